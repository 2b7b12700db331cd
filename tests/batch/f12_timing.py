"""Run inside a Blender: `PYTHONPATH=ROOT blender -b --python-use-system-env --factory-startup
--python f12_timing.py -- ROOT`. Renders a lit
sphere at 1280x720 with F12's operator three times and prints one JSON line: each render's wall time
in this process and the figures the engine left in scene.adaptive_shading.stats."""

import json
import math
import sys
import time

import bpy

import addon

addon.register()
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.engine = "ADAPTIVE_SAMPLE_SHADING"
scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 1280, 720, 100
camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
camera.location, camera.rotation_euler = (0.0, -6.0, 0.0), (math.radians(90), 0.0, 0.0)
scene.collection.objects.link(camera)
scene.camera = camera
bpy.ops.mesh.primitive_uv_sphere_add(segments=24, ring_count=12, radius=1.5)
bpy.ops.object.shade_smooth()
light = bpy.data.objects.new("Point", bpy.data.lights.new("Point", "POINT"))
light.data.energy, light.location = 800.0, (2.0, -4.0, 3.0)
scene.collection.objects.link(light)

renders = []
for _ in range(3):
    started = time.perf_counter()
    bpy.ops.render.render()
    renders.append({"wall_s": time.perf_counter() - started, "stats": scene.adaptive_shading.stats.as_dict()})
print("F12_TIMING " + json.dumps({"version": list(bpy.app.version), "renders": renders}))
