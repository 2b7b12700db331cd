"""Blender data written from timers and handlers goes through a property update callback, which
Blender always runs with writes allowed: so it still works where Blender refuses Python writes
(inside a readonly callback here; after an F12 render, Blender bug #114455). Real headless bpy."""

import bpy
import pytest

from addon.blender.writes import write_blender_data


def run_inside_a_readonly_callback(body):
    """Runs body() inside an operator's poll, which Blender calls with Python writes refused."""
    seen = {}

    class ADAPTIVE_SHADING_OT_probe_writes(bpy.types.Operator):
        bl_idname = "adaptive_shading.probe_writes"
        bl_label = "Probe writes"

        @classmethod
        def poll(cls, context):
            try:
                seen["result"] = body()
            except Exception as error:
                seen["error"] = error
            return False

        def execute(self, context):
            return {"FINISHED"}

    bpy.utils.register_class(ADAPTIVE_SHADING_OT_probe_writes)
    try:
        bpy.ops.adaptive_shading.probe_writes.poll()
    finally:
        bpy.utils.unregister_class(ADAPTIVE_SHADING_OT_probe_writes)
    return seen


def test_a_refused_write_goes_through(scene):
    refused = run_inside_a_readonly_callback(lambda: setattr(scene, "frame_end", 77))
    assert "Writing to ID classes in this context is not allowed" in str(refused["error"])
    assert scene.frame_end != 77
    done = run_inside_a_readonly_callback(lambda: write_blender_data(setattr, scene, "frame_end", 77))
    assert "error" not in done and scene.frame_end == 77


def test_the_writes_own_errors_reach_the_caller(scene):
    def failing_write():
        scene.frame_end = 5
        raise ValueError("this write failed")

    with pytest.raises(ValueError, match="this write failed"):
        write_blender_data(failing_write)
    outcome = run_inside_a_readonly_callback(lambda: write_blender_data(failing_write))
    assert isinstance(outcome["error"], ValueError) and scene.frame_end == 5
