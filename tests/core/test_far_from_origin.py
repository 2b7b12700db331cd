"""Camera-relative shading and conservative culls (SPEC 2, 5): a scene's image and certified cost do
not depend on where it sits in the world, certify keeps its bound at any offset and scale the input
accepts, and local light analysis's culls hold for the float32 points the shading evaluates, which
may lie a float step off the exact triangle."""

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import adaptive_shading
from blend_scenes import paper_scenes, procedural
from .random_scenes import random_scene
from .reference import interior_mask, render_reference
from .scenes import placed, pulled_back, translated
from .test_certify import certified_error_bound, worst_error

PROPERTY = settings(max_examples=25, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
MANY = settings(PROPERTY, max_examples=120)  # about 10 ms an example
OFF_AXIS = np.array([0.6, -0.48, 0.64])  # a unit direction off every axis


def render(scene, **options):
    return adaptive_shading.render(scene, options)


@pytest.fixture(scope="module")
def sphere():
    return paper_scenes.four_light_sphere(160, 120)


@pytest.mark.parametrize("mode,span", [("phong", "triangle"), ("adaptive_1d", "surface"), ("adaptive_1d", "triangle"),
                                       ("adaptive_2d", "surface"), ("adaptive_2d", "triangle")])
def test_the_same_scene_far_from_the_origin_costs_and_looks_the_same(sphere, mode, span):
    options = {"mode": mode, "span": span, "certify": mode != "phong", "threshold": 0.085}
    at_origin = render(sphere, **options)
    for offset in (1e4, 1e6):
        far = render(translated(sphere, offset * OFF_AXIS), **options)
        assert np.array_equal(far["triangle_id"], at_origin["triangle_id"])
        assert np.abs(far["image"] - at_origin["image"]).max() <= 1e-5
        evaluations, origin_evaluations = far["stats"]["light_evaluations"], at_origin["stats"]["light_evaluations"]
        assert abs(evaluations / origin_evaluations - 1) <= 0.05, (offset, evaluations, origin_evaluations)
        assert far["stats"]["cost_ratio"] >= 0.95 * at_origin["stats"]["cost_ratio"]


def test_shadows_far_from_the_origin_cost_and_look_the_same():
    from .scenes import shadow_scene

    scene = shadow_scene("point", 96, 72)
    options = {"mode": "adaptive_1d", "span": "surface", "certify": True}
    at_origin = render(scene, **options)
    far = render(translated(scene, 1e6 * OFF_AXIS), **options)
    assert at_origin["stats"]["shadow_rays_blocked"] > 0
    assert np.abs(far["image"] - at_origin["image"]).max() <= 1e-5
    assert abs(far["stats"]["light_evaluations"] / at_origin["stats"]["light_evaluations"] - 1) <= 0.05


# ---- Any offset, any scale: certify's bound, and per-pixel Phong against the float64 reference.

modes = st.sampled_from([{"mode": "phong"},
                         {"mode": "adaptive_1d", "certify": True},
                         {"mode": "adaptive_2d", "certify": True},
                         {"mode": "adaptive_1d", "certify": True, "threshold_on": "per_light"},
                         {"mode": "adaptive_2d", "certify": True, "threshold_on": "per_light"}])


@MANY
@given(seed=st.integers(0, 2 ** 32 - 1), offset=st.sampled_from([1e3, 1e4, 1e5, 1e6, 1e7]),
       relative_size=st.sampled_from([1e-3, 1e-4, 1e-5, 1e-6]), mode=modes,
       span=st.sampled_from(["surface", "triangle"]), threshold=st.sampled_from([0.085, 4 / 255]),
       local_lighting=st.booleans())
def test_certify_holds_at_any_offset_and_scale(seed, offset, relative_size, mode, span, threshold, local_lighting):
    """A random scene of about unit size, scaled to relative_size x offset and moved offset away."""
    rng = np.random.default_rng(seed)
    direction = rng.normal(size=3)
    scene = placed(random_scene(seed, 40, 30), offset * relative_size, offset * direction / np.linalg.norm(direction))
    exact = render(scene, mode="phong", local_lighting=False)
    assume((exact["triangle_id"] >= 0).sum() >= 20)
    options = dict(mode, span=span, threshold=threshold, local_lighting=local_lighting)
    result = render(scene, **options)
    bound = certified_error_bound(result, scene, options) if mode["mode"] != "phong" else 1e-5 + (
        len(scene["lights"]) / 512 if local_lighting else 0.0)
    assert worst_error(result, exact) <= bound


@PROPERTY
@given(seed=st.integers(0, 2 ** 32 - 1), offset=st.sampled_from([0.0, 1e4, 1e6, 1e7]),
       relative_size=st.sampled_from([1e-3, 1e-4, 1e-5, 1e-6]))
def test_phong_far_from_the_origin_matches_the_float64_reference(seed, offset, relative_size):
    rng = np.random.default_rng(seed)
    direction = rng.normal(size=3)
    scale = offset * relative_size if offset else 1.0
    scene = placed(random_scene(seed, 40, 30), scale, offset * direction / np.linalg.norm(direction))
    result = render(scene, mode="phong", local_lighting=False)
    ref_ids, ref_image, stable = render_reference(scene)
    compared = interior_mask(ref_ids) & stable & (result["triangle_id"] == ref_ids)
    assume(compared.sum() >= 20)
    error = np.abs(result["image"].astype(np.float64) - ref_image).max(axis=-1)[compared]
    assert error.max() <= 2e-3, f"{error.max():.3e} over {compared.sum()} pixels"


# ---- Conservative culls: a light just across a cull's edge for the exact triangle, where float32's
# step at the triangle's distance from the camera is larger than the cull's own margin. The camera
# sits at the world's origin, so the float32 corners given are the camera-relative ones exactly.

def rotation_of(seed):
    q = np.random.default_rng(seed).normal(size=4)
    a, b, c, d = q / np.linalg.norm(q)
    return np.array([[a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c)],
                     [2 * (b * c + a * d), a * a - b * b + c * c - d * d, 2 * (c * d - a * b)],
                     [2 * (b * d - a * c), 2 * (c * d + a * b), a * a - b * b - c * c + d * d]])


def cull_edge_scene(kind: str, distance: float, seed: int, width=32, height=24):
    """An equilateral triangle facing the camera `distance` ahead, framed whole, turned by a random
    rotation (so that the float grid does not line up with it), with a light just across one cull's
    edge for the exact triangle:
    - "behind": a triangle of circumradius 0.5 under a point light 2 units above it, behind every
      corner plane by local lighting's margin and a tenth of a float step;
    - "spot": a triangle of circumradius 1.5 float steps (its shaded points snap to a handful of
      grid points, some outside its bounding sphere) under a spot 1.5 units in front, whose cone
      passes beside the bounding sphere by the cull's angular margin and 0.02 steps.
    Shaded points a float step off the triangle are not all on the culled side."""
    rotation = rotation_of(seed)
    step = float(np.spacing(np.float32(distance)))
    size = 0.5 if kind == "behind" else 1.5 * step
    angles = np.radians([90.0, 210.0, 330.0])
    local = np.stack([size * np.cos(angles), size * np.sin(angles), np.full(3, -distance)], -1)
    corners = (local @ rotation.T).astype(np.float32)
    normal = (rotation @ np.array([0.0, 0.0, 1.0])).astype(np.float32)
    c = corners.astype(np.float64)
    centroid = c.mean(0)
    n = normal.astype(np.float64) / np.linalg.norm(normal.astype(np.float64))
    if kind == "behind":
        up = rotation @ np.array([0.0, 1.0, 0.0])
        position = centroid + 2.0 * up
        for _ in range(4):  # place it so that the float32 position lies as far behind as wanted
            light = position.astype(np.float32).astype(np.float64)
            along = max(float(n @ (light - corner)) for corner in c)
            position = position + (-(1e-4 * 2.0 * 1.01 + 0.1 * step) - along) * n
        light = {"type": "point", "position": tuple(position.astype(np.float32).astype(np.float64)),
                 "diffuse": (60, 60, 60), "specular": (0, 0, 0)}
    else:
        position = (centroid + 1.5 * n).astype(np.float32).astype(np.float64)
        to_centre = centroid - position
        dist = np.linalg.norm(to_centre)
        radius = max(np.linalg.norm(corner - centroid) for corner in c) * (1 + 1e-6)
        beside = np.arcsin(radius / dist) + 1e-3 + 0.02 * step / dist
        sideways = rotation @ np.array([np.cos(seed), np.sin(seed), 0.0])  # the side the cone passes on
        sideways -= (sideways @ to_centre) / dist ** 2 * to_centre
        turn = np.radians(20.0) + beside
        axis = np.cos(turn) * to_centre / dist + np.sin(turn) * sideways / np.linalg.norm(sideways)
        light = {"type": "spot", "position": tuple(position), "direction": tuple(axis), "spot_cutoff": 20.0,
                 "diffuse": (1, 1, 1), "specular": (0, 0, 0)}
    # The view framing the triangle, a little wider than it, through an off-centre frustum.
    window = 1.2 * size
    target = rotation.T @ centroid  # camera space (the camera's axes are the rotation's)
    projection = np.zeros((4, 4))
    projection[0, 0] = distance / (window * width / height)
    projection[1, 1] = distance / window
    projection[0, 2] = projection[0, 0] * target[0] / distance
    projection[1, 2] = projection[1, 1] * target[1] / distance
    projection[2, 2], projection[2, 3], projection[3, 2] = -1.0, -0.2, -1.0
    view = np.eye(4)
    view[:3, :3] = rotation.T
    material = {"ambient": (0, 0, 0), "diffuse": (0.8, 0.8, 0.8), "specular": (0, 0, 0), "shininess": 10.0}
    return {"triangles": corners[None], "normals": np.broadcast_to(normal, (1, 3, 3)).copy(),
            "material": np.zeros(1, np.int32), "materials": [material], "lights": [light], "ambient": (0, 0, 0),
            "camera": {"world_to_camera": view, "projection": projection, "width": width, "height": height}}


@pytest.mark.parametrize("kind", ["behind", "spot"])
@pytest.mark.parametrize("distance", [1e5, 1e6, 4e6])
def test_culls_judge_the_points_the_shading_evaluates(kind, distance):
    """Per-pixel Phong with local lighting on stays within lights x cull_tolerance of the same frame
    without it, and certify (local lighting on) within t + lights x cull_tolerance, for several turns
    of the scene. Behind the surface, shaded points across the exact triangle's plane do show (the
    cull judging the exact triangle alone was 1.0 off here); the spot's grid points have not been
    seen across its cone's edge, and the test holds it to the bound all the same."""
    lit = 0
    for seed in range(6):
        scene = cull_edge_scene(kind, distance, seed)
        off = render(scene, mode="phong", local_lighting=False)
        assert (off["triangle_id"] >= 0).sum() > 80
        lit += int((off["image"].max(axis=-1) > 0.01).sum())
        on = render(scene, mode="phong")
        assert np.array_equal(on["triangle_id"], off["triangle_id"])
        assert np.abs(on["image"] - off["image"]).max() <= 1 / 512 + 1e-5, (seed, on["stats"]["culled"])
        for mode in ("adaptive_1d", "adaptive_2d"):
            options = {"mode": mode, "certify": True, "threshold": 0.085}
            certified = render(scene, **options)
            assert worst_error(certified, off) <= certified_error_bound(certified, scene, options), (seed, mode)
    if kind == "behind":
        assert lit > 0


def test_the_culls_still_cut_a_far_scene():
    """Conservative, not disabled: the spot quads far from the origin cull as many pairs as at it."""
    from .scenes import spot_quads_scene

    scene = spot_quads_scene(64, 48)
    at_origin = render(scene, mode="phong")["stats"]["culled"]
    far = render(translated(scene, 1e6 * OFF_AXIS), mode="phong")["stats"]["culled"]
    assert at_origin["outside_spot_cone"] > 0 and far == at_origin


def test_positions_beyond_float32_of_the_camera_are_refused_by_name():
    from .scenes import spot_quads_scene

    scene = spot_quads_scene(32, 24)
    far = np.asarray(scene["triangles"], np.float64)
    far[3, 1, 0] = 1e39
    with pytest.raises(ValueError, match=r"scene\.triangles: .*float32.*triangle 3, corner 1"):
        render(dict(scene, triangles=far))
    lights = [dict(scene["lights"][0], position=(0.0, -5e38, 0.0))] + scene["lights"][1:]
    with pytest.raises(ValueError, match=r"scene\.lights\[0\]\.position: .*float32"):
        render(dict(scene, lights=lights))
    # Far from the origin but near the camera is fine, in float64.
    assert (render(translated(scene, (1e10, 0, 0)), mode="phong")["triangle_id"] >= 0).any()


# ---- The attack's finds that shading in world coordinates let through (formerly known holes).

def test_the_spot_cone_cull_is_conservative_far_from_the_origin():
    """The attack's find (2026-12-24): one triangle 8e5 from the origin inside a spot's cone. Shaded in
    world coordinates, the float32 points lay a step (0.06) off the 0.04-unit triangle, local light
    analysis culled the spot ("outside_spot_cone") for the exact triangle, and per-pixel Phong with
    local lighting on was 0.516 off the same frame without it, against SPEC 5's allowance of
    cull_tolerance (1/512) per light. Camera-relative, the triangle is 6.7 units from the origin."""
    scene = {
        "triangles": np.array([[[56436.875, -130950.6484375, -798163.3125], [56436.9140625, -130950.6484375, -798163.25],
                                [56436.9140625, -130950.6484375, -798163.3125]]], np.float32),
        "normals": np.array([[[-0.10940772294998169, 0.9939476847648621, 0.009894249029457569],
                              [-0.12101812660694122, 0.9926485419273376, -0.0018720984226092696],
                              [-0.10991300642490387, 0.9939388036727905, -0.0021743271499872208]]], np.float32),
        "material": np.zeros(1, np.int32),
        "materials": [{"ambient": (0.2751, 0.1498, 0.0683), "diffuse": (0.6891, 0.9986, 0.7626),
                       "specular": (0.8861, 0.8257, 0.6314), "shininess": 50.0}],
        "lights": [{"type": "spot", "position": (56435.836253665904, -130949.49052757028, -798163.8739853858),
                    "direction": (2.1192000949951293, -1.1558558704053599, -0.23098089829583124),
                    "spot_cutoff": 30.0, "spot_exponent": 0.0, "attenuation": (1.0, 0.0, 0.0),
                    "diffuse": (0.9371, 0.4768, 0.6820), "specular": (0.6477, 0.5461, 0.9528)}],
        "ambient": (0.1844, 0.0479, 0.1774),
        "camera": {"world_to_camera": np.array([[0.9520852267837229, 0.0, -0.30583283169108405, -297838.5319934219],
                                                [-0.20258243652959734, 0.7491539048778078, -0.6306574214389806, -393832.5897101892],
                                                [0.22911586010121301, 0.6623959743282959, 0.7132583654214992, 643100.6266589082],
                                                [0, 0, 0, 1.0]]),
                   "projection": np.array([[1.4366806354354005, 0, 0, 0], [0, 2.155020953153101, 0, 0],
                                           [0, 0, -1.0017499093614588, -0.13909122001464128], [0, 0, -1.0, 0]]),
                   "width": 48, "height": 32},
    }
    off = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    on = adaptive_shading.render(scene, {"mode": "phong"})
    assert (off["triangle_id"] >= 0).any()
    assert np.abs(on["image"] - off["image"]).max() <= 1 / 512 + 1e-5


def sun_self_shadow_scene():
    """The attack's find (seed 1014699 of its random search): a low sun with shadows over a smooth
    rolling height field 1e4 from the origin, textured (tests/core/data/sun_self_shadow_1e4.*)."""
    import json
    from pathlib import Path

    data = Path(__file__).parent / "data"
    arrays = dict(np.load(data / "sun_self_shadow_1e4.npz"))
    described = json.loads((data / "sun_self_shadow_1e4.json").read_text())
    camera = {k: np.array(v) if isinstance(v, list) else v for k, v in described["camera"].items()}
    scene = {k: v for k, v in arrays.items() if k != "textures_0"}
    scene.update(described["rest"], camera=camera, textures=[arrays["textures_0"]])
    scene["materials"] = [dict(m, diffuse_texture=dict(m["diffuse_texture"])) if m.get("diffuse_texture") else m
                          for m in scene["materials"]]
    scene["lights"] = [dict(light, diffuse=tuple(light["diffuse"]), specular=tuple(light["specular"]),
                            direction=tuple(light["direction"])) for light in scene["lights"]]
    return scene


def test_certified_shadows_of_a_sun_over_a_height_field_far_from_the_origin():
    """The attack's find: shaded in world coordinates, a pixel lit in per-pixel Phong was interpolated
    as shadowed between two shadowed neighbours on other triangles of its surface span, 0.088 off at
    t = 0.03, and the float64 NumPy reference (tests/core/reference.py) shaded it shadowed: Phong's
    own shadow ray leaked, from a shaded point rounded to float32 (about 1e-3 at 1e4, above the 6e-4
    band). Camera-relative, the points round to the camera's distance, and the ray no longer leaks."""
    scene = sun_self_shadow_scene()
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False, "threads": 1})
    result = adaptive_shading.render(scene, {"mode": "adaptive_1d", "span": "surface", "certify": True,
                                             "sample_distance": 0, "threshold": 0.03, "local_lighting": False,
                                             "threads": 1})
    covered = exact["triangle_id"] >= 0
    assert covered.any()
    assert np.abs(result["image"] - exact["image"]).max(axis=-1)[covered].max() <= 0.03 + 1e-5
