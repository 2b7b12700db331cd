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

SCENES = ["sphere_4lights", "teapot", "cube_spots", "room_2lights", "room_4lights", "cone_demo", "animated_lights"]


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
    assert len(SHIPPED) == 8
    for path in SHIPPED:
        bpy.ops.wm.open_mainfile(filepath=str(path))
        assert tuple(bpy.data.version[:2]) == (3, 4), path.name  # the version that saved it
        scene = bpy.context.scene
        assert scene.render.engine == "ADAPTIVE_SAMPLE_SHADING" and scene.camera is not None, path.name
        assert any(o.type == "MESH" for o in scene.objects) and any(o.type == "LIGHT" for o in scene.objects)
    assert not list((ROOT / "blend_scenes").glob("*.blend1"))  # no backups shipped
