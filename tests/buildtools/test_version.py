"""One version: VERSION. CMake and the wheel's metadata read it; the extension manifest and the
add-on's bl_info must repeat it as literals, since Blender reads both without running any code (the
manifest as TOML, bl_info by parsing __init__.py), so this test holds them to it."""

import ast
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
VERSION = (ROOT / "VERSION").read_text().strip()


def test_the_version_is_one_semantic_version():
    assert re.fullmatch(r"\d+\.\d+\.\d+", VERSION), VERSION


def test_the_manifest_states_the_version_and_lists_wheels_of_it():
    manifest = (ROOT / "addon" / "blender_manifest.toml").read_text()
    assert re.findall(r'^version = "([^"]+)"', manifest, re.M) == [VERSION]
    wheels = re.findall(r'"\./wheels/adaptive_shading-([^-]+)-', manifest)
    assert len(wheels) == 2 and set(wheels) == {VERSION}, wheels


def test_bl_info_states_the_version():
    tree = ast.parse((ROOT / "addon" / "__init__.py").read_text())
    (bl_info,) = [ast.literal_eval(node.value) for node in tree.body if isinstance(node, ast.Assign)
                  and any(getattr(t, "id", None) == "bl_info" for t in node.targets)]
    assert ".".join(map(str, bl_info["version"])) == VERSION


def test_the_core_build_reads_the_version_file_and_types_none():
    cmake = (ROOT / "native" / "CMakeLists.txt").read_text()
    assert "../VERSION" in cmake and not re.search(r"project\([^)]*VERSION \d", cmake)
    pyproject = (ROOT / "native" / "pyproject.toml").read_text()
    assert 'input = "../VERSION"' in pyproject and not re.search(r'^version\s*=', pyproject, re.M)


def test_the_built_core_reports_the_version():
    reported = subprocess.run([sys.executable, "-c", "import adaptive_shading; print(adaptive_shading.__version__)"],
                              capture_output=True, text=True, cwd="/")
    assert reported.returncode == 0, reported.stderr
    assert reported.stdout.strip() == VERSION
