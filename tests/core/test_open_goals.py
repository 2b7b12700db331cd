"""Goals not reached yet, kept as strict expected failures so that reaching one shows: each test
states the goal and fails today (blend_scenes/certificate_goals.py reports them on every scene)."""

import pytest

import adaptive_shading


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="#33: 2D's edge samples (every boundary pixel) and quadtree splits cost more than 1D's runs")
def test_certified_2d_costs_no_more_than_1d_on_a_teapot():
    """#33's goal: the 2D certified cost ratio at least 1D's. Border and outside evaluations are gone
    (test_sampling_2d), but at 160 x 120 the teapot's 2D ratio is 1.03 against 1.16 in 1D (triangle
    spans, t = 0.085): half its covered pixels are edge samples in 2D, a third in 1D."""
    from blend_scenes import paper_scenes

    scene = paper_scenes.teapot(160, 120)
    for span in ("triangle", "surface"):
        for threshold in (0.085, 4 / 255):
            ratio = {mode: adaptive_shading.render(scene, {"mode": mode, "span": span, "sample_distance": 16,
                                                           "threshold": threshold, "local_lighting": False,
                                                           "certify": True})["stats"]["cost_ratio"]
                     for mode in ("adaptive_1d", "adaptive_2d")}
            assert ratio["adaptive_2d"] >= ratio["adaptive_1d"], (span, threshold, ratio)
