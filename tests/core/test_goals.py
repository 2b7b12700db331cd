"""The local-lighting issue's quality goals (D = 16, t = 0.085, local lighting on, 640x480), on the goal
sphere and on a held-out one that was never tuned for them, every variant on its own: mean error
<= 1/255 and at most 0.5 % of pixels off by more than t in every variant; with surface spans also cost
ratio >= 12 and sampled <= 15 %. `blend_scenes/goals.py` reports these and the paper's own figures
(met or missed) for the README."""

import pytest

import adaptive_shading
from addon.io.metrics import image_errors
from bench.scenes import sphere
from blend_scenes.paper_scenes import four_light_sphere

SCENES = {"goal_sphere": lambda: four_light_sphere(640, 480), "held_out_sphere": lambda: sphere(4, 640, 480)}


@pytest.mark.parametrize("span", ["triangle", "surface"])
@pytest.mark.parametrize("mode", ["adaptive_1d", "adaptive_2d"])
@pytest.mark.parametrize("name", sorted(SCENES))
def test_quality_goals_per_variant(name, mode, span):
    scene = SCENES[name]()
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    result = adaptive_shading.render(scene, {"mode": mode, "sample_distance": 16, "threshold": 0.085,
                                             "span": span, "local_lighting": True})
    stats = result["stats"]
    errors = image_errors(result["image"], exact["image"], exact["triangle_id"] >= 0, 0.085)
    assert errors["mean_error"] <= 1 / 255
    assert errors["over_threshold"] <= 0.005
    if span == "surface":
        assert stats["cost_ratio"] >= 12
        assert stats["sampled_fraction"] <= 0.15
