"""render(out=...): a caller's arrays, kept from frame to frame, are written in place and returned,
with the same bytes as fresh ones; its FrameMemory hands a frame the blocks the frame before left,
with the same bytes again; arrays (or memory) of the wrong kind are refused by name."""

import numpy as np
import pytest

import adaptive_shading as core

from .scenes import heightfield_scene, sphere_scene

KEYS = ("image", "sample_class", "triangle_id")
SETTINGS = ({"mode": "phong"}, {"mode": "adaptive_1d", "span": "surface"}, {"mode": "adaptive_2d"})


def test_reused_arrays_get_the_same_bytes_as_fresh_ones_frame_after_frame():
    scene = sphere_scene(96, 64)
    out = core.frame_arrays(96, 64)
    assert out["image"].shape == (64, 96, 3) and out["image"].dtype == np.float32
    assert out["sample_class"].dtype == np.uint8 and out["triangle_id"].dtype == np.int32
    for settings in SETTINGS:
        for key in KEYS:
            out[key][...] = 7  # stale contents from an earlier frame must all be overwritten
        reused = core.render(scene, settings, out=out)
        fresh = core.render(scene, settings)
        for key in KEYS:
            assert reused[key] is out[key]
            assert np.array_equal(reused[key], fresh[key]), (settings, key)
        assert reused["stats"]["light_evaluations"] == fresh["stats"]["light_evaluations"]


def test_some_arrays_may_be_given_and_the_rest_are_new():
    scene = sphere_scene(40, 30)
    image = np.zeros((30, 40, 3), np.float32)
    frame = core.render(scene, {"mode": "adaptive_1d"}, out={"image": image})
    assert frame["image"] is image and frame["triangle_id"].shape == (30, 40)
    assert np.array_equal(image, core.render(scene, {"mode": "adaptive_1d"})["image"])


@pytest.mark.parametrize("out, message", [
    ({"image": np.zeros((30, 40, 4), np.float32)}, "out.image: must have the frame's shape (30, 40, 3)"),
    ({"image": np.zeros((30, 40, 3), np.float64)}, "out.image: must be a numpy array of float32"),
    ({"sample_class": np.zeros((40, 30), np.uint8)}, "out.sample_class: must have the frame's shape (30, 40)"),
    ({"triangle_id": np.zeros((30, 80), np.int32)[:, ::2]}, "out.triangle_id: must be C-contiguous"),
    ({"image": [[0.0]]}, "out.image: must be a numpy array of float32"),
    ({"colour": np.zeros((30, 40, 3), np.float32)}, "out.colour: unknown key"),
    ({"memory": bytearray(16)}, "out.memory: must be a FrameMemory"),
    ("image", "out: must be a dict of arrays or None"),
])
def test_wrong_output_arrays_are_refused_by_name(out, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        core.render(sphere_scene(40, 30), {"mode": "adaptive_1d"}, out=out)


def test_a_read_only_output_array_is_refused():
    image = np.zeros((30, 40, 3), np.float32)
    image.flags.writeable = False
    with pytest.raises(ValueError, match="out.image: must be writeable"):
        core.render(sphere_scene(40, 30), {"mode": "adaptive_1d"}, out={"image": image})


def test_frame_arrays_refuse_an_empty_frame():
    with pytest.raises(ValueError, match="width and height must be positive"):
        core.frame_arrays(0, 10)


def test_frame_memory_gives_later_frames_the_same_bytes_from_the_blocks_earlier_ones_left():
    """Meshes large enough that their working buffers come from the FrameMemory (a megabyte and
    up), one after another in every mode, so that each frame takes blocks that another frame,
    scene or mode filled: every frame has the bytes of a fresh render with no memory kept."""
    width, height = 160, 120
    scenes = [heightfield_scene(width, height, cells=120), heightfield_scene(width, height, cells=90),
              sphere_scene(width, height, 96, 48)]
    modes = SETTINGS + ({"mode": "adaptive_1d", "span": "surface", "certify": True},
                        {"mode": "adaptive_2d", "span": "surface", "certify": True})
    out = core.frame_arrays(width, height)
    assert isinstance(out["memory"], core.FrameMemory) and out["memory"].held_bytes == 0
    for repeat in range(2):
        for scene in scenes:
            for settings in modes:
                reused = core.render(scene, settings, out=out)
                fresh = core.render(scene, settings)
                for key in KEYS:
                    assert np.array_equal(reused[key], fresh[key]), (repeat, len(scene["triangles"]), settings, key)
                assert out["memory"].held_bytes > 0  # every one of these meshes keeps blocks


def test_frame_memory_frees_the_blocks_a_frame_did_not_take_and_outlives_none_of_them():
    """A small frame after a large one leaves the large one's blocks free for a frame, then they go
    back to the system. Triangles a GeometryCache keeps stay valid after their FrameMemory is gone."""
    large, small = heightfield_scene(160, 120, cells=120), sphere_scene(160, 120)
    memory = core.FrameMemory()
    settings = {"mode": "adaptive_1d", "span": "surface"}
    core.render(large, settings, out={"memory": memory})
    held = memory.held_bytes
    assert held >= 28_800 * 192  # at least the triangles' setup
    core.render(small, settings, out={"memory": memory})
    assert memory.held_bytes == held  # left for a frame that may want them
    core.render(small, settings, out={"memory": memory})
    assert memory.held_bytes == 0

    cache = core.GeometryCache()
    kept = core.render(large, settings, cache, out={"memory": memory})
    del memory  # the cache still holds the frame's triangles and adjacency, taken from it
    again = core.render(large, settings, cache)
    assert again["stats"]["geometry_reused"]
    for key in KEYS:
        assert np.array_equal(again[key], kept[key])


def test_output_arrays_off_a_cache_line_get_the_same_bytes_and_unaligned_ones_are_refused():
    """Image rows are streamed a cache line at a time from the first line boundary: an array that
    starts a float past one gets every byte all the same, at a width whose rows are not whole
    lines. One at an odd byte (numpy makes such arrays from a buffer) is refused by name."""
    width, height = 83, 61
    scene = sphere_scene(width, height)
    floats = height * width * 3

    def image_at(offset_bytes):
        storage = bytearray(floats * 4 + 64 + offset_bytes)
        base = (-np.frombuffer(storage, np.uint8).ctypes.data) % 64  # the first byte on a cache line
        image = np.frombuffer(storage, np.float32, floats, base + offset_bytes).reshape(height, width, 3)
        assert image.ctypes.data % 64 == offset_bytes and image.flags.c_contiguous and image.flags.writeable
        return image

    image = image_at(4)
    for settings in SETTINGS:
        image[...] = 7.0
        reused = core.render(scene, settings, out={"image": image})
        assert reused["image"] is image
        assert np.array_equal(image, core.render(scene, settings)["image"]), settings
    with pytest.raises(ValueError, match=r"out.image: must be aligned to its element size \(4 bytes\)"):
        core.render(scene, {"mode": "adaptive_1d"}, out={"image": image_at(1)})
