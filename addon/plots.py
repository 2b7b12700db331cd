"""Pictures of per-frame figures (matplotlib with the Agg backend, no display; no bpy)."""

from __future__ import annotations

import os
from pathlib import Path

from .image_files import temporary_beside


def plot_frames(path: Path, records: list, jitter_tolerance: float | None = None) -> None:
    """stats.png: sampled %, cost ratio, errors and flicker per frame, worst flicker frames marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    frames = [r["frame"] for r in records]
    series = lambda key, scale=1.0: [None if r.get(key) is None else r[key] * scale for r in records]
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True, constrained_layout=True)
    axes[0].plot(frames, series("sampled_fraction", 100), marker=".", color="tab:blue")
    axes[0].set_ylabel("sampled %")
    axes[1].plot(frames, series("cost_ratio"), marker=".", color="tab:green")
    axes[1].set_ylabel("cost ratio")
    axes[2].plot(frames, series("mean_error", 255), marker=".", label="mean")
    axes[2].plot(frames, series("max_error", 255), marker=".", label="max")
    axes[2].set_ylabel("error (/255)")
    axes[2].legend(loc="upper right")
    for key, label in (("flicker_mean", "mean"), ("flicker_p99", "99th percentile"), ("flicker_max", "max")):
        axes[3].plot(frames, series(key, 255), marker=".", label=label)
    if jitter_tolerance is not None:
        axes[3].axhline(jitter_tolerance * 255, color="red", linestyle="--", label="tolerance")
    popping = [r["frame"] for r in records if r.get("popping")]
    if popping:
        axes[3].plot(popping, [0] * len(popping), "v", color="black", label="popping")
    axes[3].set_ylabel("flicker (/255)")
    axes[3].set_xlabel("frame")
    axes[3].legend(loc="upper right")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title("Adaptive Sample Shading, per frame")
    path = Path(path)
    partial = temporary_beside(path)
    fig.savefig(partial, dpi=80, format="png")
    plt.close(fig)
    os.replace(partial, path)
