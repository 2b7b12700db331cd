"""SPEC 4.1 on every committed blend_scene, exported by the add-on from real Blender: with certify, every
covered pixel is within the threshold of per-pixel Phong (plus lights x cull tolerance with local
lighting), in 1D and 2D, triangle and surface spans, both threshold_on, at D = 8 and 16."""

import bpy
import numpy as np
import pytest

import adaptive_shading

from .conftest import ROOT, export

BLEND_SCENES = sorted(p.stem for p in (ROOT / "blend_scenes").glob("*.blend"))
assert len(BLEND_SCENES) >= 7


@pytest.fixture(scope="module", params=BLEND_SCENES)
def blend_scene(request):
    bpy.ops.wm.open_mainfile(filepath=str(ROOT / "blend_scenes" / f"{request.param}.blend"))
    bpy.context.scene.render.resolution_percentage = 50
    scene = export()[0]
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    assert (exact["triangle_id"] >= 0).sum() > 1000
    return scene, exact


@pytest.mark.parametrize("distance", [8, 16])
@pytest.mark.parametrize("mode", ["adaptive_1d", "adaptive_2d"])
def test_certified_pixels_stay_within_the_threshold(blend_scene, mode, distance):
    scene, exact = blend_scene
    covered = exact["triangle_id"] >= 0
    for span in ("triangle", "surface"):
        for threshold_on in ("final", "per_light"):
            for local_lighting in (False, True):
                settings = {"mode": mode, "sample_distance": distance, "threshold": 0.085, "span": span,
                            "threshold_on": threshold_on, "local_lighting": local_lighting, "certify": True}
                result = adaptive_shading.render(scene, settings)
                error = np.abs(result["image"] - exact["image"]).max(axis=-1)[covered].max()
                bound = 0.085 + (len(scene["lights"]) / 512 if local_lighting else 0.0) + 1e-5
                assert error <= bound, (span, threshold_on, local_lighting, error)


def certified_stats(scene, mode, span, threshold):
    return adaptive_shading.render(scene, {"mode": mode, "span": span, "sample_distance": 16, "threshold": threshold,
                                           "local_lighting": False, "certify": True})["stats"]


def test_certified_2d_lights_nothing_but_samples(blend_scene):
    """A point on a cell's right or bottom border is lit once and becomes a sample of the cell it belongs
    to; a corner off the span takes the value of the span's nearest pixel: every 2D evaluation is a
    sample's (light_evaluations = samples x lights, no outside or border evaluation)."""
    scene, _ = blend_scene
    for span in ("triangle", "surface"):
        for threshold in (0.085, 4 / 255):
            stats = certified_stats(scene, "adaptive_2d", span, threshold)
            samples = stats["edge_samples"] + stats["regular_samples"] + stats["adaptive_samples"]
            assert stats["interpolated_pixels"] > 0
            assert stats["outside_evaluations"] == 0 and stats["border_evaluations"] == 0
            assert stats["light_evaluations"] == samples * len(scene["lights"]), (span, threshold)


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="#33: 2D's edge samples (every boundary pixel) and quadtree splits cost more than 1D's runs")
def test_certified_2d_costs_no_more_than_1d(blend_scene):
    """#33's goal: the 2D certified cost ratio at least 1D's, both spans, t = 0.085 and 4/255. Every scene
    misses it somewhere at 50 %, most on triangle spans (utah_teapot: 1.18 against 1.62 at t = 0.085),
    where 2D makes every boundary pixel an edge sample."""
    scene, _ = blend_scene
    for span in ("triangle", "surface"):
        for threshold in (0.085, 4 / 255):
            one, two = (certified_stats(scene, mode, span, threshold)["cost_ratio"] for mode in ("adaptive_1d", "adaptive_2d"))
            assert two >= one, (span, threshold, one, two)
