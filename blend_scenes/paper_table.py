"""`.venv/bin/python -m blend_scenes.paper_table`: the paper's figures beside this implementation's, as a Markdown table.

For each analog of the paper's scenes (blend_scenes.paper_scenes) at D = 8 and 16 with t = 0.085, 1D and 2D,
triangle and surface spans: the sampled fraction, the cost ratio, the pixels whose triangle needs
every component, and the errors of SPEC 8 against per-pixel Phong.
"""

from __future__ import annotations

import argparse
import sys

import adaptive_shading

from addon.io.metrics import image_errors
from .paper_scenes import PAPER_SCENES


def rows(width: int, height: int):
    for name, (build, figure, claim) in PAPER_SCENES.items():
        scene = build(width, height)
        exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
        covered = exact["triangle_id"] >= 0
        for mode in ("adaptive_1d", "adaptive_2d"):
            for distance in (8, 16):
                for span in ("triangle", "surface"):
                    settings = {"mode": mode, "sample_distance": distance, "threshold": 0.085, "span": span}
                    result = adaptive_shading.render(scene, settings)
                    stats = result["stats"]
                    errors = image_errors(result["image"], exact["image"], covered, 0.085)
                    yield {"scene": name, "figure": figure, "paper": claim, "mode": mode[-2:], "D": distance,
                           "span": span, **stats, **errors}


def markdown(table) -> str:
    lines = ["| scene | paper | mode | D | span | sampled | cost ratio | all components | mean error | max error "
             "| over t | over 8-bit | PSNR |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    last = None
    for r in table:
        label = (f"{r['scene']}", f"{r['figure']}: {r['paper']}") if r["scene"] != last else ("", "")
        last = r["scene"]
        lines.append(f"| {label[0]} | {label[1]} | {r['mode']} | {r['D']} | {r['span']} | "
                     f"{100 * r['sampled_fraction']:.2f} % | {r['cost_ratio']:.1f} | "
                     f"{100 * r['all_components_fraction']:.1f} % | {255 * r['mean_error']:.2f}/255 | "
                     f"{255 * r['max_error']:.0f}/255 | {100 * r['over_threshold']:.2f} % | "
                     f"{100 * r['over_8bit']:.1f} % | {r['psnr_db']:.1f} dB |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    args = parser.parse_args(argv)
    print(f"{args.width}x{args.height}, t = 0.085, local lighting on, errors against per-pixel Phong\n")
    print(markdown(list(rows(args.width, args.height))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
