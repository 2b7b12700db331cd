"""Phong mode against the independent NumPy ray caster (tests/core/reference.py)."""

import numpy as np
import pytest

import adaptive_shading
from .reference import distance_to_edge_in_pixels, interior_mask, render_reference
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

    # Coverage differs from the ray caster only where a pixel centre lies within the rasteriser's
    # 1/256-pixel snapping of an edge of the triangle it was given to.
    disagree = ids != ref_ids
    assert not (disagree & interior_mask(ref_ids)).any()
    for row, column in zip(*np.nonzero(disagree)):
        near = [distance_to_edge_in_pixels(scene, int(t), row, column) for t in (ids[row, column], ref_ids[row, column])
                if t >= 0]
        assert min(near) <= 2 / 256, (row, column, near)


@pytest.mark.parametrize("name", sorted(REFERENCE_SCENES))
def test_local_lighting_keeps_phong_within_tolerance(name):
    scene = REFERENCE_SCENES[name]()
    off = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    on = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": True})
    tolerance = on["stats"]["lights"] * (1 / 512)
    assert np.abs(on["image"] - off["image"]).max() <= tolerance + 1e-6
