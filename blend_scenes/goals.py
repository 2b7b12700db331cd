"""The quality goals, per scene and per variant (no best-of), met or missed:

- the goal sphere of the local-lighting issue (the four-light sphere, 640x480, surface spans): cost
  ratio >= 12, sampled <= 15 %, mean error <= 1/255, at most 0.5 % of pixels off by more than t;
- the same goals on a held-out sphere (bench/scenes.py's four-light sphere, never tuned for them);
- the paper's own figures for its own spans (triangle spans): the Utah teapot (Figs. 7-8) 31.4 %
  sampled in 1D, the sphere (Figs. 10-12) 19.25 % sampled in 2D.

Every scene at D = 16, t = 0.085, local lighting on, against per-pixel Phong without it.

    .venv/bin/python blend_scenes/goals.py
"""

from __future__ import annotations

import os
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
os.environ.setdefault("HOME", tempfile.mkdtemp(prefix="ass-goals-home-"))

VARIANTS = [(mode, span) for mode in ("adaptive_1d", "adaptive_2d") for span in ("triangle", "surface")]


def scenes():
    from blend_scenes.paper_scenes import four_light_sphere
    from blend_scenes.procedural import ring_lit_sphere

    yield "four_light_sphere (goal scene)", four_light_sphere(640, 480)
    yield "held-out sphere (bench sphere_4)", ring_lit_sphere(4, 640, 480)
    from blend_scenes.exported import exported_scenes

    for name, scene in exported_scenes(["utah_teapot", "sphere_4lights"]):
        yield f"{name}.blend", scene


def goals_of(scene_name: str, mode: str, span: str):
    """(goal, value, limit, at_most) for this scene and variant."""
    if span == "surface" and "sphere" in scene_name and "blend" not in scene_name:
        yield "cost ratio", "cost_ratio", 12.0, False
        yield "sampled", "sampled_fraction", 0.15, True
    if span == "triangle" and scene_name.startswith("utah_teapot") and mode == "adaptive_1d":
        yield "sampled (paper: 31.4 %)", "sampled_fraction", 0.314, True
    if span == "triangle" and scene_name.startswith("sphere_4lights") and mode == "adaptive_2d":
        yield "sampled (paper: 19.25 %)", "sampled_fraction", 0.1925, True
    yield "mean error", "mean_error", 1 / 255, True
    yield "over t", "over_threshold", 0.005, True


def rows():
    import adaptive_shading
    from addon.io.metrics import image_errors

    for name, scene in scenes():
        exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
        covered = exact["triangle_id"] >= 0
        for mode, span in VARIANTS:
            result = adaptive_shading.render(scene, {"mode": mode, "span": span, "sample_distance": 16,
                                                     "threshold": 0.085, "local_lighting": True})
            figures = {**result["stats"], **image_errors(result["image"], exact["image"], covered, 0.085)}
            for goal, key, limit, at_most in goals_of(name, mode, span):
                value = figures[key]
                yield {"scene": name, "variant": f"{mode[-2:]} {span}", "goal": goal, "value": value, "limit": limit,
                       "at_most": at_most, "met": value <= limit if at_most else value >= limit}


def shown(key: str, value: float) -> str:
    if "sampled" in key or "over" in key:
        return f"{100 * value:.2f} %"
    if "error" in key:
        return f"{255 * value:.2f}/255"
    return f"{value:.2f}"


def markdown(table) -> str:
    lines = ["| scene | variant | goal | measured | limit | met |", "|---|---|---|---|---|---|"]
    for r in table:
        lines.append(f"| {r['scene']} | {r['variant']} | {r['goal']} | {shown(r['goal'], r['value'])} | "
                     f"{'≤' if r['at_most'] else '≥'} {shown(r['goal'], r['limit'])} | {'yes' if r['met'] else 'NO'} |")
    return "\n".join(lines)


def main() -> int:
    print(markdown(list(rows())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
