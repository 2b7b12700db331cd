"""Phong mode against the independent NumPy ray caster (tests/core/reference.py)."""

import numpy as np
import pytest

import adaptive_shading
from .reference import interior_mask, render_reference
from .scenes import REFERENCE_SCENES


@pytest.mark.parametrize("name", sorted(REFERENCE_SCENES))
def test_phong_matches_reference_away_from_edges(name):
    scene = REFERENCE_SCENES[name]()
    ref_ids, ref_image, stable = render_reference(scene)
    result = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    ids, image = result["triangle_id"], result["image"]

    interior = interior_mask(ref_ids) & stable
    assert interior.sum() > 500, "the scene should show plenty of interior pixels"
    assert np.array_equal(ids[interior], ref_ids[interior])
    error = np.abs(image.astype(np.float64) - ref_image).max(axis=-1)
    assert error[interior].max() <= 2e-3, f"max interior error {error[interior].max():.2e}"

    # Coverage differs from the ray caster only next to an edge (sub-pixel snapping).
    disagree = ids != ref_ids
    assert not (disagree & interior_mask(ref_ids)).any()
    assert disagree.mean() < 0.01


@pytest.mark.parametrize("name", sorted(REFERENCE_SCENES))
def test_local_lighting_keeps_phong_within_tolerance(name):
    scene = REFERENCE_SCENES[name]()
    off = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    on = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": True})
    tolerance = on["stats"]["lights"] * (1 / 512)
    assert np.abs(on["image"] - off["image"]).max() <= tolerance + 1e-6
