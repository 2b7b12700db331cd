"""How near the certificate comes to its floor (SPEC 4.3): certified 1D sampling against the deviation
oracle (tests/core/oracle.py) on every untextured committed .blend (frame 1, as the add-on exports it, at its own
resolution) and on the paper's four-light sphere at 640 x 480, with the regular grid (D = 16) and
without it (D = 0), at t = 0.085 and 4/255, local lighting and the highlight guard off. Prints a
Markdown table, the paper rule's own samples against the oracle's (D = 16, no certify: a floor for
certify with the grid, which keeps the paper's threshold test), and the cost of D = 0 against the
paper rule's; and for 2D the same comparison over the cells one span covers whole (the 2D oracle of
tests/core/oracle.py, the core's own quadtree split only where a pixel deviates from the bilinear
interpolation by more than t).

    .venv/bin/python blend_scenes/oracle_table.py
"""

from __future__ import annotations

import sys
import numpy as np

import adaptive_shading

from blend_scenes import paper_scenes
from blend_scenes.exported import exported_scenes
from tests.core.oracle import certified_2d_beside_oracle, certified_beside_oracle, sampled_by

THRESHOLDS = (0.085, 4 / 255)
LIMIT = 1.5  # the goal: certified samples at most 1.5x the oracle's


def measure(scene: dict, span: str, distance: int, threshold: float) -> tuple[float, float, float]:
    """(certified sampled fraction, oracle sampled fraction, certified cost ratio) of covered pixels."""
    result, covered, oracle = certified_beside_oracle(scene, span, distance, threshold)
    n = max(int(covered.sum()), 1)
    return float(sampled_by(result)[covered].sum() / n), float(oracle[covered].sum() / n), result["stats"]["cost_ratio"]


def measure_2d(scene: dict, span: str, distance: int, threshold: float) -> float:
    """Certified 2D samples / the 2D oracle's, over the cells one span covers whole."""
    result, oracle, region = certified_2d_beside_oracle(scene, span, distance, threshold)
    return float(sampled_by(result)[region].sum() / max(int(oracle[region].sum()), 1))


def paper_rule(scene: dict, span: str, threshold: float) -> tuple[float, float]:
    """(sampled fraction of covered pixels, cost ratio) of the paper rule (D = 16, no certify)."""
    options = {"mode": "adaptive_1d", "span": span, "sample_distance": 16, "threshold": threshold,
               "local_lighting": False, "highlight_guard": False}
    result = adaptive_shading.render(scene, options)
    covered = result["triangle_id"] >= 0
    return float(sampled_by(result)[covered].sum() / max(int(covered.sum()), 1)), result["stats"]["cost_ratio"]


def main() -> int:
    scenes = [("four_light_sphere (640x480)", paper_scenes.four_light_sphere(640, 480))]
    # A textured scene's image varies with its texels, which the oracle would try to follow; the lighting
    # it samples is not the image, so the oracle of the image does not apply (SPEC 12).
    scenes += [(f"{name} ({s['camera']['width']}x{s['camera']['height']})", s) for name, s in exported_scenes()
               if "textures" not in s and "corner_color" not in s]
    print("| scene | spans | t | D = 16: certified / oracle | ratio | paper rule (D = 16) / oracle | "
          "D = 0: certified / oracle | ratio | D = 0 cost ratio / paper rule's (D = 16) | "
          "2D, D = 16: certified / oracle | 2D, D = 0: certified / oracle |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    worst = {16: (0.0, ""), 0: (0.0, "")}
    for name, scene in scenes:
        for span in ("surface", "triangle"):
            for threshold in THRESHOLDS:
                cells = []
                paper_sampled, paper_cost = paper_rule(scene, span, threshold)
                for distance in (16, 0):
                    certified, oracle, cost = measure(scene, span, distance, threshold)
                    ratio = certified / oracle if oracle > 0 else float("nan")
                    if ratio > worst[distance][0]:
                        worst[distance] = (ratio, f"{name}, {span}, t = {threshold:.3f}")
                    cells += [f"{100 * certified:.2f} % / {100 * oracle:.2f} %",
                              f"{ratio:.2f}" + ("" if ratio <= LIMIT else " (over 1.5)")]
                    if distance == 16:
                        cells.append(f"{paper_sampled / oracle:.2f}" if oracle > 0 else "-")
                    else:
                        cells.append(f"{cost / paper_cost:.2f}")
                cells += [f"{measure_2d(scene, span, distance, threshold):.2f}" for distance in (16, 0)]
                print(f"| {name} | {span} | {threshold:.3f} | " + " | ".join(cells) + " |")
    print()
    for distance, (ratio, where) in worst.items():
        print(f"Worst certified / oracle with D = {distance}: {ratio:.2f} ({where}); the goal is at most {LIMIT}.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
