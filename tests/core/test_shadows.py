"""Shadows (SPEC 13): per-pixel Phong against the independent NumPy ray caster's shadow segments,
the stats, the cache, bad input, bytes unchanged without shadows, and certify's guarantee with
shadow edges in every mode and span."""

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import adaptive_shading
from blend_scenes import procedural
from . import reference
from .reference import interior_mask
from .scenes import DULL, SHINY, assemble, shadow_scene

EXAMPLES = int(os.environ.get("ASS_SHADOW_EXAMPLES", "40"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much])
FLOAT_SLACK = 1e-5  # SPEC 4.1


def without_shadows(scene):
    out = dict(scene)
    out["lights"] = [{k: v for k, v in light.items() if k != "shadow"} for light in scene["lights"]]
    out.pop("casts_shadow", None)
    return out


def sphere_lit_from_the_side(width=160, height=120):
    """A closed smooth sphere, a point light level with its equator: the shadow terminator."""
    body = procedural.uv_sphere(1.0, 24, 12)
    lights = [{"type": "point", "position": (4.0, 0.3, 0.5), "diffuse": (1, 1, 1), "specular": (0.5, 0.5, 0.5),
               "shadow": True}]
    cam = procedural.camera((0.5, 0.4, 4.0), (0, 0, 0), width, height, fov=32)
    return assemble([(*body, 0)], [SHINY], lights, cam)


def open_mesh_from_behind(width=160, height=120):
    """An open half-cylinder seen from its open side: its inside shows, lit through the opening, and
    shadowed by the mesh where the light is behind it."""
    import math
    points, normals = [], []
    segments = 16
    tris, norms = [], []
    for k in range(segments):
        a0, a1 = math.pi * k / segments, math.pi * (k + 1) / segments
        p = [(math.cos(a), y, -math.sin(a)) for a in (a0, a1) for y in (-1.0, 1.0)]
        n = [(math.cos(a), 0.0, -math.sin(a)) for a in (a0, a1) for _ in (0, 1)]
        tris += [[p[0], p[2], p[3]], [p[0], p[3], p[1]]]
        norms += [[n[0], n[2], n[3]], [n[0], n[3], n[1]]]
    floor = procedural.quad_grid((-3, -1, 3), (6, 0, 0), (0, 0, -6), 2, 2)
    lights = [{"type": "point", "position": (1.5, 2.5, 2.0), "diffuse": (1, 1, 1), "specular": (0.3, 0.3, 0.3),
               "shadow": True}]
    cam = procedural.camera((0.2, 0.5, 4.0), (0, -0.2, 0), width, height, fov=50)
    return assemble([(np.array(tris), np.array(norms), 0, 0), (*floor, 1, 1)], [SHINY, DULL], lights, cam)


def shadow_on_beside_off():
    scene = shadow_scene("point")
    other = {"type": "point", "position": (-1.5, 2.5, 0.0), "diffuse": (0.4, 0.5, 0.6), "specular": (0.2, 0.2, 0.2)}
    scene["lights"] = scene["lights"] + [other]
    return scene


SCENES = {
    "point": lambda: shadow_scene("point"),
    "spot": lambda: shadow_scene("spot"),
    "sun": lambda: shadow_scene("sun"),
    "box_point": lambda: shadow_scene("point", occluder="box"),
    "shadow_on_beside_off": shadow_on_beside_off,
    "occluder_casts_no_shadow": lambda: shadow_scene("point", casts=False),
    "terminator": sphere_lit_from_the_side,
    "open_mesh_from_behind": open_mesh_from_behind,
    "contact_shadow": lambda: shadow_scene("point", occluder="box", touching=True),
}


@pytest.mark.parametrize("name", sorted(SCENES))
def test_phong_with_shadows_matches_the_reference(name):
    scene = SCENES[name]()
    ref_ids, bary = reference.cast_once(scene)  # five of the scenes share one geometry
    ref_image, robust = reference.shade(scene, ref_ids, bary)
    result = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    covered = ref_ids >= 0
    compared = interior_mask(ref_ids) & robust & (result["triangle_id"] == ref_ids)
    assert compared.sum() >= 0.3 * covered.sum(), f"only {compared.sum()} of {covered.sum()} covered pixels compared"
    error = np.abs(result["image"].astype(np.float64) - ref_image).max(axis=-1)
    assert error[compared].max() <= 2e-3, f"max error {error[compared].max():.2e}"
    stats = result["stats"]
    assert stats["shadow_rays"] > 0 and 0 <= stats["shadow_rays_blocked"] <= stats["shadow_rays"]
    assert stats["shadow_rays"] <= stats["covered_pixels"] * sum(bool(l.get("shadow")) for l in scene["lights"])
    assert stats["time_ms"]["shadows"] >= 0.0


@pytest.mark.parametrize("name", ["point", "spot", "sun", "box_point", "contact_shadow", "open_mesh_from_behind"])
def test_the_shadowed_area_agrees_with_the_reference(name):
    """Where the shadowed light matters, the core darkens exactly the pixels the reference shadows."""
    scene = SCENES[name]()
    unshadowed = without_shadows(scene)
    # One ray cast serves the three reference images: the shadows change only the shading.
    ids, bary = reference.cast_once(scene)
    core = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    core_off = adaptive_shading.render(unshadowed, {"mode": "phong", "local_lighting": False})
    ref_off, _ = reference.shade(unshadowed, ids, bary)
    lit_by_it = (ids >= 0) & (core["triangle_id"] == ids) & (ref_off.max(-1) > 0)
    # The reference's own shadow test at each pixel's point.
    tris = np.asarray(scene["triangles"], float)
    covered = ids >= 0
    P = np.einsum("nk,nkc->nc", bary[covered], tris[ids[covered]])
    visible, _ = reference.shadow_visibility(scene, P, ids[covered], reference._light(scene["lights"][0]))
    ref_shadowed = np.zeros(ids.shape, bool)
    ref_shadowed[covered] = ~visible
    core_shadowed = (core_off["image"] - core["image"]).max(-1) > 1e-6
    # A shadowed pixel the light reaches is darker; one it does not reach shows no difference either way.
    reached = (ref_off - reference.shade(dict(unshadowed, lights=[]), ids, bary)[0]).max(-1) > 1e-3
    judged = lit_by_it & reached
    assert judged.sum() > 1000 and ref_shadowed[judged].sum() > 100
    agreement = (core_shadowed[judged] == ref_shadowed[judged]).mean()
    assert agreement >= 0.995, f"shadowed areas agree at {agreement:.4f} of {judged.sum()} pixels"


def test_shadows_darken_only_under_the_occluder_and_casts_shadow_zero_casts_none():
    on = adaptive_shading.render(shadow_scene("point"), {"mode": "phong"})
    off = adaptive_shading.render(without_shadows(shadow_scene("point")), {"mode": "phong"})
    none = adaptive_shading.render(shadow_scene("point", casts=False), {"mode": "phong"})
    darker = (off["image"] - on["image"]).max(-1) > 0.05
    assert darker.sum() > 200
    assert on["stats"]["shadow_rays_blocked"] > 0
    # The occluder casts nothing: only the plane, which shadows nothing above it.
    assert none["stats"]["shadow_rays_blocked"] == 0
    assert np.array_equal(none["image"], off["image"])


def test_a_light_with_shadow_off_beside_one_with_shadow_on_traces_only_that_one():
    scene = shadow_on_beside_off()
    result = adaptive_shading.render(scene, {"mode": "phong"})
    stats = result["stats"]
    assert 0 < stats["shadow_rays"] <= stats["covered_pixels"]


@pytest.mark.parametrize("settings_", [{"mode": "phong"}, {"mode": "adaptive_1d"}, {"mode": "adaptive_2d"},
                                       {"mode": "adaptive_1d", "certify": True, "span": "surface"},
                                       {"mode": "adaptive_2d", "certify": True, "threshold_on": "per_light"}])
def test_bytes_are_unchanged_with_every_shadow_off(settings_):
    from .scenes import sphere_scene, spot_quads_scene
    for scene in (sphere_scene(), spot_quads_scene(), without_shadows(shadow_scene("spot"))):
        plain = adaptive_shading.render(scene, settings_)
        keyed = dict(scene, casts_shadow=np.ones(len(scene["triangles"]), np.uint8))
        keyed["lights"] = [dict(light, shadow=False) for light in scene["lights"]]
        with_keys = adaptive_shading.render(keyed, settings_)
        for key in ("image", "sample_class", "triangle_id"):
            assert with_keys[key].tobytes() == plain[key].tobytes(), key
        assert with_keys["stats"]["shadow_rays"] == 0 and with_keys["stats"]["light_evaluations"] == plain["stats"]["light_evaluations"]


def test_adaptive_modes_trace_only_at_the_samples_they_light():
    scene = shadow_scene("point", width=320, height=240)
    phong = adaptive_shading.render(scene, {"mode": "phong"})["stats"]
    for mode in ("adaptive_1d", "adaptive_2d"):
        stats = adaptive_shading.render(scene, {"mode": mode})["stats"]
        assert 0 < stats["shadow_rays"] <= stats["light_evaluations"]
        assert stats["shadow_rays"] < phong["shadow_rays"] / 2


def test_the_casters_bvh_is_kept_with_the_static_geometry():
    """An animated light: the second frame reuses the geometry, and with it the casters' BVH."""
    scene = shadow_scene("point")
    cache = adaptive_shading.GeometryCache()
    first = adaptive_shading.render(scene, {"mode": "adaptive_1d"}, cache=cache)
    moved = dict(scene, lights=[dict(scene["lights"][0], position=(0.8, 3.0, -0.5))])
    second = adaptive_shading.render(moved, {"mode": "adaptive_1d"}, cache=cache)
    assert second["stats"]["geometry_reused"]
    assert second["stats"]["time_ms"]["shadows"] < first["stats"]["time_ms"]["shadows"] + 5
    fresh = adaptive_shading.render(moved, {"mode": "adaptive_1d"})
    assert np.array_equal(second["image"], fresh["image"])


@pytest.mark.parametrize("value,problem", [
    (lambda n: np.ones(n + 1, np.uint8), "shape"),
    (lambda n: np.ones(n, np.int32), "uint8"),
    (lambda n: np.ones(n, np.float32), "integers"),
    (lambda n: np.ones((n, 1), np.uint8), "shape"),
])
def test_bad_casts_shadow_is_refused_by_name(value, problem):
    scene = shadow_scene("point")
    scene["casts_shadow"] = value(len(scene["triangles"]))
    with pytest.raises(ValueError, match=r"scene\.casts_shadow.*" + problem):
        adaptive_shading.render(scene, {"mode": "phong"})


def test_a_bad_shadow_flag_is_refused_by_name():
    scene = shadow_scene("point")
    scene["lights"][0]["shadow"] = 1
    with pytest.raises(ValueError, match=r"scene\.lights\[0\]\.shadow"):
        adaptive_shading.render(scene, {"mode": "phong"})


def random_occluder_scene(seed, width, height):
    """A ground plane, one to three random boxes and spheres floating or resting on it, and one to
    three lights (point, spot, sun) with shadow on or off."""
    rng = np.random.default_rng(seed)
    parts = [(*procedural.quad_grid((-3, 0, 2), (6, 0, 0), (0, 0, -6), 3, 3), 0, 0)]
    for k in range(int(rng.integers(1, 4))):
        centre = (rng.uniform(-1.2, 1.2), rng.uniform(0.2, 1.4), rng.uniform(-2.0, 0.5))
        if rng.random() < 0.5:
            body = procedural.box(tuple(rng.uniform(0.2, 0.8, 3)), centre)
        else:
            body = procedural.uv_sphere(float(rng.uniform(0.2, 0.6)), 12, 6, centre)
        parts.append((*body, 1, k + 1))
    lights = []
    for _ in range(int(rng.integers(1, 4))):
        kind = rng.choice(["point", "spot", "sun"])
        light = {"type": str(kind), "diffuse": tuple(rng.uniform(0.3, 1.0, 3)), "specular": tuple(rng.uniform(0, 0.8, 3)),
                 "ambient": tuple(rng.uniform(0, 0.1, 3)) if rng.random() < 0.3 else (0, 0, 0),
                 "shadow": bool(rng.random() < 0.8)}
        position = (rng.uniform(-2, 2), rng.uniform(2, 4), rng.uniform(-2.5, 1))
        if kind != "sun":
            light["position"] = position
            light["attenuation"] = (1.0, 0.0, float(rng.uniform(0, 0.05)))
        if kind != "point":
            light["direction"] = (rng.uniform(-0.5, 0.5), -1.0, rng.uniform(-0.5, 0.5))
        if kind == "spot":
            light["spot_cutoff"] = float(rng.uniform(20, 60))
            light["spot_exponent"] = float(rng.uniform(0, 8))
        lights.append(light)
    cam = procedural.camera((rng.uniform(-1, 1), rng.uniform(1.5, 3.5), 3.0), (0, 0.3, -1.0), width, height, fov=50)
    return assemble(parts, [DULL, SHINY], lights, cam)


@FUZZ
@given(seed=st.integers(0, 2 ** 32 - 1), size=st.sampled_from([(48, 36), (40, 30), (33, 47)]),
       mode=st.sampled_from(["adaptive_1d", "adaptive_2d"]), span=st.sampled_from(["triangle", "surface"]),
       threshold=st.sampled_from([0.085, 4 / 255]), threshold_on=st.sampled_from(["final", "per_light"]),
       distance=st.sampled_from([4, 8, 16]), textured=st.booleans())
def test_certified_pixels_stay_within_the_threshold_with_shadows(seed, size, mode, span, threshold, threshold_on,
                                                                 distance, textured):
    scene = random_occluder_scene(seed, *size)
    if textured:  # SPEC 12: the two-part path
        rng = np.random.default_rng(seed)
        scene["textures"] = [rng.integers(0, 256, (8, 8, 3), dtype=np.uint8)]
        scene["uv"] = rng.uniform(-1, 2, (len(scene["triangles"]), 3, 2)).astype(np.float32)
        scene["materials"] = [dict(scene["materials"][0], diffuse_texture={"texture": 0}), scene["materials"][1]]
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    assume((exact["triangle_id"] >= 0).any())
    options = {"mode": mode, "span": span, "threshold": threshold, "threshold_on": threshold_on,
               "sample_distance": distance, "certify": True, "local_lighting": False}
    result = adaptive_shading.render(scene, options)
    covered = exact["triangle_id"] >= 0
    error = np.abs(result["image"] - exact["image"]).max(-1)[covered].max()
    assert error <= threshold + FLOAT_SLACK


@pytest.mark.parametrize("mode", ["adaptive_1d", "adaptive_2d"])
@pytest.mark.parametrize("span", ["triangle", "surface"])
@pytest.mark.parametrize("threshold_on", ["final", "per_light"])
def test_certify_holds_on_the_shadow_scenes(mode, span, threshold_on):
    for name, make in SCENES.items():
        scene = make()
        exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
        for threshold in (0.085, 4 / 255):
            result = adaptive_shading.render(scene, {"mode": mode, "span": span, "threshold_on": threshold_on,
                                                     "threshold": threshold, "certify": True, "local_lighting": False})
            covered = exact["triangle_id"] >= 0
            error = np.abs(result["image"] - exact["image"]).max(-1)[covered].max()
            assert error <= threshold + FLOAT_SLACK, (name, threshold, error)
            assert result["stats"]["shadow_certify_splits"] <= result["stats"]["certify_splits"]


@pytest.mark.parametrize("options", [{"mode": "phong"}, {"mode": "adaptive_1d", "certify": True},
                                     {"mode": "adaptive_2d", "certify": True, "span": "surface"},
                                     {"mode": "adaptive_1d", "certify": True, "budget": 4.0},
                                     {"mode": "adaptive_1d", "certify": True, "threshold_on": "per_light"}])
def test_shadowed_frames_are_the_same_bytes_for_any_thread_count(options):
    scene = random_occluder_scene(7, 160, 120)
    for light in scene["lights"]:
        light["shadow"] = True
    one = adaptive_shading.render(scene, dict(options, threads=1))
    for threads in (2, 3):
        other = adaptive_shading.render(scene, dict(options, threads=threads))
        for key in ("image", "sample_class"):
            assert other[key].tobytes() == one[key].tobytes(), (key, threads)
        assert other["stats"]["shadow_rays"] == one["stats"]["shadow_rays"]


def sphere_over_plane(width, height, lights=8, segments=48, rings=24):
    """A smooth sphere over a ground plane under a ring of shadowed point lights (the goal scene of
    issue 32 with segments=96, rings=48: 9k triangles)."""
    import math
    floor = procedural.quad_grid((-4, 0, 3), (8, 0, 0), (0, 0, -8), 8, 8)
    body = procedural.uv_sphere(0.8, segments, rings, (0.0, 1.1, -1.0))
    ring = [{"type": "point", "position": (2.5 * math.cos(2 * math.pi * k / lights), 3.0 + 0.3 * (k % 2),
                                            -1.0 + 2.5 * math.sin(2 * math.pi * k / lights)),
             "diffuse": (0.25, 0.22, 0.2), "specular": (0.2, 0.2, 0.2), "attenuation": (1, 0, 0.01), "shadow": True}
            for k in range(lights)]
    cam = procedural.camera((0, 3.0, 4.5), (0, 0.5, -1.0), width, height, fov=45)
    return assemble([(*floor, 0, 0), (*body, 1, 1)], [DULL, SHINY], ring, cam)


@pytest.mark.parametrize("mode", ["adaptive_1d", "adaptive_2d"])
def test_shadows_keep_most_of_the_certified_cost_ratio(mode):
    """Shadow edges cost samples, but the proofs keep lit and blocked stretches interpolated: with 8
    shadowed lights the certified cost ratio keeps at least 0.6 of the unshadowed scene's, and each
    light evaluation takes at most one shadow ray."""
    scene = sphere_over_plane(480, 270)
    settings_ = {"mode": mode, "certify": True}
    shadowed = adaptive_shading.render(scene, settings_)["stats"]
    plain = adaptive_shading.render(without_shadows(scene), settings_)["stats"]
    assert shadowed["cost_ratio"] >= 0.6 * plain["cost_ratio"], (shadowed["cost_ratio"], plain["cost_ratio"])
    assert 0 < shadowed["shadow_rays"] <= shadowed["light_evaluations"]
    assert shadowed["shadow_rays_blocked"] > 0.1 * shadowed["shadow_rays"]
