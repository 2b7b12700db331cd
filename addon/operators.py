"""Operators (uses bpy): adaptive_shading.render_frame renders the current frame into the four Image
Editor images of SPEC 11 and stores its stats in scene.adaptive_shading.stats."""

from __future__ import annotations

import bpy

from . import images
from .extraction import ExportError, export_scene
from .frame import add_reference, shade_frame


def frame_stages(context, props):
    """Renders the current frame in stages, yielding (fraction, label) between them; returns the Frame."""
    yield 0.0, "exporting the scene"
    depsgraph = context.evaluated_depsgraph_get()
    scene_dict, report = export_scene(depsgraph)
    yield 0.15, "shading"
    settings = props.core_settings()
    frame = shade_frame(scene_dict, settings)
    if props.reference:
        yield 0.5, "per-pixel Phong reference"
        add_reference(frame, scene_dict, settings)
    yield 0.85, "updating images"
    shown = images.update_images(frame, props.overlay_opacity)
    props.stats.store(context.scene.frame_current, frame.stats)
    return frame, report, shown


class ADAPTIVE_SHADING_OT_render_frame(bpy.types.Operator):
    """Render the current frame with Adaptive Sample Shading into the Image Editor: result, sample
    classes, per-pixel Phong reference and error"""

    bl_idname = "adaptive_shading.render_frame"
    bl_label = "Render Frame (Adaptive Shading)"
    bl_options = {"REGISTER"}

    _timer = None
    _stages = None

    def _finish(self, context, outcome):
        frame, report, shown = outcome
        for warning in report.warnings:
            self.report({"WARNING"}, warning)
        images.show_in_image_editors(context, shown[1] if len(shown) > 1 else shown[0])
        stats = frame.stats
        self.report({"INFO"}, f"Sampled {100 * stats['sampled_fraction']:.2f} %, cost ratio "
                              f"{stats['cost_ratio']:.2f}, {stats['time_ms']['total']:.0f} ms")

    def execute(self, context):
        wm = context.window_manager
        wm.progress_begin(0, 100)
        try:
            stages = frame_stages(context, context.scene.adaptive_shading)
            while True:
                fraction, _ = next(stages)
                wm.progress_update(int(100 * fraction))
        except StopIteration as done:
            self._finish(context, done.value)
            return {"FINISHED"}
        except (ExportError, ValueError) as e:
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}
        finally:
            wm.progress_end()

    def invoke(self, context, event):
        # Interactive: one stage per timer tick, so the window stays live and Esc can cancel.
        self._stages = frame_stages(context, context.scene.adaptive_shading)
        wm = context.window_manager
        wm.progress_begin(0, 100)
        self._timer = wm.event_timer_add(0.01, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        wm = context.window_manager
        if event.type == "ESC":
            self._stop(context)
            self.report({"WARNING"}, "Adaptive shading render cancelled")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        try:
            fraction, label = next(self._stages)
            wm.progress_update(int(100 * fraction))
            context.workspace.status_text_set(f"Adaptive Sample Shading: {label} (Esc to cancel)")
            return {"RUNNING_MODAL"}
        except StopIteration as done:
            self._stop(context)
            self._finish(context, done.value)
            return {"FINISHED"}
        except (ExportError, ValueError) as e:
            self._stop(context)
            self.report({"ERROR"}, str(e))
            return {"CANCELLED"}

    def _stop(self, context):
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
        wm.progress_end()
        if context.workspace is not None:
            context.workspace.status_text_set(None)


CLASSES = (ADAPTIVE_SHADING_OT_render_frame,)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)


def unregister():
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
