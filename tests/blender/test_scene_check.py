"""Approximations said where the user looks, in real headless Blender: F12's reports and stats line,
the Scene Check panel's list, and Render Animation's reports."""

import bpy
import pytest

from addon.blender import engine, scene_check
from addon.io.approximations import LATEST

from .conftest import add_light, add_mesh

QUAD = [(-1, 0, -1), (1, 0, -1), (1, 0, 1), (-1, 0, 1)]


def noise_material(name="Marble"):
    mat = bpy.data.materials.new(name)
    if bpy.app.version < (5, 0, 0):
        mat.use_nodes = True
    tree = mat.node_tree
    noise = tree.nodes.new("ShaderNodeTexNoise")
    tree.links.new(noise.outputs["Color"], tree.nodes["Principled BSDF"].inputs["Base Color"])
    return mat


def approximated_scene(scene):
    add_mesh(scene, "Quad", QUAD, [(0, 1, 2, 3)], materials=[noise_material()])
    add_light(scene, "AREA", location=(0, -3, 0), rotation=(1.5708, 0, 0)).name = "Softbox"


def test_f12_reports_each_approximation_by_name(scene, capfd):
    approximated_scene(scene)
    assert bpy.ops.render.render() == {"FINISHED"}
    printed = capfd.readouterr()
    lines = [l for l in (printed.out + printed.err).splitlines() if "Approximation:" in l]
    assert len(lines) == 2, lines
    assert any("Light 'Softbox'" in l and "area light" in l for l in lines)
    assert any("Material 'Marble', node 'Noise Texture'" in l and "mean colour" in l for l in lines)
    records, source = LATEST.get(scene.name)  # and the Scene Check panel lists the same
    assert source == "F12 render, frame 1" and [r.name for r in records] == ["Marble", "Softbox"]


def test_the_stats_line_counts_the_approximations():
    stats = {"sampled_fraction": 0.25, "cost_ratio": 4.0, "time_ms": {"total": 3.0}}
    assert engine.stats_line(stats) == "Sampled 25.00 % | Cost ratio 4.00 | 3 ms"
    records = [object(), object()]
    assert engine.stats_line(stats, records).endswith("| 2 approximations (Render Properties > Scene Check)")


def test_the_check_scene_button_lists_without_rendering(scene):
    approximated_scene(scene)
    LATEST.clear()
    assert scene_check.RENDER_PT_adaptive_shading_scene_check.poll(bpy.context)
    assert bpy.ops.adaptive_shading.check_scene() == {"FINISHED"}
    records, source = LATEST.get(scene.name)
    assert source == "Check Scene"
    assert {(r.subject, r.name, r.node) for r in records} == {("material", "Marble", "Noise Texture"),
                                                               ("light", "Softbox", "")}
    scene.camera = None  # no camera: listed too, and the button still finishes
    assert bpy.ops.adaptive_shading.check_scene() == {"FINISHED"}
    records, _ = LATEST.get(scene.name)
    assert len(records) == 1 and "no camera" in records[0].text()


def test_the_panel_shows_only_for_this_engine(scene):
    assert scene_check.RENDER_PT_adaptive_shading_scene_check.poll(bpy.context)
    scene.render.engine = "CYCLES"
    assert not scene_check.RENDER_PT_adaptive_shading_scene_check.poll(bpy.context)


def test_an_animation_reports_an_unchanged_list_once(scene, capfd, tmp_path):
    approximated_scene(scene)
    scene.frame_start, scene.frame_end = 1, 3
    scene.render.filepath = str(tmp_path / "frame_")
    assert bpy.ops.render.render(animation=True) == {"FINISHED"}
    printed = capfd.readouterr()
    lines = [l for l in (printed.out + printed.err).splitlines() if "Approximation:" in l]
    assert len(lines) == 2, lines
    assert len(list(tmp_path.glob("frame_*.png"))) == 3
