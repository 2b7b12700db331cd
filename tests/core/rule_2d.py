"""SPEC 4's 2D rule, rebuilt in plain Python for one surface that covers the whole image, where every
grid and quadtree point is a pixel of it, so the exact (per-pixel Phong) image gives every sample.

The quadtree visits children depth first in the order top-left, bottom-left, top-right,
bottom-right, and skips a node that has no pixel left to interpolate, as the core does. A cell
owns its pixels half-open, [x0, x0 + D) x [y0, y0 + D): a quadtree point on its right or bottom
border is lit once, as its corner, and becomes an adaptive sample of the next cell, which comes later
in scan order and interpolates only what is left.
"""

from __future__ import annotations

import numpy as np

EDGE, REGULAR, ADAPTIVE, INTERPOLATED = 1, 2, 3, 4


def default_levels(distance):
    return int(np.ceil(np.log2(distance))) if distance > 1 else 0


def _lerp(a, b, f):
    return a + (b - a) * f


def rebuild(exact, distance, threshold, levels=None):
    levels = default_levels(distance) if levels is None else levels
    h, w = exact.shape[:2]
    t = np.float32(threshold)
    classes = np.full((h, w), INTERPOLATED, np.uint8)
    image = exact.copy()
    classes[0, :] = classes[-1, :] = classes[:, 0] = classes[:, -1] = EDGE
    computed = classes == EDGE
    for y in range(0, h, distance):
        for x in range(0, w, distance):
            if not computed[y, x]:
                classes[y, x] = REGULAR
                computed[y, x] = True

    def differ(v):
        return any(np.max(np.abs(v[i] - v[j])) > t for i in range(4) for j in range(i + 1, 4))

    def visit(x0, y0, x1, y1, level, pixels):
        pixels = [(x, y) for x, y in pixels if not computed[y, x]]
        if not pixels:
            return
        corners = [exact[y0, x0], exact[y0, x1], exact[y1, x0], exact[y1, x1]]
        cw, ch = x1 - x0, y1 - y0
        if level >= levels or (cw < 2 and ch < 2) or not differ(corners):
            for x, y in pixels:
                fx = np.float32(x - x0) / np.float32(cw) if cw else np.float32(0)
                fy = np.float32(y - y0) / np.float32(ch) if ch else np.float32(0)
                image[y, x] = _lerp(_lerp(corners[0], corners[1], fx), _lerp(corners[2], corners[3], fx), fy)
            return
        mx = (x0 + x1) // 2 if cw >= 2 else None
        my = (y0 + y1) // 2 if ch >= 2 else None
        new = []
        if mx is not None:
            new += [(mx, y0), (mx, y1)]
        if my is not None:
            new += [(x0, my), (x1, my)]
        if mx is not None and my is not None:
            new.append((mx, my))
        for x, y in new:
            if not computed[y, x]:
                computed[y, x] = True
                classes[y, x] = ADAPTIVE
                image[y, x] = exact[y, x]
        xs = [(x0, mx), (mx, x1)] if mx is not None else [(x0, x1)]
        ys = [(y0, my), (my, y1)] if my is not None else [(y0, y1)]
        for cx0, cx1 in xs:
            for cy0, cy1 in ys:
                inside = [(x, y) for x, y in pixels
                          if (mx is None or (x < mx) == (cx1 == mx)) and (my is None or (y < my) == (cy1 == my))]
                visit(cx0, cy0, cx1, cy1, level + 1, inside)

    for ty in range(0, h, distance):
        for tx in range(0, w, distance):
            x1, y1 = min(tx + distance, w - 1), min(ty + distance, h - 1)
            owned = [(x, y) for y in range(ty, min(ty + distance, h)) for x in range(tx, min(tx + distance, w))
                     if not computed[y, x]]
            visit(tx, ty, x1, y1, 0, owned)
    return classes, image
