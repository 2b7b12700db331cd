"""The test runs: every test in both runtimes, the core tests on a sanitizer build, and lizard's
report on function length and complexity (a report, not a gate)."""

from __future__ import annotations

import os
import subprocess

from .common import NATIVE, ROOT, SetupError, log, run
from .daemons import stopping_what_starts
from .environment import PRIMARY, RUNTIMES

LONG_FUZZ_EXAMPLES = "10000"
# lizard's limits: functions over 100 lines or cyclomatic complexity 30 are listed.
LIZARD_ARGS = ["-L", "100", "-C", "30", "native/src", "addon"]


def test(pytest_args: list, long: bool = False) -> int:
    """Every test in each runtime; the daemons the tests start (the SLURM cluster) are stopped after."""
    env = dict(os.environ)
    if long:
        env["ASS_FUZZ_EXAMPLES"] = LONG_FUZZ_EXAMPLES
        log(f"--long: {LONG_FUZZ_EXAMPLES} cases for each property test")
    status = 0
    with stopping_what_starts():
        for rt in RUNTIMES:
            leaves = f" (the primary runtime alone runs {', '.join(rt.primary_only)})" if rt.primary_only else ""
            log(f"tests in {rt.name}: {' '.join(rt.test_paths)}{leaves}")
            deselect = [f"--deselect={test}" for test in rt.primary_only]
            result = subprocess.run([rt.python, "-m", "pytest", "-q", *rt.test_paths, *deselect, *pytest_args],
                                    cwd=ROOT, env=env)
            status = status or result.returncode
    lizard_report()
    log("all tests passed" if status == 0 else f"tests failed (exit status {status})")
    return status


def lizard_report() -> None:
    """The functions over lizard's limits, printed; the exit status does not depend on them."""
    log(f"lizard {' '.join(LIZARD_ARGS)} (a report, not a gate):")
    subprocess.run([PRIMARY.python, "-m", "lizard", "-w", *LIZARD_ARGS], cwd=ROOT)


def compiler_library(name: str) -> str:
    return subprocess.run(["g++", f"-print-file-name={name}"], capture_output=True, text=True).stdout.strip()


def sanitize_test(pytest_args: list) -> int:
    """The core built with AddressSanitizer and UndefinedBehaviorSanitizer, and the core tests on it."""
    out = ROOT / "build" / "sanitize"
    pybind11_dir = subprocess.run([PRIMARY.python, "-m", "pybind11", "--cmakedir"], capture_output=True, text=True,
                                  check=True).stdout.strip()
    log("building the core with ASan and UBSan")
    run(["cmake", "-S", NATIVE, "-B", out, "-G", "Ninja", "-DADAPTIVE_SANITIZE=ON", "-DCMAKE_BUILD_TYPE=RelWithDebInfo",
         f"-Dpybind11_DIR={pybind11_dir}", f"-DPython_EXECUTABLE={PRIMARY.python}"], stdout=subprocess.DEVNULL)
    run(["cmake", "--build", out], stdout=subprocess.DEVNULL)
    # ASan first; libstdc++ with it, or ASan's exception interceptor finds no __cxa_throw to forward to
    # (Python itself does not link libstdc++).
    env = dict(os.environ, PYTHONPATH=str(out),
               LD_PRELOAD=f"{compiler_library('libasan.so')} {compiler_library('libstdc++.so')}",
               # Python itself is not instrumented: its allocations are no leaks of ours.
               ASAN_OPTIONS="detect_leaks=0:abort_on_error=1:strict_string_checks=1",
               UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
    where = subprocess.run([PRIMARY.python, "-c", "import adaptive_shading; print(adaptive_shading.__file__)"],
                           capture_output=True, text=True, env=env, cwd=ROOT)
    if where.returncode != 0 or not where.stdout.startswith(str(out)):
        raise SetupError(f"the sanitized core does not load: {where.stderr.strip() or where.stdout.strip()}")
    log(f"core tests on {where.stdout.strip()}")
    status = subprocess.run([PRIMARY.python, "-m", "pytest", "-q", "-p", "no:cacheprovider", "tests/core",
                             *pytest_args], cwd=ROOT, env=env).returncode
    log("sanitizers: clean" if status == 0 else f"sanitizers: tests failed (exit status {status})")
    return status
