"""Animations: per-frame records and output files, the jitter pair of each frame, and the merge of every
record in an output folder into stats.json, stats.csv and stats.png (numpy, OpenImageIO, matplotlib;
no bpy). The batch tool and the Blender operators share it.

An output folder holds, per frame N: NNNN.png, NNNN_classes.png, NNNN.exr and frames/NNNN.json. The
record is written last, so a frame counts as done exactly when its record exists. stats.json is
rebuilt from the records alone and holds no wall-clock figures, so runs on disjoint chunks of frames
merge into the same bytes as one full run (timings go to stats.csv and timings.json).
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .approximations import merged as merged_approximations
from .frame import Frame
from .image_files import (json_safe, read_exr_channels, temporary_beside, write_display_png, write_json,
                          write_linear_exr, write_overlay_png)
from .metrics import flicker_map, flicker_stats, flip_mean, popping_map
from .overlay import error_heatmap

RECORDS = "frames"
POPPING_LIMIT = 1.0 / 255.0  # a local-lighting jump a display can show
CSV_COLUMNS = ["frame", "sampled_fraction", "cost_ratio", "light_evaluations", "covered_pixels", "edge_samples",
               "regular_samples", "adaptive_samples", "interpolated_pixels", "threshold", "max_error", "mean_error",
               "psnr_db", "over_threshold", "over_8bit", "flip_mean", "flicker_mean", "flicker_p99", "flicker_max",
               "popping", "popping_max", "popping_pixels", "pipe_cycles", "fps_at_80mhz", "time_total_ms"]


class OutputError(Exception):
    """The output folder holds something that cannot be merged; the message says what."""


def stem(frame: int) -> str:
    return f"{frame:04d}" if frame >= 0 else f"-{-frame:04d}"


def frame_ranges(frames) -> str:
    """Frame numbers as the batch tool's --frames reads them: runs as A-B, joined by commas."""
    numbers = sorted(set(frames))
    runs = []
    for n in numbers:
        if runs and n == runs[-1][1] + 1:
            runs[-1][1] = n
        else:
            runs.append([n, n])
    return ",".join(str(a) if a == b else f"{a}-{b}" for a, b in runs)


def file_sha256(path) -> str | None:
    """A saved .blend's content hash: frames rendered from another version of it are not reused."""
    if not path or not Path(path).is_file():
        return None
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def file_settings(settings: dict, reference: bool, popping: bool, resolution_percent: int | None, scene_name: str,
                  scene_sha256: str | None) -> dict:
    """What a frame's files depend on: a frame stored with other file settings is never reused. The thread
    count is left out, since it changes no byte of the output."""
    return {**{k: v for k, v in settings.items() if k != "threads"}, "reference": reference, "popping": popping,
            "resolution_percent": resolution_percent, "scene": scene_name, "scene_sha256": scene_sha256}


def frames_done(out: Path, frames, expected: dict) -> list[int]:
    """The frames of `frames` that `out` holds whole (record and images), stored with file settings that
    agree with `expected` on every key it has."""
    wanted = json_safe(expected)
    done = []
    for number in frames:
        try:
            stored = json.loads((Path(out) / RECORDS / f"{stem(number)}.json").read_text())["settings"]
        except (OSError, ValueError, KeyError, TypeError):
            continue
        name = stem(number)
        if all(stored.get(k) == v for k, v in wanted.items()) and all(
                (Path(out) / f"{name}{suffix}").exists() for suffix in (".png", "_classes.png", ".exr")):
            done.append(number)
    return done


@dataclass
class PairImages:
    """What the jitter pair (t - 1, t) needs of a frame."""

    image: np.ndarray
    reference: np.ndarray | None
    unculled: np.ndarray | None  # the frame with local lighting off, for popping
    covered: np.ndarray


def pair_images(frame: Frame, unculled: np.ndarray | None) -> PairImages:
    ref = frame.reference["image"] if frame.reference is not None else None
    return PairImages(frame.result["image"], ref, unculled, frame.result["triangle_id"] >= 0)


# Stats that say how a frame was computed, not what it is: they differ between a run in one piece and
# the same frames in chunks (a chunk's first frame finds nothing cached), so records leave them out.
HOW_COMPUTED = ("time_ms", "surface_topology_reused", "geometry_reused", "background_kept")


def frame_record(number: int, frame: Frame, current: PairImages, previous: PairImages | None) -> dict:
    """The figures of one frame: the core's stats (timings and cache use apart), errors, FLIP, flicker
    and popping."""
    stats = frame.stats
    record = {"frame": number, **{k: v for k, v in stats.items() if k not in HOW_COMPUTED}}
    if frame.reference is not None:
        record["flip_mean"] = flip_mean(frame.result["image"], frame.reference["image"])
    flicker = popping = None
    if previous is not None and current.reference is not None and previous.reference is not None:
        covered = current.covered | previous.covered
        flicker = flicker_map(current.image, previous.image, current.reference, previous.reference, covered)
        record.update(flicker_stats(flicker, covered))
        if current.unculled is not None and previous.unculled is not None:
            popping = popping_map(current.image, current.unculled, previous.image, previous.unculled, covered)
            record["popping_max"] = float(popping.max())
            record["popping_pixels"] = int((popping > POPPING_LIMIT).sum())
            record["popping"] = record["popping_max"] > POPPING_LIMIT
    return record, flicker, popping


def frame_writes(out: Path, number: int, frame: Frame, current: PairImages, record: dict, settings: dict,
                 flicker=None, popping=None, time_ms=None, settings_source=None):
    """The frame's files as two steps: the image writes (independent of each other, so they may run
    at once), and the record, to run after all of them: its existence marks the frame done."""
    name = stem(number)
    result = frame.result
    channels = {"R": result["image"][..., 0], "G": result["image"][..., 1], "B": result["image"][..., 2]}
    if frame.reference is not None:
        for i, c in enumerate("RGB"):
            channels[f"reference.{c}"] = frame.reference["image"][..., i]
        channels["error"] = frame.error_map
    channels["sample_class"] = result["sample_class"].astype(np.float32)
    if current.unculled is not None:
        for i, c in enumerate("RGB"):
            channels[f"unculled.{c}"] = current.unculled[..., i]
    if flicker is not None:
        channels["flicker"] = flicker.astype(np.float32)
    if popping is not None:
        channels["popping"] = popping.astype(np.float32)
    images = [
        lambda: write_display_png(out / f"{name}.png", result["image"]),
        lambda: write_overlay_png(out / f"{name}_classes.png", result["image"], result["sample_class"]),
        lambda: write_linear_exr(out / f"{name}.exr", channels),
    ]
    record_step = lambda: write_json(out / RECORDS / f"{name}.json",
                                     {"settings": settings, "record": record, "time_ms": time_ms or {},
                                      **({"settings_source": settings_source} if settings_source else {})})
    return images, record_step


def _stored(out: Path, number: int, settings: dict) -> dict | None:
    """The frame's record file, if the frame is in the folder with these settings."""
    try:
        data = json.loads((out / RECORDS / f"{stem(number)}.json").read_text())
        return data if data["settings"] == json_safe(settings) else None
    except (OSError, ValueError, KeyError):
        return None


def read_pair_images(out: Path, number: int, settings: dict) -> PairImages | None:
    """The jitter-pair images of a frame already in the folder with the same settings, else None."""
    return _pair_from_exr(out / f"{stem(number)}.exr") if _stored(out, number, settings) is not None else None


def _pair_from_exr(exr: Path) -> PairImages | None:
    try:
        ch = read_exr_channels(exr)
    except OSError:
        return None
    rgb = lambda prefix: np.stack([ch[f"{prefix}{c}"] for c in "RGB"], -1) if f"{prefix}R" in ch else None
    image = rgb("")
    if image is None:
        return None
    return PairImages(image, rgb("reference."), rgb("unculled."), ch["sample_class"] > 0)


def kept_frame(out: Path, number: int, settings: dict):
    """(record, PairImages) of a frame rendered into the folder with these settings with all its files
    there, else None."""
    data = _stored(out, number, settings)
    name = stem(number)
    if data is None or not all((out / f"{name}{suffix}").exists() for suffix in (".png", "_classes.png", ".exr")):
        return None
    return data["record"], _pair_from_exr(out / f"{name}.exr")


def load_records(out: Path):
    """(settings, {frame: record}, {frame: time_ms}, {setting: where it came from}) of every frame in the
    folder; a setting whose frames say different things ("file", "flag") gets them all, joined by " + "."""
    folder = out / RECORDS
    records, times, settings, sources = {}, {}, None, {}
    for path in sorted(folder.glob("*.json")) if folder.exists() else []:
        try:
            data = json.loads(path.read_text())
            record = data["record"]
            frame_settings = data["settings"]
        except (OSError, ValueError, KeyError) as e:
            raise OutputError(f"{path} is not a frame record ({e})") from None
        if settings is None:
            settings = frame_settings
        elif frame_settings != settings:
            raise OutputError(f"{path.name} was rendered with other settings than the rest of {out}: "
                              "use one output folder per set of settings")
        records[int(record["frame"])] = record
        times[int(record["frame"])] = data.get("time_ms", {})
        for name, source in data.get("settings_source", {}).items():
            sources.setdefault(name, set()).add(source)
    return settings, records, times, {name: " + ".join(sorted(found)) for name, found in sources.items()}


def _spread(values):
    values = [v for v in values if v is not None]
    if not values:
        return None
    return {"mean": float(np.mean(values)), "min": float(np.min(values)), "max": float(np.max(values))}


def _worst(records, key, count=5):
    ranked = sorted((r for r in records if r.get(key) is not None), key=lambda r: (-r[key], r["frame"]))
    return [{"frame": r["frame"], key: r[key]} for r in ranked[:count]]


def summarise(records: list, jitter_tolerance: float | None) -> tuple[dict, dict]:
    summary = {
        "frames": len(records),
        "first_frame": records[0]["frame"] if records else None,
        "last_frame": records[-1]["frame"] if records else None,
        "sampled_fraction": _spread([r["sampled_fraction"] for r in records]),
        "cost_ratio": _spread([r["cost_ratio"] for r in records]),
        "mean_error": _spread([r.get("mean_error") for r in records]),
        "max_error": _spread([r.get("max_error") for r in records]),
        "worst_frames": {key: _worst(records, key) for key in ("max_error", "mean_error", "flicker_p99")},
    }
    with_flicker = [r for r in records if r.get("flicker_p99") is not None]
    over = [r["frame"] for r in with_flicker if jitter_tolerance is not None and r["flicker_p99"] > jitter_tolerance]
    jitter = {
        "tolerance": jitter_tolerance,
        "frames_checked": len(with_flicker),
        "flicker_p99": _spread([r["flicker_p99"] for r in with_flicker]),
        "flicker_max": _spread([r["flicker_max"] for r in with_flicker]),
        "worst_frames": _worst(with_flicker, "flicker_p99"),
        "frames_over_tolerance": over,
        "popping_frames": [r["frame"] for r in records if r.get("popping")],
        "passed": None if jitter_tolerance is None else not over,
    }
    return summary, jitter


def merge(out: Path, jitter_tolerance: float | None = None, expected_frames=None) -> dict:
    """Rebuilds stats.json, stats.csv, timings.json, stats.png and flicker_worst.png from the records. With
    expected_frames, refuses (and writes nothing) unless every one of them has its record."""
    settings, by_frame, times, sources = load_records(out)
    if settings is None:
        raise OutputError(f"{out} holds no rendered frames")
    missing = sorted(set(expected_frames or ()) - set(by_frame))
    if missing:
        raise OutputError(f"{len(missing)} of the {len(set(expected_frames))} frames are missing from {out}: "
                          f"{frame_ranges(missing)}; nothing was merged (render them, then merge again)")
    records = [by_frame[n] for n in sorted(by_frame)]
    summary, jitter = summarise(records, jitter_tolerance)
    sources = {name: source for name, source in sources.items() if name in settings}  # threads: no byte changes
    stats = {"settings": {**settings, "jitter_tolerance": jitter_tolerance},
             **({"settings_source": sources} if sources else {}), "frames": records, "summary": summary,
             "jitter": jitter, "approximations": merged_approximations(r.get("approximations") for r in records)}
    write_json(out / "stats.json", stats)
    write_json(out / "timings.json", {str(n): times[n] for n in sorted(times)})
    _write_csv(out / "stats.csv", records, times)
    from .plots import plot_frames, plot_pipe_timeline

    plot_frames(out / "stats.png", records, jitter_tolerance)
    # The frame that costs the pipe the most clocks, drawn as the paper's Fig. 6.
    costly = [r for r in records if r.get("hardware") and r["hardware"]["timeline"]]
    if costly:
        worst_hw = max(costly, key=lambda r: (r["hardware"]["cycles"], -r["frame"]))
        plot_pipe_timeline(out / "pipe_timeline.png", worst_hw["hardware"],
                           f"Frame {worst_hw['frame']}, scanline {worst_hw['hardware']['timeline_row']}: "
                           f"{worst_hw['hardware']['cycles']} clocks, {worst_hw['hardware']['fps_at_80mhz']:.0f} fps "
                           f"at 80 MHz on {worst_hw['hardware']['pipes']} pipe(s)")
    worst = jitter["worst_frames"]
    if worst:
        channels = read_exr_channels(out / f"{stem(worst[0]['frame'])}.exr")
        if "flicker" in channels:
            scale = jitter_tolerance or max(worst[0]["flicker_p99"], 1.0 / 255.0)
            write_display_png(out / "flicker_worst.png", error_heatmap(channels["flicker"], scale))
    return stats


def _write_csv(path: Path, records: list, times: dict) -> None:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for r in records:
        hardware = r.get("hardware") or {}
        row = dict(r, time_total_ms=times.get(r["frame"], {}).get("total"), pipe_cycles=hardware.get("cycles"),
                   fps_at_80mhz=hardware.get("fps_at_80mhz"))
        writer.writerow(["" if row.get(c) is None else row.get(c) for c in CSV_COLUMNS])
    partial = temporary_beside(path)
    partial.write_text(buffer.getvalue())
    os.replace(partial, path)
