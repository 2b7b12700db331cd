"""Per-light mode with many lights (SPEC 4.1): each light is certified to its share of t on each
triangle, half split evenly and half by how much the light can vary there, so the shares add up to t
at every pixel and the guarantee holds on the final colour, while a light that barely varies on a
triangle leaves its share to those that do."""

import numpy as np
import pytest

import adaptive_shading
from .scenes import sphere_scene


def many_lights_sphere(count, width=192, height=144):
    """The demo sphere under `count` coloured points on a ring around and above it, each 1/count as
    bright as one full light, with a few much brighter ones: a frame whose lights vary unevenly."""
    scene = sphere_scene(width, height, 48, 24)
    rng = np.random.default_rng(7)
    lights = []
    for k in range(count):
        angle = 2 * np.pi * k / count
        position = (4 * np.cos(angle), 1.5 + rng.uniform(0, 2), 4 * np.sin(angle))
        strength = (6.0 if k % 8 == 0 else 1.0) * 8 / count
        colour = tuple(float(c) for c in strength * rng.uniform(0.4, 1.0, 3))
        lights.append({"type": "point", "position": position, "diffuse": colour, "specular": colour,
                       "attenuation": (1.0, 0.0, 0.02)})
    return dict(scene, lights=lights)


@pytest.mark.parametrize("mode", ["adaptive_1d", "adaptive_2d"])
@pytest.mark.parametrize("threshold", [0.085, 4 / 255])
def test_many_lights_stay_within_t_on_the_final_colour(mode, threshold):
    scene = many_lights_sphere(48)
    settings = {"mode": mode, "span": "surface", "threshold_on": "per_light", "certify": True,
                "threshold": threshold, "local_lighting": False}
    result = adaptive_shading.render(scene, settings)
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    covered = exact["triangle_id"] >= 0
    assert covered.sum() > 5000
    assert np.abs(result["image"] - exact["image"]).max(axis=-1)[covered].max() <= threshold + 1e-5


def test_64_lights_certified_cost_at_most_twice_the_paper_rules_in_1d():
    """An even split (t / 64 for each light) took 2.27x the paper rule's evaluations here (2D: 5.5x)."""
    scene = many_lights_sphere(64)
    base = {"mode": "adaptive_1d", "span": "surface", "threshold_on": "per_light", "local_lighting": False}
    paper = adaptive_shading.render(scene, base)["stats"]["light_evaluations"]
    certified = adaptive_shading.render(scene, dict(base, certify=True))["stats"]["light_evaluations"]
    assert certified <= 2.0 * paper, (certified, paper)
