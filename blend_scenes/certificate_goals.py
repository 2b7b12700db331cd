"""The certificate's goals (SPEC 4.1-4.3), each on its worst scene, met or missed, at 640 x 480 (the
committed .blends at their own resolution), t = 0.085 and 4/255, surface and triangle spans, local
lighting and the highlight guard off:

- certified 1D samples at most 1.5x the deviation oracle's, with the grid (D = 16) and without (D = 0),
  on every untextured committed .blend and the four-light sphere;
- without the grid, a certified cost ratio at least 1.5x the paper rule's at D = 16, on the
  four-light sphere and the teapots;
- the same sphere moved 1e4 and 1e6 from the origin (scene, lights and camera together, off every
  axis): its certified cost (1D and 2D) at least 0.95x the cost at the origin, its image the same
  within 1e-5;
- 2D's certified cost ratio at least 1D's, on every .blend and the teapots (D = 16);
- 64 lights in per-light mode: certified light evaluations at most 2x the paper rule's.

    .venv/bin/python blend_scenes/certificate_goals.py
"""

from __future__ import annotations

import sys

import numpy as np

import adaptive_shading

from blend_scenes import paper_scenes
from blend_scenes.exported import exported_scenes
from blend_scenes.oracle_table import THRESHOLDS, measure
from blend_scenes.procedural import ring_lit_sphere
from tests.core.scenes import translated

SPANS = ("surface", "triangle")
OFFSETS = (1e4, 1e6)
DIRECTION = np.array([0.6, -0.48, 0.64])  # off every axis


def certified(scene: dict, mode: str, span: str, threshold: float, distance: int = 16, **more) -> dict:
    return adaptive_shading.render(scene, {"mode": mode, "span": span, "certify": True, "sample_distance": distance,
                                           "threshold": threshold, "local_lighting": False,
                                           "highlight_guard": False, **more})


def paper_rule(scene: dict, mode: str, span: str, threshold: float, **more) -> dict:
    return adaptive_shading.render(scene, {"mode": mode, "span": span, "sample_distance": 16, "threshold": threshold,
                                           "local_lighting": False, "highlight_guard": False, **more})


def worst(rows: list, at_most: bool) -> tuple[float, str]:
    return (max if at_most else min)(rows, key=lambda row: row[0])


def goals(sphere: dict, blends: list, teapots: list) -> list:
    """(goal, worst value, where, limit, at_most) per goal."""
    out = []
    oracle_scenes = [("four_light_sphere", sphere)] + [(n, s) for n, s in blends if "textures" not in s and "corner_color" not in s]
    for distance in (16, 0):
        rows = []
        for name, scene in oracle_scenes:
            for span in SPANS:
                for t in THRESHOLDS:
                    got, oracle, _ = measure(scene, span, distance, t)
                    rows.append((got / oracle if oracle > 0 else float("inf"), f"{name}, {span}, t = {t:.3f}"))
        out.append((f"certified 1D samples / oracle's, D = {distance}", *worst(rows, True), 1.5, True))
    rows = []
    for name, scene in [("four_light_sphere", sphere)] + teapots:
        for span in SPANS:
            for t in THRESHOLDS:
                ratio = certified(scene, "adaptive_1d", span, t, 0)["stats"]["cost_ratio"] / \
                    paper_rule(scene, "adaptive_1d", span, t)["stats"]["cost_ratio"]
                rows.append((ratio, f"{name}, {span}, t = {t:.3f}"))
    out.append(("D = 0 certified cost ratio / paper rule's (D = 16), 1D", *worst(rows, False), 1.5, False))
    rows, images = [], []
    for mode in ("adaptive_1d", "adaptive_2d"):
        for span in SPANS:
            for t in THRESHOLDS:
                origin = certified(sphere, mode, span, t)
                for offset in OFFSETS:
                    far = certified(translated(sphere, offset * DIRECTION), mode, span, t)
                    where = f"{mode[-2:].upper()}, offset {offset:.0e}, {span}, t = {t:.3f}"
                    rows.append((far["stats"]["cost_ratio"] / origin["stats"]["cost_ratio"], where))
                    images.append((float(np.abs(far["image"] - origin["image"]).max()), where))
    out.append(("certified cost far away / at the origin, four-light sphere", *worst(rows, False), 0.95, False))
    out.append(("image far away - at the origin (max abs), four-light sphere", *worst(images, True), 1e-5, True))
    rows = []
    for name, scene in blends + teapots:
        for span in SPANS:
            for t in THRESHOLDS:
                one = certified(scene, "adaptive_1d", span, t)["stats"]["cost_ratio"]
                two = certified(scene, "adaptive_2d", span, t)["stats"]["cost_ratio"]
                rows.append((two / one, f"{name}, {span}, t = {t:.3f}"))
    out.append(("2D certified cost ratio / 1D's (D = 16)", *worst(rows, False), 1.0, False))
    lights64 = ring_lit_sphere(64, 640, 480)
    for mode in ("adaptive_1d", "adaptive_2d"):
        rows = []
        for span in SPANS:
            for t in THRESHOLDS:
                got = certified(lights64, mode, span, t, threshold_on="per_light")["stats"]["light_evaluations"]
                paper = paper_rule(lights64, mode, span, t, threshold_on="per_light")["stats"]["light_evaluations"]
                rows.append((got / paper, f"ring-lit sphere, 64 lights, {span}, t = {t:.3f}"))
        out.append((f"per-light certified evaluations / paper rule's, {mode[-2:].upper()}", *worst(rows, True), 2.0, True))
    return out


def main() -> int:
    blends = list(exported_scenes())
    teapots = [("teapot (paper_scenes)", paper_scenes.teapot(640, 480))]
    print("| goal | worst value | where | limit | met |")
    print("|---|---|---|---|---|")
    for goal, value, where, limit, at_most in goals(paper_scenes.four_light_sphere(640, 480), blends, teapots):
        met = value <= limit if at_most else value >= limit
        shown = f"{value:.2e}" if limit < 1e-3 else f"{value:.2f}"
        print(f"| {goal} | {shown} | {where} | {'≤' if at_most else '≥'} {limit:g} | {'yes' if met else 'NO'} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
