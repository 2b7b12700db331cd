"""The README's screenshots of a real Blender window (Debian's Blender 3.4 under Xvfb): the Rendered
viewport with its stats line, and the 3D view's sidebar. Writes docs/screenshots/*.png and prints the
figures the driver measured.

    .venv/bin/python docs/screenshots.py      (also: python3 build.py docs screenshots)
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

from tests.gui.blender_window import run_viewport_driver  # noqa: E402


def main() -> int:
    target = ROOT / "docs" / "screenshots"
    target.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="ass-screenshots-") as work:
        report, out = run_viewport_driver(Path(work))
        for name in ("viewport.png", "sidebar.png", "image_editor.png", "f12.png"):
            shutil.copyfile(out / name, target / name)
    moves = report["light_move_ms"]
    print(json.dumps({"region": report["region"], "light_move_ms": [round(m) for m in moves],
                      "longest_timer_gap_ms": round(report["longest_timer_gap_ms"]),
                      "matches_core_within_2_levels": report["compare"]["within_2"]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
