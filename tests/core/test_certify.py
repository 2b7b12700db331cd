"""Certified interpolation (SPEC 4.1): with certify, every covered pixel is within the threshold of
per-pixel Phong without local lighting (plus lights x cull_tolerance with local lighting), in every mode,
span and threshold_on, over the wild scenes test_fuzz draws and over the procedural scenes."""

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import adaptive_shading
from blend_scenes import paper_scenes, procedural
from .random_scenes import random_scene, wild_scene
from .scenes import heightfield_scene, random_triangles_scene, sphere_scene, spot_quads_scene, terminator_scene

EXAMPLES = int(os.environ.get("ASS_FUZZ_EXAMPLES", "300"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=EXAMPLES <= 300,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much])
FLOAT_SLACK = 1e-5  # SPEC 4.1: the guarantee holds in float32 as computed


def certified_error_bound(result, scene, options):
    """The bound SPEC 4.1 promises, at the threshold the frame used (a budget picks its own)."""
    bound = result["stats"]["threshold"] + FLOAT_SLACK
    if options.get("local_lighting", True):
        bound += len(scene["lights"]) * options.get("cull_tolerance", 1 / 512)
    return bound


def worst_error(result, exact):
    covered = exact["triangle_id"] >= 0
    assert np.array_equal(result["triangle_id"], exact["triangle_id"])
    return float(np.abs(result["image"] - exact["image"]).max(axis=-1)[covered].max())


certify_options = st.fixed_dictionaries({
    "mode": st.sampled_from(["adaptive_1d", "adaptive_2d"]),
    "sample_distance": st.sampled_from([0, 2, 3, 8, 16]),  # 0: no regular grid (SPEC 4.1)
    "threshold": st.sampled_from([0.085, 4 / 255]),
    "threshold_on": st.sampled_from(["final", "per_light"]),
    "span": st.sampled_from(["triangle", "surface"]),
    "max_subdivisions": st.sampled_from([None, 0, 1, 3]),
    "local_lighting": st.booleans(),
    "cull_tolerance": st.sampled_from([0.0, 1 / 512, 0.01]),
    "highlight_guard": st.booleans(),
    "budget": st.sampled_from([None, None, None, 3.0]),
    "threads": st.sampled_from([1, 2]),
})


@FUZZ
@given(seed=st.integers(0, 2 ** 32 - 1), size=st.sampled_from([(24, 18), (40, 30), (17, 13), (64, 8), (33, 47)]),
       kind=st.sampled_from(["wild", "tame", "random"]), options=certify_options)
def test_certified_pixels_stay_within_the_threshold_of_phong(seed, size, kind, options):
    scene = random_scene(seed, *size) if kind == "random" else wild_scene(seed, size, tame=kind == "tame")
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    assume((exact["triangle_id"] >= 0).any())
    result = adaptive_shading.render(scene, dict(options, certify=True))
    assert result["stats"]["certify"] is True
    assert worst_error(result, exact) <= certified_error_bound(result, scene, options)


SCENES = {
    "demo": lambda: procedural.demo_scene(320, 180),
    "four_light_sphere": lambda: paper_scenes.four_light_sphere(320, 240),
    "teapot": lambda: paper_scenes.teapot(320, 240),
    "cube_room": lambda: paper_scenes.cube_room(320, 240),
    "objects_4": lambda: paper_scenes.objects_scene(4, 320, 240),
    "sphere": sphere_scene,
    "spot_quads": spot_quads_scene,
    "random_triangles": random_triangles_scene,
}


@pytest.mark.parametrize("distance", [0, 8, 16])
@pytest.mark.parametrize("mode,span,threshold_on", [("adaptive_1d", "triangle", "final"),
                                                    ("adaptive_1d", "surface", "final"),
                                                    ("adaptive_1d", "surface", "per_light"),
                                                    ("adaptive_2d", "triangle", "final"),
                                                    ("adaptive_2d", "surface", "final"),
                                                    ("adaptive_2d", "surface", "per_light")])
@pytest.mark.parametrize("name", sorted(SCENES))
def test_certified_bound_on_the_procedural_scenes(name, mode, span, threshold_on, distance):
    scene = SCENES[name]()
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    for local_lighting in (False, True):
        options = {"mode": mode, "span": span, "threshold_on": threshold_on, "sample_distance": distance,
                   "threshold": 0.085, "local_lighting": local_lighting}
        result = adaptive_shading.render(scene, dict(options, certify=True))
        assert worst_error(result, exact) <= certified_error_bound(result, scene, options)


@pytest.mark.parametrize("threshold_on", ["final", "per_light"])
def test_certified_bound_over_many_small_triangles_in_a_segment(threshold_on):
    # Triangles of about two pixels: a 1D segment crosses many, which certification bounds together
    # from all their corners. The paper rule misses what lies between its samples here.
    scene = heightfield_scene()
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    options = {"mode": "adaptive_1d", "span": "surface", "threshold_on": threshold_on, "sample_distance": 16,
               "threshold": 0.085, "local_lighting": False}
    paper_rule = adaptive_shading.render(scene, options)
    assert worst_error(paper_rule, exact) > certified_error_bound(paper_rule, scene, options)
    result = adaptive_shading.render(scene, dict(options, certify=True))
    assert worst_error(result, exact) <= certified_error_bound(result, scene, options)


def test_certify_splits_count_what_the_threshold_test_passed():
    """certify only adds samples: the paper rule's samples stay, the extra ones are certify_splits, and with
    certify off none are counted."""
    scene = paper_scenes.four_light_sphere(320, 240)
    base = {"mode": "adaptive_1d", "span": "surface", "local_lighting": False}
    paper = adaptive_shading.render(scene, base)
    certified = adaptive_shading.render(scene, dict(base, certify=True))
    assert paper["stats"]["certify"] is False and paper["stats"]["certify_splits"] == 0
    splits = certified["stats"]["certify_splits"]
    assert splits > 0
    paper_sampled = (paper["sample_class"] >= 1) & (paper["sample_class"] <= 3)
    certified_sampled = (certified["sample_class"] >= 1) & (certified["sample_class"] <= 3)
    assert (certified_sampled | ~paper_sampled).all()
    # In 1D with threshold_on final, each split adds one adaptive sample; the halves it makes may then
    # fail the threshold test and add more.
    added = int(certified_sampled.sum() - paper_sampled.sum())
    assert 0 < splits <= added
    assert certified["stats"]["adaptive_samples"] - paper["stats"]["adaptive_samples"] == added


def test_certified_budget_searches_under_the_guarantee():
    scene = paper_scenes.four_light_sphere(320, 240)
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    options = {"mode": "adaptive_1d", "span": "surface", "budget": 6.0, "local_lighting": False}
    result = adaptive_shading.render(scene, dict(options, certify=True))
    stats = result["stats"]
    assert stats["budget_met"] and stats["cost_ratio"] == pytest.approx(6.0, rel=0.02)
    assert worst_error(result, exact) <= certified_error_bound(result, scene, options)


def test_a_highlight_between_two_samples_is_caught():
    """The paper rule's blind spot: a sharp highlight between two regular samples of equal colour. The
    threshold test passes the gap; certification refuses it."""
    quad, normals = procedural.quad_grid((-16, -4, -4), (32, 0, 0), (0, 8, 0))
    scene = {"triangles": quad, "normals": normals, "material": np.zeros(len(quad), np.int32),
             "materials": [{"diffuse": (0.3, 0.3, 0.3), "specular": (1, 1, 1), "shininess": 300.0}],
             # Mirrored in the quad, the light shows at pixel (row 8, column 72): between grid points.
             "lights": [{"type": "point", "position": (3.7, 3.3, -1.0), "diffuse": (0.5, 0.5, 0.5)}],
             "camera": procedural.camera((0, 0, 0), (0, 0, -1), 128, 32, fov=90), "ambient": (0, 0, 0)}
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    for mode in ("adaptive_1d", "adaptive_2d"):
        paper = adaptive_shading.render(scene, {"mode": mode, "local_lighting": False})
        certified = adaptive_shading.render(scene, {"mode": mode, "local_lighting": False, "certify": True})
        assert exact["image"][8, 72].min() == 1.0
        assert worst_error(paper, exact) > 0.5
        assert worst_error(certified, exact) <= 0.085 + FLOAT_SLACK


@pytest.mark.parametrize("orthographic", [False, True])
@pytest.mark.parametrize("mode,span", [("adaptive_1d", "surface"), ("adaptive_1d", "triangle"),
                                       ("adaptive_2d", "surface")])
def test_certified_bound_at_the_terminator_and_a_highlight_peak(mode, span, orthographic):
    # Large curved triangles, a light close to the surface and a tight highlight: the bound's N.L and
    # M.L ranges (from pairs and quadruples of the points' normals, views and light directions, less
    # loose than cones) meet negative cosines, fast-turning light directions and a peak inside a
    # triangle. The paper rule misses something here in 1D; certification must not, in any mode.
    scene = terminator_scene(orthographic=orthographic)
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    missed = False
    for threshold in (0.085, 4 / 255):
        for threshold_on in ("final", "per_light"):
            options = {"mode": mode, "span": span, "threshold": threshold, "threshold_on": threshold_on,
                       "sample_distance": 16, "local_lighting": False}
            paper_rule = adaptive_shading.render(scene, options)
            missed |= worst_error(paper_rule, exact) > certified_error_bound(paper_rule, scene, options)
            result = adaptive_shading.render(scene, dict(options, certify=True))
            assert worst_error(result, exact) <= certified_error_bound(result, scene, options)
    assert missed or mode == "adaptive_2d"
