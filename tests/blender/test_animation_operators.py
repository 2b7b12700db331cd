"""render_animation and jitter_check in real headless Blender: the batch tool's files, per-frame stats in
the scene, the plot image and the verdict."""

import json
from pathlib import Path

import bpy
import pytest

from addon.blender.operators import PLOT_IMAGE

from .conftest import add_light, add_mesh


def animated(scene, frames=4):
    bpy.ops.mesh.primitive_uv_sphere_add(segments=24, ring_count=12, radius=1.2)
    bpy.ops.object.shade_smooth()
    add_mesh(scene, "Floor", [(-4, -4, -1.2), (4, -4, -1.2), (4, 4, -1.2), (-4, 4, -1.2)], [(0, 1, 2, 3)])
    lamp = add_light(scene, "POINT", location=(2, -3, 2), energy=600.0)
    scene.frame_start, scene.frame_end = 1, frames
    for frame in range(1, frames + 1):
        lamp.location = (2 - frame * 0.3, -3, 2)
        lamp.keyframe_insert("location", frame=frame)
    scene.render.resolution_percentage = 100


def test_render_animation_writes_frames_and_stats(scene, tmp_path):
    animated(scene)
    props = scene.adaptive_shading
    props.animation_output = str(tmp_path / "anim")
    props.reference = True
    assert bpy.ops.adaptive_shading.render_animation() == {"FINISHED"}
    stats = json.loads((tmp_path / "anim" / "stats.json").read_text())
    assert [f["frame"] for f in stats["frames"]] == [1, 2, 3, 4]
    assert [item.frame for item in props.frames] == [1, 2, 3, 4]
    assert props.frames[1].has_flicker and not props.frames[0].has_flicker
    assert props.frames[2].cost_ratio == pytest.approx(stats["frames"][2]["cost_ratio"], rel=1e-6)  # a float32 property
    assert PLOT_IMAGE in bpy.data.images and tuple(bpy.data.images[PLOT_IMAGE].size) != (0, 0)
    assert scene.frame_current == 1
    props.frames_index = 2  # choosing a table row moves the timeline to its frame
    assert scene.frame_current == props.frames[2].frame == 3
    # The frames as one image sequence, for the Image Editor to scrub with the timeline.
    from addon.blender.operators import FRAMES_IMAGE

    sequence = bpy.data.images[FRAMES_IMAGE]
    assert sequence.source == "SEQUENCE" and Path(bpy.path.abspath(sequence.filepath)) == tmp_path / "anim" / "0001.png"
    assert all((tmp_path / "anim" / f"{n:04d}.png").is_file() for n in (1, 2, 3, 4))


def test_jitter_check_gives_a_verdict(scene, tmp_path):
    animated(scene, frames=3)
    props = scene.adaptive_shading
    props.animation_output = str(tmp_path / "jitter")
    props.jitter_tolerance_levels = 127.5  # the field speaks /255, as the verdict does
    assert props.jitter_tolerance == pytest.approx(0.5)
    assert bpy.ops.adaptive_shading.jitter_check() == {"FINISHED"}
    assert props.jitter_passed and props.jitter_verdict.startswith("Passed")
    assert "127.50/255" in props.jitter_verdict and "largest single-pixel flicker" in props.jitter_verdict
    props.jitter_tolerance = 0.0
    bpy.ops.adaptive_shading.render_animation()
    assert props.jitter_verdict == "" and not props.jitter_passed  # the old verdict does not outlive its frames
    bpy.ops.adaptive_shading.jitter_check()
    assert not props.jitter_passed and props.jitter_verdict.startswith("Failed")
    stats = json.loads((tmp_path / "jitter" / "stats.json").read_text())
    assert stats["settings"]["popping"] is True and stats["jitter"]["frames_checked"] == 2
    flicker_max = 255 * stats["jitter"]["flicker_max"]["max"]
    assert f"largest single-pixel flicker {flicker_max:.1f}/255" in props.jitter_verdict
    # The Frame Table popup has every column, popping among them, as stats.json has it.
    from addon.blender.panels import FRAME_TABLE_COLUMNS, frame_row

    assert "Popping" in FRAME_TABLE_COLUMNS and bpy.ops.adaptive_shading.frame_table.poll()
    rows = [frame_row(item) for item in props.frames]
    assert all(len(row) == len(FRAME_TABLE_COLUMNS) for row in rows)
    assert [row[-1] for row in rows] == ["popping" if record.get("popping") else "-" for record in stats["frames"]]
    assert [row[0] for row in rows] == [str(record["frame"]) for record in stats["frames"]]


def test_unsaved_file_with_a_relative_folder_gets_a_clear_error(scene):
    animated(scene, frames=2)
    scene.adaptive_shading.animation_output = "//anim/"
    try:
        bpy.ops.adaptive_shading.render_animation()
    except RuntimeError as e:
        assert "Save the .blend file" in str(e)
    else:
        raise AssertionError("expected an error report")
