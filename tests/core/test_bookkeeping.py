"""Stats against the images they describe (SPEC 7), in every mode."""

import numpy as np
import pytest

import adaptive_shading
from .scenes import random_triangles_scene, sphere_scene, spot_quads_scene

REQUIRED_KEYS = {"width", "height", "triangles", "lights", "covered_pixels", "edge_samples", "regular_samples",
                 "adaptive_samples", "interpolated_pixels", "sampled_fraction", "light_evaluations",
                 "phong_light_evaluations", "cost_ratio", "diffuse_evaluations", "specular_evaluations", "time_ms"}
TIME_KEYS = {"setup", "visibility", "lighting", "interpolation", "total"}

SETTINGS = [
    {"mode": "phong"},
    {"mode": "phong", "local_lighting": False},
    {"mode": "adaptive_1d"},
    {"mode": "adaptive_1d", "local_lighting": False},
    {"mode": "adaptive_1d", "threshold_on": "per_light"},
    {"mode": "adaptive_1d", "threshold_on": "per_light", "local_lighting": False, "sample_distance": 8},
]


@pytest.mark.parametrize("settings", SETTINGS, ids=lambda s: "-".join(f"{k}={v}" for k, v in s.items()))
@pytest.mark.parametrize("make_scene", [sphere_scene, spot_quads_scene, random_triangles_scene])
def test_stats_agree_with_images(make_scene, settings):
    scene = make_scene()
    result = adaptive_shading.render(scene, settings)
    stats, classes, ids, image = result["stats"], result["sample_class"], result["triangle_id"], result["image"]
    assert REQUIRED_KEYS <= stats.keys() and TIME_KEYS <= stats["time_ms"].keys()
    h, w = ids.shape
    assert (stats["width"], stats["height"]) == (w, h) and image.shape == (h, w, 3)
    assert image.dtype == np.float32 and classes.dtype == np.uint8 and ids.dtype == np.int32
    assert stats["triangles"] == len(scene["triangles"]) and stats["lights"] == len(scene["lights"])

    covered = ids >= 0
    assert stats["covered_pixels"] == covered.sum()
    assert np.array_equal(classes == 0, ~covered)
    assert (image[~covered] == 0).all() and (image >= 0).all() and (image <= 1).all()
    counts = {code: int((classes == code).sum()) for code in range(1, 5)}
    assert stats["edge_samples"] == counts[1]
    assert stats["regular_samples"] == counts[2]
    assert stats["adaptive_samples"] == counts[3]
    assert stats["interpolated_pixels"] == counts[4]
    assert sum(counts.values()) == stats["covered_pixels"]
    samples = counts[1] + counts[2] + counts[3]
    assert stats["sampled_fraction"] == pytest.approx(samples / stats["covered_pixels"])

    lights = stats["lights"]
    assert stats["phong_light_evaluations"] == stats["covered_pixels"] * lights
    assert stats["cost_ratio"] == pytest.approx(stats["phong_light_evaluations"] / stats["light_evaluations"])
    assert sum(stats["light_evaluations_per_light"]) == stats["light_evaluations"]
    assert stats["diffuse_evaluations"] <= stats["light_evaluations"]
    assert stats["specular_evaluations"] <= stats["light_evaluations"]

    if settings["mode"] == "phong":
        assert counts[2] == stats["covered_pixels"] and stats["sampled_fraction"] == 1.0
    per_light = settings.get("threshold_on") == "per_light"
    if settings.get("local_lighting") is False:
        # Every (sample, light) pair is lit with every component.
        expected = ((counts[1] + counts[2]) * lights + stats["adaptive_light_samples"]) if per_light else samples * lights
        assert stats["light_evaluations"] == expected
        assert stats["diffuse_evaluations"] == stats["specular_evaluations"] == expected
    else:
        assert stats["light_evaluations"] <= (samples * lights if not per_light else
                                              (counts[1] + counts[2]) * lights + stats["adaptive_light_samples"])
    if per_light:
        assert stats["adaptive_light_samples"] >= counts[3]
    else:
        assert stats["adaptive_light_samples"] == 0
    t = stats["time_ms"]
    assert all(v >= 0 for v in t.values())
    assert t["total"] >= t["visibility"]


def test_empty_scene_renders_background():
    scene = sphere_scene()
    scene.update(triangles=np.zeros((0, 3, 3), np.float32), normals=np.zeros((0, 3, 3), np.float32),
                 material=np.zeros(0, np.int32))
    result = adaptive_shading.render(scene)
    assert (result["triangle_id"] == -1).all() and (result["image"] == 0).all()
    stats = result["stats"]
    assert stats["covered_pixels"] == 0 and stats["sampled_fraction"] == 0.0 and stats["cost_ratio"] == 1.0


def test_no_lights_costs_nothing_and_shows_the_light_independent_terms():
    scene = dict(sphere_scene(), lights=[])
    result = adaptive_shading.render(scene)
    stats = result["stats"]
    assert stats["light_evaluations"] == 0 and stats["phong_light_evaluations"] == 0 and stats["cost_ratio"] == 1.0
    m = scene["materials"][0]
    base = np.array(m["emission"]) + np.array(m["ambient"]) * np.array(scene["ambient"])
    covered = result["triangle_id"] >= 0
    assert np.allclose(result["image"][covered], base, atol=1e-7)
