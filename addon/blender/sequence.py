"""Rendering a sequence of frames into an output folder (uses bpy): the batch tool and the
render_animation and jitter_check operators share it."""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import bpy

from ..io import animation
from ..io.frame import FrameArrays, core, shade_frame
from .extraction import export_scene


@dataclass
class FrameDone:
    index: int          # 1-based position in the sequence
    number: int         # the frame number
    record: dict
    wall_ms: float
    kept: bool = False  # already in the folder with the same settings
    warnings: list = field(default_factory=list)
    approximations: list = field(default_factory=list)  # io.approximations records (also in the record)


class ReusedArrays:
    """The core's output arrays for a sequence, reused round robin so that no frame faults in fresh
    memory: three sets, because while one frame renders the previous one is still the flicker
    pair's other half and an older one may still be being written to its files. A set is handed out
    again only once the writes queued with it are done."""

    count = 3

    def __init__(self):
        self._sets, self._next = [], 0

    def take(self, width: int, height: int, reference: bool) -> dict:
        """{"result", "reference" (None without one), "writes"}: the caller puts the set's file writes in
        "writes"."""
        if len(self._sets) < self.count:
            self._sets.append({"arrays": FrameArrays(), "writes": []})
        held = self._sets[self._next]
        self._next = (self._next + 1) % self.count
        for future in held["writes"]:
            future.result()  # a failed write surfaces where the sequence waits for it anyway
        held["writes"] = []
        held["result"] = held["arrays"].get(width, height)
        held["reference"] = held["arrays"].get(width, height, "reference") if reference else None
        return held


class FrameSequence:
    """Frames of `scene` rendered into `out`. With `reference`, each frame also gets per-pixel Phong, its
    errors and the flicker of its pair with the previous frame; with `popping`, the frame is also
    rendered with local lighting off, to tell jumps that local light analysis causes."""

    def __init__(self, scene, out: Path, settings: dict, reference: bool, popping: bool, overwrite: bool = False,
                 settings_source: dict | None = None):
        self.scene = scene
        self.settings_source = settings_source  # {setting: "file" | "flag"}, for stats.json
        self.out = Path(out)
        self.settings = settings
        self.reference = reference
        self.popping = popping and settings.get("local_lighting", True)
        self.overwrite = overwrite
        # What the files in `out` depend on; a frame rendered with other settings is never reused.
        self.file_settings = animation.file_settings(
            settings, reference, self.popping, scene.render.resolution_percentage,
            Path(bpy.data.filepath).name if bpy.data.filepath else scene.name, animation.file_sha256(bpy.data.filepath))
        self._last = {}
        self._geometry = core().GeometryCache()  # static meshes set up once for the whole sequence
        self._arrays = ReusedArrays()
        # Files are written on two threads (OpenImageIO releases the GIL) while the next frame renders.
        self._writer = ThreadPoolExecutor(max_workers=2, thread_name_prefix="adaptive-shading-writer")
        self._pending = []

    def _check_writes(self, wait: bool) -> None:
        still = []
        for future in self._pending:
            if wait or future.done():
                future.result()  # a failed write surfaces here
            else:
                still.append(future)
        self._pending = still

    def finish(self) -> None:
        """Waits for every frame's files; call before merging the folder."""
        self._check_writes(wait=True)
        self._writer.shutdown(wait=True)

    def _render(self, number):
        self.scene.frame_set(number)
        scene_dict, report = export_scene(bpy.context.evaluated_depsgraph_get(),
                                          purpose=f"frame {number} into {self.out}")
        camera = scene_dict["camera"]
        arrays = self._arrays.take(camera["width"], camera["height"], self.reference)
        frame = shade_frame(scene_dict, self.settings, reference=self.reference, geometry=self._geometry,
                            out=arrays["result"], reference_out=arrays.get("reference"))
        unculled = None
        if self.popping:
            unculled = core().render(scene_dict, {**self.settings, "local_lighting": False}, self._geometry)["image"]
        return frame, animation.pair_images(frame, unculled), report, arrays

    def _previous(self, number):
        if not self.reference or number - 1 < self.scene.frame_start:
            return None
        previous = self._last.get(number - 1) or animation.read_pair_images(self.out, number - 1, self.file_settings)
        if previous is None:  # a chunk's first frame: its predecessor belongs to another chunk
            previous = self._render(number - 1)[1]
        return previous

    def render_frame(self, index: int, number: int) -> FrameDone:
        kept = None if self.overwrite else animation.kept_frame(self.out, number, self.file_settings)
        if kept is not None:
            record, pair = kept
            self._last = {number: pair}
            return FrameDone(index, number, record, 0.0, kept=True)
        started = time.perf_counter()
        frame, current, report, arrays = self._render(number)
        previous = self._previous(number)
        record, flicker, popping = animation.frame_record(number, frame, current, previous)
        record["approximations"] = [a.as_dict() for a in report.approximations]
        wall_ms = 1000 * (time.perf_counter() - started)
        time_ms = dict(frame.result["stats"]["time_ms"], wall=wall_ms)
        self.out.mkdir(parents=True, exist_ok=True)
        images, record_step = animation.frame_writes(self.out, number, frame, current, record, self.file_settings,
                                                     flicker, popping, time_ms, self.settings_source)
        self._check_writes(wait=False)
        written = [self._writer.submit(write) for write in images]

        def record_after_images():
            for future in written:
                future.result()  # a failed image leaves the frame without its record: not done
            record_step()

        # Queued after its images, so a worker that reaches it finds them all started.
        self._pending += written + [self._writer.submit(record_after_images)]
        arrays["writes"] = written
        self._last = {number: current}
        return FrameDone(index, number, record, wall_ms, warnings=list(report.warnings),
                         approximations=list(report.approximations))
