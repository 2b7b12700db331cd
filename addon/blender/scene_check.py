"""The Scene Check panel in Render Properties (uses bpy): every approximation of the newest export (an
F12 render, the Rendered viewport, a batch frame or the Check Scene button), each with its object,
material, light or image."""

from __future__ import annotations

import bpy

from ..io.approximations import LATEST
from .extraction import ExportError, export_scene
from .panels import EnginePropertiesPanel, draw_wrapped
from .registration import registration

ICONS = {"scene": "SCENE_DATA", "object": "OBJECT_DATA", "material": "MATERIAL", "light": "LIGHT",
         "image": "IMAGE_DATA", "world": "WORLD"}


class ADAPTIVE_SHADING_OT_check_scene(bpy.types.Operator):
    """List what this renderer approximates of the scene, without rendering it"""

    bl_idname = "adaptive_shading.check_scene"
    bl_label = "Check Scene"
    bl_options = {"REGISTER"}

    def execute(self, context):
        try:
            _, report = export_scene(context.evaluated_depsgraph_get(), purpose="Check Scene")
        except ExportError as e:
            self.report({"WARNING"}, str(e))  # kept for the panel as well
            return {"FINISHED"}
        count = len(report.approximations)
        self.report({"INFO"}, f"Scene Check: {count} approximation{'s' if count != 1 else ''}")
        return {"FINISHED"}


class RENDER_PT_adaptive_shading_scene_check(EnginePropertiesPanel, bpy.types.Panel):
    bl_label = "Scene Check"
    bl_context = "render"
    context_member = "scene"

    def draw(self, context):
        layout = self.layout
        layout.operator(ADAPTIVE_SHADING_OT_check_scene.bl_idname, icon="VIEWZOOM")
        latest = LATEST.get(context.scene.name)
        if latest is None:
            draw_wrapped(layout, context, "Not checked yet: press Check Scene, or render", icon="INFO")
            return
        records, source = latest
        draw_wrapped(layout, context, f"From: {source}", indent="    ")
        if not records:
            draw_wrapped(layout, context, "No approximations: the scene renders as Blender describes it",
                         icon="CHECKMARK")
            return
        column = layout.column(align=True)
        for record in records:
            where = record.name + (f" > {record.node}" if record.node else "")
            draw_wrapped(column, context, where or "Scene", icon=ICONS.get(record.subject, "ERROR"))
            draw_wrapped(column, context, f"    {record.message}", indent="    ")


CLASSES = (ADAPTIVE_SHADING_OT_check_scene, RENDER_PT_adaptive_shading_scene_check)


@bpy.app.handlers.persistent
def forget_checks(*_args):
    LATEST.clear()  # another file: its scenes are not these


register, unregister = registration(CLASSES, [("load_pre", forget_checks)])
