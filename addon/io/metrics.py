"""The image-error and jitter measures of SPEC 8 (numpy only)."""

from __future__ import annotations

import math

import numpy as np


def channel_max(values: np.ndarray) -> np.ndarray:
    """The largest of the last axis's values (the channels), as max(axis=-1), in a fraction of its time
    on 3 channels (numpy reduces so short an axis slowly)."""
    out = values[..., 0].copy()
    for channel in range(1, values.shape[-1]):
        np.maximum(out, values[..., channel], out=out)
    return out


def pixel_error(image: np.ndarray, reference: np.ndarray, dtype=np.float64) -> np.ndarray:
    """Per pixel, the largest channel difference max_c |A - R|. For float32 images, dtype float32 gives
    the float64 result rounded to float32 (a subtraction is rounded once), in half the time."""
    return channel_max(np.abs(image.astype(dtype, copy=False) - reference.astype(dtype, copy=False)))


def image_errors(image: np.ndarray, reference: np.ndarray, covered: np.ndarray, threshold: float) -> dict:
    """max_error, mean_error, psnr_db (RGB, peak 1), over_threshold and over_8bit, over covered pixels."""
    if not covered.any():
        return {"max_error": 0.0, "mean_error": 0.0, "psnr_db": math.inf, "over_threshold": 0.0, "over_8bit": 0.0}
    # The covered pixels taken by index: much faster than a boolean mask over (H, W, 3).
    pixels = np.flatnonzero(covered)
    channels = image.shape[-1]
    difference = (np.take(image.reshape(-1, channels), pixels, axis=0).astype(np.float64)
                  - np.take(reference.reshape(-1, channels), pixels, axis=0))
    e = channel_max(np.abs(difference))
    mse = float(np.square(difference).mean())
    return {
        "max_error": float(e.max()),
        "mean_error": float(e.mean()),
        "psnr_db": math.inf if mse == 0 else 10.0 * math.log10(1.0 / mse),
        "over_threshold": float((e > threshold).mean()),
        "over_8bit": float((e > 1.0 / 255.0).mean()),
    }


def flicker_map(image, previous, reference, previous_reference, covered) -> np.ndarray:
    """SPEC 8: per pixel max_c |(A_t - A_t-1) - (R_t - R_t-1)|, zero where neither frame covers it."""
    a = image.astype(np.float64) - previous.astype(np.float64)
    r = reference.astype(np.float64) - previous_reference.astype(np.float64)
    return np.where(covered, np.abs(a - r).max(axis=-1), 0.0)


def flicker_stats(flicker: np.ndarray, covered: np.ndarray) -> dict:
    values = flicker[covered]
    if values.size == 0:
        return {"flicker_mean": 0.0, "flicker_p99": 0.0, "flicker_max": 0.0}
    return {"flicker_mean": float(values.mean()), "flicker_p99": float(np.percentile(values, 99)),
            "flicker_max": float(values.max())}


def popping_map(image, unculled, previous, previous_unculled, covered) -> np.ndarray:
    """Per pixel, how far the part of the image that local light analysis decides (the adaptive frame
    minus the same frame with local lighting off) jumped since the previous frame."""
    now = image.astype(np.float64) - unculled.astype(np.float64)
    before = previous.astype(np.float64) - previous_unculled.astype(np.float64)
    return np.where(covered, np.abs(now - before).max(axis=-1), 0.0)


def flip_mean(image, reference) -> float | None:
    """Mean FLIP (LDR, on the display-encoded images) where the flip-evaluator package is installed.
    Its inputs are checked here, as the package exits the process on bad arguments."""
    try:
        import flip_evaluator
    except ImportError:
        return None
    from .overlay import linear_to_srgb

    if image.shape != reference.shape or image.ndim != 3 or image.shape[2] != 3 or min(image.shape[:2]) < 2:
        return None
    test = np.ascontiguousarray(linear_to_srgb(image), dtype=np.float32)
    ref = np.ascontiguousarray(linear_to_srgb(reference), dtype=np.float32)
    if not (np.isfinite(test).all() and np.isfinite(ref).all()):
        return None
    _, mean, _ = flip_evaluator.evaluate(ref, test, "LDR", applyMagma=False)
    return float(mean)
