"""How fast the Rendered viewport follows a moved light, in a real Blender window (Debian's 3.4 under
Xvfb) at 960 x 540: tests/gui/latency_driver.py moves a light 14 times, once quiet and once with a
busy process on every core beside Blender. Prints the median and 95th percentile of each run.

    .venv/bin/python tests/gui/measure_latency.py [--moves N] [--only quiet|load]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from tests.gui.blender_window import run_driver  # noqa: E402

# Blender's top bar and status bar take 48 rows of the window: the 3D view gets 960 x 540.
WINDOW = (960, 588)
BUSY = "while True: pass"


def summary(moves: list) -> dict:
    return {"moves": len(moves), "median_ms": round(float(np.median(moves)), 1),
            "p95_ms": round(float(np.percentile(moves, 95)), 1), "max_ms": round(max(moves), 1)}


def measure(moves: int, load: bool) -> dict:
    busy = [subprocess.Popen([sys.executable, "-c", BUSY]) for _ in range(os.cpu_count() or 1)] if load else []
    try:
        with tempfile.TemporaryDirectory(prefix="ass-latency-") as work:
            report, _ = run_driver(Path(work), "latency_driver.py", *WINDOW, args=(str(moves),))
    finally:
        for process in busy:
            process.kill()
            process.wait()
    result = {"region": report["region"], **summary(report["light_move_ms"]),
              "light_move_ms": [round(m) for m in report["light_move_ms"]],
              "previews": len(report["preview_ms"]), "last_frame_render_ms": round(report["frame_ms"] or 0)}
    result["breakdown"] = report["breakdown"]
    if report["preview_ms"]:
        result["preview_median_ms"] = round(float(np.median(report["preview_ms"])), 1)
    return result


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--moves", type=int, default=14)
    parser.add_argument("--only", choices=("quiet", "load"))
    args = parser.parse_args()
    if args.moves < 2:
        print("measure_latency: --moves must be at least 2", file=sys.stderr)
        return 2
    runs = {}
    for name in ("quiet", "load"):
        if args.only in (None, name):
            runs[name] = measure(args.moves, load=name == "load")
            print(json.dumps({name: runs[name]}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
