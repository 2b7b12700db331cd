"""CoverageRecord (out["coverage"]): frames whose GeometryCache reuses the visibility the caller's
arrays were last written from leave their background pixels and triangle ids as they are, and every
frame still holds the bytes of a fresh render."""

import numpy as np
import pytest

import adaptive_shading as core

from .scenes import sphere_scene, spot_quads_scene
from .test_geometry_cache import moved_light, same_output
from .test_textures import checker, textured

MODES = [
    {"mode": "phong"},
    {"mode": "adaptive_1d", "span": "surface"},
    {"mode": "adaptive_1d", "certify": True},
    {"mode": "adaptive_2d", "span": "surface"},
    {"mode": "adaptive_2d", "certify": True, "threshold_on": "per_light"},
    {"mode": "adaptive_1d", "budget": 4.0, "highlight_guard": True},
]


def small_sphere(width=160, height=120):
    """The sphere seen from farther away: most of the frame is background."""
    scene = sphere_scene(width, height)
    view = np.array(scene["camera"]["world_to_camera"], np.float64)
    view[2, 3] -= 3.0
    return dict(scene, camera=dict(scene["camera"], world_to_camera=view))


@pytest.mark.parametrize("settings", MODES, ids=lambda s: "-".join(str(v) for v in s.values()))
def test_a_static_sequence_keeps_its_background_and_matches_fresh_frames(settings):
    base = small_sphere()
    cache, out = core.GeometryCache(), core.frame_arrays(160, 120, skip_unchanged=True)
    kept = []
    for step in range(4):
        scene = moved_light(base, step)
        result = core.render(scene, settings, cache, out=out)
        kept.append(result["stats"]["background_kept"])
        assert result["image"] is out["image"] and result["triangle_id"] is out["triangle_id"]
        assert same_output(result, core.render(scene, settings)), f"frame {step}"
    assert kept == [False, True, True, True]
    assert (out["triangle_id"] < 0).mean() > 0.5  # the frame is mostly background


def test_background_left_alone_is_really_not_written():
    """Marks painted into the background stay when the coverage is kept: the frame did not write
    there (which is why the caller must not write into the arrays itself)."""
    scene = small_sphere()
    settings = {"mode": "adaptive_1d", "span": "surface"}
    cache, out = core.GeometryCache(), core.frame_arrays(160, 120, skip_unchanged=True)
    core.render(scene, settings, cache, out=out)
    background = out["triangle_id"] < 0
    out["image"][background] = 0.5
    out["sample_class"][background] = 7
    result = core.render(moved_light(scene, 1), settings, cache, out=out)
    assert result["stats"]["background_kept"]
    assert (result["image"][background] == 0.5).all() and (result["sample_class"][background] == 7).all()
    # Covered pixels are written whole every frame.
    assert same_output({k: np.where(background[..., None] if k == "image" else background, 0, v)
                        for k, v in result.items() if k != "stats"},
                       {k: np.where(background[..., None] if k == "image" else background, 0, v)
                        for k, v in core.render(moved_light(scene, 1), settings).items() if k != "stats"})


@pytest.mark.parametrize("settings", MODES[1:4:2], ids=["1d", "2d"])
def test_changed_coverage_or_other_arrays_write_everything(settings):
    base = small_sphere()
    cache, out = core.GeometryCache(), core.frame_arrays(160, 120, skip_unchanged=True)
    core.render(base, settings, cache, out=out)
    # The camera moves: new coverage, every pixel written.
    view = np.array(base["camera"]["world_to_camera"], np.float64)
    view[0, 3] += 0.4
    moved = dict(base, camera=dict(base["camera"], world_to_camera=view))
    result = core.render(moved, settings, cache, out=out)
    assert not result["stats"]["background_kept"] and same_output(result, core.render(moved, settings))
    # The same record with arrays it did not write: not kept either.
    other = dict(core.frame_arrays(160, 120), coverage=out["coverage"])
    result = core.render(moved, settings, cache, out=other)
    assert not result["stats"]["background_kept"] and same_output(result, core.render(moved, settings))
    # And back on the record's own arrays, which the frame before did not write: not kept.
    result = core.render(moved, settings, cache, out=out)
    assert not result["stats"]["background_kept"] and same_output(result, core.render(moved, settings))


def test_without_a_record_or_a_cache_every_pixel_is_written():
    scene = small_sphere()
    settings = {"mode": "adaptive_1d"}
    plain_cache, plain = core.GeometryCache(), core.frame_arrays(160, 120)
    recorded = core.frame_arrays(160, 120, skip_unchanged=True)
    assert "coverage" not in plain and isinstance(recorded["coverage"], core.CoverageRecord)
    for step in range(3):
        frame = moved_light(scene, step)
        assert not core.render(frame, settings, plain_cache, out=plain)["stats"]["background_kept"]
        assert not core.render(frame, settings, out=recorded)["stats"]["background_kept"]  # no cache


def test_textured_frames_keep_their_background_too():
    scene = textured(spot_quads_scene(), checker())
    settings = {"mode": "adaptive_1d", "span": "surface", "certify": True}
    cache, out = core.GeometryCache(), core.frame_arrays(160, 120, skip_unchanged=True)
    for step in range(3):
        frame = moved_light(scene, step)
        result = core.render(frame, settings, cache, out=out)
        assert result["stats"]["background_kept"] == (step > 0)
        assert same_output(result, core.render(frame, settings))


def test_a_bad_record_is_refused_by_name():
    scene = small_sphere()
    out = dict(core.frame_arrays(160, 120), coverage=object())
    with pytest.raises(ValueError, match="out.coverage"):
        core.render(scene, {"mode": "adaptive_1d"}, core.GeometryCache(), out=out)


def test_a_record_holds_the_arrays_it_names():
    """The record knows its arrays by address; it keeps them alive, so that new arrays made after the
    caller lets the old ones go cannot sit at the same address and be taken for them."""
    import gc
    import weakref

    scene = small_sphere()
    settings = {"mode": "adaptive_1d", "span": "surface"}
    cache, out = core.GeometryCache(), core.frame_arrays(160, 120, skip_unchanged=True)
    core.render(scene, settings, cache, out=out)
    record, image = out["coverage"], weakref.ref(out["image"])
    del out
    gc.collect()
    assert image() is not None  # held by the record
    for step in range(1, 4):  # fresh arrays with the old record: every pixel written
        fresh = dict(core.frame_arrays(160, 120), coverage=record)
        result = core.render(moved_light(scene, step), settings, cache, out=fresh)
        assert not result["stats"]["background_kept"]
        assert same_output(result, core.render(moved_light(scene, step), settings))
        del fresh, result
        gc.collect()
