"""Certified sampling against the deviation oracle (tests/core/oracle.py, SPEC 4.3). Nothing in a
segment the certificate accepts deviates from the line between its ends by more than t: wherever the
oracle splits, certify splits too. So on the same binary subdivision the oracle's samples are a subset
of the certified frame's, row by row; fewer certified samples would mean the oracle or the
certificate is wrong. Without the regular grid the certificate alone decides (SPEC 4.2), and then it
comes within 1.5x of the oracle (the goal of SPEC 4.3)."""

import numpy as np
import pytest

from blend_scenes import paper_scenes
from .oracle import certified_beside_oracle, oracle_samples, oracle_samples_2d, sampled_by
from .scenes import heightfield_scene, sphere_scene, spot_quads_scene, terminator_scene

SCENES = {
    "sphere": sphere_scene,
    "four_light_sphere": lambda: paper_scenes.four_light_sphere(200, 150),
    "teapot": lambda: paper_scenes.teapot(200, 150),
    "spot_quads": spot_quads_scene,
    "terminator": terminator_scene,
    "heightfield": heightfield_scene,
}


@pytest.mark.parametrize("threshold", [0.085, 4 / 255])
@pytest.mark.parametrize("distance", [0, 16])
@pytest.mark.parametrize("span", ["triangle", "surface"])
@pytest.mark.parametrize("name", sorted(SCENES))
def test_certified_samples_include_the_oracles(name, span, distance, threshold):
    result, covered, oracle = certified_beside_oracle(SCENES[name](), span, distance, threshold)
    certified = sampled_by(result)
    assert covered.any() and oracle[covered].sum() >= 2
    missing = oracle & ~certified
    assert not missing.any(), f"{missing.sum()} oracle samples the certified frame lacks, first at {np.argwhere(missing)[0]}"
    if distance == 0:
        assert certified[covered].sum() <= 1.5 * oracle[covered].sum()


def test_the_oracle_splits_where_the_line_misses_and_only_there():
    """The oracle itself on a known row: a tent of height 0.3 over a flat run, at t = 0.1."""
    width = 33
    row = np.zeros((1, width, 3), np.float32)
    row[0, :, :] = 0.2
    row[0, 8:25, 1] = 0.2 + 0.3 * (1 - np.abs(np.arange(8, 25) - 16) / 8)  # the peak at 16
    classes = np.zeros((1, width), np.uint8)
    classes[0, [0, width - 1]] = 1  # the run's ends
    samples = oracle_samples(row, classes, np.ones((1, width), bool), 0.1)
    # 0-32 deviates by 0.3 at 16: split at 16; then 0-16 and 16-32 each deviate by 0.15 near 8 and 24:
    # split at 8 and 24; each quarter then lies on its line within 0.0375 + 0.0375.
    assert sorted(np.flatnonzero(samples[0])) == [0, 8, 16, 24, 32]
    assert sorted(np.flatnonzero(oracle_samples(row, classes, np.ones((1, width), bool), 0.35)[0])) == [0, 32]


def test_the_2d_oracle_splits_a_cell_where_bilinear_interpolation_misses():
    """One 17-pixel cell: flat, it keeps its four corners; a cone of height 0.3 at its centre splits it
    once at t = 0.1 (the centre and the four edge midpoints), and its quarters then fit; a cell that an
    edge sample crosses is left out."""
    size = 17
    flat = np.full((size, size, 3), 0.2, np.float32)
    classes = np.full((size, size), 4, np.uint8)
    covered = np.ones((size, size), bool)
    samples, region = oracle_samples_2d(flat, classes, covered, 0.1, 16)
    assert region.all() and sorted(map(tuple, np.argwhere(samples))) == [(0, 0), (0, 16), (16, 0), (16, 16)]
    y, x = np.mgrid[0:size, 0:size]
    cone = flat.copy()
    cone[..., 0] += 0.3 * np.clip(1 - np.hypot(x - 8, y - 8) / 8, 0, None)
    samples, _ = oracle_samples_2d(cone, classes, covered, 0.1, 16)
    assert {(8, 8), (0, 8), (8, 0), (16, 8), (8, 16)} <= set(map(tuple, np.argwhere(samples)))
    assert samples.sum() == 9
    classes[5, 5] = 1
    samples, region = oracle_samples_2d(cone, classes, covered, 0.1, 16)
    assert not region.any() and not samples.any()
