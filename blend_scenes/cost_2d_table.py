"""2D against 1D certified cost (SPEC 4.1): on every .blend here (exported by the add-on from real
Blender, frame 1) and on the paper's teapot, all at 640 x 480 (a wider view keeps its vertical field
of view), certify on, D = 16, t = 0.085 and 4/255, triangle and surface spans, local lighting off.
Prints a Markdown table of the cost ratios (per-pixel Phong's light evaluations over certify's), the
2D / 1D ratio of the two, and 2D's outside and border evaluations as shares of all its evaluations.

    .venv/bin/python blend_scenes/cost_2d_table.py
"""

from __future__ import annotations

import os
import sys
import tempfile

import numpy as np

os.environ.setdefault("HOME", tempfile.mkdtemp(prefix="ass-cost-2d-home-"))

WIDTH, HEIGHT = 640, 480
THRESHOLDS = (0.085, 4 / 255)


def at_640x480(scene: dict) -> dict:
    """The scene at WIDTH x HEIGHT: the projection's x scale follows the aspect (the vertical field stays)."""
    camera = dict(scene["camera"])
    projection = np.array(camera["projection"], np.float64)
    projection[0, 0] *= (camera["width"] / camera["height"]) / (WIDTH / HEIGHT)
    camera.update(projection=projection, width=WIDTH, height=HEIGHT)
    return dict(scene, camera=camera)


def certified(scene: dict, mode: str, span: str, threshold: float) -> dict:
    import adaptive_shading

    return adaptive_shading.render(scene, {"mode": mode, "span": span, "sample_distance": 16, "threshold": threshold,
                                           "local_lighting": False, "certify": True})["stats"]


def main() -> int:
    from blend_scenes.exported import exported_scenes
    from blend_scenes.paper_scenes import teapot

    scenes = [(name, at_640x480(scene)) for name, scene in exported_scenes()] + [("paper teapot", teapot(WIDTH, HEIGHT))]
    print("| scene | spans | t | 1D cost ratio | 2D cost ratio | 2D / 1D | 2D outside | 2D border |")
    print("|---|---|---|---|---|---|---|---|")
    worst = (np.inf, "")
    for name, scene in scenes:
        for span in ("surface", "triangle"):
            for threshold in THRESHOLDS:
                one = certified(scene, "adaptive_1d", span, threshold)
                two = certified(scene, "adaptive_2d", span, threshold)
                ratio = two["cost_ratio"] / one["cost_ratio"]
                worst = min(worst, (ratio, f"{name}, {span}, t = {threshold:.3f}"))
                evaluations = max(two["light_evaluations"], 1)
                print(f"| {name} | {span} | {threshold:.3f} | {one['cost_ratio']:.2f} | {two['cost_ratio']:.2f} | "
                      f"{ratio:.2f}{'' if ratio >= 1 else ' (below 1)'} | "
                      f"{100 * two['outside_evaluations'] / evaluations:.1f} % | "
                      f"{100 * two['border_evaluations'] / evaluations:.1f} % |")
    print(f"\nLowest 2D / 1D: {worst[0]:.2f} ({worst[1]}); the goal is at least 1.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
