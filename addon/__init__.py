"""Adaptive Sample Shading for Blender: a render engine, Image Editor inspection and a batch tool.

As in glTF-Blender-IO, the folders show which code touches bpy:
- `blender/` imports bpy: extraction (the evaluated depsgraph into the core's plain arrays),
  properties, engine, viewport, images, operators, panels, scene_check (the approximations
  panel), sequence (a frame range into a
  folder), and writes (Blender data written from timers and handlers);
- `io/` never does: frame (one frame through the core), metrics, animation (per-frame records and
  their merge), image_files, overlay, plots, material_mapping; tools and tests run it without Blender;
- `batch.py` is the headless tool (it runs inside Blender), `farm/` the Flamenco job type.
Registration imports the Blender modules lazily, so importing this package needs no bpy.
"""

bl_info = {  # for Blender before 4.2, which loads legacy add-ons
    "name": "Adaptive Sample Shading",
    "author": "Adaptive Sample Shading developers",
    "version": (0, 1, 0),  # VERSION's; Blender reads this without running it (tests/buildtools/test_version.py)
    "blender": (3, 4, 0),
    "location": "Render Properties > Render Engine; Image Editor > Sidebar > Adaptive Shading",
    "description": "Per-pixel lighting for a fraction of the cost (Bonello et al.), with sample-class inspection",
    "category": "Render",
}

_modules = []


def register():
    from .blender import engine, operators, panels, properties, scene_check, writes

    _modules[:] = [writes, properties, engine, operators, panels, scene_check]
    for module in _modules:
        module.register()


def unregister():
    for module in reversed(_modules):
        module.unregister()
    _modules.clear()
