"""render(out=...): a caller's arrays, kept from frame to frame, are written in place and returned,
with the same bytes as fresh ones; arrays of the wrong kind are refused by name."""

import numpy as np
import pytest

import adaptive_shading as core

from .scenes import sphere_scene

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
