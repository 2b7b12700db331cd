"""sample_distance 0 with certify (SPEC 4.1, "Without the regular grid"): no regular samples, the
certificate alone decides where to split; refused without certify. The guarantee itself is checked with
every other setting in test_certify.py, whose strategies draw sample_distance 0 too."""

import numpy as np
import pytest

import adaptive_shading
from blend_scenes import paper_scenes
from .scenes import sphere_scene, spot_quads_scene

REGULAR, EDGE = 2, 1


def test_no_grid_without_certify_is_refused_by_name():
    with pytest.raises(ValueError, match="settings.sample_distance.*certify"):
        adaptive_shading.render(sphere_scene(), {"mode": "adaptive_1d", "sample_distance": 0})


@pytest.mark.parametrize("span", ["triangle", "surface"])
@pytest.mark.parametrize("guard", [False, True])
def test_1d_samples_each_run_at_its_ends_and_where_the_certificate_splits(span, guard):
    scene = paper_scenes.four_light_sphere(320, 240)
    options = {"mode": "adaptive_1d", "span": span, "certify": True, "sample_distance": 0, "threshold": 0.085,
               "local_lighting": False, "highlight_guard": guard}
    result = adaptive_shading.render(scene, options)
    classes, stats = result["sample_class"], result["stats"]
    assert stats["sample_distance"] == 0 and stats["regular_samples"] == 0 and (classes == REGULAR).sum() == 0
    assert stats["guard_distance"] == 0
    assert (classes == EDGE).sum() == stats["edge_samples"] > 0 and stats["adaptive_samples"] > 0
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    covered = exact["triangle_id"] >= 0
    assert np.abs(result["image"] - exact["image"]).max(axis=-1)[covered].max() <= 0.085 + 1e-5


@pytest.mark.parametrize("span", ["triangle", "surface"])
def test_2d_starts_from_64_pixel_cells(span):
    """sample_distance 0 in 2D is the 64-pixel cell (its corners the same regular samples as
    sample_distance 64's) split by the certificate alone: where the threshold test would split a cell
    the certificate proves, no sample is taken, so it costs less, and stays within t."""
    scene = spot_quads_scene()
    with_grid = adaptive_shading.render(scene, {"mode": "adaptive_2d", "span": span, "certify": True,
                                                "sample_distance": 64, "local_lighting": False})
    without = adaptive_shading.render(scene, {"mode": "adaptive_2d", "span": span, "certify": True,
                                              "sample_distance": 0, "local_lighting": False})
    assert without["stats"]["sample_distance"] == 0
    assert np.array_equal(without["sample_class"] == REGULAR, with_grid["sample_class"] == REGULAR)
    assert np.array_equal(without["sample_class"] == EDGE, with_grid["sample_class"] == EDGE)
    assert without["stats"]["adaptive_samples"] < with_grid["stats"]["adaptive_samples"]
    assert without["stats"]["light_evaluations"] < with_grid["stats"]["light_evaluations"]
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    covered = exact["triangle_id"] >= 0
    assert np.abs(without["image"] - exact["image"]).max(axis=-1)[covered].max() <= 0.085 + 1e-5


def test_without_the_grid_the_smooth_sphere_costs_fewer_samples():
    """What the certificate proves, the grid only guessed: on a smooth sphere under four lights
    (surface spans, t = 0.085) the regular samples are mostly waste."""
    scene = paper_scenes.four_light_sphere(320, 240)
    costs = {}
    for distance in (16, 0):
        options = {"mode": "adaptive_1d", "span": "surface", "certify": True, "sample_distance": distance,
                   "threshold": 0.085, "local_lighting": False}
        costs[distance] = adaptive_shading.render(scene, options)["stats"]["light_evaluations"]
    assert costs[0] < costs[16]
