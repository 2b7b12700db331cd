"""The highlight guard (paper 2.1.1) and the frame budget (paper 2)."""

import numpy as np
import pytest

import adaptive_shading
from blend_scenes import procedural
from .scenes import random_triangles_scene, sphere_scene, spot_quads_scene

WIDTH, HEIGHT = 64, 16


def tiny_highlight_scene(column=24):
    """A flat plane under an orthographic camera (one world unit a pixel) and a light straight above the
    centre of pixel `column` on every row: a sharp highlight about 3 pixels wide, centred between the
    regular samples at 16 and 32."""
    to_world = lambda px: px - WIDTH / 2
    quad, n = procedural.quad_grid((-100, -50, 0), (200, 0, 0), (0, 100, 0), 1, 1)
    height = 50.0
    light = {"type": "point", "position": (to_world(column + 0.5), 0.0, height), "diffuse": (0, 0, 0),
             "specular": (1, 1, 1)}
    return {"triangles": quad, "normals": n, "material": np.zeros(2, np.int32),
            "materials": [{"ambient": (0, 0, 0), "diffuse": (0, 0, 0), "specular": (1, 1, 1), "shininess": 1100.0}],
            "lights": [light], "ambient": (0, 0, 0),
            "camera": procedural.camera((0, 0, 10), (0, 0, 0), WIDTH, HEIGHT, ortho_half_height=HEIGHT / 2)}


@pytest.mark.parametrize("mode", ["adaptive_1d", "adaptive_2d"])
def test_guard_finds_a_small_highlight_that_regular_samples_miss(mode):
    scene = tiny_highlight_scene()
    exact = adaptive_shading.render(scene, {"mode": "phong"})["image"]
    assert exact[8, 24, 0] > 0.9 and exact[8, 16, 0] < 0.01 and exact[8, 32, 0] < 0.01

    plain = adaptive_shading.render(scene, {"mode": mode, "sample_distance": 16})
    missed = np.abs(plain["image"] - exact).max()
    assert missed > 0.5, "without the guard the highlight between two regular samples is lost"

    guarded = adaptive_shading.render(scene, {"mode": mode, "sample_distance": 16, "highlight_guard": True})
    stats = guarded["stats"]
    assert stats["guarded_triangles"] == 2 and stats["guard_distance"] == 4
    assert np.abs(guarded["image"] - exact).max() < 0.085
    assert stats["cost_ratio"] > 2


def test_guard_leaves_triangles_without_a_possible_highlight_alone():
    scene = tiny_highlight_scene()
    scene["lights"][0]["position"] = (0.0, 0.0, -5.0)  # below the plane: no highlight on it
    stats = adaptive_shading.render(scene, {"highlight_guard": True})["stats"]
    assert stats["guarded_triangles"] == 0


BUDGET_SCENES = {"sphere": lambda: sphere_scene(320, 240, 48, 24),
                 "spot_quads": lambda: spot_quads_scene(320, 240),
                 "random": lambda: random_triangles_scene(count=40, width=320, height=240)}


@pytest.mark.parametrize("mode", ["adaptive_1d", "adaptive_2d"])
@pytest.mark.parametrize("name", sorted(BUDGET_SCENES))
def test_budget_lands_within_two_percent(name, mode):
    scene = BUDGET_SCENES[name]()
    cheapest = adaptive_shading.render(scene, {"mode": mode, "threshold": 1.0})["stats"]["cost_ratio"]
    dearest = adaptive_shading.render(scene, {"mode": mode, "threshold": 0.0})["stats"]["cost_ratio"]
    assert cheapest > 1.2 * dearest
    for target in (dearest + 0.3 * (cheapest - dearest), dearest + 0.8 * (cheapest - dearest)):
        result = adaptive_shading.render(scene, {"mode": mode, "budget": target})
        stats = result["stats"]
        assert stats["cost_ratio"] == pytest.approx(target, rel=0.02), stats["threshold"]
        assert stats["budget_met"] and stats["budget"] == target
        # The frame is exactly the frame rendered at the chosen threshold.
        again = adaptive_shading.render(scene, {"mode": mode, "threshold": stats["threshold"]})
        assert np.array_equal(again["image"], result["image"])
        assert again["stats"]["light_evaluations"] == stats["light_evaluations"]


def test_unreachable_budget_takes_the_nearest_threshold_and_says_so():
    scene = sphere_scene(160, 120)
    cheapest = adaptive_shading.render(scene, {"threshold": 1.0})["stats"]["cost_ratio"]
    stats = adaptive_shading.render(scene, {"budget": 100 * cheapest})["stats"]
    assert not stats["budget_met"]
    assert stats["cost_ratio"] == pytest.approx(cheapest)
