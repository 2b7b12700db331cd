"""Shadows from real Blender (SPEC 13): a cube over a plane under a point light with Cast Shadow on
renders the plane under the cube at least 30 % darker than with it off, through the export, the
Render Frame operator (the F12 images) and the batch tool; the object's shadow ray visibility and
Render Properties' Shadows toggle turn it off."""

import os
import subprocess
import sys
from pathlib import Path

import bpy
import numpy as np
import OpenImageIO as oiio

import adaptive_shading
from addon.blender import images

from .conftest import add_camera, add_light, add_mesh, export

ROOT = Path(__file__).resolve().parents[2]
WIDTH, HEIGHT = 96, 72
FOOTPRINT = 0.35  # half the side of the square of the plane right under the cube (its half side is 0.5)


def cube_over_plane(sc):
    sc.render.resolution_x, sc.render.resolution_y = WIDTH, HEIGHT
    for obj in list(sc.objects):
        bpy.data.objects.remove(obj)
    add_camera(sc, (0.0, -6.0, 6.0), (0.7854, 0.0, 0.0))
    add_mesh(sc, "Plane", [(-3, -3, 0), (3, -3, 0), (3, 3, 0), (-3, 3, 0)], [(0, 1, 2, 3)])
    cube = [(x, y, z) for z in (1.0, 2.0) for y in (-0.5, 0.5) for x in (-0.5, 0.5)]
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    add_mesh(sc, "Cube", cube, faces)
    light = add_light(sc, "POINT", location=(0.0, 0.0, 5.0), energy=1000.0)
    light.data.shadow_soft_size = 0.0
    return light


def under_the_cube(camera):
    """Pixels whose centres see the plane within the footprint (the camera looks over the cube at it)."""
    world_to_clip = np.asarray(camera["projection"]) @ np.asarray(camera["world_to_camera"])
    corners = np.array([[-FOOTPRINT, -FOOTPRINT, 0, 1], [FOOTPRINT, -FOOTPRINT, 0, 1], [FOOTPRINT, FOOTPRINT, 0, 1],
                        [-FOOTPRINT, FOOTPRINT, 0, 1]]) @ world_to_clip.T
    ndc = corners[:, :2] / corners[:, 3:]
    px = np.c_[(ndc[:, 0] + 1) / 2 * camera["width"], (1 - ndc[:, 1]) / 2 * camera["height"]]
    cols, rows = np.meshgrid(np.arange(camera["width"]) + 0.5, np.arange(camera["height"]) + 0.5)
    inside = np.ones(cols.shape, bool)
    for k in range(4):  # the projected square is convex: inside all four edges (either winding)
        a, b = px[k], px[(k + 1) % 4]
        inside &= (b[0] - a[0]) * (rows - a[1]) - (b[1] - a[1]) * (cols - a[0]) > 0
    if not inside.any():
        inside = np.ones(cols.shape, bool)
        for k in range(4):
            a, b = px[k], px[(k + 1) % 4]
            inside &= (b[0] - a[0]) * (rows - a[1]) - (b[1] - a[1]) * (cols - a[0]) < 0
    return inside


def darkening(on, off, region):
    return 1.0 - on[region].mean() / off[region].mean()


def test_cast_shadow_darkens_the_plane_under_the_cube(scene):
    light = cube_over_plane(scene)
    scene_dict, report = export()
    assert all(l["shadow"] for l in scene_dict["lights"]) and "casts_shadow" not in scene_dict
    region = under_the_cube(scene_dict["camera"])
    assert region.sum() > 50
    on = adaptive_shading.render(scene_dict, scene.adaptive_shading.core_settings())
    assert on["stats"]["shadow_rays_blocked"] > 0
    light.data.use_shadow = False
    off_dict, _ = export()
    assert not off_dict["lights"][0]["shadow"]
    off = adaptive_shading.render(off_dict, scene.adaptive_shading.core_settings())
    assert off["stats"]["shadow_rays"] == 0
    assert darkening(on["image"], off["image"], region) >= 0.3


def test_the_cubes_shadow_visibility_and_the_shadows_toggle_turn_it_off(scene):
    cube_over_plane(scene)
    plain, _ = export()
    off = adaptive_shading.render(dict(plain, lights=[dict(l, shadow=False) for l in plain["lights"]]), {})
    bpy.data.objects["Cube"].visible_shadow = False
    no_caster, _ = export()
    assert no_caster["casts_shadow"].sum() == 2  # the plane's two triangles only
    assert np.array_equal(adaptive_shading.render(no_caster, {})["image"], off["image"])
    bpy.data.objects["Cube"].visible_shadow = True
    scene.adaptive_shading.shadows = False
    settings = scene.adaptive_shading.core_settings()
    assert settings["shadows"] is False
    toggled = adaptive_shading.render(plain, settings)
    assert toggled["stats"]["shadow_rays"] == 0
    assert not np.array_equal(toggled["image"], adaptive_shading.render(plain, dict(settings, shadows=True))["image"])


def result_pixels():
    image = bpy.data.images[images.RESULT]
    w, h = image.size
    px = np.empty(w * h * 4, np.float32)
    image.pixels.foreach_get(px)
    return np.flipud(px.reshape(h, w, 4))[..., :3]


def test_the_render_frame_images_show_the_shadow(scene):
    light = cube_over_plane(scene)
    region = under_the_cube(export()[0]["camera"])
    assert bpy.ops.adaptive_shading.render_frame() == {"FINISHED"}
    on = result_pixels()
    assert scene.adaptive_shading.stats.as_dict()["shadow_rays_blocked"] > 0
    assert scene.adaptive_shading.stats.shadow_rays == scene.adaptive_shading.stats.as_dict()["shadow_rays"] > 0
    light.data.use_shadow = False
    assert bpy.ops.adaptive_shading.render_frame() == {"FINISHED"}
    assert darkening(on, result_pixels(), region) >= 0.3


def test_the_batch_tool_renders_the_shadow_and_turns_it_off_by_flag(scene, tmp_path):
    cube_over_plane(scene)
    region = under_the_cube(export()[0]["camera"])
    blend = tmp_path / "cube.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(blend))
    home = tmp_path / "home"
    home.mkdir()
    env = {"HOME": str(home), "PATH": os.environ.get("PATH", "/usr/bin:/bin")}
    frames = {}
    for name, extra in (("on", []), ("off", ["--no-shadows"])):
        run = subprocess.run([sys.executable, str(ROOT / "addon" / "batch.py"), str(blend), "--out",
                              str(tmp_path / name), *extra], capture_output=True, text=True, env=env, timeout=600)
        assert run.returncode == 0, run.stderr
        exr = oiio.ImageBuf(str(next((tmp_path / name).glob("*.exr"))))
        names = list(exr.spec().channelnames)
        frames[name] = exr.get_pixels(oiio.FLOAT)[..., [names.index(c) for c in "RGB"]]
    assert darkening(frames["on"], frames["off"], region) >= 0.3
