"""Which panels show for this engine: its own, and only those of Blender's that it honours; never an
EEVEE, Workbench or Cycles one. Real headless Blender (bpy), the add-on registered."""

import bpy
import pytest

from addon.blender import panels, scene_check

ENGINE = "ADAPTIVE_SAMPLE_SHADING"
FOREIGN = ("EEVEE", "WORKBENCH", "CYCLES", "OPENGL", "HYDRA")


def panel_classes():
    return list(bpy.types.Panel.__subclasses__())


def test_this_engine_is_listed_only_by_its_own_panels_and_the_generic_ones_it_honours():
    listed = [p for p in panel_classes() if ENGINE in (getattr(p, "COMPAT_ENGINES", None) or ())]
    ours = {cls.__name__ for cls in panels.CLASSES + scene_check.CLASSES}
    borrowed = [p.__name__ for p in listed if p.__name__ not in ours]
    assert not [name for name in borrowed if any(word in name.upper() for word in FOREIGN)]
    assert set(borrowed) <= panels.BORROWED_PANELS
    # Output, format, colour management, camera, light colour and spot shape are all there.
    for needed in ("RENDER_PT_format", "RENDER_PT_output", "RENDER_PT_color_management", "DATA_PT_lens",
                   "DATA_PT_camera", "DATA_PT_light", "DATA_PT_context_light"):
        assert needed in borrowed, needed
    assert {"MATERIAL_PT_adaptive_shading_surface", "WORLD_PT_adaptive_shading", "DATA_PT_adaptive_shading_light",
            "DATA_PT_adaptive_shading_spot"} <= ours


def test_every_borrowed_sub_panel_has_a_parent_that_shows_for_this_engine():
    # Blender's Spot Shape is a sub-panel of EEVEE's light panel: borrowing it alone would show nothing.
    shown = {cls.__name__ for cls in panels.CLASSES} | panels.BORROWED_PANELS
    checked = 0
    for name in panels.BORROWED_PANELS:
        panel = getattr(bpy.types, name, None)
        parent = getattr(panel, "bl_parent_id", "") if panel is not None else ""
        if parent:
            checked += 1
            assert parent in shown, (name, parent)
    assert checked >= 5


def test_a_spot_lights_cone_shows_in_this_engines_own_sub_panel(scene):
    spot = bpy.data.objects.new("Spot", bpy.data.lights.new("Spot", "SPOT"))
    point = bpy.data.objects.new("Point", bpy.data.lights.new("Point", "POINT"))
    for obj in (spot, point):
        scene.collection.objects.link(obj)
    shown = {}
    for obj in (spot, point):
        bpy.context.view_layer.objects.active = obj
        with bpy.context.temp_override(light=obj.data):
            shown[obj.name] = (panels.DATA_PT_adaptive_shading_spot.poll(bpy.context),
                               bpy.types.DATA_PT_EEVEE_light.poll(bpy.context))
    # Ours for the spot only; Blender's Spot Shape hangs under EEVEE's light panel, which never shows for us.
    assert shown["Spot"] == (True, False) and shown["Point"] == (False, False)
    assert bpy.types.DATA_PT_spot.bl_parent_id == "DATA_PT_EEVEE_light"


def test_no_eevee_or_workbench_panel_polls_true_for_this_engine(scene):
    light = bpy.data.objects.new("Lamp", bpy.data.lights.new("Lamp", "SPOT"))
    scene.collection.objects.link(light)
    bpy.context.view_layer.objects.active = light
    assert bpy.context.engine == ENGINE
    checked = 0
    for panel in panel_classes():
        name = panel.__name__.upper()
        engines = getattr(panel, "COMPAT_ENGINES", None)
        if not engines or not any(word in name for word in ("EEVEE", "WORKBENCH", "OPENGL")):
            continue
        checked += 1
        try:
            shown = panel.poll(bpy.context) if hasattr(panel, "poll") else ENGINE in engines
        except AttributeError:  # a context member only the Properties editor has: judge by its engines
            shown = ENGINE in engines
        assert not shown, panel.__name__
    assert checked >= 30


def test_a_lights_diffuse_and_specular_factors_scale_ld_and_ls(scene):
    from addon.blender.extraction import light_terms
    import numpy as np

    data = bpy.data.lights.new("Lamp", "POINT")
    data.energy = 500.0
    full = light_terms(data, np.eye(4))
    data.diffuse_factor, data.specular_factor = 0.0, 0.5
    scaled = light_terms(data, np.eye(4))
    assert scaled["diffuse"] == (0.0, 0.0, 0.0)
    assert np.allclose(scaled["specular"], np.array(full["specular"]) * 0.5) and max(full["specular"]) > 0


def test_the_legend_swatches_are_the_overlay_and_error_map_colours(scene):
    import numpy as np

    from addon.io import overlay

    props = scene.adaptive_shading
    assert tuple(props.legend_edge) == pytest.approx(overlay.CLASS_COLOURS[overlay.EDGE])
    assert tuple(props.legend_regular) == pytest.approx(overlay.CLASS_COLOURS[overlay.REGULAR])
    assert tuple(props.legend_adaptive) == pytest.approx(overlay.CLASS_COLOURS[overlay.ADAPTIVE])
    assert tuple(props.legend_interpolated) == pytest.approx((overlay.INTERPOLATED_BRIGHTNESS,) * 3)
    ramp = overlay.error_heatmap(np.array([[0.0, 0.5, 1.0]]), 1.0)[0]
    for name, colour in zip(("error_scale_zero", "error_scale_half", "error_scale_full"), ramp):
        assert tuple(getattr(props, name)) == pytest.approx(tuple(colour))
    assert tuple(props.error_scale_zero) != tuple(props.error_scale_full)
    assert "IMAGE_PT_adaptive_shading_legend" in {cls.__name__ for cls in panels.CLASSES}


def test_the_legend_swatches_are_the_overlays_colours_and_editable_looking(scene):
    from addon.io import overlay

    props = scene.adaptive_shading
    for code, name in overlay.CLASS_NAMES.items():
        if code == overlay.BACKGROUND:
            continue
        expected = overlay.CLASS_COLOURS.get(code, (overlay.INTERPOLATED_BRIGHTNESS,) * 3)
        assert tuple(getattr(props, f"legend_{name}")) == pytest.approx(expected), name
        # Editable, so Blender does not grey the swatch out; an edit changes nothing.
        assert props.bl_rna.properties[f"legend_{name}"].is_readonly is False
        setattr(props, f"legend_{name}", (0.0, 0.0, 0.0))
        assert tuple(getattr(props, f"legend_{name}")) == pytest.approx(expected), name
    # Edge, as the Samples image shows it on a display: (255, 237, 0).
    import numpy as np
    assert overlay.to_display_uint8(np.array([[props.legend_edge]], np.float32))[0, 0].tolist() == [255, 237, 0]


def test_the_material_panel_reads_only_the_principled_inputs_the_engine_uses(scene):
    from addon.blender.materials import principled_node

    material = bpy.data.materials.new("Shiny")
    if bpy.app.version < (5, 0, 0):  # Blender 5 always shades with nodes and deprecates the switch
        material.use_nodes = True
    node, other = principled_node(material)
    assert node is not None and other is None
    read, ignored = panels.principled_inputs(node)
    names = [socket.name for socket in read]
    assert names[:3] == ["Base Color", "Metallic", "Roughness"] and "Roughness" in names
    assert any(name.startswith("Emission") for name in names) and any(name.startswith("Specular") for name in names)
    for never_read in ("IOR", "Alpha", "Normal"):
        assert never_read in ignored and never_read not in names
    assert any(name.startswith("Subsurface") for name in ignored) and any("Transmission" in n for n in ignored)
    assert not set(names) & set(ignored)


def test_line_art_and_the_passes_panel(scene):
    # Blender's Line Art panel ignores COMPAT_ENGINES: hidden while this engine renders.
    assert not bpy.types.MATERIAL_PT_lineart.poll(bpy.context)
    assert "MATERIAL_PT_lineart" in panels.HIDDEN_PANELS
    # Reference and Error are chosen in Render Properties, where F12's passes are.
    assert panels.RENDER_PT_adaptive_shading_passes.bl_parent_id == "RENDER_PT_adaptive_shading"
    assert panels.RENDER_PT_adaptive_shading_passes.poll(bpy.context)
