"""Local light analysis (SPEC 5; paper 2.2): exact culls change nothing, tolerance culls at most
cull_tolerance per light, and the stats count what was culled and evaluated."""

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import adaptive_shading
from blend_scenes import paper_scenes, procedural
from .random_scenes import random_scene
from .scenes import sphere_scene, spot_quads_scene

PROPERTY = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def phong(scene, **extra):
    return adaptive_shading.render(scene, {"mode": "phong", **extra})


@PROPERTY
@given(seed=st.integers(0, 2 ** 32 - 1), tolerance=st.sampled_from([1 / 512, 1 / 64, 0.02, 0.1]),
       lights=st.integers(1, 5))
def test_tolerance_culls_move_no_pixel_by_more_than_lights_times_tolerance(seed, tolerance, lights):
    scene = random_scene(seed, lights=lights)
    off = phong(scene, local_lighting=False)
    on = phong(scene, local_lighting=True, cull_tolerance=tolerance)
    assert (off["triangle_id"] >= 0).any()  # something to compare
    assert np.array_equal(on["triangle_id"], off["triangle_id"])
    bound = lights * tolerance
    assert np.abs(on["image"] - off["image"]).max() <= bound + 1e-5


@PROPERTY
@given(seed=st.integers(0, 2 ** 32 - 1))
def test_exact_culls_change_nothing_bit_for_bit(seed):
    # With cull_tolerance = 0 only the exact culls remain: lights outside a spot cone, lights behind
    # every corner plane, zero colour products, and reflections turned more than 90 degrees away.
    scene = random_scene(seed, lights=4)
    off = phong(scene, local_lighting=False)
    exact = phong(scene, local_lighting=True, cull_tolerance=0.0)
    assert (off["triangle_id"] >= 0).any()
    assert np.array_equal(exact["image"], off["image"])
    assert exact["stats"]["culled"]["attenuation"] == 0


def test_exact_culls_do_happen_and_cut_evaluations():
    scene = spot_quads_scene(160, 120)
    off = phong(scene, local_lighting=False)["stats"]
    exact = phong(scene, cull_tolerance=0.0)
    stats = exact["stats"]
    assert stats["culled"]["outside_spot_cone"] > 0
    assert stats["light_evaluations"] < off["light_evaluations"]
    assert np.array_equal(exact["image"], phong(scene, local_lighting=False)["image"])


def test_back_side_lights_lose_diffuse_and_specular():
    quad, n = procedural.quad_grid((-1, -1, -3), (2, 0, 0), (0, 2, 0), 2, 2)
    cam = procedural.camera((0, 0, 0), (0, 0, -3), 32, 32)
    behind = {"type": "point", "position": (0, 0, -6), "ambient": (0.1, 0.1, 0.1)}
    scene = {"triangles": quad, "normals": n, "material": np.zeros(len(quad), np.int32),
             "materials": [{"specular": (1, 1, 1), "shininess": 10}], "lights": [behind], "camera": cam}
    result = phong(scene)
    stats = result["stats"]
    assert stats["culled"]["behind_surface"] == len(quad)
    # The light's ambient term is still lit; its diffuse and specular never are.
    assert stats["light_evaluations"] == stats["covered_pixels"]
    assert stats["diffuse_evaluations"] == stats["specular_evaluations"] == 0
    assert np.array_equal(result["image"], phong(scene, local_lighting=False)["image"])


def test_attenuation_sphere_drops_far_lights():
    scene = sphere_scene(96, 72)
    far = {"type": "point", "position": (0, 0, 40), "attenuation": (1, 0, 2.0), "specular": (1, 1, 1)}
    scene["lights"] = scene["lights"] + [far]
    stats = phong(scene)["stats"]
    # Only triangles that show are analysed; the far light is culled on every one of them.
    assert 0 < stats["visible_triangles"] < stats["triangles"]
    assert stats["culled"]["attenuation"] >= stats["visible_triangles"]
    assert stats["light_evaluations_per_light"][-1] == 0


def test_specular_cone_drops_highlights_that_cannot_reach_a_triangle():
    stats = phong(sphere_scene(160, 120, 48, 24))["stats"]
    assert stats["culled"]["specular_cone"] > 0
    assert stats["specular_evaluations"] < stats["diffuse_evaluations"]
    assert stats["all_components_fraction"] < 1.0


def test_all_components_fraction_counts_pixels_that_lost_nothing():
    # The paper's "only 6 % of the pixels had to be calculated with all components turned on".
    scene = paper_scenes.objects_scene(2, 160, 120)
    stats = phong(scene)["stats"]
    assert 0.0 < stats["all_components_fraction"] < 1.0
    assert phong(scene, local_lighting=False)["stats"]["all_components_fraction"] == 1.0


def test_local_lighting_off_evaluates_everything():
    stats = phong(sphere_scene(), local_lighting=False)["stats"]
    assert all(v == 0 for v in stats["culled"].values())
    assert stats["light_evaluations"] == stats["phong_light_evaluations"]
    assert stats["diffuse_evaluations"] == stats["specular_evaluations"] == stats["light_evaluations"]
    assert stats["all_components_fraction"] == 1.0


@pytest.mark.parametrize("mode", ["adaptive_1d", "adaptive_2d"])
def test_adaptive_modes_spend_only_on_lights_left_on(mode):
    scene = spot_quads_scene(160, 120)
    on = adaptive_shading.render(scene, {"mode": mode})["stats"]
    off = adaptive_shading.render(scene, {"mode": mode, "local_lighting": False})["stats"]
    assert on["light_evaluations"] < off["light_evaluations"]
    assert on["cost_ratio"] > off["cost_ratio"]


@pytest.mark.parametrize("attenuation", [(1.0, 6.0, 0.0), (0.5, 0.0, 0.8), (0.2, 0.6, 0.3)])
def test_the_attenuation_cull_radius_leaves_at_most_the_tolerance(attenuation):
    # A wall facing the light at 3/4 of the radius where att * the light's whole contribution falls
    # to the tolerance (solved here on its own): there the light still gives more than the
    # tolerance, so a radius too small drops it and moves pixels by more than the tolerance.
    tolerance, whole = 0.02, 0.9 + 0.5 * 0.3  # kd * Ld + ks * Ls: N.L and M.L near 1 on the wall
    k0, k1, k2 = attenuation
    radius = max(np.roots([k2, k1, k0 - whole / tolerance]).real)
    distance = 0.75 * radius
    wall = procedural.quad_grid((-3, -3, -distance), (6, 0, 0), (0, 6, 0), 12, 12)
    light = {"type": "point", "position": (0.0, 0.0, 0.0), "attenuation": attenuation,
             "diffuse": (1.0, 1.0, 1.0), "specular": (0.5, 0.5, 0.5)}
    scene = procedural.assemble([(*wall, 0)], [{"ambient": (0, 0, 0), "diffuse": (0.9, 0.9, 0.9),
                                                "specular": (0.3, 0.3, 0.3), "shininess": 4.0}],
                                [light], procedural.camera((0, 0, 0.5), (0, 0, -distance), 64, 64, fov=60))
    off = phong(scene, local_lighting=False)
    on = phong(scene, local_lighting=True, cull_tolerance=tolerance)
    lit = off["image"][off["triangle_id"] >= 0].max(axis=-1)
    assert (lit > 1.2 * tolerance).sum() > 100, "the wall should lie inside the radius"
    assert np.abs(on["image"] - off["image"]).max() <= tolerance + 1e-5
