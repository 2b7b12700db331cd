"""blend_scenes/make_scenes.py builds its scenes deterministically, and the committed .blend files are
what it builds (compared through the export: Blender's files themselves carry pointers and times)."""

import os
import subprocess
import sys

import bpy
import numpy as np
import pytest

from addon.blender.extraction import export_scene

from .conftest import ROOT

SCENES = ["sphere_4lights", "teapot", "cube_spots", "room_2lights", "room_4lights", "cone_demo", "animated_lights",
          "textured_8lights"]


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("scenes")
    run = subprocess.run([sys.executable, str(ROOT / "blend_scenes" / "make_scenes.py"), "--out", str(out)],
                         capture_output=True, text=True, env=dict(os.environ, HOME=str(out)))
    assert run.returncode == 0, run.stderr[-2000:]
    return out


def exported(path, frame=1):
    bpy.ops.wm.open_mainfile(filepath=str(path))
    bpy.context.scene.frame_set(frame)
    scene, _ = export_scene(bpy.context.evaluated_depsgraph_get())
    return scene


def assert_same(a, b):
    for key in ("triangles", "normals", "material", "object"):
        assert np.array_equal(a[key], b[key]), key
    assert a["materials"] == b["materials"] and a["lights"] == b["lights"] and a["ambient"] == b["ambient"]
    for key in ("uv", "corner_color"):  # SPEC 12
        assert (key in a) == (key in b) and (key not in a or np.array_equal(a[key], b[key])), key
    assert len(a.get("textures", [])) == len(b.get("textures", []))
    for ta, tb in zip(a.get("textures", []), b.get("textures", [])):
        assert ta.dtype == tb.dtype and np.array_equal(ta, tb)
    for key in ("world_to_camera", "projection", "width", "height"):
        assert np.array_equal(a["camera"][key], b["camera"][key]), key


@pytest.mark.parametrize("name", SCENES)
def test_committed_scene_is_what_the_script_builds(built, name):
    frame = 20 if name == "animated_lights" else 1
    assert_same(exported(ROOT / "blend_scenes" / f"{name}.blend", frame), exported(built / f"{name}.blend", frame))
    assert bpy.context.scene.render.engine == "ADAPTIVE_SAMPLE_SHADING"


SHIPPED = sorted((ROOT / "blend_scenes").glob("*.blend"))


def test_every_shipped_scene_was_saved_by_the_oldest_blender_the_project_supports():
    """Saved by Debian's Blender 3.4 (blender -b --python blend_scenes/make_scenes.py), so that 3.4,
    4.2 LTS, 4.5 LTS and 5.x all read them: files saved by 5.x have a header that 3.4 and 4.x refuse."""
    assert len(SHIPPED) == 9
    for path in SHIPPED:
        bpy.ops.wm.open_mainfile(filepath=str(path))
        assert tuple(bpy.data.version[:2]) == (3, 4), path.name  # the version that saved it
        scene = bpy.context.scene
        assert scene.render.engine == "ADAPTIVE_SAMPLE_SHADING" and scene.camera is not None, path.name
        assert any(o.type == "MESH" for o in scene.objects) and any(o.type == "LIGHT" for o in scene.objects)
    assert not list((ROOT / "blend_scenes").glob("*.blend1"))  # no backups shipped


def test_the_textured_scene_reaches_the_core_with_its_images_and_paint():
    """textured_8lights (SPEC 12): the bricks as a byte image, the label through its Mix with a constant
    baked into float texels, the sphere's paint as corner colours, and one approximation named: the
    sun's angle."""
    import adaptive_shading
    from addon.io.textures import srgb_to_linear
    from blend_scenes.make_scenes import brick_pixels, label_pixels

    bpy.ops.wm.open_mainfile(filepath=str(ROOT / "blend_scenes" / "textured_8lights.blend"))
    scene, report = export_scene(bpy.context.evaluated_depsgraph_get())
    textures = scene["textures"]
    assert [t.dtype for t in textures] == [np.uint8, np.float32]
    assert np.array_equal(textures[0], brick_pixels())
    label = 0.75 * srgb_to_linear(label_pixels() / 255.0) + 0.25 * np.array([0.9, 0.85, 0.6])
    assert np.allclose(textures[1], label, atol=1e-6)
    maps = [m.get("diffuse_texture") for m in scene["materials"]]
    assert sorted((m["texture"], m["interpolation"]) for m in maps if m) == [(0, "linear"), (0, "linear"), (1, "closest")]
    assert sum(bool(m.get("use_corner_color")) for m in scene["materials"]) == 1
    assert [(a.subject, a.name) for a in report.approximations] == [("light", "Sun")]
    assert len(scene["lights"]) == 8
    plain = {k: v for k, v in scene.items() if k not in ("uv", "corner_color", "textures")}
    plain["materials"] = [{k: v for k, v in m.items() if k not in ("diffuse_texture", "use_corner_color")}
                          for m in scene["materials"]]
    textured = adaptive_shading.render(scene, {"mode": "adaptive_1d", "certify": True})
    assert textured["stats"]["texture_lookups"] > textured["stats"]["covered_pixels"]
    # Bricks and mortar: the floor's pixels are far from one flat colour.
    assert textured["image"][textured["triangle_id"] >= 0].std(axis=0).min() > 0.05
    untextured = adaptive_shading.render(plain, {"mode": "adaptive_1d", "certify": True})
    assert untextured["stats"]["texture_lookups"] == 0
