"""addon/farm/slurm.py on a live one-node SLURM cluster (`python3 build.py cluster`), with Debian's
Blender 3.4 as the worker binary, on a 6-frame animation no limit was tuned on."""

import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from .test_blender_binary import BLENDER, SYSTEM_PATH, blender

ROOT = Path(__file__).resolve().parents[2]
SLURM = ROOT / "addon" / "farm" / "slurm.py"
OPTIONS = ["--jitter-tolerance", "0.5", "--resolution-percent", "25"]


@pytest.fixture(scope="module")
def cluster():
    started = subprocess.run([sys.executable, str(ROOT / "build.py"), "cluster"], capture_output=True, text=True,
                             timeout=600)
    assert started.returncode == 0, started.stdout + started.stderr
    assert "listening on 127.0.0.1 only" in started.stdout or "already up" in started.stdout
    if "listening on 127.0.0.1 only" in started.stdout:
        # started here: in the ledger, so that `build.py test` stops them after the run
        from buildtools.daemons import Ledger

        assert {"slurmctld", "slurmd"} <= {e["name"] for e in Ledger().alive()}
    return {"SLURM_CONF": str(ROOT / "build" / "cluster" / "slurm.conf")}


@pytest.fixture(scope="module")
def animation(tmp_path_factory):
    """The held-out scene, built in Blender 3.4, and one direct batch run of it."""
    folder = tmp_path_factory.mktemp("slurm_scene")
    home = folder / "home"
    home.mkdir()
    scene = folder / "held_out.blend"
    made = blender("--python", ROOT / "tests" / "batch" / "held_out_animation.py", "--", scene, home=home)
    assert made.returncode == 0 and scene.is_file(), made.stdout[-2000:] + made.stderr[-2000:]
    # One Blender thread, as slurm.py's tasks run: Blender 3.4's smooth normals vary in their last bits
    # with its thread timing, the core's output does not.
    direct = blender("-t", "1", scene, "--python", ROOT / "addon" / "batch.py", "--", "--out", folder / "direct", "--frames",
                     "1-6", *OPTIONS, home=home)
    assert direct.returncode == 0, direct.stdout[-2000:] + direct.stderr[-2000:]
    return scene, home, (folder / "direct" / "stats.json").read_bytes()


def slurm(*args, home, cluster, timeout=300):
    env = {"HOME": str(home), "PATH": SYSTEM_PATH, **cluster}  # the system PATH: Debian's Blender needs it
    return subprocess.run([str(ROOT / ".venv" / "bin" / "python"), str(SLURM), *map(str, args)], capture_output=True,
                          text=True, env=env, timeout=timeout)


def queue(cluster) -> list[str]:
    listed = subprocess.run(["squeue", "-h", "-o", "%i"], capture_output=True, text=True, env={**os.environ, **cluster})
    assert listed.returncode == 0, listed.stderr
    return listed.stdout.split()


def task_state(task: str, cluster) -> tuple[str, str]:
    """(state, reason) of one array task as squeue shows it."""
    shown = subprocess.run(["squeue", "-h", "-j", task, "-o", "%T|%r"], capture_output=True, text=True,
                           env={**os.environ, **cluster})
    assert shown.returncode == 0, shown.stderr
    state, _, reason = shown.stdout.strip().partition("|")
    return state, reason


def test_chunks_merge_into_the_bytes_of_one_direct_run(cluster, animation, tmp_path):
    scene, home, direct = animation
    out = tmp_path / "farm"
    run = slurm("submit", scene, "--out", out, "--frames", "1-6", "--chunk", "2", "--blender", BLENDER, *OPTIONS,
                "--wait", home=home, cluster=cluster)
    assert run.returncode == 0, run.stdout + run.stderr
    ids = re.search(r"array job (\d+) \(3 task\(s\) of up to 2 frames\), merge job (\d+)", run.stdout)
    assert ids and "6/6 frames done" in run.stdout and "jitter check passed" in run.stdout
    assert (out / "stats.json").read_bytes() == direct
    assert sorted(json.loads(p.read_text())["exit"] for p in (out / "slurm" / "tasks").glob("*.json")) == [0, 0, 0]

    # Again on the finished folder: only the merge runs, and the result is the same.
    again = slurm("submit", scene, "--out", out, "--frames", "1-6", "--chunk", "2", "--blender", BLENDER, *OPTIONS,
                  "--wait", home=home, cluster=cluster)
    assert again.returncode == 0, again.stdout + again.stderr
    assert "all 6 frames are already in" in again.stdout and "submitted only the merge" in again.stdout
    assert (out / "stats.json").read_bytes() == direct
    status = slurm("status", out, home=home, cluster=cluster)
    assert status.returncode == 0 and re.search(r"done\s+6\s+1-6", status.stdout), status.stdout
    assert re.search(r"missing\s+0", status.stdout) and "merge    exit 0, jitter check passed" in status.stdout

    # A merge asked for frames that are not there says which, and writes nothing.
    before = (out / "stats.json").read_bytes()
    partial = subprocess.run([str(ROOT / ".venv" / "bin" / "python"), str(ROOT / "addon" / "batch.py"), str(scene),
                              "--out", str(out), "--merge-only", "--frames", "1-8"], capture_output=True, text=True,
                             env={"HOME": str(home), "PATH": SYSTEM_PATH})
    lines = [l for l in partial.stderr.splitlines() if l.startswith("batch.py")]
    assert partial.returncode == 2 and len(lines) == 1 and "2 of the 8 frames are missing" in lines[0]
    assert ": 7-8;" in lines[0] and (out / "stats.json").read_bytes() == before


def whole_files(out: Path) -> list[str]:
    """Every final-named file in out, each read whole (images by OpenImageIO, records as JSON)."""
    import OpenImageIO as oiio

    checked = []
    for path in sorted(out.rglob("*")):
        if not path.is_file() or path.parent.name == "slurm" or path.parent.name == "tasks":
            continue
        assert ".partial" not in path.name, f"{path} was left behind"
        if path.suffix in (".png", ".exr"):
            image = oiio.ImageBuf(str(path))
            assert not image.has_error and image.get_pixels() is not None, f"{path}: {image.geterror()}"
        elif path.suffix == ".json":
            json.loads(path.read_text())
        checked.append(path.name)
    return checked


def test_a_task_requeued_mid_chunk_keeps_its_frames_and_the_result(cluster, animation, tmp_path):
    scene, home, direct = animation
    out = tmp_path / "farm"
    run = slurm("submit", scene, "--out", out, "--frames", "1-6", "--chunk", "3", "--blender", BLENDER, *OPTIONS,
                home=home, cluster=cluster)
    assert run.returncode == 0, run.stdout + run.stderr
    job = json.loads((out / "slurm" / "job.json").read_text())
    first = out / "frames" / "0001.json"
    deadline = time.monotonic() + 120
    while not first.exists():
        assert time.monotonic() < deadline, "the first chunk never finished a frame"
        time.sleep(0.02)
    # Held still at once: a suspended task writes nothing more, so what is asserted below does not
    # race the chunk's last frames (a frame takes a fraction of a second here).
    held = subprocess.run(["scontrol", "suspend", f"{job['array_job']}_0"], capture_output=True, text=True,
                          env={**os.environ, **cluster})
    assert held.returncode == 0, held.stderr
    assert not (out / "frames" / "0003.json").exists(), "the chunk ended before it could be held and requeued"
    requeued = subprocess.run(["scontrol", "requeue", f"{job['array_job']}_0"], capture_output=True, text=True,
                              env={**os.environ, **cluster})
    assert requeued.returncode == 0, requeued.stderr
    status = slurm("status", out, home=home, cluster=cluster)
    assert status.returncode == 0 and re.search(r"missing\s+[1-5]\s", status.stdout), status.stdout
    # A suspended task comes back from its requeue held, after a second or two in COMPLETING. A release
    # sent while it completes is a no-op that still exits 0, so wait for the hold before letting it go.
    task = f"{job['array_job']}_0"
    deadline = time.monotonic() + 60
    while (state := task_state(task, cluster)) != ("PENDING", "JobHeldAdmin"):
        assert time.monotonic() < deadline, f"the requeued task never came back held: {state}"
        time.sleep(0.1)
    status = slurm("status", out, home=home, cluster=cluster)
    assert f"held: scontrol release {task} lets it run" in status.stdout, status.stdout
    released = subprocess.run(["scontrol", "release", task], capture_output=True, text=True,
                              env={**os.environ, **cluster})
    assert released.returncode == 0, released.stderr
    assert task_state(task, cluster)[1] != "JobHeldAdmin", "the release did not take"

    merged = out / "slurm" / "merge.json"
    deadline = time.monotonic() + 150
    while not merged.exists():
        assert time.monotonic() < deadline, slurm("status", out, home=home, cluster=cluster).stdout
        time.sleep(0.5)
    assert json.loads(merged.read_text())["exit"] == 0
    assert (out / "stats.json").read_bytes() == direct
    rerun = (out / "slurm" / f"chunk-{job['array_job']}_0.log").read_text()
    assert "frame 1: already in" in rerun and "kept" in rerun  # the rerun resumed, it did not start over
    shown = subprocess.run(["scontrol", "show", "job", f"{job['array_job']}_0"], capture_output=True, text=True,
                           env={**os.environ, **cluster}).stdout
    assert "Restarts=1" in shown
    assert len(whole_files(out)) >= 6 * 4


def test_bad_input_exits_2_with_one_line_before_anything_is_submitted(cluster, animation, tmp_path):
    scene, home, _ = animation
    before = queue(cluster)
    cases = {
        "no such .blend file": ["submit", tmp_path / "missing.blend", "--out", tmp_path / "a"],
        "not a .blend file": ["submit", ROOT / "README.md", "--out", tmp_path / "a"],
        "give an absolute path": ["submit", scene, "--out", "relative/out"],
        "settings.sample_distance": ["submit", scene, "--out", tmp_path / "a", "--distance", "-1"],
        "unrecognized arguments: --no-such-option": ["submit", scene, "--out", tmp_path / "a", "--no-such-option"],
        "--chunk must be at least 1": ["submit", scene, "--out", tmp_path / "a", "--chunk", "0"],
    }
    for expected, args in cases.items():
        if "--chunk" not in args:
            args = [*args, "--chunk", "2"]
        run = slurm(*args, "--frames", "1-6", "--blender", BLENDER, home=home, cluster=cluster)
        lines = [l for l in run.stderr.splitlines() if l.strip()]
        assert run.returncode == 2 and len(lines) == 1 and expected in lines[0], (expected, run.stderr)
    assert queue(cluster) == before and not (tmp_path / "a").exists()


def test_failed_tasks_stop_the_merge_and_say_which_frames_are_missing(cluster, animation, tmp_path):
    scene, home, _ = animation
    out = tmp_path / "farm"
    # A worker that fails at once: every task exits 1, so the merge's dependency can never be met.
    run = slurm("submit", scene, "--out", out, "--frames", "1-4", "--chunk", "2", "--python", "/bin/false", "--wait",
                home=home, cluster=cluster, timeout=120)
    errors = [l for l in run.stderr.splitlines() if l.startswith("slurm.py: error")]
    assert run.returncode == 1 and len(errors) == 1, run.stdout + run.stderr
    assert "the merge did not run" in errors[0] and "missing frames 1-4" in errors[0]
    assert "chunk 0 (1-2) exit 1" in errors[0] and "chunk 1 (3-4) exit 1" in errors[0]
    assert not (out / "stats.json").exists()
    status = slurm("status", out, home=home, cluster=cluster)
    assert re.search(r"failed\s+4\s+1-4", status.stdout) and "merge    not run yet" in status.stdout, status.stdout


def as_root(*cmd) -> list[str]:
    return [str(c) for c in cmd] if os.geteuid() == 0 else ["sudo", "-n", *map(str, cmd)]


def ports_free(deadline: float) -> bool:
    import socket

    while time.monotonic() < deadline:
        with socket.socket() as a, socket.socket() as b:
            if a.connect_ex(("127.0.0.1", 6817)) != 0 and b.connect_ex(("127.0.0.1", 6818)) != 0:
                return True
        time.sleep(0.5)
    return False


def test_another_checkouts_cluster_on_the_ports_is_named_not_taken_for_this_ones(cluster, tmp_path):
    """A controller on the cluster's ports that another checkout started (one deleted since, say) is
    refused by name. This checkout used to take it for its own, and sbatch then failed with an I/O
    error writing into that checkout's state folder, which was gone."""
    build = [sys.executable, str(ROOT / "build.py"), "cluster"]
    subprocess.run(as_root("scontrol", "shutdown"), env={**os.environ, **cluster}, check=True, capture_output=True)
    assert ports_free(time.monotonic() + 60)
    ours = ROOT / "build" / "cluster"
    foreign = tmp_path / "slurm.conf"
    foreign.write_text((ours / "slurm.conf").read_text().replace(str(ours), str(tmp_path)))
    (tmp_path / "state").mkdir(), (tmp_path / "spool").mkdir()
    foreign_env = {**os.environ, "SLURM_CONF": str(foreign)}
    subprocess.run(as_root("slurmctld", "-f", foreign), env=foreign_env, check=True, capture_output=True)
    try:
        deadline = time.monotonic() + 60
        while subprocess.run(["scontrol", "ping"], env=foreign_env, capture_output=True, text=True).stdout.find("UP") < 0:
            assert time.monotonic() < deadline, "the second controller did not come up"
            time.sleep(0.5)
        refused = subprocess.run(build, capture_output=True, text=True, timeout=600)
        assert refused.returncode != 0
        assert "another checkout's" in refused.stderr and str(foreign) in refused.stderr, refused.stderr
        stopped = subprocess.run([*build, "--stop"], capture_output=True, text=True, timeout=120)
        assert stopped.returncode == 0 and "another checkout's" in stopped.stdout, stopped.stdout + stopped.stderr
        assert subprocess.run(["scontrol", "ping"], env=foreign_env, capture_output=True, text=True).stdout.find("UP") >= 0
    finally:
        subprocess.run(as_root("scontrol", "shutdown"), env=foreign_env, capture_output=True)
        assert ports_free(time.monotonic() + 60)
    restarted = subprocess.run(build, capture_output=True, text=True, timeout=600)
    assert restarted.returncode == 0 and "listening on 127.0.0.1 only" in restarted.stdout, restarted.stdout + restarted.stderr
