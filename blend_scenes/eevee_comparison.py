"""The textured scene beside EEVEE's render of the same file, for the README: textured_8lights.blend
through the batch tool (adaptive 1D, certified, frame 1) and through Debian's Blender 3.4 with EEVEE
(16 samples, Standard view transform, on Mesa's llvmpipe in a private Xvfb display), side by side at
640 x 360 in docs/scenes/textured_8lights_eevee.png. Prints a caption with the figures of ours
(EEVEE's time goes to stderr: a caption that changed every run would keep `build.py docs` from being
idempotent).

    .venv/bin/python blend_scenes/eevee_comparison.py [--out docs/scenes]

Needs `blender` (apt) and `Xvfb` (python3 build.py setup installs both). EEVEE is used here only, for
a picture: no test depends on it.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
SCENE = HERE / "textured_8lights.blend"
WIDTH, HEIGHT, PERCENT = 640, 360, 50  # the file's 1280 x 720 at 50 %

EEVEE_SCRIPT = """
import sys, time
import bpy
scene = bpy.context.scene
scene.render.engine = "BLENDER_EEVEE"
scene.eevee.taa_render_samples = 16
scene.render.resolution_percentage = {percent}
scene.view_settings.view_transform = "Standard"
scene.render.image_settings.file_format = "PNG"
scene.render.filepath = sys.argv[-1]
start = time.perf_counter()
bpy.ops.render.render(write_still=True)
print("EEVEE_SECONDS", time.perf_counter() - start)
"""


def free_display() -> int:
    for number in range(140, 200):
        if not Path(f"/tmp/.X11-unix/X{number}").exists() and not Path(f"/tmp/.X{number}-lock").exists():
            return number
    raise SystemExit("eevee_comparison: no free X display number between :140 and :199")


def eevee(work: Path) -> tuple[np.ndarray, float]:
    blender, xvfb = shutil.which("blender"), shutil.which("Xvfb")
    if blender is None or xvfb is None:
        raise SystemExit("eevee_comparison: needs Debian's `blender` and `Xvfb`: run `python3 build.py setup`")
    number = free_display()
    server = subprocess.Popen([xvfb, f":{number}", "-screen", "0", "1280x1024x24", "-nolisten", "tcp"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        for _ in range(100):
            if Path(f"/tmp/.X11-unix/X{number}").exists():
                break
            time.sleep(0.05)
        script = work / "eevee.py"
        script.write_text(EEVEE_SCRIPT.format(percent=PERCENT))
        target = work / "eevee.png"
        run = subprocess.run([blender, "-b", "--factory-startup", str(SCENE), "--python-exit-code", "1", "--python",
                              str(script), "--", str(target)], capture_output=True, text=True, timeout=900,
                             env=dict(os.environ, DISPLAY=f":{number}", HOME=str(work)))
    finally:
        server.terminate()
        server.wait(timeout=10)
    seconds = [float(line.split()[1]) for line in run.stdout.splitlines() if line.startswith("EEVEE_SECONDS")]
    if run.returncode != 0 or not target.is_file() or not seconds:
        raise SystemExit(f"eevee_comparison: EEVEE did not render (no GL context?):\n{run.stderr[-2000:]}")
    return read_png(target)[..., :3], seconds[0]


def ours(work: Path) -> tuple[np.ndarray, dict]:
    folder = work / "ours"
    run = subprocess.run([sys.executable, str(ROOT / "addon" / "batch.py"), str(SCENE), "--out", str(folder),
                          "--frames", "1", "--mode", "adaptive_1d", "--certify", "--resolution-percent",
                          str(PERCENT)], capture_output=True, text=True, env=dict(os.environ, HOME=str(work)))
    if run.returncode != 0:
        raise SystemExit(f"eevee_comparison: the batch tool failed:\n{run.stderr[-2000:]}")
    frame = json.loads((folder / "stats.json").read_text())["frames"][0]
    return read_png(folder / "0001.png")[..., :3], frame


def read_png(path):
    import OpenImageIO as oiio

    return oiio.ImageBuf(str(path)).get_pixels(oiio.UINT8)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", default=str(ROOT / "docs" / "scenes"))
    args = parser.parse_args(argv)
    import OpenImageIO as oiio

    with tempfile.TemporaryDirectory(prefix="ass-eevee-") as work:
        mine, frame = ours(Path(work))
        theirs, seconds = eevee(Path(work))
    print(f"eevee_comparison: EEVEE took {seconds:.1f} s", file=sys.stderr)
    if mine.shape != theirs.shape:
        raise SystemExit(f"eevee_comparison: the renders differ in size ({mine.shape} and {theirs.shape})")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    oiio.ImageBuf(np.ascontiguousarray(np.concatenate([mine, theirs], axis=1))).write(
        str(out / "textured_8lights_eevee.png"))
    print(f"Left: this renderer (adaptive 1D, certified at t = {frame['threshold']:.3f}, "
          f"{100 * frame['sampled_fraction']:.1f} % of pixels sampled, cost ratio {frame['cost_ratio']:.1f}, "
          f"{frame['texture_lookups']} texel reads). Right: EEVEE in Blender 3.4 on llvmpipe "
          f"(16 samples), its shadows soft where ours are hard (SPEC 13: point sources). "
          f"Both {WIDTH}x{HEIGHT}, Standard view transform.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
