"""Adaptive Sample Shading for Blender: a render engine, Image Editor inspection and a batch tool.

Modules that import bpy: extraction (bpy data to the core's plain arrays), properties, engine,
images, operators, panels (presentation), sequence (a frame range into a folder) and batch (the
headless tool). The rest use numpy only, so tools and tests run them without Blender: frame,
animation, metrics, overlay, image_files, plots, material_mapping, procedural, paper_scenes, demo,
paper_table. Registration imports the Blender modules lazily, so importing this package needs no bpy.
"""

bl_info = {  # for Blender before 4.2, which loads legacy add-ons
    "name": "Adaptive Sample Shading",
    "author": "Adaptive Sample Shading developers",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "Render Properties > Render Engine; Image Editor > Sidebar > Adaptive Shading",
    "description": "Per-pixel lighting for a fraction of the cost (Bonello et al.), with sample-class inspection",
    "category": "Render",
}

_modules = []


def register():
    from . import engine, operators, panels, properties

    _modules[:] = [properties, engine, operators, panels]
    for module in _modules:
        module.register()


def unregister():
    for module in reversed(_modules):
        module.unregister()
    _modules.clear()
