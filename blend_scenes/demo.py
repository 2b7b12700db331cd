"""`.venv/bin/python -m blend_scenes.demo`: the procedural four-light sphere through the core, without
Blender (`python3 build.py demo` renders blend_scenes/sphere_4lights.blend through the batch tool).

Writes result.png, classes.png, overview.png (the two side by side, cropped to the object) and
stats.json into the output folder, and prints one line.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

import adaptive_shading

from addon.io.image_files import write_display_png, write_json
from addon.io.overlay import class_overlay
from .procedural import demo_scene


def side_by_side(left, right, covered, margin: int = 8):
    """The two images next to each other, cropped to the covered pixels' bounding box."""
    rows, cols = np.nonzero(covered)
    if len(rows) == 0:
        return np.concatenate([left, right], axis=1)
    h, w = covered.shape
    r0, r1 = max(rows.min() - margin, 0), min(rows.max() + margin + 1, h)
    c0, c1 = max(cols.min() - margin, 0), min(cols.max() + margin + 1, w)
    return np.concatenate([left[r0:r1, c0:c1], right[r0:r1, c0:c1]], axis=1)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default="out/demo", help="output folder (default: out/demo)")
    parser.add_argument("--width", type=int, default=1280)
    parser.add_argument("--height", type=int, default=720)
    parser.add_argument("--mode", default="adaptive_1d", choices=["phong", "adaptive_1d", "adaptive_2d"])
    args = parser.parse_args(argv)

    settings = {"mode": args.mode}
    scene = demo_scene(args.width, args.height)
    result = adaptive_shading.render(scene, settings)
    stats = result["stats"]
    out = Path(args.out)
    write_display_png(out / "result.png", result["image"])
    overlay = class_overlay(result["image"], result["sample_class"])
    write_display_png(out / "classes.png", overlay)
    write_display_png(out / "overview.png", side_by_side(result["image"], overlay[..., :3], result["triangle_id"] >= 0))
    write_json(out / "stats.json", {"scene": "demo: four-light sphere", "settings": settings, "stats": stats})
    print(f"{args.mode} {args.width}x{args.height}: sampled {100 * stats['sampled_fraction']:.2f} % of "
          f"{stats['covered_pixels']} covered pixels, cost ratio {stats['cost_ratio']:.2f}, "
          f"{stats['time_ms']['total']:.1f} ms -> {out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
