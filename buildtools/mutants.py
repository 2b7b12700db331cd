"""`build.py mutants`: a mutation run. The listed one-line mutants of the core (native/mutants.txt),
each applied alone, the core rebuilt incrementally (a g++ build in build/mutants that the virtual
environments never see), tests/core run until its first failure, the source restored; then mutmut
over the jitter metrics and the material mapping (pyproject.toml's [tool.mutmut]). Prints the score,
every survivor and a Markdown table for docs/development.md. Takes many minutes: not part of CI."""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path

from .common import NATIVE, ROOT, SetupError, log, run
from .environment import PRIMARY

LIST = NATIVE / "mutants.txt"
BUILD = ROOT / "build" / "mutants"
TEST_TIMEOUT = 1800  # seconds; a mutant that hangs the tests counts as killed


def parse(text: str) -> list:
    """The mutants of native/mutants.txt: dicts of name, kind, file, from, to."""
    mutants = []
    for block in text.split("\n\n"):
        fields = {}
        for line in block.splitlines():
            if line.startswith("#") or not line.strip():
                continue
            key, sep, value = line.partition(": ")
            if not sep or key not in ("name", "kind", "file", "from", "to"):
                raise SetupError(f"native/mutants.txt: cannot read the line {line!r}")
            fields[key] = value
        if fields:
            missing = {"name", "kind", "file", "from", "to"} - set(fields)
            if missing:
                raise SetupError(f"native/mutants.txt: mutant {fields.get('name', '?')} lacks {', '.join(sorted(missing))}")
            mutants.append(fields)
    return mutants


def apply(mutant: dict) -> tuple:
    """The mutated file's path and its original bytes; SetupError if `from` is not there exactly once."""
    path = NATIVE / "src" / mutant["file"]
    original = path.read_bytes()
    text = original.decode()
    if text.count(mutant["from"]) != 1:
        raise SetupError(f"mutant {mutant['name']}: its text is in {mutant['file']} {text.count(mutant['from'])} "
                         "times, not once (the source changed: update native/mutants.txt)")
    path.write_text(text.replace(mutant["from"], mutant["to"]))
    return path, original


def build_core() -> bool:
    pybind11_dir = subprocess.run([PRIMARY.python, "-m", "pybind11", "--cmakedir"], capture_output=True, text=True,
                                  check=True).stdout.strip()
    if not (BUILD / "build.ninja").exists():
        run(["cmake", "-S", NATIVE, "-B", BUILD, "-G", "Ninja", "-DCMAKE_BUILD_TYPE=Release",
             f"-Dpybind11_DIR={pybind11_dir}", f"-DPython_EXECUTABLE={PRIMARY.python}"], quiet=True)
    return subprocess.run(["cmake", "--build", BUILD], capture_output=True).returncode == 0


def core_tests_pass() -> bool:
    env = dict(os.environ, PYTHONPATH=str(BUILD))
    try:
        done = subprocess.run([PRIMARY.python, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "tests/core"],
                              cwd=ROOT, env=env, capture_output=True, timeout=TEST_TIMEOUT)
    except subprocess.TimeoutExpired:
        return False
    return done.returncode == 0


def run_core_mutants(mutants: list) -> list:
    """(mutant, outcome) with outcome killed, survived or no build."""
    for mutant in mutants:  # every text checked before anything is changed
        path = NATIVE / "src" / mutant["file"]
        if path.read_text().count(mutant["from"]) != 1:
            apply(mutant)  # raises with the reason
    log("the unmutated core: build and tests/core")
    if not build_core() or not core_tests_pass():
        raise SetupError("the unmutated core fails to build or fails tests/core: fix that first")
    results = []
    for number, mutant in enumerate(mutants, 1):
        start = time.monotonic()
        path, original = apply(mutant)
        try:
            outcome = "no build" if not build_core() else ("survived" if core_tests_pass() else "killed")
        finally:
            path.write_bytes(original)
        log(f"[{number}/{len(mutants)}] {mutant['name']}: {outcome} ({time.monotonic() - start:.0f} s)")
        results.append((mutant, outcome))
    build_core()  # build/mutants back to the sources as they are
    return results


def run_mutmut() -> tuple:
    """(killed, survivors, untested) of mutmut over pyproject.toml's only_mutate files."""
    shutil.rmtree(ROOT / "mutants", ignore_errors=True)
    for folder in ("addon", "tests"):  # mutmut copies also_copy's files into existing folders only
        (ROOT / "mutants" / folder).mkdir(parents=True)
    log("mutmut over addon/io (metrics, material_mapping) against tests/addon_io")
    subprocess.run([PRIMARY.python, "-m", "mutmut", "run"], cwd=ROOT, capture_output=True)
    listed = subprocess.run([PRIMARY.python, "-m", "mutmut", "results", "--all", "true"], cwd=ROOT,
                            capture_output=True, text=True).stdout.splitlines()
    status = {line.split(":")[0].strip(): line.rsplit(":", 1)[1].strip() for line in listed if ":" in line}
    killed = [name for name, s in status.items() if s == "killed"]
    survivors = [name for name, s in status.items() if s == "survived"]
    untested = [name for name, s in status.items() if s not in ("killed", "survived")]
    return killed, survivors, untested


def report(results: list, mutmut: tuple | None) -> None:
    killed = sum(outcome == "killed" for _, outcome in results)
    built = sum(outcome != "no build" for _, outcome in results)
    print("\n| mutant | what it breaks | file | outcome |\n|---|---|---|---|")
    for mutant, outcome in results:
        print(f"| `{mutant['name']}` | {mutant['kind']} | {mutant['file']} | {outcome} |")
    print(f"\ncore mutants: {killed} of {built} killed" + (f" ({len(results) - built} did not build)"
                                                          if built < len(results) else ""))
    for mutant, outcome in results:
        if outcome == "survived":
            print(f"  survivor: {mutant['name']} ({mutant['file']}): {mutant['from']!r} -> {mutant['to']!r}")
    if mutmut is not None:
        killed_py, survivors, untested = mutmut
        print(f"mutmut (addon/io metrics, material_mapping): {len(killed_py)} of {len(killed_py) + len(survivors)} "
              f"killed, {len(untested)} not run by any test (`.venv/bin/python -m mutmut show NAME` shows one)")
        for name in survivors:
            print(f"  survivor: {name}")


def main(only=None, with_mutmut: bool = True) -> int:
    mutants = parse(LIST.read_text())
    if only:
        unknown = set(only) - {m["name"] for m in mutants}
        if unknown:
            raise SetupError(f"no mutants named {', '.join(sorted(unknown))} in native/mutants.txt")
        mutants = [m for m in mutants if m["name"] in only]
    results = run_core_mutants(mutants)
    report(results, run_mutmut() if with_mutmut else None)
    return 0
