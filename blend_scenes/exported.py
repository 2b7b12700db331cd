"""The committed .blend scenes as the add-on exports them (real bpy, frame 1), for the table scripts."""

from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).resolve().parent


def exported_scenes(names=None):
    """(name, SPEC 7 scene dict) for each .blend here, or for `names` in that order."""
    import bpy

    import addon
    from addon.blender.extraction import export_scene

    paths = [HERE / f"{name}.blend" for name in names] if names else sorted(HERE.glob("*.blend"))
    addon.register()
    try:
        for path in paths:
            bpy.ops.wm.open_mainfile(filepath=str(path))
            bpy.context.scene.frame_set(1)
            yield path.stem, export_scene(bpy.context.evaluated_depsgraph_get())[0]
    finally:
        addon.unregister()
