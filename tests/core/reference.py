"""An independent per-pixel reference: a NumPy ray caster in float64 that shares no code with the core.

Each pixel centre's ray starts on the near plane (so geometry nearer than it is clipped, as
SPEC 2 asks) and is intersected with every triangle (Moller-Trumbore); the nearest hit wins, ties
to the lower index. The hit is shaded with SPEC 3 in float64, and with SPEC 13's shadows: a light
with "shadow" on is blocked where the segment to it (the ray towards a sun) meets another
shadow-casting triangle beyond epsilon = 1e-4 x the scene's bounding-box diagonal of both ends,
found by Moller-Trumbore again.
"""

from __future__ import annotations

import hashlib
import math

import numpy as np


def _unit(v, axis=-1):
    n = np.linalg.norm(v, axis=axis, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def pixel_rays(camera: dict):
    w, h = camera["width"], camera["height"]
    world_to_clip = np.asarray(camera["projection"], float) @ np.asarray(camera["world_to_camera"], float)
    clip_to_world = np.linalg.inv(world_to_clip)
    cols, rows = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5)
    x = 2.0 * cols / w - 1.0
    y = 1.0 - 2.0 * rows / h
    ones = np.ones_like(x)
    near = np.stack([x, y, -ones, ones], -1) @ clip_to_world.T
    far = np.stack([x, y, ones, ones], -1) @ clip_to_world.T
    near = near[..., :3] / near[..., 3:]
    far = far[..., :3] / far[..., 3:]
    return near.reshape(-1, 3), (far - near).reshape(-1, 3)


def cast(scene: dict, chunk: int = 1024):
    """Per pixel: the visible triangle (-1: none) and its barycentrics (w0, w1, w2)."""
    cam = scene["camera"]
    tris = np.asarray(scene["triangles"], float)
    origins, dirs = pixel_rays(cam)
    n_pix = len(origins)
    ids = np.full(n_pix, -1, dtype=np.int64)
    bary = np.zeros((n_pix, 3))
    if len(tris) == 0:
        return ids.reshape(cam["height"], cam["width"]), bary.reshape(cam["height"], cam["width"], 3)
    w2c = np.asarray(cam["world_to_camera"], float)
    p0, e1, e2 = tris[:, 0], tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]
    for start in range(0, n_pix, chunk):
        o = origins[start:start + chunk, None, :]
        d = dirs[start:start + chunk, None, :]
        pvec = np.cross(d, e2[None])
        det = np.sum(e1[None] * pvec, -1)
        ok = np.abs(det) > 1e-300
        inv = np.divide(1.0, det, out=np.zeros_like(det), where=ok)
        tvec = o - p0[None]
        u = np.sum(tvec * pvec, -1) * inv
        qvec = np.cross(tvec, e1[None])
        v = np.sum(d * qvec, -1) * inv
        t = np.sum(e2[None] * qvec, -1) * inv
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t >= 0)
        point = o + t[..., None] * d
        depth = -(point @ w2c[:3, :3].T + w2c[:3, 3])[..., 2]
        depth = np.where(hit, depth, np.inf)
        best = np.argmin(depth, axis=1)
        rows = np.arange(len(best))
        found = np.isfinite(depth[rows, best])
        ids[start:start + chunk] = np.where(found, best, -1)
        bu, bv = u[rows, best], v[rows, best]
        bary[start:start + chunk] = np.stack([1 - bu - bv, bu, bv], -1) * found[:, None]
    return ids.reshape(cam["height"], cam["width"]), bary.reshape(cam["height"], cam["width"], 3)


_CASTS = {}


def cast_once(scene: dict):
    """cast(scene), kept for later scenes with the same triangles and camera (another light, shadows on
    or off, casts_shadow: these change only the shading). The arrays returned are shared: do not write them."""
    cam = scene["camera"]
    key = hashlib.sha256(b"".join(np.ascontiguousarray(a, np.float64).tobytes() for a in (
        scene["triangles"], cam["projection"], cam["world_to_camera"], (cam["width"], cam["height"])))).hexdigest()
    if key not in _CASTS:
        _CASTS[key] = cast(scene)
    return _CASTS[key]


def _material(m):
    defaults = {"ambient": (0.2, 0.2, 0.2), "diffuse": (0.8, 0.8, 0.8), "specular": (0, 0, 0),
                "emission": (0, 0, 0), "shininess": 0.0}
    return {k: np.asarray(m.get(k, v), float) for k, v in defaults.items()}


def _light(l):
    defaults = {"position": (0, 0, 0), "direction": (0, 0, -1), "ambient": (0, 0, 0), "diffuse": (1, 1, 1),
                "specular": (1, 1, 1), "attenuation": (1, 0, 0), "spot_cutoff": 180.0, "spot_exponent": 0.0}
    out = {k: np.asarray(l.get(k, v), float) for k, v in defaults.items()}
    out["type"] = l["type"]
    out["shadow"] = bool(l.get("shadow", False))
    return out


# A shadow ray is "robust" where no casting triangle's edge passes within this barycentric margin of
# it, and no hit lies within this fraction of epsilon of the ignored bands: there float32 (the core)
# and float64 (here) may legitimately disagree about the hit.
GRAZING_MARGIN = 1e-3


def shadow_visibility(scene: dict, P: np.ndarray, own: np.ndarray, light: dict, chunk: int = 512):
    """SPEC 13 at points P (n, 3) on triangles `own`: (visible, robust), both bool (n,)."""
    tris = np.asarray(scene["triangles"], float)
    casts = np.asarray(scene.get("casts_shadow", np.ones(len(tris), np.uint8))) != 0
    corners = tris.reshape(-1, 3)
    eps = 1e-4 * float(np.linalg.norm(corners.max(0) - corners.min(0))) if len(tris) else 0.0
    caster = np.flatnonzero(casts)
    visible = np.ones(len(P), bool)
    robust = np.ones(len(P), bool)
    if len(caster) == 0 or len(P) == 0:
        return visible, robust
    p0, e1, e2 = tris[caster, 0], tris[caster, 1] - tris[caster, 0], tris[caster, 2] - tris[caster, 0]
    for start in range(0, len(P), chunk):
        o = P[start:start + chunk]
        if light["type"] == "sun":
            d = np.broadcast_to(-_unit(light["direction"]), o.shape)
            length = np.ones(len(o))
            t_max = np.full(len(o), np.inf)
        else:
            d = light["position"] - o
            length = np.linalg.norm(d, axis=-1)
            t_max = 1.0 - eps / np.maximum(length, 1e-300)
        t_min = eps / np.maximum(length, 1e-300)
        pvec = np.cross(d[:, None], e2[None])
        det = np.sum(e1[None] * pvec, -1)
        ok = np.abs(det) > 1e-300
        inv = np.divide(1.0, det, out=np.zeros_like(det), where=ok)
        tvec = o[:, None] - p0[None]
        u = np.sum(tvec * pvec, -1) * inv
        qvec = np.cross(tvec, e1[None])
        v = np.sum(d[:, None] * qvec, -1) * inv
        t = np.sum(e2[None] * qvec, -1) * inv
        mine = own[start:start + chunk, None] == caster[None]
        w = 1 - u - v
        inside = ok & (u >= 0) & (v >= 0) & (w >= 0) & ~mine
        lo, hi = t_min[:, None], t_max[:, None]
        hit = inside & (t > lo) & (t < hi)
        visible[start:start + chunk] = ~hit.any(1)
        band = GRAZING_MARGIN * t_min[:, None]
        near_edge = ok & ~mine & (np.minimum(np.minimum(u, v), w) > -GRAZING_MARGIN) & (t > lo - band) & (t < hi + band)
        near_edge &= np.minimum(np.minimum(u, v), w) < GRAZING_MARGIN
        near_band = inside & ((np.abs(t - lo) < band) | (np.abs(t - hi) < band))
        robust[start:start + chunk] = ~(near_edge | near_band).any(1)
    return visible, robust


def _decoded(texture) -> np.ndarray:
    """A SPEC 12 texture as linear float64 RGB: uint8 through the sRGB EOTF, floats as they are."""
    t = np.asarray(texture)
    rgb = t[..., :3]
    if t.dtype == np.uint8:
        c = rgb.astype(float) / 255.0
        return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return rgb.astype(float)


def texel_lookup(texture, u, v, interpolation="linear", extension="repeat") -> np.ndarray:
    """SPEC 12's texel lookup at arrays u, v: texel (row i from the top, column j) centred at
    ((j + 0.5) / w, 1 - (i + 0.5) / h)."""
    tex = _decoded(texture)
    h, w = tex.shape[:2]
    u = np.asarray(u, float)
    v = np.asarray(v, float)
    inside = (u >= 0) & (u <= 1) & (v >= 0) & (v <= 1)
    if extension == "repeat":
        u, v = u - np.floor(u), v - np.floor(v)
    x, y = u * w, (1 - v) * h  # texel-space, y down from the top row

    def fetch(i, j):
        """Texels at integer rows i and columns j after the extension; black where clip has none."""
        if extension == "repeat":
            return tex[np.mod(i, h), np.mod(j, w)]
        if extension == "extend":
            return tex[np.clip(i, 0, h - 1), np.clip(j, 0, w - 1)]
        ok = (i >= 0) & (i < h) & (j >= 0) & (j < w)
        return np.where(ok[..., None], tex[np.clip(i, 0, h - 1), np.clip(j, 0, w - 1)], 0.0)

    if interpolation == "closest":
        # The cell holding (u, v); u or v exactly 1 (the far edge) is the last texel's.
        j = np.minimum(np.floor(np.clip(x, -2.0, w + 2.0)).astype(np.int64), w - 1)
        i = np.minimum(np.floor(np.clip(y, -2.0, h + 2.0)).astype(np.int64), h - 1)
        out = fetch(i, j)
    else:
        xs, ys = np.clip(x, -2.0, w + 2.0) - 0.5, np.clip(y, -2.0, h + 2.0) - 0.5
        j0, i0 = np.floor(xs).astype(np.int64), np.floor(ys).astype(np.int64)
        fx, fy = (xs - j0)[..., None], (ys - i0)[..., None]
        top = fetch(i0, j0) * (1 - fx) + fetch(i0, j0 + 1) * fx
        bottom = fetch(i0 + 1, j0) * (1 - fx) + fetch(i0 + 1, j0 + 1) * fx
        out = top * (1 - fy) + bottom * fy
    if extension == "clip":
        out = np.where(inside[..., None], out, 0.0)
    return out


def albedo(scene: dict, t: np.ndarray, b: np.ndarray) -> np.ndarray:
    """SPEC 12's T at hits on triangles t with barycentrics b: texel colour times corner colour,
    clamped to [0, 1]; 1 where the material has neither."""
    out = np.ones((len(t), 3))
    mats = scene["materials"]
    mat_index = np.asarray(scene["material"])[t]
    for m, material in enumerate(mats):
        sel = mat_index == m
        if not sel.any():
            continue
        colour = np.ones((int(sel.sum()), 3))
        texture = material.get("diffuse_texture")
        if texture is not None:
            uv = np.einsum("nk,nkc->nc", b[sel], np.asarray(scene["uv"], float)[t[sel]])
            colour = texel_lookup(scene["textures"][texture["texture"]], uv[:, 0], uv[:, 1],
                                  texture.get("interpolation", "linear"), texture.get("extension", "repeat"))
        if material.get("use_corner_color"):
            colour = colour * np.einsum("nk,nkc->nc", b[sel], np.asarray(scene["corner_color"], float)[t[sel]])
        out[sel] = np.clip(colour, 0, 1)
    return out


def shade(scene: dict, ids: np.ndarray, bary: np.ndarray):
    """SPEC 3 at every visible pixel. Returns (image, well_conditioned): the second is False where a
    pixel sits within rounding of a discontinuity (spot cut-off, N.L = 0), where float32 and
    float64 may legitimately disagree."""
    cam = scene["camera"]
    h, w = ids.shape
    image = np.zeros((h, w, 3))
    stable = np.ones((h, w), bool)
    covered = ids >= 0
    if not covered.any():
        return image, stable
    tris = np.asarray(scene["triangles"], float)
    normals = np.asarray(scene["normals"], float).copy()
    face = _unit(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]))
    zero = np.all(normals == 0, axis=-1)
    normals[zero] = np.broadcast_to(face[:, None, :], normals.shape)[zero]

    t = ids[covered]
    b = bary[covered]
    P = np.einsum("nk,nkc->nc", b, tris[t])
    N = _unit(np.einsum("nk,nkc->nc", b, normals[t]))
    w2c = np.asarray(cam["world_to_camera"], float)
    c2w = np.linalg.inv(w2c)
    projection = np.asarray(cam["projection"], float)
    if np.array_equal(projection[3], [0, 0, 0, 1]):
        V = np.broadcast_to(_unit(c2w[:3, 2]), P.shape)
    else:
        V = _unit(c2w[:3, 3] - P)
    M = 2 * N * np.sum(N * V, -1, keepdims=True) - V

    mats = [_material(m) for m in scene["materials"]]
    mat_index = np.asarray(scene["material"])[t]
    def per_pixel(key):
        return np.stack([mats[i][key] for i in range(len(mats))])[mat_index]
    ka, kd, ks, ke = (per_pixel(k) for k in ("ambient", "diffuse", "specular", "emission"))
    shin = np.array([mats[i]["shininess"] for i in range(len(mats))])[mat_index]
    # SPEC 12: I = ke + T A + S, T the albedo (1 without textures or corner colours).
    lit = ka * np.asarray(scene.get("ambient", (0.2, 0.2, 0.2)), float)
    specular = np.zeros_like(lit)
    ok = np.ones(len(t), bool)
    for raw in scene.get("lights", []):
        l = _light(raw)
        visible = np.ones(len(t), bool)
        if l["shadow"]:
            visible, robust = shadow_visibility(scene, P, t, l)
            ok &= robust
        if l["type"] == "sun":
            L = np.broadcast_to(-_unit(l["direction"]), P.shape)
            att = np.ones(len(t))
        else:
            d = l["position"] - P
            dist = np.linalg.norm(d, axis=-1)
            L = _unit(d)
            k0, k1, k2 = l["attenuation"]
            att = 1.0 / (k0 + k1 * dist + k2 * dist ** 2)
        spot = np.ones(len(t))
        if l["type"] == "spot" and l["spot_cutoff"] != 180.0:
            c = -np.sum(L * _unit(l["direction"]), -1)
            cos_cut = np.cos(np.radians(l["spot_cutoff"]))
            spot = np.where(c >= cos_cut, np.maximum(c, 0) ** l["spot_exponent"], 0.0)
            ok &= np.abs(c - cos_cut) > 1e-5
        ndotl = np.sum(N * L, -1)
        ok &= np.abs(ndotl) > 1e-5
        diff = np.maximum(ndotl, 0)
        spec = np.where(ndotl > 0, np.maximum(np.sum(M * L, -1), 0) ** shin, 0.0)
        factor = (att * spot * visible)[:, None]
        lit = lit + factor * (ka * l["ambient"] + kd * l["diffuse"] * diff[:, None])
        specular = specular + factor * ks * l["specular"] * spec[:, None]
    image[covered] = np.clip(ke + albedo(scene, t, b) * lit + specular, 0, 1)
    stable[covered] = ok
    return image, stable


def render_reference(scene: dict):
    ids, bary = cast(scene)
    image, stable = shade(scene, ids, bary)
    return ids, image, stable


def interior_mask(ids: np.ndarray, margin: int = 1) -> np.ndarray:
    """Covered pixels whose neighbourhood (within `margin`) shows the same triangle."""
    h, w = ids.shape
    padded = np.pad(ids, margin, constant_values=-2)
    same = ids >= 0
    for dy in range(-margin, margin + 1):
        for dx in range(-margin, margin + 1):
            same &= padded[margin + dy:margin + dy + h, margin + dx:margin + dx + w] == ids
    return same


def distance_to_edge_in_pixels(scene: dict, triangle: int, row: int, column: int) -> float:
    """How far (in pixels) the centre of pixel (row, column) lies from the boundary of the triangle's
    projection; inf when a corner is behind the eye, where the projection is no triangle."""
    cam = scene["camera"]
    clip = (np.asarray(cam["projection"], float) @ np.asarray(cam["world_to_camera"], float)
            @ np.c_[np.asarray(scene["triangles"][triangle], float), np.ones(3)].T).T
    if (clip[:, 3] <= 0).any():
        return math.inf
    ndc = clip[:, :2] / clip[:, 3:4]
    corners = np.c_[(ndc[:, 0] + 1) / 2 * cam["width"], (1 - ndc[:, 1]) / 2 * cam["height"]]
    p = np.array([column + 0.5, row + 0.5])
    distances = []
    for a, b in ((0, 1), (1, 2), (2, 0)):
        e = corners[b] - corners[a]
        t = np.clip(np.dot(p - corners[a], e) / max(np.dot(e, e), 1e-300), 0.0, 1.0)
        distances.append(np.linalg.norm(p - (corners[a] + t * e)))
    return float(min(distances))
