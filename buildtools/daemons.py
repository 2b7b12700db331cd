"""Which daemons this checkout started, so that a run stops exactly those it started.

`build.py cluster` records each daemon it starts (munged, slurmctld, slurmd) in a ledger
(build/daemons.json) as its pid and its start time, so that a pid reused by another process is never
signalled. `build.py test` notes what is already running, and stops afterwards whatever the tests
started beyond that (the SLURM tests start the cluster)."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import time
from pathlib import Path

from .common import ROOT, as_root, log

LEDGER_PATH = ROOT / "build" / "daemons.json"


def start_time(pid: int):
    """The process's start time in clock ticks since boot, or None if it is gone (or a zombie)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = stat[stat.rindex(")") + 2:].split()  # after "pid (comm) "
    return None if fields[0] in ("Z", "X") else int(fields[19])


def pid_from_file(path: Path):
    try:
        return int(Path(path).read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return None


class Ledger:
    """The daemons started, as a JSON list of {name, pid, start}."""

    def __init__(self, path: Path = LEDGER_PATH):
        self.path = Path(path)

    def entries(self) -> list:
        try:
            return json.loads(self.path.read_text())
        except (OSError, ValueError):
            return []

    def _write(self, entries: list) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.path.write_text(json.dumps(entries, indent=1))

    def record(self, name: str, pid: int) -> None:
        started = start_time(pid)
        if started is not None:
            self._write([*self.alive(), {"name": name, "pid": pid, "start": started}])

    def alive(self) -> list:
        """The entries whose process still runs (same pid, same start time)."""
        return [e for e in self.entries() if start_time(e["pid"]) == e["start"]]

    def stop(self, entries: list, timeout: float = 15.0) -> list:
        """Stops these entries' processes (the newest first) and forgets them; their names."""
        stopped = []
        for entry in reversed(entries):
            if start_time(entry["pid"]) == entry["start"]:
                terminate(entry["pid"], entry["start"], timeout)
                stopped.append(entry["name"])
        gone = {(e["pid"], e["start"]) for e in entries}
        self._write([e for e in self.alive() if (e["pid"], e["start"]) not in gone])
        return stopped


def send(pid: int, sig: int) -> None:
    try:
        os.kill(pid, sig)
    except PermissionError:  # a root daemon, and we are not root
        subprocess.run(as_root(["kill", f"-{int(sig)}", str(pid)]), capture_output=True)
    except ProcessLookupError:
        pass


def terminate(pid: int, start: int, timeout: float) -> None:
    """SIGTERM, then SIGKILL if it is still there after timeout seconds."""
    send(pid, signal.SIGTERM)
    deadline = time.monotonic() + timeout
    while start_time(pid) == start:
        if time.monotonic() > deadline:
            send(pid, signal.SIGKILL)
            deadline = time.monotonic() + timeout
        time.sleep(0.1)


@contextlib.contextmanager
def stopping_what_starts(ledger: Ledger = None):
    """Inside: whatever gets recorded in the ledger; on leaving, those daemons are stopped, while the
    ones already running on entering are kept."""
    ledger = ledger or Ledger()
    before = {(e["pid"], e["start"]) for e in ledger.alive()}
    try:
        yield ledger
    finally:
        started = [e for e in ledger.alive() if (e["pid"], e["start"]) not in before]
        stopped = ledger.stop(started)
        if stopped:
            log(f"stopped the daemons the run started: {', '.join(stopped)}")
