"""The farm goal: a 48-frame jitter check at 960x720 through SLURM on this machine against one direct run.

    .venv/bin/python bench/farm.py        (starts the one-node cluster with `python3 build.py cluster`)

Both runs use Debian's Blender 3.4 on blend_scenes' animated_lights (built inside it), frames 1-48 at
150 % (960x720), with the reference and the jitter check. The direct run is one process on every core;
Blender itself runs with -t 1 in both (slurm.py's default: see its --blender-threads); the SLURM run is
slurm.py submit --chunk 8 --wait: six one-core tasks, two at a time on two cores, then
the merge. Writes bench/farm_results.json; `python3 build.py docs farm` puts it in the README.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SYSTEM_PATH = "/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin"
OPTIONS = ["--frames", "1-48", "--resolution-percent", "150", "--jitter-tolerance", "0.02"]
CHUNK = 8
GOAL = 1.3


def frame_ms(log: str) -> list[float]:
    return [float(m) for m in re.findall(r"^\[\d+/\d+\] frame -?\d+: .*, (\d+) ms$", log, re.M)]


def main() -> int:
    started = subprocess.run([sys.executable, str(ROOT / "build.py"), "cluster"], capture_output=True, text=True)
    if started.returncode != 0:
        raise SystemExit(started.stdout + started.stderr)
    cluster = {"SLURM_CONF": str(ROOT / "build" / "cluster" / "slurm.conf")}
    blender = shutil.which("blender")
    work = Path(tempfile.mkdtemp(prefix="farm-goal-"))
    home = work / "home"
    home.mkdir()
    env = {"HOME": str(home), "PATH": SYSTEM_PATH, **cluster}
    subprocess.run([blender, "-b", "--python", str(ROOT / "blend_scenes" / "make_scenes.py"), "--", "--out", str(work),
                    "animated_lights"], check=True, capture_output=True, env=env)
    scene = work / "animated_lights.blend"

    t = time.perf_counter()
    # Blender's own threads: one, in both runs (slurm.py's default), since Blender 3.4 sums smooth normals
    # in a thread-timing-dependent order; the core renders on every core (--threads 0) in the direct run.
    direct = subprocess.run([blender, "-t", "1", "-b", str(scene), "--python", str(ROOT / "addon" / "batch.py"), "--", "--out",
                             str(work / "direct"), *OPTIONS], capture_output=True, text=True, env=env)
    direct_s = time.perf_counter() - t
    if direct.returncode not in (0, 3):
        raise SystemExit(direct.stdout[-3000:] + direct.stderr[-3000:])

    t = time.perf_counter()
    farm = subprocess.run([str(ROOT / ".venv" / "bin" / "python"), str(ROOT / "addon" / "farm" / "slurm.py"), "submit",
                           str(scene), "--out", str(work / "farm"), "--chunk", str(CHUNK), "--blender", blender,
                           *OPTIONS, "--wait"], capture_output=True, text=True, env=env)
    farm_s = time.perf_counter() - t
    if farm.returncode != direct.returncode:
        raise SystemExit(f"slurm.py exited {farm.returncode}, the direct run {direct.returncode}:\n"
                         + farm.stdout[-3000:] + farm.stderr[-3000:])
    identical = (work / "farm" / "stats.json").read_bytes() == (work / "direct" / "stats.json").read_bytes()

    tasks = []
    slurm_dir = work / "farm" / "slurm"
    job = json.loads((slurm_dir / "job.json").read_text())
    for k in job["tasks"]:
        record = json.loads((slurm_dir / "tasks" / f"{k}.json").read_text())
        wall = record["ended"] - record["started"]
        rendering = sum(frame_ms((slurm_dir / f"chunk-{job['array_job']}_{k}.log").read_text())) / 1000
        tasks.append({"task": k, "frames": job["chunks"][k], "wall_s": wall, "frames_s": rendering,
                      "overhead_s": wall - rendering})
    merge = json.loads((slurm_dir / "merge.json").read_text())
    results = {
        "scene": "animated_lights, frames 1-48, 960x720, reference and jitter check",
        "direct_s": direct_s, "direct_frames_s": sum(frame_ms(direct.stdout)) / 1000,
        "slurm_s": farm_s, "ratio": farm_s / direct_s, "goal": GOAL, "met": farm_s / direct_s <= GOAL,
        "chunk": CHUNK, "tasks": tasks, "merge_s": merge["ended"] - merge["started"],
        "stats_identical": identical, "exit": farm.returncode,
        "measured": time.strftime("%Y-%m-%d"), "machine": f"{os.cpu_count()} cores",
    }
    (ROOT / "bench" / "farm_results.json").write_text(json.dumps(results, indent=1) + "\n")
    print(readme_markdown(results))
    if not identical:
        print(f"bench/farm.py: the two stats.json differ; both are kept in {work}", file=sys.stderr)
        return 1
    shutil.rmtree(work, ignore_errors=True)
    return 0


def readme_markdown(r: dict) -> str:
    overhead = [t["overhead_s"] for t in r["tasks"]]
    rows = [
        "| run | wall time | |",
        "|---|---|---|",
        f"| direct: one `blender -t 1 -b` process, the core on both cores | {r['direct_s']:.1f} s | frames {r['direct_frames_s']:.1f} s |",
        f"| SLURM: {len(r['tasks'])} tasks of {r['chunk']} frames, one core each, two at a time, then the merge "
        f"| {r['slurm_s']:.1f} s | merge {r['merge_s']:.1f} s |",
        f"| **SLURM / direct** | **{r['ratio']:.2f}** | goal ≤ {r['goal']}: {'met' if r['met'] else 'missed'} |",
        "",
        f"Per task, the time outside its frames (Blender's start, loading the scene, the first frame's "
        f"predecessor for its flicker pair, writing): {min(overhead):.1f} to {max(overhead):.1f} s "
        f"(mean {sum(overhead) / len(overhead):.1f} s). stats.json of the two runs "
        f"{'is byte-identical' if r['stats_identical'] else 'DIFFERS'}. {r['scene']}; measured {r['measured']} "
        f"on {r['machine']} with `.venv/bin/python bench/farm.py`.",
    ]
    return "\n".join(rows)


if __name__ == "__main__":
    sys.exit(main())
