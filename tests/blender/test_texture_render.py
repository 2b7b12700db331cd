"""Textured scenes rendered by the core from real Blender (SPEC 12): a packed image on Base Color renders
the image, warped by the known UV mapping; a colour attribute renders its corner colours; both survive
F12, Render Animation and the batch tool.

The scene (tests/batch/textured_scene.py, --unlit): an orthographic 96 x 32 frame over x in [-3, 3],
z in [-1, 1]; no lights and a white world, so every pixel is its albedo exactly."""

import os
import subprocess
import sys
from pathlib import Path

import bpy
import numpy as np
import OpenImageIO as oiio
import pytest

import adaptive_shading
from tests.batch import textured_scene

from .conftest import export

ROOT = Path(__file__).resolve().parents[2]
WIDTH, HEIGHT = textured_scene.FRAME_WIDTH, textured_scene.FRAME_HEIGHT
pixel_centres, expected_picture = textured_scene.pixel_centres, textured_scene.expected_picture


def expected_painted():
    """The painted quad's pixels: its corner colours, interpolated over its two triangles as exported."""
    scene_dict, _ = export()
    x, z = pixel_centres()
    inside = (x > -3) & (x < -1) & (np.abs(z) < 1)
    colours = np.zeros((HEIGHT, WIDTH, 3))
    painted = [t for t in range(len(scene_dict["triangles"])) if scene_dict["triangles"][t][:, 0].max() < -0.5]
    assert len(painted) == 2
    for t in painted:
        corners = scene_dict["triangles"][t][:, [0, 2]].astype(np.float64)
        a, b, c = corners
        det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1])
        w1 = ((x - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (z - a[1])) / det
        w2 = ((b[0] - a[0]) * (z - a[1]) - (x - a[0]) * (b[1] - a[1])) / det
        w0 = 1 - w1 - w2
        hit = inside & (w0 >= 0) & (w1 >= 0) & (w2 >= 0)
        corner_colours = scene_dict["corner_color"][t].astype(np.float64)
        colours[hit] = (w0[hit, None] * corner_colours[0] + w1[hit, None] * corner_colours[1] +
                        w2[hit, None] * corner_colours[2])
    return inside, colours[inside]


@pytest.fixture
def unlit(scene):
    textured_scene.build(unlit=True)
    sc = bpy.context.scene
    sc.render.engine = "ADAPTIVE_SAMPLE_SHADING"
    return sc


@pytest.mark.parametrize("mode", ["phong", "adaptive_1d", "adaptive_2d"])
def test_a_packed_image_on_base_color_renders_the_image(unlit, mode):
    scene_dict, report = export()
    # The noise, and that there are no lights; the picture and the paint are exact.
    assert [(a.subject, a.name) for a in report.approximations] == [("material", "Marble"), ("scene", "")]
    image = adaptive_shading.render(scene_dict, {"mode": mode, "threshold": 4 / 255})["image"]
    inside, expected = expected_picture()
    assert np.abs(image[inside] - expected).max() <= 2e-3
    assert len(np.unique(expected.round(3), axis=0)) > 16  # a picture, not a flat colour


def test_a_colour_attribute_renders_its_corner_colours(unlit):
    scene_dict, _ = export()
    image = adaptive_shading.render(scene_dict, {"mode": "phong"})["image"]
    inside, expected = expected_painted()
    assert np.abs(image[inside] - expected).max() <= 2e-3
    corner = image[HEIGHT - 1, 0]  # next to (-3, -1): red
    assert corner[0] > 0.9 and corner[1:].max() < 0.1


def read_rgb(path):
    return oiio.ImageBuf(str(path)).get_pixels(oiio.FLOAT)[..., :3]


def test_textures_survive_f12_and_render_animation(unlit, tmp_path):
    unlit.render.image_settings.file_format = "OPEN_EXR"
    unlit.render.image_settings.color_depth = "32"
    unlit.render.filepath = str(tmp_path / "f12_")
    assert bpy.ops.render.render(write_still=True) == {"FINISHED"}
    inside, expected = expected_picture()
    (still,) = tmp_path.glob("f12_*.exr")
    assert np.abs(read_rgb(still)[inside] - expected).max() <= 2e-3
    unlit.render.filepath = str(tmp_path / "anim_")
    assert bpy.ops.render.render(animation=True) == {"FINISHED"}
    frames = sorted(tmp_path.glob("anim_*.exr"))
    assert len(frames) == 2
    for frame in frames:
        assert np.abs(read_rgb(frame)[inside] - expected).max() <= 2e-3


def test_textures_survive_the_batch_tool(tmp_path):
    home = tmp_path / "home"
    home.mkdir()
    env = {"HOME": str(home), "PATH": os.environ.get("PATH", "/usr/bin:/bin")}
    blend = tmp_path / "textured.blend"
    made = subprocess.run([sys.executable, str(ROOT / "tests" / "batch" / "textured_scene.py"), str(blend), "--unlit"],
                          capture_output=True, text=True, env=env)
    assert made.returncode == 0, made.stderr
    run = subprocess.run([sys.executable, str(ROOT / "addon" / "batch.py"), str(blend), "--out", str(tmp_path / "out"),
                          "--frames", "1-2", "--mode", "adaptive_1d"], capture_output=True, text=True, env=env,
                         timeout=600)
    assert run.returncode == 0, run.stderr
    inside, expected = expected_picture()
    for frame in (1, 2):
        exr = oiio.ImageBuf(str(tmp_path / "out" / f"{frame:04d}.exr"))
        names = list(exr.spec().channelnames)
        pixels = exr.get_pixels(oiio.FLOAT)[..., [names.index(c) for c in "RGB"]]
        assert np.abs(pixels[inside] - expected).max() <= 2e-3
