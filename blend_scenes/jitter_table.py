"""The README's certified jitter check: every frame of animated_lights.blend through the batch tool,
with and without --certify (local lighting on, a jitter tolerance of 2/255 on the 99th percentile),
as a Markdown table of the worst per-frame flicker and error.

    .venv/bin/python blend_scenes/jitter_table.py
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
THRESHOLD = 0.085


def main() -> int:
    rows = []
    with tempfile.TemporaryDirectory() as work:
        for certify in (False, True):
            out = Path(work) / f"certify_{certify}"
            run = subprocess.run([sys.executable, str(ROOT / "addon" / "batch.py"), str(HERE / "animated_lights.blend"),
                                  "--out", str(out), "--frames", "all", "--jitter-tolerance", f"{2 / 255}",
                                  "--certify" if certify else "--no-certify"],
                                 capture_output=True, text=True, env=dict(os.environ, HOME=work))
            if run.returncode not in (0, 3):
                print(run.stderr, file=sys.stderr)
                return run.returncode
            stats = json.loads((out / "stats.json").read_text())
            frames = stats["frames"]
            paired = [f for f in frames if f.get("flicker_max") is not None]
            lights = frames[0]["lights"]
            rows.append((certify, len(frames), lights, max(f["flicker_max"] for f in paired),
                         max(f["flicker_p99"] for f in paired), max(f["max_error"] for f in frames),
                         sum(f["cost_ratio"] for f in frames) / len(frames), stats["jitter"]["passed"]))
    bound = 2 * (THRESHOLD + rows[0][2] / 512)
    print(f"animated_lights.blend, {rows[0][1]} frames at 640x480, D = 16, t = {THRESHOLD}, local lighting on "
          f"({rows[0][2]} lights, so the certified bound on flicker is 2 (t + lights / 512) = {255 * bound:.1f}/255):\n")
    print("| certify | worst per-frame maximum flicker | worst per-frame p99 flicker | worst max error "
          "| mean cost ratio | p99 check at 2/255 |")
    print("|---|---|---|---|---|---|")
    for certify, _, _, flicker_max, flicker_p99, max_error, cost, passed in rows:
        print(f"| {'on' if certify else 'off'} | {255 * flicker_max:.1f}/255{' ✓' if certify and flicker_max <= bound else ''} "
              f"| {255 * flicker_p99:.2f}/255 | {255 * max_error:.1f}/255 | {cost:.2f} | {'passed' if passed else 'failed'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
