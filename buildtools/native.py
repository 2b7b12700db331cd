"""The native core: wheels built with zig's clang for glibc 2.28, retagged by auditwheel, installed
into each runtime, and the bare module unpacked where Debian's Blender finds it."""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import zipfile
from pathlib import Path

from .common import NATIVE, ROOT, SetupError, log, run, sha256_of
from .environment import PRIMARY, RUNTIMES, Runtime

# The shipped wheels run on glibc 2.28 and later (Blender 4.2+, the VFX Reference Platform, RHEL 8):
# zig's clang compiles against glibc 2.28's symbol versions and links its own libc++ statically.
ZIG_TARGET = "x86_64-linux-gnu.2.28"
MANYLINUX_TAG = "manylinux_2_28_x86_64"


def native_sources() -> list:
    """What the core's build reads: native/ but the mutation list, and VERSION (CMake and the
    wheel's metadata read it)."""
    return [p for p in NATIVE.rglob("*") if p.is_file() and "__pycache__" not in p.parts
            and p.name != "mutants.txt"] + [ROOT / "VERSION"]


def zig_toolchain() -> dict:
    """build/toolchain/zig-{c++,ar,ranlib}: wrappers around the primary runtime's ziglang (pinned in
    requirements/py313.txt), since CMake wants a compiler as one executable."""
    zig = PRIMARY.site_packages / "ziglang" / "zig"
    if not zig.exists():
        raise SetupError(f"{zig} is missing: `python3 build.py setup` installs ziglang into {PRIMARY.name}")
    folder = ROOT / "build" / "toolchain"
    folder.mkdir(parents=True, exist_ok=True)
    tools = {}
    for tool, args in (("c++", f"c++ -target {ZIG_TARGET}"), ("ar", "ar"), ("ranlib", "ranlib")):
        path = folder / f"zig-{tool}"
        text = f'#!/bin/sh\nexec "{zig}" {args} "$@"\n'
        if not path.exists() or path.read_text() != text:
            path.write_text(text)
            path.chmod(0o755)
        tools[tool] = path
    return tools


def build_wheel(rt: Runtime) -> None:
    """rt's wheel in rt.wheel_dir: pip wheel with the zig toolchain, then auditwheel's tag."""
    tools = zig_toolchain()
    out = rt.wheel_dir
    shutil.rmtree(out, ignore_errors=True)
    unrepaired = out / "linux"
    unrepaired.mkdir(parents=True)
    defines = {"CMAKE_CXX_COMPILER": tools["c++"], "CMAKE_AR": tools["ar"], "CMAKE_RANLIB": tools["ranlib"]}
    # zig's own cache (its libc++ for glibc 2.28) in the checkout, whatever HOME a caller gives.
    zig_cache = str(ROOT / "build" / "zig-cache")
    run([rt.python, "-m", "pip", "wheel", "-q", "--disable-pip-version-check", "--no-build-isolation", "--no-deps",
         *[f"--config-settings=cmake.define.{k}={v}" for k, v in defines.items()], "-w", unrepaired, NATIVE],
        env=dict(os.environ, ZIG_GLOBAL_CACHE_DIR=zig_cache, ZIG_LOCAL_CACHE_DIR=zig_cache))
    # auditwheel checks every symbol version against the tag and retags the wheel; it refuses if any is newer.
    tool_path = f"{PRIMARY.venv / 'bin'}{os.pathsep}{os.environ.get('PATH', '')}"  # its pinned patchelf
    run([PRIMARY.python, "-m", "auditwheel", "repair", "--plat", MANYLINUX_TAG, "--only-plat",
         "-w", out, *unrepaired.glob("*.whl")], env=dict(os.environ, PATH=tool_path), quiet=True)
    shutil.rmtree(unrepaired)


def build_runtime(rt: Runtime) -> None:
    stamp = rt.venv / ".core.sha256"
    wanted = sha256_of(native_sources(), extra=f"{rt.python_version} {ZIG_TARGET} {MANYLINUX_TAG}")
    if stamp.exists() and stamp.read_text() == wanted and core_importable(rt):
        return
    log(f"building the core for {rt.name} (Python {rt.python_version}, zig c++ for glibc 2.28; the first build "
        "also compiles zig's libc++, about 3 minutes)")
    build_wheel(rt)
    run([rt.python, "-m", "pip", "install", "-q", "--disable-pip-version-check", "--force-reinstall", "--no-deps",
         rt.wheel()])
    if not core_importable(rt):
        raise SetupError(f"the core was built but does not import in {rt.name}")
    stamp.write_text(wanted)


def core_importable(rt: Runtime) -> bool:
    return subprocess.run([rt.python, "-c", "import adaptive_shading"], capture_output=True, cwd="/").returncode == 0


def blender_site(rt: Runtime) -> Path:
    """Where a Blender with its own CPython of this version finds the core (Debian's Blender 3.4 runs
    the system Python 3.11): the batch tool looks here in a checkout."""
    return ROOT / "build" / "blender-site" / f"python{rt.python_version}"


def unpack_for_blender(rt: Runtime) -> None:
    wheel = rt.wheel()
    site = blender_site(rt)
    stamp = site / ".wheel"
    digest = hashlib.sha256(wheel.read_bytes()).hexdigest()
    if stamp.exists() and stamp.read_text() == digest:
        return
    shutil.rmtree(site, ignore_errors=True)
    site.mkdir(parents=True)
    with zipfile.ZipFile(wheel) as z:
        for name in z.namelist():
            if name.endswith(".so"):
                z.extract(name, site)
    stamp.write_text(digest)


def build() -> None:
    for rt in RUNTIMES:
        build_runtime(rt)
        unpack_for_blender(rt)
