"""Whether the image and the certified cost depend on where a scene sits (SPEC 1.1, camera-relative
shading): the paper's four-light sphere at 640 x 480, moved with its camera and lights 0, 1e4 and 1e6
units from the origin, certified 1D and 2D (D = 16) at t = 0.085 and 4/255, surface and triangle
spans. Prints a Markdown table of each frame's cost ratio, its ratio to the origin's, and its
largest pixel difference from the origin's image.

    .venv/bin/python blend_scenes/offset_table.py
"""

from __future__ import annotations

import sys

import numpy as np

import adaptive_shading

from blend_scenes import paper_scenes
from tests.core.scenes import translated

OFFSETS = (0.0, 1e4, 1e6)
THRESHOLDS = (0.085, 4 / 255)


def main() -> int:
    sphere = paper_scenes.four_light_sphere(640, 480)
    direction = np.array([0.6, -0.48, 0.64])  # off every axis
    print("| mode | spans | t | " + " | ".join(f"offset {o:g}: cost ratio (x origin's), image diff" for o in OFFSETS) + " |")
    print("|---|---|---|" + "---|" * len(OFFSETS))
    worst = 1.0
    for mode in ("adaptive_1d", "adaptive_2d"):
        for span in ("surface", "triangle"):
            for t in THRESHOLDS:
                settings = {"mode": mode, "span": span, "certify": True, "threshold": t, "sample_distance": 16}
                cells, origin = [], None
                for offset in OFFSETS:
                    result = adaptive_shading.render(translated(sphere, offset * direction), settings)
                    ratio = result["stats"]["cost_ratio"]
                    if origin is None:
                        origin = result
                    relative = ratio / origin["stats"]["cost_ratio"]
                    worst = min(worst, relative)
                    diff = float(np.abs(result["image"] - origin["image"]).max())
                    cells.append(f"{ratio:.2f} ({relative:.3f}), {diff:.1e}")
                print(f"| {mode} | {span} | {t:.3f} | " + " | ".join(cells) + " |")
    print(f"\nLeast certified cost ratio far from the origin against the origin's: {worst:.3f} (goal: >= 0.95).")
    return 0


if __name__ == "__main__":
    sys.exit(main())
