"""Panels (uses bpy): render settings, material overrides, light attenuation, and the Image Editor
sidebar tab with the settings and the latest stats."""

from __future__ import annotations

import blf
import bpy

from ..io import settings_table
from .engine import AdaptiveShadingRenderEngine
from .operators import PIPE_IMAGE, PLOT_IMAGE

ENGINE = AdaptiveShadingRenderEngine.bl_idname


def draw_settings(layout, props):
    """The render settings' rows, in the settings table's order, with its short labels (the tooltips
    say the rest), so they fit the Properties editor and the sidebars at their default widths."""
    layout.use_property_split = True
    layout.use_property_decorate = False
    for setting in settings_table.SETTINGS:
        name = setting.name
        row = layout.row()
        row.prop(props, name)
        if name == "cull_tolerance":
            row.enabled = props.local_lighting
        if props.mode == "phong" and name not in ("mode", "local_lighting", "cull_tolerance", "threads"):
            row.enabled = False


def text_room(context) -> float:
    """The pixels a full-width label has in this panel's region at its UI scale (the region less the
    category tabs of a sidebar, the panel's margins and the label's own)."""
    scale = context.preferences.system.ui_scale
    tabs = 20 * scale if context.region.type == "UI" else 0.0
    return context.region.width - tabs - 16 * scale - 16 * scale


def wrapped_lines(context, text: str, room: float, indent: str = "") -> list:
    """`text` broken into lines that fit `room` pixels in the UI font: at spaces, and inside a word
    (a path) too long for a line; later lines indented."""
    blf.size(0, context.preferences.ui_styles[0].widget.points * context.preferences.system.ui_scale)

    def fits(line):
        return blf.dimensions(0, line)[0] <= room

    lines, line = [], ""
    for word in text.split(" "):
        candidate = f"{line} {word}" if line else (indent if lines else "") + word
        if fits(candidate):
            line = candidate
            continue
        if line:
            lines.append(line)
        line = indent + word
        while not fits(line) and len(line) > len(indent) + 1:
            cut = len(line) - 1
            while cut > len(indent) + 1 and not fits(line[:cut]):
                cut -= 1
            lines.append(line[:cut])
            line = indent + line[cut:]
    return lines + [line] if line.strip() else lines


def draw_wrapped(layout, context, text: str, icon: str = "NONE", indent: str = "") -> None:
    """A long message as labels that fit the panel's width (Blender cuts a label that does not)."""
    column = layout.column(align=True)
    room = text_room(context) - (20 * context.preferences.system.ui_scale if icon != "NONE" else 0)
    for number, line in enumerate(wrapped_lines(context, text, room, indent)):
        column.label(text=line, icon=icon if number == 0 else ("BLANK1" if icon != "NONE" else "NONE"))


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


class EnginePropertiesPanel:
    """What this engine's Properties panels share (Blender's own panels use such mixins too): they show
    only for this engine, and only where the context has their `context_member` (a material...)."""
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    COMPAT_ENGINES = {ENGINE}
    context_member = ""

    @classmethod
    def poll(cls, context):
        return context.engine == ENGINE and getattr(context, cls.context_member, None) is not None


class RENDER_PT_adaptive_shading_passes(EnginePropertiesPanel, bpy.types.Panel):
    """The passes F12 writes beside Combined; Reference and Error are a choice (they render per-pixel
    Phong too)."""
    bl_label = "Passes"
    bl_context = "render"
    bl_parent_id = "RENDER_PT_adaptive_shading"
    context_member = "scene"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        layout.use_property_decorate = False
        layout.label(text="Sample Class, Sample Overlay")
        layout.prop(context.scene.adaptive_shading, "reference", text="Reference, Error")


class MATERIAL_PT_adaptive_shading(EnginePropertiesPanel, bpy.types.Panel):
    bl_label = "Adaptive Shading Material"
    bl_context = "material"
    context_member = "material"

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
            layout.label(text="Off: from the Principled BSDF", icon="INFO")


class DATA_PT_adaptive_shading_light(EnginePropertiesPanel, bpy.types.Panel):
    bl_label = "Adaptive Shading Light"
    bl_context = "data"
    context_member = "light"

    def draw(self, context):
        light = context.light
        layout = self.layout
        layout.use_property_split = True
        # Blender's generic Light panel shows only the type: colour and power are drawn here.
        layout.prop(light, "color")
        for name in ("use_temperature", "temperature", "exposure"):
            if hasattr(light, name) and (name != "temperature" or light.use_temperature):
                layout.prop(light, name)
        layout.prop(light, "energy", text="Strength" if light.type == "SUN" else "Power")
        # OpenGL's separate diffuse and specular light colours: Ld and Ls scale by these.
        layout.prop(light, "diffuse_factor", text="Diffuse (Ld)")
        layout.prop(light, "specular_factor", text="Specular (Ls)")
        layout.prop(light, "use_shadow", text="Cast Shadow")  # SPEC 13: the light's `shadow`
        if light.type != "SUN":
            layout.prop(light.adaptive_shading, "attenuation", text="k0, k1, k2")


class DATA_PT_adaptive_shading_spot(EnginePropertiesPanel, bpy.types.Panel):
    """The spot's cone: the core's spot_cutoff is half of Size, and Blend sets its spot_exponent."""
    bl_label = "Spot Shape"
    bl_context = "data"
    bl_parent_id = "DATA_PT_adaptive_shading_light"
    context_member = "light"

    @classmethod
    def poll(cls, context):
        return super().poll(context) and context.light.type == "SPOT"

    def draw(self, context):
        layout = self.layout
        layout.use_property_split = True
        light = context.light
        layout.prop(light, "spot_size", text="Size")
        layout.prop(light, "spot_blend", text="Blend", slider=True)
        layout.prop(light, "show_cone")


def _surface_output(tree):
    """The active output node of a material or world node tree, if it has one."""
    outputs = [n for n in tree.nodes if n.bl_idname in ("ShaderNodeOutputMaterial", "ShaderNodeOutputWorld")]
    active = [n for n in outputs if getattr(n, "is_active_output", False)]
    return (active or outputs or [None])[0]


class MATERIAL_PT_adaptive_shading_slots(bpy.types.Panel):
    """The object's material slots (Blender's own slot panel is EEVEE's)."""
    bl_label = ""
    bl_options = {"HIDE_HEADER"}
    bl_space_type = "PROPERTIES"
    bl_region_type = "WINDOW"
    bl_context = "material"
    COMPAT_ENGINES = {ENGINE}

    @classmethod
    def poll(cls, context):
        return context.engine == ENGINE and (context.material or context.object)

    def draw(self, context):
        layout = self.layout
        obj, slot, space = context.object, context.material_slot, context.space_data
        if obj:
            rows = 3 if len(obj.material_slots) < 2 else 5
            row = layout.row()
            row.template_list("MATERIAL_UL_matslots", "", obj, "material_slots", obj, "active_material_index", rows=rows)
            col = row.column(align=True)
            col.operator("object.material_slot_add", icon="ADD", text="")
            col.operator("object.material_slot_remove", icon="REMOVE", text="")
        split = layout.split(factor=0.65)
        if obj:
            split.template_ID(obj, "active_material", new="material.new")
            if slot:
                split.row().prop(slot, "link", text="")
        elif context.material:
            split.template_ID(space, "pin_id")


def draw_surface_shader(layout, owner, fallback: tuple) -> None:
    """The shader plugged into the active output of a material's or world's node tree, as node
    inputs; without nodes, the owner's own `fallback` properties."""
    output = _surface_output(owner.node_tree) if owner.node_tree else None
    if output is None:
        layout.use_property_split = True
        for name in fallback:
            layout.prop(owner, name)
        return
    layout.template_node_view(owner.node_tree, output, output.inputs["Surface"])


def principled_inputs(node) -> tuple:
    """(the Principled BSDF's input sockets this engine reads, the names of those it ignores)."""
    from .materials import PRINCIPLED_INPUTS_READ

    read = [next((node.inputs[n] for n in names if n in node.inputs), None) for names in PRINCIPLED_INPUTS_READ]
    read = [socket for socket in read if socket is not None]
    names = {socket.name for socket in read}
    ignored = [s.name for s in node.inputs if s.name not in names and s.enabled and not s.hide and s.name != "Weight"]
    return read, ignored


# Labels that fit the Properties editor's label column (the socket's tooltip keeps its full name).
SOCKET_LABELS = {"Specular IOR Level": "Specular", "Emission Color": "Emission", "Emission Strength": "Strength"}


def draw_principled_inputs(layout, context, node) -> None:
    """The Principled BSDF's inputs this engine reads, editable (or naming the node that feeds them),
    then the names of those it ignores."""
    layout.use_property_split = True
    layout.use_property_decorate = False
    read, ignored = principled_inputs(node)
    for socket in read:
        if socket.is_linked:
            source = socket.links[0].from_node
            draw_wrapped(layout, context, f"{socket.name}: {source.label or source.bl_label}", icon="NODE")
        else:
            layout.prop(socket, "default_value", text=SOCKET_LABELS.get(socket.name, socket.name))
    if ignored:
        draw_wrapped(layout.column(), context, "Ignored: " + ", ".join(ignored), icon="INFO", indent="  ")


class MATERIAL_PT_adaptive_shading_surface(EnginePropertiesPanel, bpy.types.Panel):
    """The material's surface shader as the engine reads it: of a Principled BSDF (mapped to SPEC 3),
    only the inputs it reads."""
    bl_label = "Surface"
    bl_context = "material"
    context_member = "material"

    def draw(self, context):
        from .materials import principled_node

        node, other = principled_node(context.material)
        if node is not None and other is None:
            draw_principled_inputs(self.layout, context, node)
        else:
            draw_surface_shader(self.layout, context.material, ("diffuse_color", "roughness", "metallic"))


class WORLD_PT_adaptive_shading(EnginePropertiesPanel, bpy.types.Panel):
    """The world colour, which is the global ambient term (Background colour x strength)."""
    bl_label = "Ambient (World Color)"
    bl_context = "world"
    context_member = "world"

    def draw(self, context):
        draw_surface_shader(self.layout, context.world, ("color",))


class SidebarPanel:
    """What this add-on's sidebar panels share: their tab."""
    bl_region_type = "UI"
    bl_category = "Adaptive Shading"


class ImageEditorSubPanel(SidebarPanel):
    """A sub-panel of the Image Editor's Adaptive Sample Shading panel."""
    bl_space_type = "IMAGE_EDITOR"
    bl_parent_id = "IMAGE_PT_adaptive_shading"


class IMAGE_PT_adaptive_shading(SidebarPanel, bpy.types.Panel):
    bl_label = "Adaptive Sample Shading"
    bl_space_type = "IMAGE_EDITOR"

    def draw(self, context):
        props = context.scene.adaptive_shading
        layout = self.layout
        row = layout.row(align=True)
        row.operator("adaptive_shading.render_frame", text="Render Frame", icon="RENDER_STILL")
        row.prop(props, "auto_refresh", text="", icon="FILE_REFRESH")
        column = layout.column()
        column.use_property_split = True
        column.use_property_decorate = False
        column.prop(props, "image_editor_shows", text="Shows")
        column.prop(props, "reference", text="Reference")
        column.prop(props, "overlay_opacity", text="Opacity")
        grid = layout.grid_flow(columns=2, align=True)
        for name in ("edge", "regular", "adaptive", "interpolated"):
            grid.prop(props, f"overlay_{name}", toggle=True)


class IMAGE_PT_adaptive_shading_settings(ImageEditorSubPanel, bpy.types.Panel):
    """The render settings, folded away by default so the legend and the figures stay in view."""
    bl_label = "Settings"
    bl_options = {"DEFAULT_CLOSED"}

    def draw(self, context):
        draw_settings(self.layout, context.scene.adaptive_shading)


class VIEW3D_PT_adaptive_shading(SidebarPanel, bpy.types.Panel):
    """The Rendered viewport's choices, in the 3D view's sidebar."""
    bl_label = "Adaptive Sample Shading"
    bl_space_type = "VIEW_3D"

    @classmethod
    def poll(cls, context):
        return context.engine == ENGINE

    def draw(self, context):
        props = context.scene.adaptive_shading
        layout = self.layout
        column = layout.column()
        column.use_property_split = True
        column.use_property_decorate = False
        column.prop(props, "viewport_shows", text="Shows")
        if props.viewport_shows == "SAMPLES":
            column.prop(props, "overlay_opacity", text="Opacity")
        shading = getattr(context.space_data, "shading", None)
        if shading is not None and shading.type != "RENDERED":
            layout.label(text="In Rendered shading (Z)", icon="INFO")
        draw_settings(layout.column(), props)


class IMAGE_PT_adaptive_shading_legend(ImageEditorSubPanel, bpy.types.Panel):
    """What the colours of the Samples and Error images mean."""
    bl_label = "Legend"

    def draw(self, context):
        props = context.scene.adaptive_shading
        layout = self.layout
        column = layout.column(align=True)
        column.label(text="Samples image:")
        for name in ("legend_edge", "legend_regular", "legend_adaptive", "legend_interpolated"):
            column.prop(props, name)  # drawn enabled: a disabled swatch is dimmed
        column.label(text="Interpolated: darkened result")
        column = layout.column(align=True)
        column.label(text=f"Error, full at {255 * props.threshold:.1f}/255:")
        row = column.row(align=True)
        for name in ("error_scale_zero", "error_scale_half", "error_scale_full"):
            row.prop(props, name, text="")
        column.label(text="0   ...   half   ...   threshold+")


class IMAGE_PT_adaptive_shading_stats(ImageEditorSubPanel, bpy.types.Panel):
    bl_label = "Latest Frame"

    def draw(self, context):
        stats = context.scene.adaptive_shading.stats
        layout = self.layout
        if not stats.valid:
            layout.label(text="Render a frame to see its figures")
            return
        if stats.stale:
            draw_wrapped(layout, context, "Out of date: the scene changed", icon="ERROR")
        col = layout.column(align=True)
        col.label(text=f"Frame {stats.frame}")
        col.label(text=f"Sampled: {100 * stats.sampled_fraction:.2f} %")
        col.label(text=f"  of {stats.covered_pixels} pixels")
        col.label(text=f"Cost ratio: {stats.cost_ratio:.2f}")
        col.label(text=f"  ({stats.light_evaluations} light evals)")
        col.label(text=f"Threshold used: {stats.threshold:.4f}")
        if stats.certify:
            col.label(text=f"Certified: {stats.certify_splits} extra splits")
        else:
            col.label(text="Not certified: the threshold test alone")
        if stats.shadow_rays:
            col.label(text=f"Shadow rays: {stats.shadow_rays}")
            if stats.certify:
                col.label(text=f"Shadow edge splits: {stats.shadow_certify_splits}")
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
            col.label(text="The paper's pipe (80 MHz)")
            col.label(text=f"    {stats.pipe_cycles} clocks")
            col.label(text=f"    {stats.fps_at_80mhz:.1f} fps, {100 * stats.pipe_utilization:.0f} % busy")
            col.label(text=f"    Phong needs {stats.pipes_for_phong} pipes")
            if bpy.data.images.get(PIPE_IMAGE) is not None:
                col.operator("adaptive_shading.show_image", text="Show the Pipe Timeline", icon="SEQ_SEQUENCER").name = PIPE_IMAGE
        col = layout.column(align=True)
        col.label(text=f"Time: {stats.time_total_ms:.1f} ms")
        col.label(text=f"    Visibility: {stats.time_visibility_ms:.1f} ms")
        col.label(text=f"    Lighting: {stats.time_lighting_ms:.1f} ms")
        col.label(text=f"    Interpolation: {stats.time_interpolation_ms:.1f} ms")


FRAMES_HEADER = "Frame: sampled, error"  # over the compact list; Frame Table has every column
FRAME_TABLE_COLUMNS = ("Frame", "Sampled", "Cost", "Err /255", "Flicker p99", "Popping")


def frame_row(item) -> tuple:
    """One frame's cells, as Frame Table shows them (FRAME_TABLE_COLUMNS)."""
    return (str(item.frame), f"{100 * item.sampled_fraction:.1f} %", f"x{item.cost_ratio:.2f}",
            f"{255 * item.mean_error:.2f}", f"{255 * item.flicker_p99:.2f}" if item.has_flicker else "-",
            "popping" if item.popping else "-")


class ADAPTIVE_SHADING_UL_frames(bpy.types.UIList):
    """The frames of the latest run, compact for the sidebar: frame, sampled share, mean error (/255)
    and a warning icon where light culling makes the frame pop (stats.json's "popping")."""

    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index=0, flt_flag=0):
        row = layout.row(align=True)
        row.label(text=f"{item.frame}: {100 * item.sampled_fraction:.1f} %, {255 * item.mean_error:.2f}")
        row.label(text="", icon="ERROR" if item.popping else "BLANK1")


class ADAPTIVE_SHADING_OT_frame_table(bpy.types.Operator):
    """Every figure of the latest run's frames, in a table wider than the sidebar"""
    bl_idname = "adaptive_shading.frame_table"
    bl_label = "Frame Table"
    bl_options = {"INTERNAL"}

    @classmethod
    def poll(cls, context):
        return len(context.scene.adaptive_shading.frames) > 0

    def invoke(self, context, event):
        return context.window_manager.invoke_popup(self, width=int(520 * context.preferences.system.ui_scale))

    def execute(self, context):
        return {"FINISHED"}

    def draw(self, context):
        grid = self.layout.grid_flow(row_major=True, columns=len(FRAME_TABLE_COLUMNS), even_columns=True,
                                     align=True)
        for title in FRAME_TABLE_COLUMNS:
            grid.label(text=title)
        for item in context.scene.adaptive_shading.frames:
            for cell in frame_row(item):
                grid.label(text=cell, icon="ERROR" if cell == "popping" else "NONE")


class IMAGE_PT_adaptive_shading_animation(ImageEditorSubPanel, bpy.types.Panel):
    bl_label = "Animation"

    def draw(self, context):
        props = context.scene.adaptive_shading
        layout = self.layout
        layout.prop(props, "animation_output", text="")
        column = layout.column(align=True)
        column.operator("adaptive_shading.render_animation", icon="RENDER_ANIMATION", text="Render Animation")
        column.operator("adaptive_shading.jitter_check", icon="GRAPH", text="Jitter Check")
        column = layout.column()
        column.use_property_split = True
        column.use_property_decorate = False
        column.prop(props, "jitter_tolerance_levels", text="Tolerance")
        if props.jitter_verdict:
            box = layout.box()
            box.label(text="Jitter check", icon="CHECKMARK" if props.jitter_passed else "ERROR")
            for line in props.jitter_verdict.split("; "):
                draw_wrapped(box, context, line, indent="  ")
        if len(props.frames):
            layout.label(text=FRAMES_HEADER)
            layout.template_list("ADAPTIVE_SHADING_UL_frames", "", props, "frames", props, "frames_index", rows=6)
            layout.operator("adaptive_shading.frame_table", icon="SPREADSHEET")
            plot = bpy.data.images.get(PLOT_IMAGE)
            if plot is not None:
                layout.template_icon(icon_value=plot.preview_ensure().icon_id, scale=10.0)
                layout.operator("adaptive_shading.show_image", text="Show the Plot", icon="IMAGE_DATA").name = PLOT_IMAGE


CLASSES = (RENDER_PT_adaptive_shading, RENDER_PT_adaptive_shading_passes, MATERIAL_PT_adaptive_shading_slots, MATERIAL_PT_adaptive_shading_surface,
           MATERIAL_PT_adaptive_shading, DATA_PT_adaptive_shading_light, DATA_PT_adaptive_shading_spot,
           WORLD_PT_adaptive_shading,
           VIEW3D_PT_adaptive_shading, IMAGE_PT_adaptive_shading, IMAGE_PT_adaptive_shading_settings,
           IMAGE_PT_adaptive_shading_legend, IMAGE_PT_adaptive_shading_stats, ADAPTIVE_SHADING_UL_frames,
           ADAPTIVE_SHADING_OT_frame_table, IMAGE_PT_adaptive_shading_animation)

# Blender's own panels that this engine honours: output and format, colour management, the camera,
# a light's colour, power and spot shape, and the generic context, custom-property and animation
# panels. Every EEVEE, Workbench or Cycles panel stays theirs (ours draw the material surface and
# the world colour). Names from Blender 3.4 to 5.3; those a version lacks are skipped.
BORROWED_PANELS = {
    # Output properties
    "RENDER_PT_format", "RENDER_PT_format_presets", "RENDER_PT_frame_range", "RENDER_PT_time_stretching",
    "RENDER_PT_output", "RENDER_PT_output_color_management", "RENDER_PT_encoding", "RENDER_PT_encoding_video",
    "RENDER_PT_encoding_audio", "RENDER_PT_stamp", "RENDER_PT_stamp_note", "RENDER_PT_stamp_burn",
    "RENDER_PT_post_processing",
    # Colour management (Render properties)
    "RENDER_PT_color_management", "RENDER_PT_color_management_curves", "RENDER_PT_color_management_working_space",
    "RENDER_PT_color_management_advanced", "RENDER_PT_color_management_display_settings",
    "RENDER_PT_color_management_white_balance_presets", "RENDER_PT_color_management_white_balance",
    # Camera
    "DATA_PT_context_camera", "DATA_PT_lens", "DATA_PT_camera", "DATA_PT_camera_safe_areas",
    "DATA_PT_camera_safe_areas_center_cut", "DATA_PT_camera_background_image", "DATA_PT_camera_display",
    "DATA_PT_camera_display_composition_guides", "DATA_PT_camera_display_passepartout", "DATA_PT_custom_props_camera",
    "DATA_PT_camera_animation",
    # Light: its type (ours draw colour, power and the spot's cone: Blender's Spot Shape is a sub-panel
    # of EEVEE's light panel in every version)
    "DATA_PT_context_light", "DATA_PT_light", "NODE_DATA_PT_light", "DATA_PT_custom_props_light",
    "DATA_PT_light_animation",
    # Material and world: their generic panels
    "MATERIAL_PT_custom_props", "MATERIAL_PT_animation", "MATERIAL_PT_viewport", "WORLD_PT_context_world",
    "WORLD_PT_custom_props", "WORLD_PT_animation", "WORLD_PT_viewport_display",
}


# Blender's panels that show for every engine (their poll ignores COMPAT_ENGINES) with settings this
# engine does not honour: hidden while it is the scene's engine.
HIDDEN_PANELS = ("MATERIAL_PT_lineart",)
_hidden_polls = {}


def _hide_for_this_engine(panel):
    original = panel.__dict__.get("poll")

    # Exactly (cls, context): Blender 3.4 sizes the call by the function's argument count.
    def poll(cls, context):
        if context.engine == ENGINE:
            return False
        return original.__func__(cls, context) if original is not None else True
    _hidden_polls[panel.__name__] = original
    panel.poll = classmethod(poll)


def _borrowed_panels():
    for panel in bpy.types.Panel.__subclasses__():
        if panel.__name__ in BORROWED_PANELS and panel.__module__.startswith("bl_ui") and \
                getattr(panel, "COMPAT_ENGINES", None) is not None:
            yield panel


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    for panel in _borrowed_panels():
        panel.COMPAT_ENGINES.add(ENGINE)
    for name in HIDDEN_PANELS:
        panel = getattr(bpy.types, name, None)
        if panel is not None and name not in _hidden_polls:
            _hide_for_this_engine(panel)


def unregister():
    for name, original in list(_hidden_polls.items()):
        panel = getattr(bpy.types, name, None)
        if panel is not None:
            if original is None:
                del panel.poll
            else:
                panel.poll = original
        del _hidden_polls[name]
    for panel in _borrowed_panels():
        panel.COMPAT_ENGINES.discard(ENGINE)
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
