"""demo, docs and bench: the project's own scripts, run in the primary runtime."""

from __future__ import annotations

import json
import os
import shutil
import subprocess

from .common import ROOT, blender_home
from .environment import PRIMARY


def demo() -> int:
    """blend_scenes/sphere_4lights.blend through the add-on's batch tool (bpy 5.3), with the reference."""
    out = ROOT / "out" / "demo"
    scene = ROOT / "blend_scenes" / "sphere_4lights.blend"
    batch = subprocess.run([PRIMARY.python, ROOT / "addon" / "batch.py", scene, "--out", out, "--reference",
                            "--overwrite"], cwd=ROOT, env=blender_home())
    if batch.returncode != 0:
        return batch.returncode
    frame = json.loads((out / "stats.json").read_text())["frames"][0]
    number = f"{frame['frame']:04d}"
    shutil.copyfile(out / f"{number}.png", out / "result.png")
    shutil.copyfile(out / f"{number}_classes.png", out / "classes.png")
    print(f"demo: {scene.name} {frame['width']}x{frame['height']}: sampled {100 * frame['sampled_fraction']:.2f} %, "
          f"cost ratio {frame['cost_ratio']:.2f}, mean error {255 * frame['mean_error']:.2f}/255 -> "
          f"{(out / 'result.png').relative_to(ROOT)}, classes.png, stats.json")
    return 0


def docs(names: list) -> int:
    """README.md's measured tables and docs/scenes/*.png, regenerated (the bench block from the last bench)."""
    return subprocess.run([PRIMARY.python, ROOT / "docs" / "update_readme.py", *names], cwd=ROOT,
                          env=blender_home()).returncode


def bench(extra: list) -> int:
    # numpy's BLAS threads spin between calls and would steal cores from the renders being timed.
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    return subprocess.run([PRIMARY.python, ROOT / "bench" / "run.py", *extra], cwd=ROOT, env=env).returncode
