"""SPEC 4's 1D rule, rebuilt in plain Python from an exact (per-pixel Phong) image, to check the core
against. Deliberately written the simplest way, not the core's way."""

from __future__ import annotations

import numpy as np

EDGE, REGULAR, ADAPTIVE, INTERPOLATED = 1, 2, 3, 4


def runs_of(row_ids):
    runs, x, w = [], 0, len(row_ids)
    while x < w:
        if row_ids[x] < 0:
            x += 1
            continue
        start = x
        while x + 1 < w and row_ids[x + 1] == row_ids[start]:
            x += 1
        runs.append((start, x))
        x += 1
    return runs


def base_positions(first, last, distance):
    inner = [x for x in range(first + 1, last) if x % distance == 0]
    return sorted({first, last, *inner})


def subdivided(values, positions, threshold, levels):
    """All computed positions after binary subdivision; values: (W, 3) float32 exact samples."""
    t = np.float32(threshold)
    computed = set(positions)

    def split(a, b, level):
        if b - a < 2 or level >= levels:
            return
        if not np.max(np.abs(values[a] - values[b])) > t:
            return
        m = (a + b) // 2
        computed.add(m)
        split(a, m, level + 1)
        split(m, b, level + 1)

    for a, b in zip(positions, positions[1:]):
        split(a, b, 0)
    return computed


def default_levels(distance):
    return int(np.ceil(np.log2(distance))) if distance > 1 else 0


def rebuild_final(exact, ids, distance, threshold, levels=None):
    """Classes and the set of computed pixels per row for threshold_on='final'."""
    levels = default_levels(distance) if levels is None else levels
    h, w = ids.shape
    classes = np.zeros((h, w), np.uint8)
    computed = np.zeros((h, w), bool)
    for y in range(h):
        for first, last in runs_of(ids[y]):
            base = base_positions(first, last, distance)
            done = subdivided(exact[y], base, threshold, levels)
            for x in range(first, last + 1):
                if x in (first, last):
                    classes[y, x] = EDGE
                elif x in base:
                    classes[y, x] = REGULAR
                elif x in done:
                    classes[y, x] = ADAPTIVE
                else:
                    classes[y, x] = INTERPOLATED
                computed[y, x] = x in done
    return classes, computed


def rebuild_per_light(contributions, ids, distance, threshold, levels=None):
    """contributions: (lights, H, W, 3) exact per-light values. Returns classes and per-light
    computed masks (lights, H, W)."""
    levels = default_levels(distance) if levels is None else levels
    n, h, w = contributions.shape[:3]
    classes = np.zeros((h, w), np.uint8)
    computed = np.zeros((n, h, w), bool)
    for y in range(h):
        for first, last in runs_of(ids[y]):
            base = base_positions(first, last, distance)
            done = [subdivided(contributions[l, y], base, threshold, levels) for l in range(n)]
            for x in range(first, last + 1):
                if x in (first, last):
                    classes[y, x] = EDGE
                elif x in base:
                    classes[y, x] = REGULAR
                elif any(x in d for d in done):
                    classes[y, x] = ADAPTIVE
                else:
                    classes[y, x] = INTERPOLATED
                for l in range(n):
                    computed[l, y, x] = x in done[l]
    return classes, computed


def interpolate_rows(values, computed, ids):
    """Linear interpolation in screen x between computed samples, float32 as SPEC 4 says."""
    out = values.copy()
    h, w = ids.shape
    for y in range(h):
        for first, last in runs_of(ids[y]):
            xs = [x for x in range(first, last + 1) if computed[y, x]]
            for a, b in zip(xs, xs[1:]):
                for x in range(a + 1, b):
                    f = np.float32(x - a) / np.float32(b - a)
                    out[y, x] = values[y, a] + (values[y, b] - values[y, a]) * f
    return out
