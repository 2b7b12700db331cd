"""Blender images and colour sources as the textures of SPEC 12 (numpy only, no bpy).

Blender's `Image.pixels` are floats with row 0 at the BOTTOM. A byte image's pixels are its stored
bytes / 255, not decoded by its colour space; a float image's are scene-linear already (Blender makes
float buffers linear when it loads them), apart from data ("Non-Color") images, which are raw.
SPEC 12 wants row 0 at the TOP, uint8 for sRGB-encoded data and float32 for linear data.
"""

from __future__ import annotations

import numpy as np

# Colour spaces whose byte data the core decodes exactly: sRGB's EOTF on uint8.
SRGB_SPACES = {"sRGB", "sRGB OETF", "Utility - sRGB - Texture"}
# Byte data that is linear Rec.709 (scene linear) or not colour at all: passed on as float32.
LINEAR_SPACES = {"Linear", "Linear Rec.709", "scene_linear", "Non-Color", "Raw", "Utility - Raw",
                 "Utility - Linear - sRGB"}
# Pure power-law encodings of Rec.709 primaries: decoded here, exactly, into float32.
GAMMA_SPACES = {"Gamma 1.8 Encoded Rec.709": 1.8, "Gamma 2.2 Encoded Rec.709": 2.2,
                "Gamma 2.4 Encoded Rec.709": 2.4, "Rec.1886": 2.4}

# Blender's colour-to-float conversion: scene-linear Rec.709 luminance.
LUMINANCE = np.array([0.2126, 0.7152, 0.0722])


def srgb_to_linear(values: np.ndarray) -> np.ndarray:
    v = np.asarray(values, dtype=np.float64)
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


def luminance(rgb) -> float:
    return float(np.dot(LUMINANCE, np.asarray(rgb, dtype=np.float64)[:3]))


def _rgb(pixels: np.ndarray) -> np.ndarray:
    """(h, w, c) -> (h, w, 3): grey images repeat their one channel; alpha is dropped (the core ignores it)."""
    channels = pixels.shape[-1]
    if channels >= 3:
        return pixels[..., :3]
    return np.repeat(pixels[..., :1], 3, axis=-1)  # grey, or grey and alpha


def image_texture(pixels: np.ndarray, width: int, height: int, channels: int, is_float: bool,
                  colour_space: str) -> tuple[np.ndarray, list[str]]:
    """A Blender image's flat `pixels` as a SPEC 12 texture (row 0 at the top), and what was approximated
    (messages; empty when exact)."""
    notes = []
    image = np.flipud(np.asarray(pixels, dtype=np.float32).reshape(height, width, channels))
    rgb = _rgb(image)
    if is_float or colour_space in LINEAR_SPACES:
        texture = np.ascontiguousarray(rgb, dtype=np.float32)
    elif colour_space in GAMMA_SPACES:
        texture = np.ascontiguousarray(np.clip(rgb, 0.0, 1.0) ** GAMMA_SPACES[colour_space], dtype=np.float32)
    elif colour_space in SRGB_SPACES:
        texture = np.ascontiguousarray(np.rint(np.clip(rgb, 0.0, 1.0) * 255.0), dtype=np.uint8)
    elif colour_space.startswith(("Linear ", "ACES2065", "ACEScg")):
        notes.append(f"colour space '{colour_space}' is read as Linear Rec.709 (its primaries are not converted)")
        texture = np.ascontiguousarray(rgb, dtype=np.float32)
    else:
        notes.append(f"colour space '{colour_space}' is decoded as sRGB")
        texture = np.ascontiguousarray(np.rint(np.clip(rgb, 0.0, 1.0) * 255.0), dtype=np.uint8)
    if texture.dtype == np.float32 and not np.isfinite(texture).all():
        notes.append("non-finite texels (NaN or infinity) are read as black")
        texture = np.nan_to_num(texture, nan=0.0, posinf=0.0, neginf=0.0)
    return texture, notes


def linear_mean(texture: np.ndarray) -> tuple:
    """The texture's mean linear RGB, as the core decodes it (uint8 through the sRGB EOTF)."""
    if texture.size == 0:
        return (0.0, 0.0, 0.0)
    if texture.dtype == np.uint8:
        table = srgb_to_linear(np.arange(256) / 255.0)
        counts = [np.bincount(texture[..., c].ravel(), minlength=256) for c in range(3)]
        return tuple(float(np.dot(table, n) / n.sum()) for n in counts)
    return tuple(float(v) for v in texture[..., :3].reshape(-1, 3).astype(np.float64).mean(axis=0))


def mix(blend: str, factor: float, a, b) -> tuple | None:
    """The result of a Mix (colour) node on constants, for the blend types whose formula is simple;
    None for the others."""
    f = min(max(float(factor), 0.0), 1.0)
    a, b = np.asarray(a, dtype=np.float64)[:3], np.asarray(b, dtype=np.float64)[:3]
    results = {"MIX": b, "MULTIPLY": a * b, "ADD": a + b, "SUBTRACT": a - b, "DARKEN": np.minimum(a, b),
               "LIGHTEN": np.maximum(a, b), "SCREEN": 1.0 - (1.0 - a) * (1.0 - b)}
    if blend not in results:
        return None
    return tuple(float(v) for v in a + (results[blend] - a) * f)


def affine_blend(blend: str, factor: float, constant, texture_first: bool) -> tuple | None:
    """(scale, offset) with mix(T, C) = scale * T + offset for the blends that are affine in the texture T
    (Mix and Add), T first or second; None for the others."""
    f = min(max(float(factor), 0.0), 1.0)
    c = tuple(float(v) for v in constant[:3])
    if blend == "MIX":
        return ((1.0 - f,) * 3, tuple(f * v for v in c)) if texture_first else ((f,) * 3, tuple((1.0 - f) * v for v in c))
    if blend == "ADD":
        return ((1.0,) * 3, tuple(f * v for v in c)) if texture_first else ((f,) * 3, c)
    return None


def baked(texture: np.ndarray, scale, offset, clamp: bool) -> np.ndarray:
    """scale * T + offset per texel, linear float32 (a byte texture decoded first), clipped at 0 (and at 1
    where the node clamps): exact under linear and closest filtering, which commute with it."""
    linear = srgb_to_linear(texture / 255.0) if texture.dtype == np.uint8 else texture.astype(np.float64)
    out = linear[..., :3] * np.asarray(scale, dtype=np.float64) + np.asarray(offset, dtype=np.float64)
    return np.ascontiguousarray(np.clip(out, 0.0, 1.0 if clamp else np.inf), dtype=np.float32)


def tint_keeping_mean(blend: str, factor: float, constant, texture_mean, texture_first: bool) -> tuple:
    """A tint k with k * texture's mean equal to the mean of mix(texture, constant): the nearest a
    per-pixel albedo of texture * k comes to a blend that is not a product."""
    a, b = (texture_mean, constant) if texture_first else (constant, texture_mean)
    blended = mix(blend, factor, a, b) or tuple(texture_mean)
    return tuple(float(m / t) if t > 1e-6 else 1.0 for m, t in zip(blended, texture_mean))


# Mean colours of procedural textures over their domain (what a texture's colour averages to).
PROCEDURAL_GREY = {"TEX_NOISE": 0.5, "TEX_MUSGRAVE": 0.5, "TEX_VORONOI": 0.5, "TEX_WAVE": 0.5,
                   "TEX_GRADIENT": 0.5, "TEX_MAGIC": 0.5, "TEX_WHITE_NOISE": 0.5, "TEX_GABOR": 0.5}


def procedural_mean(node_type: str, colour_inputs: dict) -> tuple | None:
    """A procedural texture's mean colour: the checker's two colours averaged, the brick's colours and
    mortar by their areas (about 0.1 mortar), about 0.5 grey for noise-like ones; None if unknown."""
    if node_type == "TEX_CHECKER":
        c1, c2 = colour_inputs.get("Color1"), colour_inputs.get("Color2")
        if c1 is not None and c2 is not None:
            return tuple(0.5 * (float(x) + float(y)) for x, y in zip(c1[:3], c2[:3]))
    if node_type == "TEX_BRICK":
        c1, c2, mortar = colour_inputs.get("Color1"), colour_inputs.get("Color2"), colour_inputs.get("Mortar")
        if c1 is not None and c2 is not None and mortar is not None:
            return tuple(0.45 * (float(x) + float(y)) + 0.1 * float(m) for x, y, m in zip(c1[:3], c2[:3], mortar[:3]))
    if node_type in PROCEDURAL_GREY:
        return (PROCEDURAL_GREY[node_type],) * 3
    return None
