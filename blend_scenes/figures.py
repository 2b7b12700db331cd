"""The README's scene figures: each .blend here through the batch tool (frame 1, with the reference),
its result beside its sample-class overlay in docs/scenes/NAME.png, and a Markdown table of figures.

    .venv/bin/python blend_scenes/figures.py [--out docs/scenes]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

VARIANTS = {"triangle": ["--span", "triangle"], "surface": ["--span", "surface"]}
PAPER = {"sphere_4lights": "Figs. 10-12: 19.25 % sampled", "teapot": "Figs. 7-8 stand-in (Suzanne)",
         "utah_teapot": "Figs. 7-8: 31.4 % sampled",
         "cube_spots": "Fig. 13: 5.12 % sampled", "room_2lights": "Fig. 14: 17.32 % sampled",
         "room_4lights": "Fig. 15: 18.01 % sampled", "cone_demo": "Fig. 16: 6 % with all components",
         "animated_lights": "(jitter checks)"}


def read_png(path):
    import OpenImageIO as oiio

    return oiio.ImageBuf(str(path)).get_pixels(oiio.UINT8)


def write_png(path, pixels):
    import OpenImageIO as oiio

    oiio.ImageBuf(np.ascontiguousarray(pixels)).write(str(path))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default=str(ROOT / "docs" / "scenes"))
    args = parser.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    with tempfile.TemporaryDirectory() as work:
        env = dict(os.environ, HOME=work)
        for blend in sorted(HERE.glob("*.blend")):
            figures = {}
            for variant, options in VARIANTS.items():
                folder = Path(work) / blend.stem / variant
                run = subprocess.run([sys.executable, str(ROOT / "addon" / "batch.py"), str(blend), "--out",
                                      str(folder), "--frames", "1", "--reference", "--hardware", *options],
                                     capture_output=True, text=True, env=env)
                if run.returncode != 0:
                    print(run.stdout, run.stderr, file=sys.stderr)
                    return run.returncode
                figures[variant] = json.loads((folder / "stats.json").read_text())["frames"][0]
            triangle = Path(work) / blend.stem / "triangle"
            result = read_png(triangle / "0001.png")[..., :3]
            overlay = read_png(triangle / "0001_classes.png")
            overlay = np.where(overlay[..., 3:4] > 0, overlay[..., :3], 0).astype(np.uint8)  # background black
            write_png(out / f"{blend.stem}.png", np.concatenate([result, overlay], axis=1))
            rows.append((blend.stem, figures))
    print("| scene | paper | pixels | lights | sampled (triangle / surface spans) | cost ratio | mean error | "
          "max error | over t | all components |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    table_rows = []
    for name, f in rows:
        t, s = f["triangle"], f["surface"]
        table_rows.append(f"| {name} | {PAPER.get(name, '')} | {t['width']}x{t['height']} | {t['lights']} | "
              f"{100 * t['sampled_fraction']:.2f} % / {100 * s['sampled_fraction']:.2f} % | "
              f"{t['cost_ratio']:.1f} / {s['cost_ratio']:.1f} | {255 * t['mean_error']:.2f} / {255 * s['mean_error']:.2f} | "
              f"{255 * t['max_error']:.0f} / {255 * s['max_error']:.0f} | {100 * t['over_threshold']:.2f} % / "
              f"{100 * s['over_threshold']:.2f} % | {100 * t['all_components_fraction']:.1f} % |")
    print("\n".join(table_rows))
    print()
    print("| scene | per-pixel Phong on one pipe | adaptive 1D, triangle spans | adaptive 1D, surface spans | "
          "Phong pipes for the same fps | gates (adaptive : Phong) |")
    print("|---|---|---|---|---|---|")
    for name, f in rows:
        t, s = f["triangle"]["hardware"], f["surface"]["hardware"]
        phong_fps = 80e6 / t["phong_cycles"] if t["phong_cycles"] else 0
        pipes = t["pipes_for_phong_at_same_fps"]
        print(f"| {name} | {phong_fps:.1f} fps | {t['fps_at_80mhz']:.1f} fps ({100 * t['pipe_utilization']:.0f} % busy) | "
              f"{s['fps_at_80mhz']:.1f} fps | {pipes} | {t['gates'] / 1e3:.0f}K : {pipes * t['gates'] / 1e3:.0f}K |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
