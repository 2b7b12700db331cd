"""The deviation oracle of SPEC 4.3 (NumPy, independent of the core's certificate): knowing the true
image R (per-pixel Phong), the fewest samples 1D linear interpolation needs under the core's own
binary subdivision. Each run is sampled at the core's own base samples (its span ends and regular
grid: the pixels the adaptive frame classes edge or regular), and a gap is split at its midpoint
while some pixel it fills deviates from the straight line between its ends by more than t in some
channel."""

from __future__ import annotations

import numpy as np

import adaptive_shading

EDGE, REGULAR, ADAPTIVE = 1, 2, 3


def oracle_samples(exact: np.ndarray, classes: np.ndarray, covered: np.ndarray, threshold: float,
                   slack: float = 1e-5) -> np.ndarray:
    """A (H, W) bool mask of the pixels the oracle samples, given the adaptive frame's classes (for its
    base samples) and the covered mask. A gap whose interior holds background lies between two runs
    and is never split; a covered interior belongs to one run, since every run boundary is an edge
    sample."""
    values = exact.astype(np.float64)
    sampled = np.zeros(classes.shape, bool)
    for y in range(classes.shape[0]):
        base = np.flatnonzero((classes[y] == EDGE) | (classes[y] == REGULAR))
        sampled[y, base] = True
        row = values[y]
        for a, b in zip(base[:-1], base[1:]):
            if b - a < 2 or not covered[y, a + 1:b].all():
                continue
            stack = [(a, b)]
            while stack:
                left, right = stack.pop()
                if right - left < 2:
                    continue
                x = np.arange(left + 1, right)
                line = row[left] + (row[right] - row[left]) * ((x - left) / (right - left))[:, None]
                if np.abs(row[left + 1:right] - line).max() <= threshold + slack:
                    continue
                middle = (left + right) // 2
                sampled[y, middle] = True
                stack += [(left, middle), (middle, right)]
    return sampled


def sampled_by(result: dict) -> np.ndarray:
    """The pixels an adaptive frame lit exactly: its edge, regular and adaptive samples."""
    return np.isin(result["sample_class"], (EDGE, REGULAR, ADAPTIVE))


def certified_beside_oracle(scene: dict, span: str, distance: int, threshold: float) -> tuple[dict, np.ndarray, np.ndarray]:
    """(the certified 1D frame, the covered mask, the oracle's samples) for the scene (local lighting and
    the highlight guard off, against per-pixel Phong)."""
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    options = {"mode": "adaptive_1d", "span": span, "certify": True, "sample_distance": distance,
               "threshold": threshold, "local_lighting": False, "highlight_guard": False}
    result = adaptive_shading.render(scene, options)
    covered = exact["triangle_id"] >= 0
    return result, covered, oracle_samples(exact["image"], result["sample_class"], covered, threshold)
