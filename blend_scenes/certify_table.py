"""The README's certification tables (SPEC 4.1): on every .blend here (exported by the add-on from real
Blender, frame 1) and on the smooth four-light sphere, the paper's threshold rule against certify, in
1D and 2D, triangle and surface spans, D = 16, t = 0.085, local lighting off, against per-pixel Phong.

    .venv/bin/python blend_scenes/certify_table.py [--json out.json]

Prints Markdown: the error table (max error, pixels over 2/255, FLIP) and the cost table (light
evaluations of certify over the paper rule's), with each goal's verdict.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
os.environ.setdefault("HOME", tempfile.mkdtemp(prefix="ass-certify-home-"))

THRESHOLD = 0.085
DISTANCE = 16
COST_GOAL = 1.5         # certified light evaluations at most 1.5x the paper rule's (surface spans)
SPHERE_RATIO_GOAL = 8.0  # certified 1D cost ratio on the smooth 4-light sphere (640x480, surface spans)


def measure(name, scene):
    import adaptive_shading
    from addon.io.metrics import flip_mean, pixel_error

    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    covered = exact["triangle_id"] >= 0
    for mode in ("adaptive_1d", "adaptive_2d"):
        for span in ("triangle", "surface"):
            for certify in (False, True):
                settings = {"mode": mode, "span": span, "sample_distance": DISTANCE, "threshold": THRESHOLD,
                            "local_lighting": False, "certify": certify}
                result = adaptive_shading.render(scene, settings)
                e = pixel_error(result["image"], exact["image"])[covered]
                stats = result["stats"]
                yield {"scene": name, "mode": mode, "span": span, "certify": certify,
                       "width": stats["width"], "height": stats["height"],
                       "max_error": float(e.max()), "mean_error": float(e.mean()),
                       "over_2_255": float((e > 2 / 255).mean()), "flip": flip_mean(result["image"], exact["image"]),
                       "light_evaluations": stats["light_evaluations"], "cost_ratio": stats["cost_ratio"],
                       "sampled_fraction": stats["sampled_fraction"], "certify_splits": stats["certify_splits"]}


def error_table(rows) -> str:
    lines = ["| scene | mode | span | certify | max error | mean error | pixels > 2/255 | FLIP | cost ratio |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        flip = f"{r['flip']:.4f}" if r["flip"] is not None else "n/a"
        verdict = " ✓" if r["max_error"] <= THRESHOLD + 1e-5 else ""
        lines.append(f"| {r['scene']} | {r['mode'][-2:]} | {r['span']} | {'on' if r['certify'] else 'off'} | "
                     f"{255 * r['max_error']:.1f}/255{verdict if r['certify'] else ''} | "
                     f"{255 * r['mean_error']:.2f}/255 | {100 * r['over_2_255']:.2f} % | {flip} | "
                     f"{r['cost_ratio']:.2f} |")
    return "\n".join(lines)


def cost_table(rows) -> tuple[str, list[str]]:
    by_key = {(r["scene"], r["mode"], r["span"], r["certify"]): r for r in rows}
    lines = ["| scene | mode | paper rule evaluations | certified evaluations | ratio | goal ≤ 1.5 |",
             "|---|---|---|---|---|---|"]
    missed = []
    for (scene, mode, span, certify), r in by_key.items():
        if span != "surface" or certify or scene == "four_light_sphere":
            continue
        c = by_key[(scene, mode, span, True)]
        ratio = c["light_evaluations"] / max(r["light_evaluations"], 1)
        met = ratio <= COST_GOAL
        if not met:
            missed.append(f"{scene} {mode[-2:]}: {ratio:.2f}")
        lines.append(f"| {scene} | {mode[-2:]} | {r['light_evaluations']} | {c['light_evaluations']} | {ratio:.2f} | "
                     f"{'met' if met else 'missed'} |")
    return "\n".join(lines), missed


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", help="also write the rows here")
    args = parser.parse_args(argv)
    from blend_scenes.exported import exported_scenes
    from blend_scenes.paper_scenes import four_light_sphere

    rows = []
    for name, scene in exported_scenes():
        rows += list(measure(name, scene))
        print(f"measured {name}", file=sys.stderr)
    rows += list(measure("four_light_sphere", four_light_sphere(640, 480)))
    sphere = next(r for r in rows if r["scene"] == "four_light_sphere" and r["mode"] == "adaptive_1d"
                  and r["span"] == "surface" and r["certify"])
    cost, missed = cost_table(rows)
    worst = max(r["max_error"] for r in rows if r["certify"])
    print(f"D = {DISTANCE}, t = {THRESHOLD}, frame 1, local lighting off, against per-pixel Phong "
          f"(blend scenes at their render size, the four-light sphere at 640x480).\n")
    print(error_table(rows))
    print(f"\nWorst certified error over every row: {255 * worst:.2f}/255 (t = {255 * THRESHOLD:.2f}/255).\n")
    print(cost)
    print(f"\nCertified 1D cost ratio on the four-light sphere (surface spans): {sphere['cost_ratio']:.2f} "
          f"(goal ≥ {SPHERE_RATIO_GOAL:g}: {'met' if sphere['cost_ratio'] >= SPHERE_RATIO_GOAL else 'missed'}).")
    if missed:
        print(f"Cost goal missed on: {', '.join(missed)}.")
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
