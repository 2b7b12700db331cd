"""`python3 build.py demo`: the built-in four-light sphere through the core (no bpy).

Writes result.png, classes.png and stats.json into the output folder and prints one line.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import adaptive_shading

from .image_files import write_display_png, write_json
from .overlay import class_overlay
from .procedural import demo_scene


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
    write_display_png(out / "classes.png", class_overlay(result["image"], result["sample_class"]))
    write_json(out / "stats.json", {"scene": "demo: four-light sphere", "settings": settings, "stats": stats})
    print(f"{args.mode} {args.width}x{args.height}: sampled {100 * stats['sampled_fraction']:.2f} % of "
          f"{stats['covered_pixels']} covered pixels, cost ratio {stats['cost_ratio']:.2f}, "
          f"{stats['time_ms']['total']:.1f} ms -> {out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
