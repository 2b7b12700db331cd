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
    from matplotlib.ticker import MaxNLocator

    axes[3].xaxis.set_major_locator(MaxNLocator(integer=True))  # frames are whole numbers
    axes[3].legend(loc="upper right")
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[0].set_title("Adaptive Sample Shading, per frame")
    path = Path(path)
    partial = temporary_beside(path)
    fig.savefig(partial, dpi=80, format="png")
    plt.close(fig)
    os.replace(partial, path)


TIMELINE_SAMPLES = 48  # the first samples of the scanline: a stretch as long as the paper's figure

CLASS_STYLE = {1: ("edge", "#e0b000"), 2: ("regular", "#1a59ff"), 3: ("adaptive", "#ff00ff")}


def plot_pipe_timeline(path: Path, hardware: dict, title: str = "") -> None:
    """One scanline's samples on the lighting pipe, as the paper's Fig. 6: per sample (the first
    TIMELINE_SAMPLES to enter) a bar from the clock its first evaluation entered the pipe to the clock
    its result left, coloured by class."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    events = sorted(hardware["timeline"])[:TIMELINE_SAMPLES]
    if not events:
        return
    start = events[0][0]
    fig, ax = plt.subplots(figsize=(10, 0.9 + 0.18 * len(events)), constrained_layout=True)
    for y, (issue, out, x, work, kind) in enumerate(events):
        name, colour = CLASS_STYLE.get(kind, ("sample", "grey"))
        ax.barh(y, max(work, 1), left=issue - start, color=colour, height=0.8)
        ax.barh(y, out - issue - max(work, 1), left=issue - start + max(work, 1), color=colour, alpha=0.25, height=0.8)
        ax.text(issue - start - 0.5, y, f"{'AS' if kind == 3 else 'S'}{x}", ha="right", va="center", fontsize=7)
    handles = [plt.Rectangle((0, 0), 1, 1, color=c) for _, c in CLASS_STYLE.values()]
    ax.legend(handles, [n for n, _ in CLASS_STYLE.values()], loc="lower right", fontsize=8)
    ax.set_yticks([])
    ax.invert_yaxis()
    ax.set_xlabel(f"clock (from {start}); solid: evaluations entering, faint: in the pipe "
                  f"(latency {hardware['latency']})")
    ax.set_title(title or f"Scanline {hardware['timeline_row']} on the lighting pipe: {hardware['cycles']} cycles for "
                 f"the frame, {100 * hardware['pipe_utilization']:.1f} % busy")
    path = Path(path)
    partial = temporary_beside(path)
    fig.savefig(partial, dpi=80, format="png")
    plt.close(fig)
    os.replace(partial, path)
