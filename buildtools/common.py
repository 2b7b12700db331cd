"""Paths, logging and running commands, shared by every job."""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
NATIVE = ROOT / "native"
WHEELS = ROOT / "build" / "wheels"


class SetupError(RuntimeError):
    """Something the machine lacks; the message says what and how to get it."""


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


def as_root(cmd: list) -> list:
    if os.geteuid() == 0:
        return [str(c) for c in cmd]
    if shutil.which("sudo"):
        return ["sudo", "-n", *map(str, cmd)]
    raise SetupError("the SLURM daemons run as root: run `python3 build.py cluster` as root (or with sudo)")


def blender_home() -> dict:
    """The environment for a Blender run with its own HOME in the checkout (no user preferences)."""
    home = ROOT / "build" / "blender-home"
    home.mkdir(parents=True, exist_ok=True)
    return dict(os.environ, HOME=str(home))
