"""Issue goals on the smooth four-light sphere (640x480, D = 16, t = 0.085, surface spans, local lighting):
cost ratio >= 12, sampled <= 15 %, mean error <= 1/255, at most 0.5 % of pixels off by more than t."""

import pytest

import adaptive_shading
from addon.io.metrics import image_errors
from blend_scenes.paper_scenes import four_light_sphere


@pytest.mark.parametrize("mode", ["adaptive_1d", "adaptive_2d"])
def test_four_light_sphere_goals(mode):
    scene = four_light_sphere(640, 480)
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    result = adaptive_shading.render(scene, {"mode": mode, "sample_distance": 16, "threshold": 0.085,
                                             "span": "surface", "local_lighting": True})
    stats = result["stats"]
    errors = image_errors(result["image"], exact["image"], exact["triangle_id"] >= 0, 0.085)
    assert stats["cost_ratio"] >= 12
    assert stats["sampled_fraction"] <= 0.15
    assert errors["mean_error"] <= 1 / 255
    assert errors["over_threshold"] <= 0.005
