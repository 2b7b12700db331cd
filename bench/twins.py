"""Twins of one scene (textured or not, shadowed or not) timed against each other: each variant
renders every twin in turn, repeat after repeat, into the same reused output arrays, so that the
machine's drift hits them alike."""

from __future__ import annotations

import statistics

import adaptive_shading


def time_twins(twins: dict, variants: dict, size: tuple, repeats: int, keys: tuple, keep=None) -> tuple[dict, dict]:
    """({variant: {twin: median total ms}}, {variant: {twin: {key: the last frame's stats[key]}}}).
    `keep(variant, twin, result, entry)`, if given, may add to a frame's entry."""
    reused = adaptive_shading.frame_arrays(*size)
    times = {v: {name: [] for name in twins} for v in variants}
    stats = {v: {} for v in variants}
    for _ in range(repeats):
        for v, settings in variants.items():
            for name, scene in twins.items():
                result = adaptive_shading.render(scene, settings, out=reused)
                times[v][name].append(result["stats"]["time_ms"]["total"])
                stats[v][name] = {k: result["stats"][k] for k in keys}
                if keep is not None:
                    keep(v, name, result, stats[v][name])
    return {v: {name: statistics.median(t) for name, t in by.items()} for v, by in times.items()}, stats
