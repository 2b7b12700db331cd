#!/usr/bin/env python3
"""The project's one entry point.

    python3 build.py setup   virtual environments (.venv: bpy 5.3 on Python 3.13; .venv311: bpy 5.0.1
                             on Python 3.11) with pinned packages, and the system packages needed
    python3 build.py build   the native core as a wheel for each of those Pythons, installed into it
    python3 build.py test    setup and build where needed, then every test
                             (--long: 10,000 cases a property test; --sanitize: the core tests on an
                             ASan and UBSan build of the core)
    python3 build.py demo    setup and build where needed, then render the built-in four-light sphere
    python3 build.py package setup and build where needed, then write the Blender extension's zip
                             (the add-on with the core's wheels) into dist/
    python3 build.py bench   setup and build where needed, then run bench/ and write bench/results.md,
                             bench/results.json and bench/results.png
    python3 build.py docs    setup and build where needed, then regenerate README.md's measured tables
                             and docs/scenes/*.png (the benchmark's from its last results)
    python3 build.py cluster setup where needed, then start a one-node SLURM cluster on localhost
                             (munge, slurmctld, slurmd; state in build/cluster/) unless it is up
                             (--stop: shut it down)

Every step is idempotent: a second run checks hashes and does nothing that is already done.
Runs with any Python 3.9 or later; it never imports the project's own modules.
"""

from __future__ import annotations

import argparse
import glob
import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
NATIVE = ROOT / "native"
WHEELS = ROOT / "build" / "wheels"


class SetupError(RuntimeError):
    """Something the machine lacks; the message says what and how to get it."""


class Runtime:
    """A virtual environment the core is built for and tested in."""

    def __init__(self, name: str, python_version: str, requirements: str, test_paths: list[str]):
        self.name = name
        self.python_version = python_version
        self.venv = ROOT / name
        self.requirements = ROOT / "requirements" / requirements
        self.test_paths = test_paths

    @property
    def python(self) -> Path:
        return self.venv / "bin" / "python"

    @property
    def wheel_dir(self) -> Path:
        return WHEELS / self.name.lstrip(".")

    def wheel(self) -> Path:
        """The core's wheel built for this runtime."""
        wheels = sorted(self.wheel_dir.glob("adaptive_shading-*.whl"))
        if len(wheels) != 1:
            raise SetupError(f"expected one wheel in {self.wheel_dir}, found {len(wheels)}")
        return wheels[0]


RUNTIMES = [
    # Primary: bpy 5.3 stands for Blender 5.1 and later. Every test runs here.
    Runtime(".venv", "3.13", "py313.txt", ["tests"]),
    # bpy 5.0.1 stands for Blender 4.2 to 5.0; Debian's Blender 3.4 shares its CPython 3.11 ABI.
    Runtime(".venv311", "3.11", "py311.txt", ["tests/core", "tests/blender"]),
]

# Debian packages: the compilers for the core, and Debian's Blender 3.4 (a real `blender -b`) with
# what its system Python needs to run the batch tool.
APT_PACKAGES = ["cmake", "g++", "ninja-build", "blender", "python3-numpy", "python3-openimageio",
                "python3-matplotlib",
                # Mesa's EGL and llvmpipe, for the benchmark's OpenGL peer
                "libegl1", "libgl1-mesa-dri", "libegl-mesa0",
                # a one-node SLURM cluster (`build.py cluster`) for the farm path and its tests
                "slurm-wlm", "munge",
                # a real Blender window for the GUI tests and the README's screenshots
                "xvfb", "imagemagick", "xdotool"]


def log(message: str) -> None:
    print(f"[build.py] {message}", flush=True)


def run(cmd, quiet: bool = False, **kwargs) -> None:
    """cmd, or SetupError; quiet keeps its output unless it fails."""
    cmd = [str(c) for c in cmd]
    result = subprocess.run(cmd, **kwargs, **({"capture_output": True, "text": True} if quiet else {}))
    if result.returncode != 0:
        if quiet:
            sys.stderr.write(result.stdout + result.stderr)
        raise SetupError(f"command failed with exit status {result.returncode}: {' '.join(cmd)}")


def sha256_of(paths, extra: str = "") -> str:
    h = hashlib.sha256(extra.encode())
    for path in sorted(paths):
        h.update(str(path.relative_to(ROOT)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


# ---- system packages


def installed(package: str) -> bool:
    probe = subprocess.run(["dpkg-query", "-W", "-f=${Status}", package], capture_output=True, text=True)
    return probe.returncode == 0 and "install ok installed" in probe.stdout


def ensure_system_packages() -> None:
    if shutil.which("dpkg-query") is None or shutil.which("apt-get") is None:
        missing = [tool for tool in ("cmake", "g++", "blender") if shutil.which(tool) is None]
        if missing:
            raise SetupError(f"missing {', '.join(missing)}, and this is no Debian system with apt-get: install "
                             "them (and Blender's Python packages numpy, OpenImageIO, matplotlib) by hand")
        return
    missing = [pkg for pkg in APT_PACKAGES if not installed(pkg)]
    if not missing:
        return
    prefix = [] if os.geteuid() == 0 else (["sudo", "-n"] if shutil.which("sudo") else None)
    if prefix is None:
        raise SetupError(f"missing packages {', '.join(missing)}: run `apt-get install -y {' '.join(missing)}` as root")
    log(f"installing system packages: {' '.join(missing)} (Debian's Blender is about 800 MB)")
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    run(prefix + ["apt-get", "update", "-q"], env=env, stdout=subprocess.DEVNULL)
    run(prefix + ["apt-get", "install", "-y", "-q", *missing], env=env,
        stdout=subprocess.DEVNULL)


# ---- Pythons and virtual environments


def find_python(version: str) -> Path:
    """An interpreter of the given major.minor that can create virtual environments with pip."""
    candidates = []
    pyenv_root = os.environ.get("PYENV_ROOT") or str(Path.home() / ".pyenv")
    candidates += sorted(glob.glob(f"{pyenv_root}/versions/{version}.*/bin/python{version}"), reverse=True)
    if shutil.which("pyenv"):
        try:
            root = subprocess.run(["pyenv", "root"], capture_output=True, text=True, check=True).stdout.strip()
            candidates += sorted(glob.glob(f"{root}/versions/{version}.*/bin/python{version}"), reverse=True)
        except (subprocess.CalledProcessError, OSError):
            pass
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
    stamp = rt.venv / ".requirements.sha256"
    wanted = sha256_of([rt.requirements], extra=rt.python_version)
    if rt.python.exists() and stamp.exists() and stamp.read_text() == wanted:
        return
    if not rt.python.exists():
        interpreter = find_python(rt.python_version)
        log(f"creating {rt.name} with {interpreter}")
        run([interpreter, "-m", "venv", rt.venv])
    log(f"installing {rt.requirements.relative_to(ROOT)} into {rt.name} (bpy is about 400 MB)")
    run([rt.python, "-m", "pip", "install", "-q", "--disable-pip-version-check", "-r", rt.requirements])
    stamp.write_text(wanted)


def setup() -> None:
    ensure_system_packages()
    for rt in RUNTIMES:
        setup_runtime(rt)


# ---- the native core


def native_sources() -> list[Path]:
    return [p for p in NATIVE.rglob("*") if p.is_file() and "__pycache__" not in p.parts]


# The shipped wheels run on glibc 2.28 and later (Blender 4.2+, the VFX Reference Platform, RHEL 8):
# zig's clang compiles against glibc 2.28's symbol versions and links its own libc++ statically.
ZIG_TARGET = "x86_64-linux-gnu.2.28"
MANYLINUX_TAG = "manylinux_2_28_x86_64"


def zig_toolchain() -> dict[str, Path]:
    """build/toolchain/zig-{c++,ar,ranlib}: wrappers around the primary runtime's ziglang (pinned in
    requirements/py313.txt), since CMake wants a compiler as one executable."""
    zig = RUNTIMES[0].venv / "lib" / f"python{RUNTIMES[0].python_version}" / "site-packages" / "ziglang" / "zig"
    if not zig.exists():
        raise SetupError(f"{zig} is missing: `python3 build.py setup` installs ziglang into {RUNTIMES[0].name}")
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


def build_runtime(rt: Runtime) -> None:
    stamp = rt.venv / ".core.sha256"
    wanted = sha256_of(native_sources(), extra=f"{rt.python_version} {ZIG_TARGET} {MANYLINUX_TAG}")
    if stamp.exists() and stamp.read_text() == wanted and core_importable(rt):
        return
    tools = zig_toolchain()
    out = rt.wheel_dir
    shutil.rmtree(out, ignore_errors=True)
    unrepaired = out / "linux"
    unrepaired.mkdir(parents=True)
    log(f"building the core for {rt.name} (Python {rt.python_version}, zig c++ for glibc 2.28; the first build "
        "also compiles zig's libc++, about 3 minutes)")
    defines = {"CMAKE_CXX_COMPILER": tools["c++"], "CMAKE_AR": tools["ar"], "CMAKE_RANLIB": tools["ranlib"]}
    # zig's own cache (its libc++ for glibc 2.28) in the checkout, whatever HOME a caller gives.
    zig_cache = str(ROOT / "build" / "zig-cache")
    run([rt.python, "-m", "pip", "wheel", "-q", "--disable-pip-version-check", "--no-build-isolation", "--no-deps",
         *[f"--config-settings=cmake.define.{k}={v}" for k, v in defines.items()], "-w", unrepaired, NATIVE],
        env=dict(os.environ, ZIG_GLOBAL_CACHE_DIR=zig_cache, ZIG_LOCAL_CACHE_DIR=zig_cache))
    # auditwheel checks every symbol version against the tag and retags the wheel; it refuses if any is newer.
    tool_path = f"{RUNTIMES[0].venv / 'bin'}{os.pathsep}{os.environ.get('PATH', '')}"  # its pinned patchelf
    run([RUNTIMES[0].python, "-m", "auditwheel", "repair", "--plat", MANYLINUX_TAG, "--only-plat",
         "-w", out, *unrepaired.glob("*.whl")], env=dict(os.environ, PATH=tool_path), quiet=True)
    shutil.rmtree(unrepaired)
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
    import zipfile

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


# ---- commands


LONG_FUZZ_EXAMPLES = "10000"


def test(pytest_args: list[str], long: bool = False) -> int:
    setup()
    build()
    env = dict(os.environ)
    if long:
        env["ASS_FUZZ_EXAMPLES"] = LONG_FUZZ_EXAMPLES
        log(f"--long: {LONG_FUZZ_EXAMPLES} cases for each property test")
    status = 0
    for rt in RUNTIMES:
        log(f"tests in {rt.name}: {' '.join(rt.test_paths)}")
        result = subprocess.run([rt.python, "-m", "pytest", "-q", *rt.test_paths, *pytest_args], cwd=ROOT, env=env)
        status = status or result.returncode
    log("all tests passed" if status == 0 else f"tests failed (exit status {status})")
    return status


def sanitize_test(pytest_args: list[str]) -> int:
    """The core built with AddressSanitizer and UndefinedBehaviorSanitizer, and the core tests on it."""
    setup()
    build()
    rt = RUNTIMES[0]
    out = ROOT / "build" / "sanitize"
    pybind11_dir = subprocess.run([rt.python, "-m", "pybind11", "--cmakedir"], capture_output=True, text=True,
                                  check=True).stdout.strip()
    log("building the core with ASan and UBSan")
    run(["cmake", "-S", NATIVE, "-B", out, "-G", "Ninja", "-DADAPTIVE_SANITIZE=ON", "-DCMAKE_BUILD_TYPE=RelWithDebInfo",
         f"-Dpybind11_DIR={pybind11_dir}", f"-DPython_EXECUTABLE={rt.python}"], stdout=subprocess.DEVNULL)
    run(["cmake", "--build", out], stdout=subprocess.DEVNULL)
    library = lambda name: subprocess.run(["g++", f"-print-file-name={name}"], capture_output=True,
                                          text=True).stdout.strip()
    # ASan first; libstdc++ with it, or ASan's exception interceptor finds no __cxa_throw to forward to
    # (Python itself does not link libstdc++).
    env = dict(os.environ, PYTHONPATH=str(out), LD_PRELOAD=f"{library('libasan.so')} {library('libstdc++.so')}",
               # Python itself is not instrumented: its allocations are no leaks of ours.
               ASAN_OPTIONS="detect_leaks=0:abort_on_error=1:strict_string_checks=1",
               UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
    where = subprocess.run([rt.python, "-c", "import adaptive_shading; print(adaptive_shading.__file__)"],
                           capture_output=True, text=True, env=env, cwd=ROOT)
    if where.returncode != 0 or not where.stdout.startswith(str(out)):
        raise SetupError(f"the sanitized core does not load: {where.stderr.strip() or where.stdout.strip()}")
    log(f"core tests on {where.stdout.strip()}")
    status = subprocess.run([rt.python, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/core", *pytest_args],
                            cwd=ROOT, env=env).returncode
    log("sanitizers: clean" if status == 0 else f"sanitizers: tests failed (exit status {status})")
    return status


def demo() -> int:
    """blend_scenes/sphere_4lights.blend through the add-on's batch tool (bpy 5.3), with the reference."""
    import json

    setup()
    build()
    out = ROOT / "out" / "demo"
    scene = ROOT / "blend_scenes" / "sphere_4lights.blend"
    env = dict(os.environ, HOME=str(ROOT / "build" / "blender-home"))
    (ROOT / "build" / "blender-home").mkdir(parents=True, exist_ok=True)
    batch = subprocess.run([RUNTIMES[0].python, ROOT / "addon" / "batch.py", scene, "--out", out, "--reference",
                            "--overwrite"], cwd=ROOT, env=env)
    if batch.returncode != 0:
        return batch.returncode
    frame = json.loads((out / "stats.json").read_text())["frames"][0]
    number = f"{frame['frame']:04d}"
    shutil.copyfile(out / f"{number}.png", out / "result.png")
    shutil.copyfile(out / f"{number}_classes.png", out / "classes.png")
    print(f"demo: {scene.name} {frame['width']}x{frame['height']}: sampled {100 * frame['sampled_fraction']:.2f} %, "
          f"cost ratio {frame['cost_ratio']:.2f}, mean error {255 * frame['mean_error']:.2f}/255 -> "
          f"{(out / 'result.png').relative_to(ROOT)}, classes.png, stats.json")
    return 0


def docs(names: list[str]) -> int:
    """README.md's measured tables and docs/scenes/*.png, regenerated (the bench block from the last bench)."""
    setup()
    build()
    env = dict(os.environ, HOME=str(ROOT / "build" / "blender-home"))
    (ROOT / "build" / "blender-home").mkdir(parents=True, exist_ok=True)
    return subprocess.run([RUNTIMES[0].python, ROOT / "docs" / "update_readme.py", *names], cwd=ROOT, env=env).returncode


def bench(extra: list[str]) -> int:
    setup()
    build()
    # numpy's BLAS threads spin between calls and would steal cores from the renders being timed.
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    return subprocess.run([RUNTIMES[0].python, ROOT / "bench" / "run.py", *extra], cwd=ROOT, env=env).returncode


def manifest_version() -> str:
    for line in (ROOT / "addon" / "blender_manifest.toml").read_text().splitlines():
        if line.startswith("version"):
            return line.split("=", 1)[1].strip().strip('"')
    raise SetupError("addon/blender_manifest.toml has no version")


def blender_ext() -> list[str]:
    """Blender's own extension tool (`blender --command extension`), as the primary runtime's bpy ships it."""
    rt = RUNTIMES[0]
    found = sorted(rt.venv.glob(f"lib/python{rt.python_version}/site-packages/bpy/*/scripts/addons_core/bl_pkg/cli/"
                                "blender_ext.py"))
    if not found:
        raise SetupError(f"bpy in {rt.name} has no blender_ext.py: `python3 build.py setup` installs bpy")
    return [str(rt.python), str(found[-1])]


def manifest_wheels() -> list[str]:
    """The wheel names the manifest lists (one per line, as the manifest writes them)."""
    text = (ROOT / "addon" / "blender_manifest.toml").read_text()
    return [line.strip().strip('",').rsplit("/", 1)[-1] for line in text.splitlines()
            if line.strip().startswith('"./wheels/')]


def package() -> Path:
    """dist/adaptive_sample_shading-<version>.zip, built and validated by Blender's blender_ext.py from addon/
    (its manifest says what ships) with the core's wheels copied into addon/wheels."""
    setup()
    build()
    wheels = [rt.wheel() for rt in RUNTIMES]
    listed = manifest_wheels()
    if sorted(w.name for w in wheels) != sorted(listed):
        raise SetupError(f"addon/blender_manifest.toml lists the wheels {listed}, but the build made "
                         f"{[w.name for w in wheels]}: update the manifest's version or wheels")
    staged = ROOT / "addon" / "wheels"
    shutil.rmtree(staged, ignore_errors=True)
    staged.mkdir()
    for wheel in wheels:
        shutil.copy2(wheel, staged / wheel.name)
    out = ROOT / "dist" / f"adaptive_sample_shading-{manifest_version()}.zip"
    out.parent.mkdir(exist_ok=True)
    partial = out.with_name(out.stem + ".partial.zip")
    partial.unlink(missing_ok=True)
    run([*blender_ext(), "build", "--source-dir", ROOT / "addon", "--output-filepath", partial], quiet=True)
    run([*blender_ext(), "validate", partial], quiet=True)
    os.replace(partial, out)
    log(f"wrote {out.relative_to(ROOT)} (blender_ext.py build, validated)")
    return out


# ---- a one-node SLURM cluster on this machine


CLUSTER = ROOT / "build" / "cluster"
CLUSTER_CONF = CLUSTER / "slurm.conf"


def cluster_env() -> dict:
    return dict(os.environ, SLURM_CONF=str(CLUSTER_CONF))


def cluster_node_state() -> str | None:
    """The node's state as sinfo reports it (idle, mixed, allocated...), or None if slurmctld does not answer."""
    if not CLUSTER_CONF.exists():
        return None
    try:
        probe = subprocess.run(["sinfo", "-h", "-N", "-o", "%T"], capture_output=True, text=True, env=cluster_env(),
                               timeout=20)
    except (OSError, subprocess.TimeoutExpired):
        return None
    state = probe.stdout.strip().splitlines()
    return state[0].rstrip("*~#") if probe.returncode == 0 and state else None


def cluster_controller_conf() -> str | None:
    """The configuration file of the slurmctld that answers on this checkout's port (scontrol show
    config), or None if none answers: another checkout's cluster listens on the same port."""
    if not CLUSTER_CONF.exists():
        return None
    try:
        probe = subprocess.run(["scontrol", "show", "config"], capture_output=True, text=True, env=cluster_env(),
                               timeout=20)
    except (OSError, subprocess.TimeoutExpired):
        return None
    for line in probe.stdout.splitlines():
        key, _, value = line.partition("=")
        if key.strip() == "SLURM_CONF":
            return value.strip()
    return None


def foreign_cluster() -> str | None:
    """What to tell the user when the controller on the port is another checkout's, else None."""
    conf = cluster_controller_conf()
    if conf is None or Path(conf).resolve() == CLUSTER_CONF.resolve():
        return None
    gone = "" if Path(conf).exists() else ", which no longer exists"
    return (f"the SLURM cluster on ports 6817 and 6818 is another checkout's (its configuration {conf}{gone}): stop "
            f"it (`python3 build.py cluster --stop` in that checkout, or `SLURM_CONF={CLUSTER_CONF} scontrol "
            "shutdown` here)")


def slurm_conf(host: str, cpus: int, memory_mb: int) -> str:
    state = lambda name: CLUSTER / name
    return f"""# Written by `python3 build.py cluster`: one node, this machine, on 127.0.0.1 only.
ClusterName=adaptive-shading
SlurmctldHost={host}(127.0.0.1)
SlurmUser=root
SlurmctldPort=6817
SlurmdPort=6818
# Bind to the node's own address (127.0.0.1), never to every interface.
CommunicationParameters=NoInAddrAny,NoCtldInAddrAny
AuthType=auth/munge
# A requeued task waits this long before it runs again (Slurm's default is 120 s).
AuthInfo=cred_expire=10
StateSaveLocation={state("state")}
SlurmdSpoolDir={state("spool")}
SlurmctldPidFile={state("slurmctld.pid")}
SlurmdPidFile={state("slurmd.pid")}
SlurmctldLogFile={state("slurmctld.log")}
SlurmdLogFile={state("slurmd.log")}
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerType=sched/backfill
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
JobRequeue=1
ReturnToService=2
MinJobAge=600
SlurmdTimeout=60
NodeName={host} NodeAddr=127.0.0.1 NodeHostname={host} CPUs={cpus} RealMemory={memory_mb} State=UNKNOWN
PartitionName=local Nodes={host} Default=YES MaxTime=INFINITE State=UP
"""


def cluster_listening_beyond_loopback() -> list[str]:
    """The addresses slurmctld or slurmd listen on other than loopback (ss from iproute2)."""
    if shutil.which("ss") is None:
        return []
    sockets = subprocess.run(as_root(["ss", "-ltnpH"]), capture_output=True, text=True).stdout.splitlines()
    local = [line.split()[3] for line in sockets if "slurmctld" in line or "slurmd" in line]
    return [a for a in local if not (a.startswith("127.") or a.startswith("[::1]"))]


def port_in_use(port: int) -> bool:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        return probe.connect_ex(("127.0.0.1", port)) == 0


def as_root(cmd: list) -> list:
    if os.geteuid() == 0:
        return [str(c) for c in cmd]
    if shutil.which("sudo"):
        return ["sudo", "-n", *map(str, cmd)]
    raise SetupError("the SLURM daemons run as root: run `python3 build.py cluster` as root (or with sudo)")


def start_munge() -> None:
    if subprocess.run(["sh", "-c", "munge -n | unmunge"], capture_output=True).returncode == 0:
        return
    log("starting munged")
    run(as_root(["install", "-d", "-o", "munge", "-g", "munge", "-m", "0755", "/run/munge"]))
    run(as_root(["runuser", "-u", "munge", "--", "/usr/sbin/munged"]))


def cluster(stop: bool = False) -> int:
    import time

    if stop:
        if cluster_node_state() is None:
            log("no cluster of this checkout is running")
            return 0
        foreign = foreign_cluster()
        if foreign is not None:
            log(f"no cluster of this checkout is running; {foreign}")
            return 0
        run(as_root(["scontrol", "shutdown"]), env=cluster_env())
        log("cluster stopped")
        return 0
    setup()
    state = cluster_node_state()
    if state is not None:
        foreign = foreign_cluster()
        if foreign is not None:
            raise SetupError(f"{foreign}, and run this again")
        log(f"the cluster is already up: node {state}; export SLURM_CONF={CLUSTER_CONF}")
        return 0
    import socket

    host = socket.gethostname().split(".")[0]
    cpus = os.cpu_count() or 1
    memory_mb = int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**20 * 0.9)
    for folder in ("state", "spool"):
        (CLUSTER / folder).mkdir(parents=True, exist_ok=True)
    CLUSTER_CONF.write_text(slurm_conf(host, cpus, memory_mb))
    start_munge()
    log(f"starting slurmctld and slurmd: one node {host}, {cpus} CPUs, {memory_mb} MB, on 127.0.0.1")
    # Daemons left by an earlier start (say, slurmd without its controller) go first.
    stale = [CLUSTER / f"{daemon}.pid" for daemon in ("slurmctld", "slurmd") if (CLUSTER / f"{daemon}.pid").exists()]
    for pid_file in stale:
        subprocess.run(as_root(["pkill", "-F", pid_file]), capture_output=True)
    if stale:
        time.sleep(0.5)  # their ports free up
    busy = [port for port in (6817, 6818) if port_in_use(port)]
    if busy:
        raise SetupError(f"port(s) {', '.join(map(str, busy))} are in use, by another SLURM cluster or daemon: stop it "
                         "(`python3 build.py cluster --stop` in its checkout, or `scontrol shutdown`) and run this again")
    run(as_root(["slurmctld", "-f", CLUSTER_CONF]), env=cluster_env())
    run(as_root(["slurmd", "-f", CLUSTER_CONF]), env=cluster_env())
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        state = cluster_node_state()
        if state in ("idle", "mixed", "allocated"):
            exposed = cluster_listening_beyond_loopback()
            if exposed:
                run(as_root(["scontrol", "shutdown"]), env=cluster_env())
                raise SetupError(f"the daemons listened on {', '.join(exposed)}, beyond localhost, so the cluster "
                                 f"was shut down: make `{host}` resolve to 127.0.0.1 (/etc/hosts) and start it again")
            log(f"cluster up: node {host} {state}, listening on 127.0.0.1 only; export SLURM_CONF={CLUSTER_CONF}")
            return 0
        time.sleep(0.5)
    raise SetupError(f"the node did not come up within 60 s (state {state}): see {CLUSTER}/slurmctld.log and "
                     "slurmd.log")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    sub.add_parser("setup", help="create the virtual environments and install what the project needs")
    sub.add_parser("build", help="build and install the native core (incremental)")
    t = sub.add_parser("test", help="set up, build and run every test; extra arguments go to pytest")
    t.add_argument("--long", action="store_true", help="10,000 cases for each property test")
    t.add_argument("--sanitize", action="store_true",
                   help="build the core with ASan and UBSan and run the core tests on it instead")
    t.add_argument("pytest_args", nargs=argparse.REMAINDER)
    sub.add_parser("demo", help="render the built-in four-light sphere into out/demo")
    sub.add_parser("package", help="write the Blender extension zip into dist/")
    b = sub.add_parser("bench", help="run the benchmarks into bench/results.md; extra arguments go to bench/run.py")
    b.add_argument("bench_args", nargs=argparse.REMAINDER)
    c = sub.add_parser("cluster", help="start a one-node SLURM cluster on localhost (build/cluster/)")
    c.add_argument("--stop", action="store_true", help="shut the cluster down")
    d = sub.add_parser("docs", help="regenerate every measured table and figure in README.md (docs/update_readme.py)")
    d.add_argument("names", nargs="*", help="only these blocks (scenes, pipe, paper, goals, certify, jitter, bench)")
    args = parser.parse_args(argv)
    try:
        if args.command == "setup":
            setup()
            return 0
        if args.command == "build":
            setup()
            build()
            return 0
        if args.command == "test":
            if args.sanitize:
                return sanitize_test(args.pytest_args)
            return test(args.pytest_args, long=args.long)
        if args.command == "demo":
            return demo()
        if args.command == "package":
            package()
            return 0
        if args.command == "bench":
            return bench(args.bench_args)
        if args.command == "docs":
            return docs(args.names)
        if args.command == "cluster":
            return cluster(stop=args.stop)
    except SetupError as e:
        print(f"build.py: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
