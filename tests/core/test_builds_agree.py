"""Every build of the core gives the same bytes for the same input: the cp311 and cp313 wheels (each
runtime runs this test and asks the other), and the shipped manylinux_2_28 wheel (zig's clang and
libc++) against a build with the system's g++ and libstdc++ (in the primary runtime: with the wheels
agreeing, that says the same of the other's)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]


def digests(python: str, core_dir: Path | None = None, installed: bool = False) -> tuple[str, dict]:
    """The core file that python loads and its digest per case: the core in core_dir, or with installed
    the runtime's own wheel (not a sanitizer build's PYTHONPATH), else whichever this process uses."""
    env = dict(os.environ)
    if core_dir is not None or installed:
        for name in ("PYTHONPATH", "LD_PRELOAD"):
            env.pop(name, None)
    if core_dir is not None:
        env["PYTHONPATH"] = str(core_dir)
    run = subprocess.run([python, "-m", "tests.core.builds_cases"], capture_output=True, text=True, cwd=ROOT, env=env)
    assert run.returncode == 0, run.stderr[-3000:]
    report = json.loads(run.stdout.strip().splitlines()[-1])
    return report["core"], report["digests"]


def test_cp311_and_cp313_builds_agree_bit_for_bit():
    other = ROOT / (".venv311" if sys.version_info[:2] == (3, 13) else ".venv") / "bin" / "python"
    if not other.exists():
        pytest.skip(f"the other runtime, {other}, is missing: `python3 build.py setup` makes both")
    (_, ours), (_, theirs) = digests(sys.executable), digests(str(other))
    assert ours.keys() == theirs.keys() and len(ours) >= 20
    assert ours == theirs


def system_compiler_build(out: Path) -> Path:
    """The core built by CMake with the system's g++ (the development toolchain), incrementally."""
    import pybind11

    configure = ["cmake", "-S", str(ROOT / "native"), "-B", str(out), "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release",
                 "-DCMAKE_CXX_COMPILER=g++", f"-Dpybind11_DIR={pybind11.get_cmake_dir()}",
                 f"-DPython_EXECUTABLE={sys.executable}"]
    # The toolchain runs without a sanitizer run's preloaded runtime, which is for the core alone.
    env = {name: value for name, value in os.environ.items() if name != "LD_PRELOAD"}
    for cmd in (configure, ["cmake", "--build", str(out)]):
        run = subprocess.run(cmd, capture_output=True, text=True, env=env)
        assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    return out


def needed_libraries(shared_object: str) -> list[str]:
    dynamic = subprocess.run(["objdump", "-p", shared_object], capture_output=True, text=True, check=True).stdout
    return [line.split()[1] for line in dynamic.splitlines() if line.strip().startswith("NEEDED")]


def test_the_manylinux_wheel_renders_the_bytes_of_a_system_compiler_build():
    tag = f"cp{sys.version_info.major}{sys.version_info.minor}"
    gcc_dir = system_compiler_build(ROOT / "build" / f"gcc-{tag}")
    wheel_core, wheel_digests = digests(sys.executable, installed=True)
    gcc_core, gcc_digests = digests(sys.executable, gcc_dir)
    assert "site-packages" in wheel_core and gcc_core.startswith(str(gcc_dir))
    # Two different C++ standard libraries: a difference in their algorithms would show here.
    assert "libstdc++.so.6" in needed_libraries(gcc_core) and "libstdc++.so.6" not in needed_libraries(wheel_core)
    assert len(wheel_digests) >= 20 and wheel_digests == gcc_digests


def test_the_cases_reach_the_paths_whose_tests_run_in_the_primary_runtime_only():
    """builds_cases stands for test_shadows, test_textures and test_far_from_origin in the other
    runtime (buildtools/environment.py): its cases must trace shadow rays, read textures and sit far away."""
    import adaptive_shading

    from .builds_cases import primary_only_cases

    stats = {name: adaptive_shading.render(scene, settings)["stats"] for name, scene, settings in primary_only_cases()}
    assert all(s["covered_pixels"] > 1000 for s in stats.values())
    shadowed = [s for name, s in stats.items() if name.startswith("shadow")]
    textured = [s for name, s in stats.items() if name.startswith("texture")]
    assert len(shadowed) >= 8 and all(s["shadow_rays_blocked"] > 0 for s in shadowed)
    assert len(textured) >= 8 and all(s["texture_lookups"] > 0 for s in textured)
    far = [scene for name, scene, _ in primary_only_cases() if name.startswith("far/")]
    assert far and all(abs(np.asarray(scene["triangles"])).min() > 1e5 for scene in far)
