"""Panels (uses bpy): render settings, material overrides, light attenuation, and the Image Editor
sidebar tab with the settings and the latest stats."""

from __future__ import annotations

import bpy

from .engine import AdaptiveShadingRenderEngine
from .operators import PIPE_IMAGE, PLOT_IMAGE

ENGINE = AdaptiveShadingRenderEngine.bl_idname
SETTING_NAMES = ("mode", "sample_distance", "threshold", "certify", "threshold_on", "span", "max_subdivisions",
                 "local_lighting", "cull_tolerance", "highlight_guard", "budget", "threads")


def draw_settings(layout, props):
    layout.use_property_split = True
    layout.use_property_decorate = False
    for name in SETTING_NAMES:
        row = layout.row()
        row.prop(props, name)
        if name == "cull_tolerance":
            row.enabled = props.local_lighting
        if props.mode == "phong" and name not in ("mode", "local_lighting", "cull_tolerance", "threads"):
            row.enabled = False


class RENDER_PT_adaptive_shading(bpy.types.Panel):
    bl_label = "Adaptive Sample Shading"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "render"
    COMPAT_ENGINES = {ENGINE}

    @classmethod
    def poll(cls, context):
        return context.engine == ENGINE

    def draw(self, context):
        draw_settings(self.layout, context.scene.adaptive_shading)


class MATERIAL_PT_adaptive_shading(bpy.types.Panel):
    bl_label = "Adaptive Shading Material"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "material"
    COMPAT_ENGINES = {ENGINE}

    @classmethod
    def poll(cls, context):
        return context.material is not None and context.engine == ENGINE

    def draw_header(self, context):
        self.layout.prop(context.material.adaptive_shading, "use_override", text="")

    def draw(self, context):
        props = context.material.adaptive_shading
        layout = self.layout
        layout.use_property_split = True
        layout.active = props.use_override
        for name in ("ambient", "diffuse", "specular", "emission", "shininess"):
            layout.prop(props, name)
        if not props.use_override:
            layout.label(text="Off: mapped from the Principled BSDF", icon="INFO")


class DATA_PT_adaptive_shading_light(bpy.types.Panel):
    bl_label = "Adaptive Shading Attenuation"
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "data"
    COMPAT_ENGINES = {ENGINE}

    @classmethod
    def poll(cls, context):
        return context.light is not None and context.light.type != "SUN" and context.engine == ENGINE

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.prop(context.light.adaptive_shading, "attenuation", text="k0, k1, k2")


class IMAGE_PT_adaptive_shading(bpy.types.Panel):
    bl_label = "Adaptive Sample Shading"
    bl_space_type = "IMAGE_EDITOR"
    bl_region_type = "UI"
    bl_category = "Adaptive Shading"

    def draw(self, context):
        props = context.scene.adaptive_shading
        layout = self.layout
        layout.operator("adaptive_shading.render_frame", icon="RENDER_STILL")
        draw_settings(layout, props)
        layout.prop(props, "reference")
        layout.prop(props, "overlay_opacity")


class IMAGE_PT_adaptive_shading_stats(bpy.types.Panel):
    bl_label = "Latest Frame"
    bl_space_type = "IMAGE_EDITOR"
    bl_region_type = "UI"
    bl_category = "Adaptive Shading"
    bl_parent_id = "IMAGE_PT_adaptive_shading"

    def draw(self, context):
        stats = context.scene.adaptive_shading.stats
        layout = self.layout
        if not stats.valid:
            layout.label(text="Render a frame to see its figures")
            return
        col = layout.column(align=True)
        col.label(text=f"Frame {stats.frame}")
        col.label(text=f"Sampled: {100 * stats.sampled_fraction:.2f} % of {stats.covered_pixels} pixels")
        col.label(text=f"Cost ratio: {stats.cost_ratio:.2f}  ({stats.light_evaluations} light evaluations)")
        col.label(text=f"Threshold used: {stats.threshold:.4f}")
        if stats.certify:
            col.label(text=f"Certified: {stats.certify_splits} extra splits")
        else:
            col.label(text="Not certified: the threshold test alone")
        col = layout.column(align=True)
        col.label(text="Pixels per class")
        for name in ("edge_samples", "regular_samples", "adaptive_samples", "interpolated_pixels"):
            col.label(text=f"    {name.split('_')[0].capitalize()}: {getattr(stats, name)}")
        if stats.has_errors:
            col = layout.column(align=True)
            col.label(text="Against per-pixel Phong")
            col.label(text=f"    Max error: {255 * stats.max_error:.1f}/255")
            col.label(text=f"    Mean error: {255 * stats.mean_error:.2f}/255")
            col.label(text=f"    PSNR: {stats.psnr_db:.1f} dB")
            col.label(text=f"    Over threshold: {100 * stats.over_threshold:.3f} %")
            col.label(text=f"    Over 1/255: {100 * stats.over_8bit:.2f} %")
        if stats.has_hardware:
            col = layout.column(align=True)
            col.label(text="On the paper's lighting pipe (80 MHz)")
            col.label(text=f"    {stats.pipe_cycles} clocks: {stats.fps_at_80mhz:.1f} fps, "
                           f"{100 * stats.pipe_utilization:.0f} % busy")
            col.label(text=f"    Per-pixel Phong needs {stats.pipes_for_phong} pipes for that")
            if bpy.data.images.get(PIPE_IMAGE) is not None:
                col.operator("adaptive_shading.show_image", text="Show the Pipe Timeline", icon="SEQ_SEQUENCER").name = PIPE_IMAGE
        col = layout.column(align=True)
        col.label(text=f"Time: {stats.time_total_ms:.1f} ms")
        col.label(text=f"    Visibility {stats.time_visibility_ms:.1f}, lighting {stats.time_lighting_ms:.1f}, "
                       f"interpolation {stats.time_interpolation_ms:.1f}")


class ADAPTIVE_SHADING_UL_frames(bpy.types.UIList):
    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        row = layout.row(align=True)
        row.label(text=str(item.frame))
        row.label(text=f"{100 * item.sampled_fraction:.1f} %")
        row.label(text=f"x{item.cost_ratio:.1f}")
        row.label(text=f"{255 * item.mean_error:.2f}")
        row.label(text=f"{255 * item.flicker_p99:.2f}" if item.has_flicker else "-")
        row.label(text="", icon="ERROR" if item.popping else "BLANK1")


class IMAGE_PT_adaptive_shading_animation(bpy.types.Panel):
    bl_label = "Animation"
    bl_space_type = "IMAGE_EDITOR"
    bl_region_type = "UI"
    bl_category = "Adaptive Shading"
    bl_parent_id = "IMAGE_PT_adaptive_shading"

    def draw(self, context):
        props = context.scene.adaptive_shading
        layout = self.layout
        layout.prop(props, "animation_output")
        row = layout.row(align=True)
        row.operator("adaptive_shading.render_animation", icon="RENDER_ANIMATION", text="Render Animation")
        row.operator("adaptive_shading.jitter_check", icon="GRAPH", text="Jitter Check")
        layout.prop(props, "jitter_tolerance")
        if props.jitter_verdict:
            box = layout.box()
            box.label(text="Jitter check", icon="CHECKMARK" if props.jitter_passed else "ERROR")
            for line in props.jitter_verdict.split("; "):
                box.label(text=line)
        if len(props.frames):
            header = layout.row(align=True)
            for title in ("Frame", "Sampled", "Cost", "Err/255", "Flicker", ""):
                header.label(text=title)
            layout.template_list("ADAPTIVE_SHADING_UL_frames", "", props, "frames", props, "frames_index", rows=6)
            plot = bpy.data.images.get(PLOT_IMAGE)
            if plot is not None:
                layout.template_icon(icon_value=plot.preview_ensure().icon_id, scale=10.0)
                layout.operator("adaptive_shading.show_image", text="Show the Plot", icon="IMAGE_DATA").name = PLOT_IMAGE


CLASSES = (RENDER_PT_adaptive_shading, MATERIAL_PT_adaptive_shading, DATA_PT_adaptive_shading_light,
           IMAGE_PT_adaptive_shading, IMAGE_PT_adaptive_shading_stats, ADAPTIVE_SHADING_UL_frames,
           IMAGE_PT_adaptive_shading_animation)

# Blender's own panels for materials, lights, world, camera and output show only for the engines
# they list; list this one too, so artists keep their usual controls.
_BORROWED_FROM = {"BLENDER_EEVEE", "BLENDER_EEVEE_NEXT", "BLENDER_RENDER", "BLENDER_WORKBENCH"}


def _borrowed_panels():
    for panel in bpy.types.Panel.__subclasses__():
        engines = getattr(panel, "COMPAT_ENGINES", None)
        if engines and engines & _BORROWED_FROM and panel.__module__.startswith("bl_ui"):
            yield panel


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    for panel in _borrowed_panels():
        panel.COMPAT_ENGINES.add(ENGINE)


def unregister():
    for panel in _borrowed_panels():
        panel.COMPAT_ENGINES.discard(ENGINE)
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
