"""The render engine and the Image Editor inspection, in real headless Blender."""

import math
import time

import bpy
import numpy as np
import OpenImageIO as oiio
import pytest

import adaptive_shading
from addon.blender import engine, images
from addon.io.image_files import write_display_png
from addon.io.overlay import CLASS_COLOURS, EDGE, class_overlay, to_display_uint8

from .conftest import add_light, export


def lit_sphere(scene):
    bpy.ops.mesh.primitive_uv_sphere_add(segments=24, ring_count=12, radius=1.5)
    bpy.ops.object.shade_smooth()
    add_light(scene, "POINT", location=(2, -4, 3), energy=800.0)
    add_light(scene, "SPOT", location=(-2, -3, 1), rotation=(math.radians(80), 0, math.radians(-30)), energy=500.0,
              spot_size=math.radians(40))


def read_parts(path):
    """Multi-part EXR -> {part name: pixels (H, W, C) float32, row 0 at the top}."""
    inp = oiio.ImageInput.open(str(path))
    assert inp is not None, oiio.geterror()
    parts, index = {}, 0
    while inp.seek_subimage(index, 0):
        spec = inp.spec()
        parts[spec.get_string_attribute("name")] = (inp.read_image(oiio.FLOAT), spec)
        index += 1
    inp.close()
    return parts


def test_engine_render_writes_its_passes(scene, tmp_path):
    lit_sphere(scene)
    scene.render.image_settings.media_type = "MULTI_LAYER_IMAGE"
    scene.render.image_settings.file_format = "OPEN_EXR_MULTILAYER"
    scene.render.filepath = str(tmp_path / "frame_")
    bpy.ops.render.render(write_still=True)
    written = list(tmp_path.glob("frame_*.exr"))
    assert len(written) == 1
    parts = read_parts(written[0])
    layer = bpy.context.view_layer.name
    assert set(parts) == {f"{layer}.{p}" for p in ("Combined", "Sample Class", "Sample Overlay", "Reference", "Error")}

    expected = adaptive_shading.render(export()[0], scene.adaptive_shading.core_settings())
    combined = parts[f"{layer}.Combined"][0]
    assert combined.shape == (48, 64, 4)
    assert np.allclose(combined[..., :3], expected["image"], atol=1e-6)
    # The class pass reads as an image: code / 4 (background 0, edge 1/4, regular 1/2, adaptive 3/4,
    # interpolated 1); the Error pass is the error over the threshold (1 at t).
    classes = parts[f"{layer}.Sample Class"][0][..., 0]
    assert np.array_equal(classes, expected["sample_class"].astype(np.float32) / 4)
    assert set(np.unique(classes)) == {0.0, 0.25, 0.5, 0.75, 1.0}
    reference = parts[f"{layer}.Reference"][0]
    error = parts[f"{layer}.Error"][0][..., 0]
    threshold = scene.adaptive_shading.threshold
    assert np.allclose(error * threshold, np.abs(combined[..., :3] - reference[..., :3]).max(axis=-1), atol=1e-6)
    assert 0.1 < error.max() <= 1.0 + 1e-4  # certified: within t, and visibly above black
    assert (classes[expected["triangle_id"] >= 0] > 0).all()
    overlay = parts[f"{layer}.Sample Overlay"][0]
    assert np.allclose(overlay, class_overlay(expected["image"], expected["sample_class"]), atol=1e-6)

    # Without "Reference and Error" the render skips per-pixel Phong and writes neither pass.
    scene.adaptive_shading.reference = False
    scene.render.filepath = str(tmp_path / "plain_")
    bpy.ops.render.render(write_still=True)
    plain = read_parts(next(tmp_path.glob("plain_*.exr")))
    assert set(plain) == {f"{layer}.{p}" for p in ("Combined", "Sample Class", "Sample Overlay")}
    assert "mean_error" not in scene.adaptive_shading.stats.as_dict() or not scene.adaptive_shading.stats.has_errors


def test_f12_at_1280x720_costs_little_beyond_the_cores_frames(scene):
    """F12 writes its passes through the buffer protocol: the whole render takes at most twice the
    core's own frames (adaptive and per-pixel Phong) plus 0.3 s, and says where its time went."""
    lit_sphere(scene)
    scene.render.resolution_x, scene.render.resolution_y = 1280, 720
    assert scene.adaptive_shading.reference
    ratios = []
    for _ in range(3):  # the first render sets the meshes and arrays up
        started = time.perf_counter()
        bpy.ops.render.render()
        wall = time.perf_counter() - started
        stats = scene.adaptive_shading.stats.as_dict()
        core_s = (stats["time_ms"]["total"] + stats["reference_time_ms"]) / 1000
        ratios.append(wall / (2 * core_s + 0.3))
        stages = stats["render_wall_ms"]
        assert set(stages) == {"export", "core", "reference", "passes", "total"}
        assert sum(stages[s] for s in engine.STAGES) <= stages["total"] <= 1000 * wall
        assert stats["width"] == 1280 and stats["height"] == 720
    assert min(ratios[1:]) <= 1.0, ratios
    assert all(f"{stage} " in engine.stats_line(stats) for stage in engine.STAGES)


def test_engine_render_leaves_its_stats_in_the_scene(scene, tmp_path):
    lit_sphere(scene)
    scene.adaptive_shading.stats.valid = False
    scene.frame_current = 7
    bpy.ops.render.render()
    stats = scene.adaptive_shading.stats
    assert stats.valid and stats.frame == 7 and stats.has_errors
    assert 0 < stats.sampled_fraction < 1 and stats.cost_ratio > 1
    assert stats.as_dict()["covered_pixels"] == stats.covered_pixels > 0
    # Artists inspect what they will get: the add-on certifies by default, and the error says so.
    assert scene.adaptive_shading.certify and scene.adaptive_shading.core_settings()["certify"] is True
    assert stats.certify and stats.as_dict()["certify"] is True
    props = scene.adaptive_shading
    assert stats.max_error <= props.threshold + stats.as_dict()["lights"] * props.cull_tolerance + 1e-5


def test_renders_after_the_first_reuse_the_meshes_and_arrays_and_give_the_same_passes(scene, tmp_path):
    lit_sphere(scene)
    scene.render.image_settings.media_type = "MULTI_LAYER_IMAGE"
    scene.render.image_settings.file_format = "OPEN_EXR_MULTILAYER"
    light = bpy.data.objects["point"]
    engine.RENDER_REUSE.clear()
    reused, written = [], {}
    for name, x, drop_first in (("first", 2.0, False), ("moved", 1.0, False), ("fresh", 1.0, True)):
        if drop_first:
            engine.drop_render_reuse()  # what loading another file does
        light.location.x = x
        scene.render.filepath = str(tmp_path / f"{name}_")
        bpy.ops.render.render(write_still=True)
        reused.append(scene.adaptive_shading.stats.as_dict()["geometry_reused"])
        written[name] = read_parts(next(tmp_path.glob(f"{name}_*.exr")))
    # Only the light moved: the second render took the meshes' setup and visibility from the first.
    assert reused == [False, True, False]
    arrays = engine.RENDER_REUSE.arrays.sets
    assert set(arrays) == {"result", "reference"} and arrays["result"]["image"].shape == (48, 64, 3)
    assert set(written["moved"]) == set(written["fresh"])
    for part, (pixels, _) in written["moved"].items():
        assert np.array_equal(pixels, written["fresh"][part][0]), part
    assert not np.array_equal(written["first"][f"{bpy.context.view_layer.name}.Combined"][0],
                              written["moved"][f"{bpy.context.view_layer.name}.Combined"][0])


def test_render_frame_makes_the_four_images_at_render_resolution(scene):
    lit_sphere(scene)
    scene.render.resolution_percentage = 50
    assert bpy.ops.adaptive_shading.render_frame() == {"FINISHED"}
    for name in (images.RESULT, images.SAMPLES, images.REFERENCE, images.ERROR):
        image = bpy.data.images[name]
        assert tuple(image.size) == (32, 24) and not image.is_float
        assert image.colorspace_settings.name == "sRGB"
    stats = scene.adaptive_shading.stats
    assert stats.valid and stats.has_errors and stats.frame == scene.frame_current
    everything = stats.as_dict()
    assert everything["width"] == 32 and everything["sampled_fraction"] == pytest.approx(stats.sampled_fraction)
    assert stats.edge_samples + stats.regular_samples + stats.adaptive_samples + stats.interpolated_pixels \
        == stats.covered_pixels


def test_figures_and_images_are_marked_out_of_date_when_the_scene_changes(scene):
    lit_sphere(scene)
    assert bpy.ops.adaptive_shading.render_frame() == {"FINISHED"}
    stats = scene.adaptive_shading.stats
    bpy.context.view_layer.update()
    assert stats.valid and not stats.stale
    light = next(o for o in scene.objects if o.type == "LIGHT")
    light.location.x += 1.0
    bpy.context.view_layer.update()
    assert stats.stale
    assert bpy.ops.adaptive_shading.render_frame() == {"FINISHED"}
    assert not stats.stale


def test_overlay_opacity_applies_at_once_without_rendering(scene):
    lit_sphere(scene)
    assert bpy.ops.adaptive_shading.render_frame() == {"FINISHED"}
    stats_time = scene.adaptive_shading.stats.as_dict()["time_ms"]
    opaque = blender_pixels(images.SAMPLES)
    scene.adaptive_shading.overlay_opacity = 0.0  # the overlay gone: the result shows where covered
    clear = blender_pixels(images.SAMPLES)
    covered = clear[..., 3] > 0
    assert covered.any() and np.array_equal(clear[covered, :3], blender_pixels(images.RESULT)[covered, :3])
    assert not np.array_equal(clear, opaque)
    scene.adaptive_shading.overlay_opacity = 1.0
    assert np.array_equal(blender_pixels(images.SAMPLES), opaque)
    # A class toggled off shows the result through it; the others keep their colours.
    classes = adaptive_shading.render(export()[0], scene.adaptive_shading.core_settings())["sample_class"]
    scene.adaptive_shading.overlay_regular = False
    without_regular = blender_pixels(images.SAMPLES)
    regular = classes == 2
    assert regular.any()
    assert np.array_equal(without_regular[regular, :3], blender_pixels(images.RESULT)[regular, :3])
    assert np.array_equal(without_regular[~regular], opaque[~regular])
    scene.adaptive_shading.overlay_regular = True
    assert np.array_equal(blender_pixels(images.SAMPLES), opaque)
    assert scene.adaptive_shading.stats.as_dict()["time_ms"] == stats_time  # nothing was rendered again


def test_the_inspection_images_survive_save_and_reopen(scene, tmp_path):
    lit_sphere(scene)
    assert bpy.ops.adaptive_shading.render_frame() == {"FINISHED"}
    before = {name: blender_pixels(name) for name in (images.RESULT, images.SAMPLES, images.REFERENCE, images.ERROR)}
    assert all(p.any() for p in before.values())
    path = tmp_path / "saved.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.open_mainfile(filepath=str(path))
    for name, pixels in before.items():
        assert name in bpy.data.images and bpy.data.images[name].use_fake_user
        assert np.array_equal(blender_pixels(name), pixels), name


def blender_pixels(name):
    image = bpy.data.images[name]
    w, h = image.size
    px = np.empty(w * h * 4, np.float32)
    image.pixels.foreach_get(px)
    return np.flipud(np.round(px.reshape(h, w, 4) * 255).astype(np.uint8))


def test_samples_image_shows_the_overlay_colours(scene):
    lit_sphere(scene)
    scene.adaptive_shading.overlay_opacity = 1.0
    bpy.ops.adaptive_shading.render_frame()
    result = adaptive_shading.render(export()[0], scene.adaptive_shading.core_settings())
    samples = blender_pixels(images.SAMPLES)
    edge = result["sample_class"] == EDGE
    edge_colour = to_display_uint8(np.array(CLASS_COLOURS[EDGE], np.float32))
    assert edge.any() and (samples[edge][:, :3] == edge_colour).all()
    assert (samples[result["triangle_id"] < 0][:, 3] == 0).all()  # background transparent

    scene.adaptive_shading.overlay_opacity = 0.0
    bpy.ops.adaptive_shading.render_frame()
    covered = result["triangle_id"] >= 0
    assert np.array_equal(blender_pixels(images.SAMPLES)[covered], blender_pixels(images.RESULT)[covered])


def test_image_editor_shows_what_the_png_holds(scene, tmp_path):
    lit_sphere(scene)
    scene.view_settings.view_transform = "AgX"  # the scene's view transform must not matter
    bpy.ops.adaptive_shading.render_frame()
    result = adaptive_shading.render(export()[0], scene.adaptive_shading.core_settings())
    ours = tmp_path / "ours.png"
    write_display_png(ours, result["image"])
    png = oiio.ImageBuf(str(ours)).get_pixels(oiio.UINT8)
    assert np.array_equal(blender_pixels(images.RESULT)[..., :3], png[..., :3])
    # Blender's own save of the image writes the same bytes.
    image = bpy.data.images[images.RESULT]
    image.filepath_raw = str(tmp_path / "blender.png")
    image.file_format = "PNG"
    image.save()
    saved = oiio.ImageBuf(str(tmp_path / "blender.png")).get_pixels(oiio.UINT8)
    assert np.array_equal(saved[..., :3], png[..., :3])


def test_render_frame_reports_a_missing_camera_instead_of_failing(scene):
    lit_sphere(scene)
    scene.camera = None
    with pytest.raises(RuntimeError, match="no camera"):
        bpy.ops.adaptive_shading.render_frame()  # an operator's ERROR report surfaces as RuntimeError


def test_render_frame_on_an_empty_scene_warns_and_finishes(scene):
    assert bpy.ops.adaptive_shading.render_frame() == {"FINISHED"}
    assert scene.adaptive_shading.stats.covered_pixels == 0


def test_render_frame_shows_the_frame_on_the_lighting_pipe(scene):
    lit_sphere(scene)
    scene.adaptive_shading.mode = "adaptive_1d"
    bpy.ops.adaptive_shading.render_frame()
    stats = scene.adaptive_shading.stats
    assert stats.has_hardware and stats.pipe_cycles > 0 and stats.fps_at_80mhz > 0
    assert stats.as_dict()["hardware"]["phong_cycles"] == stats.covered_pixels * 2
    image = bpy.data.images["Adaptive Shading Pipe"]
    assert image.size[0] > 0 and image.size[1] > 0


def test_display_toggles_leave_the_frame_up_to_date(scene):
    """The Samples image blended again (a class toggle, the opacity) changes no frame: it is not marked
    out of date, as a change of the scene is."""
    lit_sphere(scene)
    assert bpy.ops.adaptive_shading.render_frame() == {"FINISHED"}
    stats = scene.adaptive_shading.stats
    bpy.context.view_layer.update()
    assert stats.valid and not stats.stale
    scene.adaptive_shading.overlay_regular = False
    scene.adaptive_shading.overlay_opacity = 0.5
    bpy.context.view_layer.update()
    assert not stats.stale
    next(o for o in scene.objects if o.type == "LIGHT").location.x += 1.0
    bpy.context.view_layer.update()
    assert stats.stale


def test_the_pipe_image_survives_save_and_reopen_like_the_others(scene, tmp_path):
    from addon.blender.operators import PIPE_IMAGE

    lit_sphere(scene)
    assert bpy.ops.adaptive_shading.render_frame() == {"FINISHED"}
    assert bpy.ops.adaptive_shading.render_frame() == {"FINISHED"}  # the second updates the same image
    pipe = bpy.data.images[PIPE_IMAGE]
    assert pipe.use_fake_user and pipe.packed_file is not None
    before = blender_pixels(PIPE_IMAGE)
    assert before.any()
    path = tmp_path / "saved.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.open_mainfile(filepath=str(path))
    assert PIPE_IMAGE in bpy.data.images and bpy.data.images[PIPE_IMAGE].use_fake_user
    assert np.array_equal(blender_pixels(PIPE_IMAGE), before)


def test_a_plot_image_takes_the_new_file_and_stays_packed(tmp_path):
    from addon.blender.operators import load_image
    from addon.io.image_files import write_display_png
    from addon.io.overlay import to_display_uint8

    for value, name in ((0.2, "a.png"), (0.9, "b.png")):
        write_display_png(tmp_path / name, np.full((6, 8, 3), value, np.float32))
        load_image("Adaptive Shading Pipe", tmp_path / name)
        image = bpy.data.images["Adaptive Shading Pipe"]
        assert image.packed_file is not None and image.use_fake_user
        shown = blender_pixels("Adaptive Shading Pipe")
        assert shown.shape == (6, 8, 4) and abs(int(shown[0, 0, 0]) - int(to_display_uint8(np.float32([value]))[0])) <= 1, \
            (name, shown[0, 0])
