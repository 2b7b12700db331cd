"""System packages (only those a command needs), Pythons and the two virtual environments."""

from __future__ import annotations

import glob
import os
import shutil
import subprocess
from pathlib import Path

from .common import ROOT, WHEELS, SetupError, log, run, sha256_of


class Runtime:
    """A virtual environment the core is built for and tested in."""

    def __init__(self, name: str, python_version: str, requirements: str, test_paths: list,
                 primary_only: tuple = ()):
        self.name = name
        self.python_version = python_version
        self.venv = ROOT / name
        self.requirements = ROOT / "requirements" / requirements
        self.test_paths = test_paths
        self.primary_only = primary_only  # tests under test_paths that this runtime leaves to the primary

    @property
    def python(self) -> Path:
        return self.venv / "bin" / "python"

    @property
    def wheel_dir(self) -> Path:
        return WHEELS / self.name.lstrip(".")

    @property
    def site_packages(self) -> Path:
        return self.venv / "lib" / f"python{self.python_version}" / "site-packages"

    def wheel(self) -> Path:
        """The core's wheel built for this runtime."""
        wheels = sorted(self.wheel_dir.glob("adaptive_shading-*.whl"))
        if len(wheels) != 1:
            raise SetupError(f"expected one wheel in {self.wheel_dir}, found {len(wheels)}")
        return wheels[0]


# Core tests of the C++ renderer's behaviour against NumPy references, oracles and properties: minutes of
# NumPy and rendering that depend on no runtime. Both wheels compile the same sources with the same zig
# toolchain and flags (only the pybind11 glue differs), and tests/core/test_builds_agree.py checks in
# both runtimes that they give the same bytes, on cases that include these paths (shadows, textures,
# certify, far from the origin: builds_cases.py). The second runtime keeps the rest of tests/core
# (the bindings: bad input, output arrays, threads and the GIL, every instruction set) and the bpy tests.
RUNTIME_INDEPENDENT_CORE_TESTS = (
    "tests/core/test_shadows.py",
    "tests/core/test_textures.py",
    "tests/core/test_certify.py",
    "tests/core/test_reference.py",
    "tests/core/test_far_from_origin.py",
    "tests/core/test_oracle.py",
    "tests/core/test_fuzz.py::test_phong_matches_the_reference_wherever_it_is_defined",
    # The g++ build against the manylinux wheel (a CMake build of its own, 1-2 min): the primary
    # runtime's, with both runtimes' wheels agreeing (test_cp311_and_cp313_builds_agree_bit_for_bit),
    # says the same of the cp311 wheel.
    "tests/core/test_builds_agree.py::test_the_manylinux_wheel_renders_the_bytes_of_a_system_compiler_build",
)

RUNTIMES = [
    # Primary: bpy 5.3 stands for Blender 5.1 and later. Every test runs here.
    Runtime(".venv", "3.13", "py313.txt", ["tests"]),
    # bpy 5.0.1 stands for Blender 4.2 to 5.0; Debian's Blender 3.4 shares its CPython 3.11 ABI.
    Runtime(".venv311", "3.11", "py311.txt", ["tests/core", "tests/blender"],
            primary_only=RUNTIME_INDEPENDENT_CORE_TESTS),
]
PRIMARY = RUNTIMES[0]

# Debian packages by what needs them.
APT_GROUPS = {
    "compilers": ["cmake", "g++", "ninja-build"],
    # Debian's Blender 3.4 (a real `blender -b`) and what its system Python needs to run the batch tool
    "blender": ["blender", "python3-numpy", "python3-openimageio", "python3-matplotlib"],
    # Mesa's EGL and llvmpipe, for the benchmark's OpenGL peer
    "gl": ["libegl1", "libgl1-mesa-dri", "libegl-mesa0"],
    # a one-node SLURM cluster (`build.py cluster`) for the farm path and its tests
    "cluster": ["slurm-wlm", "munge"],
    # a real Blender window for the GUI tests and the docs' screenshots
    "window": ["xvfb", "imagemagick", "xdotool"],
    # the Flamenco job type's compiler test runs the job type in Node.js
    "node": ["nodejs"],
}
COMMAND_NEEDS = {
    "setup": list(APT_GROUPS),
    "test": list(APT_GROUPS),
    "build": ["compilers"],
    "demo": ["compilers"],
    "package": ["compilers"],
    "mutants": ["compilers"],
    "bench": ["compilers", "blender", "gl"],
    "docs": ["compilers", "blender", "gl", "window"],
    "cluster": ["blender", "cluster"],
}


def apt_packages(command: str) -> list:
    return [pkg for group in COMMAND_NEEDS[command] for pkg in APT_GROUPS[group]]


def installed(package: str) -> bool:
    probe = subprocess.run(["dpkg-query", "-W", "-f=${Status}", package], capture_output=True, text=True)
    return probe.returncode == 0 and "install ok installed" in probe.stdout


def ensure_system_packages(command: str) -> None:
    wanted = apt_packages(command)
    if shutil.which("dpkg-query") is None or shutil.which("apt-get") is None:
        missing = [tool for tool in ("cmake", "g++") if shutil.which(tool) is None]
        if missing:
            raise SetupError(f"missing {', '.join(missing)}, and this is no Debian system with apt-get: install "
                             f"them by hand (Debian names everything `{command}` needs: {' '.join(wanted)})")
        return
    missing = [pkg for pkg in wanted if not installed(pkg)]
    if not missing:
        return
    prefix = [] if os.geteuid() == 0 else (["sudo", "-n"] if shutil.which("sudo") else None)
    if prefix is None:
        raise SetupError(f"missing packages {', '.join(missing)}: run `apt-get install -y {' '.join(missing)}` as root")
    big = " (Debian's Blender is about 800 MB)" if "blender" in missing else ""
    log(f"installing system packages: {' '.join(missing)}{big}")
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    run(prefix + ["apt-get", "update", "-q"], env=env, stdout=subprocess.DEVNULL)
    run(prefix + ["apt-get", "install", "-y", "-q", *missing], env=env, stdout=subprocess.DEVNULL)


def find_python(version: str) -> Path:
    """An interpreter of the given major.minor that can create virtual environments with pip."""
    candidates = []
    pyenv_roots = [os.environ.get("PYENV_ROOT") or str(Path.home() / ".pyenv")]
    if shutil.which("pyenv"):
        try:
            pyenv_roots.append(subprocess.run(["pyenv", "root"], capture_output=True, text=True,
                                              check=True).stdout.strip())
        except (subprocess.CalledProcessError, OSError):
            pass
    for root in pyenv_roots:
        candidates += sorted(glob.glob(f"{root}/versions/{version}.*/bin/python{version}"), reverse=True)
    found = shutil.which(f"python{version}")
    if found:
        candidates.append(found)
    for candidate in candidates:
        probe = subprocess.run([candidate, "-c", "import venv, ensurepip, sys; print(sys.version_info[:2])"],
                               capture_output=True, text=True)
        if probe.returncode == 0 and probe.stdout.strip() == str(tuple(int(p) for p in version.split("."))):
            return Path(candidate)
    raise SetupError(f"no Python {version} with venv and ensurepip was found (looked in pyenv and PATH); "
                     f"install it with `pyenv install {version}` and run build.py again")


def setup_runtime(rt: Runtime) -> None:
    """rt's virtual environment with its pinned requirements, and the checkout on its path (a .pth
    file, what an editable install writes), so that addon, blend_scenes, bench, docs and tests import
    from any folder."""
    checkout_on_path(rt)
    stamp = rt.venv / ".requirements.sha256"
    wanted = sha256_of([rt.requirements], extra=rt.python_version)
    if rt.python.exists() and stamp.exists() and stamp.read_text() == wanted:
        return
    if not rt.python.exists():
        interpreter = find_python(rt.python_version)
        log(f"creating {rt.name} with {interpreter}")
        run([interpreter, "-m", "venv", rt.venv])
        checkout_on_path(rt)
    log(f"installing {rt.requirements.relative_to(ROOT)} into {rt.name} (bpy is about 400 MB)")
    pip = [rt.python, "-m", "pip", "install", "-q", "--disable-pip-version-check"]
    run([*pip, "-r", rt.requirements])
    stamp.write_text(wanted)


def checkout_on_path(rt: Runtime) -> None:
    if not rt.site_packages.is_dir():
        return  # the venv is made first; setup_runtime calls this again after
    pth = rt.site_packages / "adaptive_sample_shading_checkout.pth"
    if not pth.exists() or pth.read_text() != f"{ROOT}\n":
        pth.write_text(f"{ROOT}\n")


def setup(command: str = "setup") -> None:
    ensure_system_packages(command)
    for rt in RUNTIMES:
        setup_runtime(rt)
