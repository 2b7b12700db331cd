"""Lights at the edges of float32 (#33): |L - P|^2 overflows float beyond about 1.8e19, and with
attenuation (1, 0, 0) 1 / (1 + 0 * inf) was NaN, which blackened per-pixel Phong, whitened a per-light
channel and slipped past certify. Such distances are now formed in double, on every instruction set,
so a point light far away with constant attenuation lights as a sun from its direction."""

import numpy as np
import pytest

import adaptive_shading
from .scenes import sphere_scene

FLOAT_SLACK = 1e-5
MODES = [("phong", {}), ("adaptive_1d", {"certify": True}), ("adaptive_2d", {"certify": True}),
         ("adaptive_1d", {"certify": True, "threshold_on": "per_light"}),
         ("adaptive_2d", {"certify": True, "threshold_on": "per_light", "span": "surface"})]


def with_second_light(light):
    scene = sphere_scene()
    return dict(scene, lights=[dict(scene["lights"][0]), light])


def grey(**light):
    return {"diffuse": (0.5, 0.5, 0.5), "specular": (0.5, 0.5, 0.5), **light}


@pytest.mark.parametrize("distance", [1.9e19, 1e30, 3e38])
@pytest.mark.parametrize("isa", adaptive_shading.instruction_sets())
def test_a_far_point_light_with_constant_attenuation_is_a_sun(distance, isa):
    far = with_second_light(grey(type="point", position=(distance, 0.0, 0.0), attenuation=(1.0, 0.0, 0.0)))
    sun = with_second_light(grey(type="sun", direction=(-1.0, 0.0, 0.0)))
    exact = adaptive_shading.render(sun, {"mode": "phong", "local_lighting": False, "instruction_set": isa})
    covered = exact["triangle_id"] >= 0
    for mode, extra in MODES:
        for local_lighting in (False, True):
            options = {"mode": mode, "local_lighting": local_lighting, "instruction_set": isa, **extra}
            image = adaptive_shading.render(far, options)["image"]
            assert np.isfinite(image).all()
            bound = (0.0 if mode == "phong" else 0.085) + FLOAT_SLACK
            if local_lighting:
                bound += 2 / 512  # lights x cull_tolerance (SPEC 5)
            assert np.abs(image - exact["image"]).max(axis=-1)[covered].max() <= bound + 1e-6, (mode, extra)


@pytest.mark.parametrize("isa", adaptive_shading.instruction_sets())
def test_a_far_light_with_quadratic_attenuation_adds_nothing(isa):
    far = with_second_light(grey(type="point", position=(0.0, 1e30, 0.0), attenuation=(0.0, 0.0, 1.0)))
    alone = dict(far, lights=far["lights"][:1])
    for mode, extra in MODES[:3]:
        options = {"mode": mode, "local_lighting": False, "instruction_set": isa, **extra}
        assert np.array_equal(adaptive_shading.render(far, options)["image"],
                              adaptive_shading.render(alone, options)["image"])


def floor_scene(light):
    tri = np.array([[[-4, 0, 4], [4, 0, 4], [4, 0, -4]], [[-4, 0, 4], [4, 0, -4], [-4, 0, -4]]], np.float32)
    up = np.zeros_like(tri)
    up[..., 1] = 1
    f = 1 / np.tan(np.radians(25))
    projection = np.array([[f / (4 / 3), 0, 0, 0], [0, f, 0, 0], [0, 0, -1.002, -0.2002], [0, 0, -1, 0]])
    world_to_camera = np.array([[1, 0, 0, 0], [0, 0.8, -0.6, 0], [0, 0.6, 0.8, -5], [0, 0, 0, 1]], float)
    return {"triangles": tri, "normals": up, "material": np.zeros(2, np.int32),
            "materials": [{"diffuse": (0.8, 0.8, 0.8), "specular": (0.5, 0.5, 0.5), "shininess": 20.0}],
            "camera": {"world_to_camera": world_to_camera, "projection": projection, "width": 64, "height": 48},
            "lights": [light]}


@pytest.mark.parametrize("kind", ["sun", "spot"])
@pytest.mark.parametrize("scale", [1e-30, 1e-20, 1e20, 1e30, 3e38])
def test_a_direction_lights_the_same_at_any_finite_length(kind, scale):
    """A sun's or spot's direction is normalised (SPEC 3): at 1e20 and beyond its squares overflowed
    float (found by an attack on the certificate: 0.96 off), and 1e-30 was refused as the zero vector."""
    def light(s):
        extra = {"position": (-0.3, 2.0, -0.2), "spot_cutoff": 60.0} if kind == "spot" else {}
        return {"type": kind, "direction": (0.3 * s, -1.0 * s, 0.2 * s), "diffuse": (1, 1, 1), "specular": (1, 1, 1),
                **extra}
    unit = adaptive_shading.render(floor_scene(light(1.0)), {"mode": "phong"})["image"]
    scaled = adaptive_shading.render(floor_scene(light(scale)), {"mode": "phong"})["image"]
    assert unit.max() > 0.1 and np.abs(scaled - unit).max() <= 1e-5
