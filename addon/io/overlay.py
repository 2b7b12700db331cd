"""The sample-class overlay of SPEC 6, and display encoding for images people look at (numpy only)."""

from __future__ import annotations

import numpy as np

BACKGROUND, EDGE, REGULAR, ADAPTIVE, INTERPOLATED = range(5)
CLASS_NAMES = {BACKGROUND: "background", EDGE: "edge", REGULAR: "regular", ADAPTIVE: "adaptive",
               INTERPOLATED: "interpolated"}
# Linear RGB, SPEC 6.
CLASS_COLOURS = {EDGE: (1.0, 0.85, 0.0), REGULAR: (0.1, 0.35, 1.0), ADAPTIVE: (1.0, 0.0, 1.0)}
INTERPOLATED_BRIGHTNESS = 0.35


_CLASS_RGBA = np.zeros((256, 4), dtype=np.float32)
for _code, _colour in CLASS_COLOURS.items():
    _CLASS_RGBA[_code] = (*_colour, 1.0)
_CLASS_RGBA[INTERPOLATED] = (INTERPOLATED_BRIGHTNESS,) * 3 + (1.0,)
_SCALES_IMAGE = np.zeros(256, dtype=bool)
_SCALES_IMAGE[INTERPOLATED] = True


def class_overlay(image: np.ndarray, sample_class: np.ndarray, shown_classes=None) -> np.ndarray:
    """Linear RGBA float32 (H, W, 4): sample colours, interpolated pixels as the result darkened to
    35 %, background transparent black. With `shown_classes` (class codes), the other classes are
    transparent too, so the result shows through them."""
    rgba = _CLASS_RGBA[sample_class]
    interpolated = _SCALES_IMAGE[sample_class][..., None]
    rgba[..., :3] *= np.where(interpolated, image, np.float32(1.0))
    if shown_classes is not None:
        rgba[~np.isin(sample_class, list(shown_classes)), 3] = 0.0
    return rgba


def blend_over(image: np.ndarray, overlay_rgba: np.ndarray, opacity: float) -> np.ndarray:
    """The overlay laid over the image with the given opacity (0..1), linear RGB."""
    if not 0.0 <= opacity <= 1.0:
        raise ValueError(f"opacity must lie in [0, 1], got {opacity}")
    alpha = overlay_rgba[..., 3:4] * np.float32(opacity)
    return (image * (1.0 - alpha) + overlay_rgba[..., :3] * alpha).astype(np.float32)


def linear_to_srgb(linear: np.ndarray) -> np.ndarray:
    """The sRGB transfer function (IEC 61966-2-1), as Blender's "Standard" view transform applies it."""
    x = np.clip(linear, 0.0, 1.0).astype(np.float64)
    encoded = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1.0 / 2.4) - 0.055)
    return encoded.astype(np.float32)


# Linear values quantised to 16 bits, then encoded: the 8-bit sRGB value of every 1/65535 step.
_SRGB_LUT = np.round(linear_to_srgb(np.linspace(0.0, 1.0, 65536)) * 255.0).astype(np.uint8)


def to_display_uint8(linear: np.ndarray) -> np.ndarray:
    """Linear RGB(A) to 8-bit display values (sRGB-encoded through a 16-bit table, within one step
    of the exact transfer function); alpha stays linear."""
    linear = np.asarray(linear, dtype=np.float32)
    steps = (np.clip(linear, 0.0, 1.0) * np.float32(65535.0) + np.float32(0.5)).astype(np.uint16)
    out = np.take(_SRGB_LUT, steps)  # the same values as _SRGB_LUT[steps], in half the time
    if linear.shape[-1] == 4:
        out[..., 3] = np.round(np.clip(linear[..., 3], 0.0, 1.0) * 255.0).astype(np.uint8)
    return out


# The 8-bit display RGBA of each class's constant colour (alpha linear), each pixel's four bytes
# as one word, so a frame's overlay is one table lookup a pixel; interpolated ones are replaced by
# the darkened result in class_overlay_display.
_CLASS_DISPLAY_WORDS = to_display_uint8(_CLASS_RGBA).view(np.uint32).reshape(256)


def class_overlay_display(image: np.ndarray, sample_class: np.ndarray) -> np.ndarray:
    """The overlay as 8-bit display RGBA (H, W, 4), the same bytes as
    to_display_uint8(class_overlay(image, sample_class)) in less than half the time (a batch writes
    one for every frame)."""
    shape = sample_class.shape
    words = np.take(_CLASS_DISPLAY_WORDS, sample_class)
    darkened = np.empty(shape + (4,), np.uint8)
    darkened[..., :3] = to_display_uint8(image * _CLASS_RGBA[INTERPOLATED, :3])
    darkened[..., 3] = _CLASS_DISPLAY_WORDS[INTERPOLATED:INTERPOLATED + 1].view(np.uint8)[3]
    np.copyto(words, darkened.view(np.uint32).reshape(shape), where=sample_class == INTERPOLATED)
    return words.view(np.uint8).reshape(shape + (4,))


# A dark-to-bright ramp (black, purple, orange, pale yellow): linear RGB control points.
_HEAT = np.array([[0.0, 0.0, 0.0], [0.12, 0.02, 0.3], [0.75, 0.12, 0.05], [1.0, 0.55, 0.0], [1.0, 1.0, 0.7]],
                 dtype=np.float32)


def error_heatmap(error: np.ndarray, full_scale: float) -> np.ndarray:
    """Linear RGB (H, W, 3) picture of a per-pixel error map: black is exact, pale yellow is
    `full_scale` (the threshold, say) or more."""
    if not full_scale > 0:
        raise ValueError(f"full_scale must be positive, got {full_scale}")
    x = np.clip(np.asarray(error, dtype=np.float32) / np.float32(full_scale), 0.0, 1.0) * (len(_HEAT) - 1)
    low = np.minimum(np.floor(x).astype(np.int64), len(_HEAT) - 2)
    f = (x - low)[..., None]
    return (_HEAT[low] * (1 - f) + _HEAT[low + 1] * f).astype(np.float32)
