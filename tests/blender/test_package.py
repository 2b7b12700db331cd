"""The extension zip of `python3 build.py package` passes Blender's own validator, carries
manylinux_2_28 wheels, and installs into a fresh Blender and renders with its bundled core (for
this runtime's Python: cp313 under bpy 5.3, cp311 under bpy 5.0.1)."""

import json
import re
import subprocess
import sys
import zipfile

from pathlib import Path

import pytest

from .conftest import ROOT

VERSION = (ROOT / "VERSION").read_text().strip()

INSTALL_AND_RENDER = r"""
import glob, importlib.util, json, os, sys
import bpy

zip_path, out = sys.argv[-2], sys.argv[-1]
result = bpy.ops.extensions.package_install_files(filepath=zip_path, repo="user_default", enable_on_install=True)
home = os.environ["HOME"]
tag = f"cpython-{sys.version_info.major}{sys.version_info.minor}"
bundled = glob.glob(f"{home}/.config/blender/*/extensions/.local/lib/python3.*/site-packages/adaptive_shading.{tag}*.so")
# Load the core from the extension's own wheel (not the development copy), and let the add-on use it.
spec = importlib.util.spec_from_file_location("adaptive_shading", bundled[0])
core = importlib.util.module_from_spec(spec)
spec.loader.exec_module(core)
sys.modules["adaptive_shading"] = core

scene = bpy.context.scene
scene.render.engine = "ADAPTIVE_SAMPLE_SHADING"
scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 80, 60, 100
scene.render.image_settings.file_format = "PNG"
scene.render.filepath = out
bpy.ops.render.render(write_still=True)
print("RESULT " + json.dumps({
    "install": sorted(result), "bundled": bundled, "core_file": sys.modules["adaptive_shading"].__file__,
    "enabled": [k for k in bpy.context.preferences.addons.keys() if "adaptive_sample_shading" in k],
    "settings": hasattr(scene, "adaptive_shading"),
    "stats": scene.adaptive_shading.stats.as_dict() if hasattr(scene, "adaptive_shading") else {},
}))
"""


@pytest.fixture(scope="module")
def package_zip():
    built = subprocess.run([sys.executable, str(ROOT / "build.py"), "package"], capture_output=True, text=True)
    assert built.returncode == 0, built.stderr
    zips = sorted((ROOT / "dist").glob("adaptive_sample_shading-*.zip"))
    assert len(zips) == 1
    return zips[0]


def test_zip_holds_the_manifest_the_add_on_and_both_wheels(package_zip):
    names = zipfile.ZipFile(package_zip).namelist()
    assert {"blender_manifest.toml", "__init__.py", "batch.py", "blender/engine.py", "io/frame.py"} <= set(names)
    # Scene builders, paper tables and tests do not ship.
    assert not [n for n in names if n.split("/")[-1] in ("procedural.py", "paper_scenes.py", "paper_table.py", "demo.py")
                or n.startswith("tests/")]
    wheels = [n for n in names if n.startswith("wheels/")]
    assert any("cp311" in w for w in wheels) and any("cp313" in w for w in wheels)
    manifest = zipfile.ZipFile(package_zip).read("blender_manifest.toml").decode()
    assert 'id = "adaptive_sample_shading"' in manifest and 'blender_version_min = "4.2.0"' in manifest
    for wheel in wheels:
        assert f'"./{wheel}"' in manifest


def primary_python() -> Path:
    return ROOT / ".venv" / "bin" / "python"


def blender_ext() -> list[str]:
    tool = sorted(ROOT.glob(".venv/lib/python3.13/site-packages/bpy/*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    assert tool, "bpy 5.3 in .venv ships blender_ext.py"
    return [str(primary_python()), str(tool[-1])]


def test_blender_ext_validate_accepts_the_zip(package_zip):
    run = subprocess.run([*blender_ext(), "validate", str(package_zip)], capture_output=True, text=True)
    assert run.returncode == 0 and "FATAL" not in run.stdout + run.stderr, run.stdout + run.stderr
    manifest = zipfile.ZipFile(package_zip).read("blender_manifest.toml").decode()
    tagline = re.search(r'^tagline = "(.*)"$', manifest, re.M).group(1)
    assert 0 < len(tagline) <= 64
    # The one platform listed is the one every wheel is for.
    assert re.search(r'^platforms = \["linux-x64"\]$', manifest, re.M)
    wheels = [n for n in zipfile.ZipFile(package_zip).namelist() if n.endswith(".whl")]
    assert len(wheels) == 2 and all(w.endswith("-manylinux_2_28_x86_64.whl") for w in wheels)


def test_a_studio_repository_indexes_the_zip(package_zip, tmp_path):
    (tmp_path / package_zip.name).write_bytes(package_zip.read_bytes())
    run = subprocess.run([*blender_ext(), "server-generate", f"--repo-dir={tmp_path}"], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    (entry,) = json.loads((tmp_path / "index.json").read_text())["data"]
    assert (entry["id"], entry["version"], entry["platforms"]) == ("adaptive_sample_shading", VERSION, ["linux-x64"])
    assert entry["archive_url"].endswith(package_zip.name)


def glibc_versions(shared_object: Path) -> set[tuple[int, ...]]:
    """The GLIBC_ symbol versions the module asks of the dynamic linker."""
    symbols = subprocess.run(["objdump", "-T", str(shared_object)], capture_output=True, text=True, check=True).stdout
    return {tuple(int(p) for p in v.split(".")) for v in re.findall(r"\bGLIBC_([0-9.]+)\b", symbols)}


@pytest.mark.parametrize("tag", ["cp311", "cp313"])
def test_each_wheel_is_manylinux_2_28(package_zip, tag, tmp_path):
    archive = zipfile.ZipFile(package_zip)
    (wheel,) = [n for n in archive.namelist() if n.startswith(f"wheels/adaptive_shading-{VERSION}-{tag}-{tag}-")]
    path = Path(archive.extract(wheel, tmp_path))
    shown = subprocess.run([str(primary_python()), "-m", "auditwheel", "show", str(path)], capture_output=True,
                           text=True)
    assert shown.returncode == 0, shown.stderr
    consistent = re.search(r'consistent with\s+the following platform tag: "manylinux_2_(\d+)_x86_64"', shown.stdout)
    assert consistent and int(consistent.group(1)) <= 28, shown.stdout
    (module,) = [n for n in zipfile.ZipFile(path).namelist() if n.endswith(".so")]
    versions = glibc_versions(Path(zipfile.ZipFile(path).extract(module, tmp_path / "so")))
    assert versions and max(versions) <= (2, 28), sorted(versions)[-3:]
    needed = subprocess.run(["objdump", "-p", str(tmp_path / "so" / module)], capture_output=True, text=True).stdout
    assert "libstdc++" not in needed and "libgcc_s" not in needed


def test_zip_installs_as_an_extension_and_renders(package_zip, tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    out = tmp_path / "frame.png"
    run = subprocess.run([sys.executable, "-c", INSTALL_AND_RENDER, str(package_zip), str(out)],
                         capture_output=True, text=True, env={"HOME": str(home), "PATH": "/usr/bin:/bin"},
                         cwd=tmp_path, timeout=300)
    lines = [l for l in run.stdout.splitlines() if l.startswith("RESULT ")]
    assert run.returncode == 0 and lines, run.stdout[-3000:] + run.stderr[-3000:]
    report = json.loads(lines[-1][len("RESULT "):])
    assert report["install"] == ["FINISHED"]
    assert report["enabled"] == ["bl_ext.user_default.adaptive_sample_shading"]
    assert report["bundled"] and report["core_file"] == report["bundled"][0]
    assert report["settings"] and 0 < report["stats"]["sampled_fraction"] < 1
    assert out.exists() and out.stat().st_size > 0
