"""The image-error and jitter measures of SPEC 8 (numpy only)."""

from __future__ import annotations

import math

import numpy as np


def pixel_error(image: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Per pixel, the largest channel difference max_c |A - R|."""
    return np.abs(image.astype(np.float64) - reference.astype(np.float64)).max(axis=-1)


def image_errors(image: np.ndarray, reference: np.ndarray, covered: np.ndarray, threshold: float) -> dict:
    """max_error, mean_error, psnr_db (RGB, peak 1), over_threshold and over_8bit, over covered pixels."""
    if not covered.any():
        return {"max_error": 0.0, "mean_error": 0.0, "psnr_db": math.inf, "over_threshold": 0.0, "over_8bit": 0.0}
    e = pixel_error(image, reference)[covered]
    squared = (image.astype(np.float64) - reference.astype(np.float64))[covered] ** 2
    mse = float(squared.mean())
    return {
        "max_error": float(e.max()),
        "mean_error": float(e.mean()),
        "psnr_db": math.inf if mse == 0 else 10.0 * math.log10(1.0 / mse),
        "over_threshold": float((e > threshold).mean()),
        "over_8bit": float((e > 1.0 / 255.0).mean()),
    }
