"""build.py test stops the daemons its run started and keeps those it found running: the daemon
ledger (buildtools/daemons.py) on real detached processes, as `build.py cluster` leaves munged,
slurmctld and slurmd (reparented away from the process that started them)."""

import subprocess

import pytest

from buildtools.daemons import Ledger, start_time, stopping_what_starts


def detached_process() -> int:
    """A real daemon: a sleep whose parent shell has exited, so that no one here is its parent."""
    out = subprocess.run(["sh", "-c", "sleep 600 >/dev/null 2>&1 & echo $!"], capture_output=True, text=True,
                         check=True)
    pid = int(out.stdout)
    assert start_time(pid) is not None
    return pid


@pytest.fixture
def daemons():
    started = []

    def start():
        started.append(detached_process())
        return started[-1]

    yield start
    for pid in started:  # whatever a failing test left
        if start_time(pid) is not None:
            subprocess.run(["kill", "-9", str(pid)])


def test_a_run_stops_the_daemons_it_started_and_keeps_those_already_running(daemons, tmp_path):
    ledger = Ledger(tmp_path / "daemons.json")
    earlier = daemons()
    ledger.record("earlier cluster", earlier)
    with stopping_what_starts(ledger):
        first, second = daemons(), daemons()
        ledger.record("munged", first)
        ledger.record("slurmctld", second)
    assert start_time(first) is None and start_time(second) is None
    assert start_time(earlier) is not None, "a daemon running before the run was stopped"
    assert [e["name"] for e in ledger.alive()] == ["earlier cluster"]


def test_the_daemons_are_stopped_when_the_tests_fail(daemons, tmp_path):
    ledger = Ledger(tmp_path / "daemons.json")
    with pytest.raises(RuntimeError):
        with stopping_what_starts(ledger):
            pid = daemons()
            ledger.record("slurmd", pid)
            raise RuntimeError("a test run that fails")
    assert start_time(pid) is None


def test_a_recorded_pid_taken_by_another_process_is_never_signalled(daemons, tmp_path):
    ledger = Ledger(tmp_path / "daemons.json")
    stranger = daemons()
    # The ledger's entry names this pid with another start time: the daemon it meant is gone and
    # the pid now belongs to someone else.
    (tmp_path / "daemons.json").write_text(f'[{{"name": "slurmd", "pid": {stranger}, "start": 1}}]')
    with stopping_what_starts(ledger):
        pass
    assert ledger.stop(ledger.entries()) == []
    assert start_time(stranger) is not None


def test_nothing_started_nothing_stopped(tmp_path):
    ledger = Ledger(tmp_path / "daemons.json")
    with stopping_what_starts(ledger):
        pass
    assert ledger.entries() == []
