"""A 6-frame animation no goal or limit was tuned on: room_2lights with its first light circling
the room. Run inside Blender with the checkout on PYTHONPATH:
blender -b --python-use-system-env --python tests/batch/held_out_animation.py -- OUT.blend"""

import math
import sys
from pathlib import Path

import bpy

from blend_scenes import make_scenes

out = sys.argv[sys.argv.index("--") + 1]
if "ADAPTIVE_SAMPLE_SHADING" not in {getattr(e, "bl_idname", "") for e in bpy.types.RenderEngine.__subclasses__()}:
    make_scenes.addon.register()
scene = make_scenes.room_2lights()
scene.frame_start, scene.frame_end = 1, 6
light = next(o for o in scene.objects if o.type == "LIGHT")
for frame in range(1, 7):
    angle = 2 * math.pi * (frame - 1) / 6
    light.location = (2.5 * math.cos(angle), 2.5 * math.sin(angle), light.location.z)
    light.keyframe_insert("location", frame=frame)
bpy.context.preferences.filepaths.save_version = 0
bpy.ops.wm.save_as_mainfile(filepath=out, compress=True)
