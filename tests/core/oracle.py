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


def oracle_samples_2d(exact: np.ndarray, classes: np.ndarray, covered: np.ndarray, threshold: float, cell: int,
                      slack: float = 1e-5) -> tuple[np.ndarray, np.ndarray]:
    """The 2D oracle: on every cell of the core's grid (cell pixels apart, the image's last row and
    column closing the last ones) that one span covers whole (every pixel covered, no edge sample of
    the adaptive frame inside), a quadtree split as the core splits (at (x0 + x1) // 2, (y0 + y1) // 2)
    while some pixel not yet sampled deviates from the bilinear interpolation of the node's corners
    by more than t. Returns (the oracle's samples, the pixels of those cells): cells crossed by an edge
    are left out, where the core's edge samples and not interpolation decide."""
    values = exact.astype(np.float64)
    height, width = classes.shape
    sampled = np.zeros(classes.shape, bool)
    region = np.zeros(classes.shape, bool)
    xs = sorted(set(range(0, width, cell)) | {width - 1})
    ys = sorted(set(range(0, height, cell)) | {height - 1})
    for y0, y1 in zip(ys[:-1], ys[1:]):
        for x0, x1 in zip(xs[:-1], xs[1:]):
            window = (slice(y0, y1 + 1), slice(x0, x1 + 1))
            if not covered[window].all() or (classes[window] == EDGE).any():
                continue
            region[window] = True
            stack = [(x0, y0, x1, y1)]
            for x, y in ((x0, y0), (x1, y0), (x0, y1), (x1, y1)):
                sampled[y, x] = True
            while stack:
                a, b, c, d = stack.pop()
                if c - a < 2 and d - b < 2:
                    continue
                fx = ((np.arange(a, c + 1) - a) / max(c - a, 1))[None, :, None]
                fy = ((np.arange(b, d + 1) - b) / max(d - b, 1))[:, None, None]
                top = values[b, a] + (values[b, c] - values[b, a]) * fx
                bottom = values[d, a] + (values[d, c] - values[d, a]) * fx
                line = top + (bottom - top) * fy
                off = np.abs(values[b:d + 1, a:c + 1] - line).max(axis=-1)
                off[sampled[b:d + 1, a:c + 1]] = 0.0
                if off.max() <= threshold + slack:
                    continue
                mx = (a + c) // 2 if c - a >= 2 else -1
                my = (b + d) // 2 if d - b >= 2 else -1
                for x, y in ([(mx, b), (mx, d)] if mx >= 0 else []) + ([(a, my), (c, my)] if my >= 0 else []) + \
                        ([(mx, my)] if mx >= 0 and my >= 0 else []):
                    sampled[y, x] = True
                columns = [(a, mx), (mx, c)] if mx >= 0 else [(a, c)]
                rows = [(b, my), (my, d)] if my >= 0 else [(b, d)]
                stack += [(p, q, r, s) for p, r in columns for q, s in rows]
    return sampled, region


def certified_2d_beside_oracle(scene: dict, span: str, distance: int, threshold: float) -> tuple[dict, np.ndarray, np.ndarray]:
    """(the certified 2D frame, the oracle's samples, the pixels compared: SPEC 4.3's oracle in 2D) for
    the scene (local lighting and the highlight guard off, against per-pixel Phong). Without the grid
    (distance 0) the core's cell is 64 pixels (SPEC 4.2)."""
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    options = {"mode": "adaptive_2d", "span": span, "certify": True, "sample_distance": distance,
               "threshold": threshold, "local_lighting": False, "highlight_guard": False}
    result = adaptive_shading.render(scene, options)
    covered = exact["triangle_id"] >= 0
    oracle, region = oracle_samples_2d(exact["image"], result["sample_class"], covered, threshold, distance or 64)
    return result, oracle, region
