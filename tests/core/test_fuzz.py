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
from .random_scenes import wild_scene
from .reference import distance_to_edge_in_pixels, interior_mask, render_reference

EXAMPLES = int(os.environ.get("ASS_FUZZ_EXAMPLES", "300"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=EXAMPLES <= 300,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

SIZES = [(1, 1), (1, 7), (9, 1), (300, 2), (2, 200), (24, 18), (32, 24), (17, 13)]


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
@given(seed=st.integers(0, 2 ** 32 - 1), size=st.sampled_from([(48, 36), (64, 48), (40, 30), (80, 20)]),
       local=st.booleans())
def test_phong_matches_the_reference_wherever_it_is_defined(seed, size, local):
    scene = wild_scene(seed, size, tame=True)
    result = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": local})
    check_consistent(result, scene)
    ref_ids, ref_image, stable = render_reference(scene)
    interior = interior_mask(ref_ids)
    # The room's walls fill the view: much of the frame is away from every edge (in 1500 drawn
    # scenes at least 26 %, typically 66 %).
    assert interior.mean() >= 0.2, f"only {interior.sum()} interior pixels"
    # Away from edges both find the same visible triangle, but for a pixel centre within the
    # rasteriser's 1/256-pixel snapping of another triangle's edge (a sliver the ray just misses).
    ids = result["triangle_id"]
    for row, column in zip(*np.nonzero(interior & (ids != ref_ids))):
        assert distance_to_edge_in_pixels(scene, int(ids[row, column]), row, column) <= 2 / 256, (row, column)
    compared = interior & stable & (ids == ref_ids)
    assert compared.mean() >= 0.15, f"only {compared.sum()} well-conditioned pixels"
    tolerance = 2e-3 + (len(scene["lights"]) / 512 if local else 0.0)
    error = np.abs(result["image"].astype(np.float64) - ref_image).max(axis=-1)[compared]
    assert error.max() <= tolerance, f"{error.max():.3e} over {compared.sum()} pixels"


FIELDS = ["triangles", "normals"]


@FUZZ
@given(seed=st.integers(0, 2 ** 32 - 1), field=st.sampled_from(FIELDS + ["light", "material", "camera"]),
       value=st.sampled_from([math.nan, math.inf, -math.inf]))
def test_nan_and_inf_anywhere_are_refused_by_name(seed, field, value):
    scene = wild_scene(seed, (16, 12), tame=True)
    rng = np.random.default_rng(seed)
    if field in FIELDS:
        assert len(scene[field]) > 0  # the room's walls at least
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
