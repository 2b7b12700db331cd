"""Committed .blend scenes as the add-on exports them, for the bench: each exported by a bpy process of
its own (bpy stays out of the timing process), at the resolution asked for, and kept for the run."""

from __future__ import annotations

import functools
import os
import pickle
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

EXPORT_SCRIPT = r"""
import pickle, sys
import bpy
import addon
from addon.blender.extraction import export_scene
addon.register()
blend, width, height, out = sys.argv[-4:]
bpy.ops.wm.open_mainfile(filepath=blend)
scene = bpy.context.scene
scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = int(width), int(height), 100
scene.frame_set(scene.frame_start)
exported, report = export_scene(bpy.context.evaluated_depsgraph_get())
with open(out, "wb") as f:
    pickle.dump({"scene": exported, "approximations": [f"{a.subject} {a.name}: {a.message}" for a in report.approximations]}, f)
"""


@functools.lru_cache(maxsize=None)
def exported(name: str, width: int, height: int) -> tuple[dict, tuple]:
    """(SPEC 7 scene, the approximations the export named) of blend_scenes/NAME.blend."""
    blend = ROOT / "blend_scenes" / f"{name}.blend"
    with tempfile.TemporaryDirectory() as work:
        out = Path(work) / "scene.pickle"
        run = subprocess.run([sys.executable, "-c", EXPORT_SCRIPT, str(blend), str(width), str(height), str(out)],
                             capture_output=True, text=True, env=dict(os.environ, HOME=work))
        if run.returncode != 0 or not out.is_file():
            raise RuntimeError(f"exporting {blend.name} failed: {run.stderr[-2000:]}")
        data = pickle.loads(out.read_bytes())
    return data["scene"], tuple(data["approximations"])


def without_shadows(scene: dict) -> dict:
    """The scene with every light's shadow off."""
    return dict(scene, lights=[dict(light, shadow=False) for light in scene["lights"]])


def builder(name: str, shadows: bool = False):
    """A bench scene builder (width, height) -> scene dict of the exported .blend; without `shadows`,
    every light's shadow off (the peer, llvmpipe, draws none; the shadowed scene has its own goals)."""
    def build(width: int, height: int) -> dict:
        scene = exported(name, width, height)[0]
        return scene if shadows else without_shadows(scene)
    return build
