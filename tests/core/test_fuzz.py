"""Property tests over wild scenes and every setting (hypothesis): no crash, a finite image, classes
consistent with the stats, and per-pixel Phong within tolerance of the NumPy reference wherever the
reference is defined. The default run tries a few hundred cases; `python3 build.py test --long`
(ASS_FUZZ_EXAMPLES=10000) at least ten thousand."""

import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import adaptive_shading
from addon import procedural
from .reference import interior_mask, render_reference

EXAMPLES = int(os.environ.get("ASS_FUZZ_EXAMPLES", "300"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=EXAMPLES <= 300,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

SIZES = [(1, 1), (1, 7), (9, 1), (300, 2), (2, 200), (24, 18), (32, 24), (17, 13)]


def wild_triangles(rng, count, eye):
    """Triangles of every awkward kind, around the eye at `eye`."""
    kinds = rng.choice(["normal", "degenerate", "huge", "tiny", "behind", "through_eye", "near"], count)
    out = []
    for kind in kinds:
        centre = rng.uniform(-3, 3, 3) + np.array([0, 0, -4])
        if kind == "normal":
            tri = centre + rng.normal(0, 1, (3, 3))
        elif kind == "degenerate":
            a, b = rng.normal(0, 1, 3), rng.normal(0, 1, 3)
            tri = centre + np.array([a, b, a if rng.random() < 0.5 else 0.5 * (a + b)])
        elif kind == "huge":
            tri = rng.normal(0, 1e5, (3, 3)) + np.array([0, 0, -10])
        elif kind == "tiny":
            tri = centre + rng.normal(0, 1e-6, (3, 3))
        elif kind == "behind":
            tri = rng.normal(0, 1, (3, 3)) + np.array([0, 0, 4])
        elif kind == "through_eye":
            tri = np.array([eye, eye + rng.normal(0, 1, 3), eye + rng.normal(0, 1, 3)])
        else:  # straddling the near plane
            tri = np.array([[0, 0, -0.001], [1, 0, 2], [-1, 1, -3]]) + rng.normal(0, 0.2, (3, 3))
        out.append(tri)
    return np.array(out, dtype=np.float64).reshape(-1, 3, 3)


def wild_scene(seed: int, size, tame: bool):
    """A random scene; `tame` keeps it where a float64 ray caster is a fair reference."""
    rng = np.random.default_rng(seed)
    width, height = size
    eye = np.zeros(3)
    parts = []
    if rng.random() < 0.4:
        t, n = procedural.uv_sphere(float(rng.uniform(0.3, 2.0)), int(rng.integers(4, 16)), int(rng.integers(3, 8)),
                                    center=(0, 0, 0) if rng.random() < 0.2 and not tame else (0, 0, -4))
        parts.append((t.astype(np.float64), n.astype(np.float64)))  # sometimes the camera sits inside it
    count = int(rng.integers(0, 16))
    tris = wild_triangles(rng, count, eye) if not tame else (rng.uniform(-2, 2, (count, 1, 3)) + np.array([0, 0, -4])
                                                            + rng.normal(0, 0.8, (count, 3, 3)))
    normals = rng.normal(0, 1, tris.shape)
    normals[rng.random(tris.shape[:2]) < 0.2] = 0.0  # zero: the face normal
    parts.append((tris, normals))
    triangles = np.concatenate([p[0] for p in parts]).astype(np.float32)
    normals = np.concatenate([p[1] for p in parts]).astype(np.float32)
    materials = [{"ambient": tuple(rng.uniform(0, 1, 3)), "diffuse": tuple(rng.uniform(0, 2, 3)),
                  "specular": tuple(rng.uniform(0, 2, 3)), "emission": tuple(rng.uniform(0, 0.2, 3)),
                  "shininess": float(rng.choice([0.0, 1.0, 30.0, 500.0, 5000.0 if not tame else 200.0]))}
                 for _ in range(int(rng.integers(1, 4)))]
    lights = []
    for _ in range(int(rng.integers(0, 6))):
        kind = str(rng.choice(["point", "spot", "sun"]))
        place = rng.choice(["random", "eye", "inside", "far"])
        position = {"random": rng.uniform(-5, 5, 3), "eye": eye, "far": rng.normal(0, 1e4, 3),
                    "inside": triangles[0].mean(axis=0) if len(triangles) else eye}[place]
        light = {"type": kind, "position": tuple(float(v) for v in position),
                 "direction": tuple(float(v) for v in rng.normal(0, 1, 3) + [0, 0, -0.5]),
                 "diffuse": tuple(rng.uniform(0, 2, 3)), "specular": tuple(rng.uniform(0, 2, 3)),
                 "ambient": tuple(rng.uniform(0, 0.3, 3)),
                 "attenuation": (float(rng.choice([0.0, 1.0])) if not tame else 1.0, float(rng.uniform(0, 0.5)),
                                 float(rng.uniform(0, 0.5)))}
        if sum(light["attenuation"]) == 0:
            light["attenuation"] = (0.0, 0.0, 1.0)
        if kind == "spot":
            light["spot_cutoff"] = float(rng.choice([0.0, 1.0, 15.0, 60.0, 90.0, 180.0]))
            light["spot_exponent"] = float(rng.choice([0.0, 2.0, 100.0]))
        lights.append(light)
    if rng.random() < 0.25:
        cam = procedural.camera((0, 0, 0), (0, 0, -1), width, height,
                                ortho_half_height=float(rng.choice([1e-3, 1.0, 5.0, 1e4])) if not tame else 3.0)
    else:
        fov = float(rng.choice([0.5, 10.0, 60.0, 120.0, 179.0])) if not tame else float(rng.uniform(20, 100))
        cam = procedural.camera((0, 0, 0), tuple(rng.normal(0, 0.3, 3) + [0, 0, -1]), width, height, fov=fov,
                                near=float(rng.choice([1e-4, 0.1, 1.0])))
    return {"triangles": triangles, "normals": normals,
            "material": rng.integers(0, len(materials), len(triangles)).astype(np.int32),
            "object": rng.integers(0, 3, len(triangles)).astype(np.int32), "materials": materials,
            "lights": lights, "camera": cam, "ambient": tuple(rng.uniform(0, 0.3, 3))}


settings_strategy = st.fixed_dictionaries({
    "mode": st.sampled_from(["phong", "adaptive_1d", "adaptive_2d"]),
    "sample_distance": st.sampled_from([1, 2, 3, 8, 16, 64]),
    "threshold": st.sampled_from([0.0, 0.01, 0.085, 0.5, 1.0]),
    "threshold_on": st.sampled_from(["final", "per_light"]),
    "span": st.sampled_from(["triangle", "surface"]),
    "max_subdivisions": st.sampled_from([None, 0, 1, 3, 8]),
    "local_lighting": st.booleans(),
    "cull_tolerance": st.sampled_from([0.0, 1 / 512, 0.1]),
    "threads": st.sampled_from([1, 2, 0]),
    "highlight_guard": st.booleans(),
    "budget": st.sampled_from([None, None, 1.0, 3.0, 50.0]),
})


def check_consistent(result, scene):
    image, classes, ids, stats = result["image"], result["sample_class"], result["triangle_id"], result["stats"]
    h, w = scene["camera"]["height"], scene["camera"]["width"]
    assert image.shape == (h, w, 3) and classes.shape == (h, w) and ids.shape == (h, w)
    assert np.isfinite(image).all() and (image >= 0).all() and (image <= 1).all()
    covered = ids >= 0
    assert (ids < len(scene["triangles"])).all()
    assert np.array_equal(classes == 0, ~covered) and (classes <= 4).all()
    assert (image[~covered] == 0).all()
    counts = [int((classes == c).sum()) for c in range(1, 5)]
    assert counts == [stats["edge_samples"], stats["regular_samples"], stats["adaptive_samples"],
                      stats["interpolated_pixels"]]
    assert stats["covered_pixels"] == covered.sum() == sum(counts)
    assert stats["phong_light_evaluations"] == stats["covered_pixels"] * len(scene["lights"])
    assert sum(stats["light_evaluations_per_light"]) == stats["light_evaluations"]
    assert math.isfinite(stats["cost_ratio"]) and math.isfinite(stats["sampled_fraction"])


@FUZZ
@given(seed=st.integers(0, 2 ** 32 - 1), size=st.sampled_from(SIZES), options=settings_strategy)
def test_wild_scenes_never_crash_and_stay_consistent(seed, size, options):
    scene = wild_scene(seed, size, tame=False)
    check_consistent(adaptive_shading.render(scene, options), scene)


@FUZZ
@given(seed=st.integers(0, 2 ** 32 - 1), size=st.sampled_from([(24, 18), (32, 24), (17, 13), (40, 8)]),
       local=st.booleans())
def test_phong_matches_the_reference_wherever_it_is_defined(seed, size, local):
    scene = wild_scene(seed, size, tame=True)
    result = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": local})
    check_consistent(result, scene)
    ref_ids, ref_image, stable = render_reference(scene)
    defined = interior_mask(ref_ids) & stable & (result["triangle_id"] == ref_ids)
    if defined.any():
        tolerance = 2e-3 + (len(scene["lights"]) / 512 if local else 0.0)
        error = np.abs(result["image"].astype(np.float64) - ref_image).max(axis=-1)[defined]
        assert error.max() <= tolerance, f"{error.max():.3e} over {defined.sum()} pixels"


FIELDS = ["triangles", "normals"]


@FUZZ
@given(seed=st.integers(0, 2 ** 32 - 1), field=st.sampled_from(FIELDS + ["light", "material", "camera"]),
       value=st.sampled_from([math.nan, math.inf, -math.inf]))
def test_nan_and_inf_anywhere_are_refused_by_name(seed, field, value):
    scene = wild_scene(seed, (16, 12), tame=True)
    rng = np.random.default_rng(seed)
    if field in FIELDS:
        if len(scene[field]) == 0:
            return
        array = scene[field].copy()
        array.reshape(-1)[rng.integers(0, array.size)] = value
        scene[field], name = array, f"scene.{field}"
    elif field == "light":
        scene["lights"] = [{"type": "point", "position": (0.0, value, 0.0)}]
        name = "scene.lights[0].position"
    elif field == "material":
        scene["materials"] = [dict(m, shininess=value) for m in scene["materials"]]
        name = "scene.materials[0].shininess"
    else:
        projection = np.array(scene["camera"]["projection"], float)
        projection[rng.integers(0, 4), rng.integers(0, 4)] = value
        scene["camera"] = dict(scene["camera"], projection=projection)
        name = "scene.camera.projection"
    with pytest.raises(ValueError, match=name.replace("[", r"\[").replace("]", r"\]").replace(".", r"\.")):
        adaptive_shading.render(scene)
