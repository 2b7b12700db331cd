"""The render engine ADAPTIVE_SAMPLE_SHADING (uses bpy): F12, `blender -b f.blend -E ADAPTIVE_SAMPLE_SHADING
-f 1` and `-a` render through the core and write through Blender's own output settings."""

from __future__ import annotations

import queue
import time

import bpy
import numpy as np

from ..io.approximations import summary_line
from ..io.frame import Cancelled, FrameArrays, core, shade_frame
from ..io.overlay import class_overlay
from .extraction import ExportError, export_scene, render_size
from .registration import registration
from .writes import write_blender_data

# Beside Combined: the sample classes as an image (SPEC 4's code / 4: background 0, edge 0.25, regular
# 0.5, adaptive 0.75, interpolated 1) and, readable in the render window, the sample-class overlay in
# colour; with "Reference and Error" (on by default), per-pixel Phong and the error divided by the
# threshold (1 at the threshold t).
SAMPLE_PASSES = (("Sample Class", 1, "X", "VALUE"), ("Sample Overlay", 4, "RGBA", "COLOR"))
REFERENCE_PASSES = (("Reference", 3, "RGB", "COLOR"), ("Error", 1, "X", "VALUE"))
CLASS_PASS_SCALE = 0.25  # the Sample Class pass holds class code x this
# The render's stages, timed for the render window and stats["render_wall_ms"].
STAGES = ("export", "core", "reference", "passes")


def render_passes(scene) -> tuple:
    return SAMPLE_PASSES + (REFERENCE_PASSES if scene.adaptive_shading.reference else ())


def error_pass_scale(threshold: float) -> float:
    """The Error pass holds the error divided by the threshold; with threshold 0, by 1/255."""
    return float(threshold) or 1.0 / 255.0


def stats_line(stats: dict, approximations=()) -> str:
    line = (f"Sampled {100 * stats['sampled_fraction']:.2f} % | Cost ratio {stats['cost_ratio']:.2f} | "
            f"{stats['time_ms']['total']:.0f} ms")
    if "mean_error" in stats:
        line += f" | Mean error {255 * stats['mean_error']:.2f}/255"
    wall = stats.get("render_wall_ms")
    if wall:
        line += " | " + ", ".join(f"{stage} {wall[stage]:.0f}" for stage in STAGES if stage in wall) + " ms"
    if approximations:
        line += " | " + summary_line(approximations)
    return line


def write_pass(render_pass, pixels: np.ndarray) -> None:
    """Copies (pixels, channels) float32 into a render pass through the buffer protocol, in one go.
    Blender 4 and later take the flat floats; 3.x counts only rect's outer dimension (the pixels)
    and takes the 2D array."""
    try:
        render_pass.rect.foreach_set(pixels.reshape(-1))
    except TypeError:
        render_pass.rect.foreach_set(pixels)


class PassPixels:
    """The passes' pixels in Blender's order (rows bottom-up), one float32 (pixels, channels) array a
    pass, kept from render to render while the size stays."""

    def __init__(self):
        self.size, self.arrays = None, {}

    def get(self, name: str, width: int, height: int, channels: int) -> np.ndarray:
        if self.size != (width, height):
            self.size, self.arrays = (width, height), {}
        array = self.arrays.get(name)
        if array is None:
            array = self.arrays[name] = np.ones((height * width, channels), np.float32)  # alpha stays 1
        return array

    def fill(self, frame, width: int, height: int) -> dict:
        """{pass name: pixels} for every pass the frame has."""
        def image_of(name, channels):  # the pass's array seen as (H, W, C), its rows top-down
            return self.get(name, width, height, channels).reshape(height, width, channels)[::-1]

        result = frame.result
        combined = image_of("Combined", 4)
        combined[..., :3] = result["image"]
        classes = image_of("Sample Class", 1)[..., 0]
        np.multiply(result["sample_class"], np.float32(CLASS_PASS_SCALE), out=classes)
        image_of("Sample Overlay", 4)[...] = class_overlay(result["image"], result["sample_class"])
        names = ["Combined", "Sample Class", "Sample Overlay"]
        if frame.reference is not None:
            image_of("Reference", 3)[...] = frame.reference["image"]
            error = image_of("Error", 1)[..., 0]
            np.divide(frame.error_map, np.float32(error_pass_scale(result["stats"]["threshold"])), out=error)
            names += ["Reference", "Error"]
        return {name: self.arrays[name] for name in names}


class ReportedApproximations:
    """Says each approximation once per render: every still, but in an animation only when a frame's
    list differs from the one before (a render job's start forgets it)."""

    def __init__(self):
        self.last = None

    def forget(self, *_args) -> None:
        self.last = None

    def report(self, engine, approximations) -> None:
        texts = [a.text() for a in approximations]
        if engine.is_animation and texts == self.last:
            return
        self.last = texts
        for text in texts:
            engine.report({"WARNING"}, f"Approximation: {text}")


REPORTED = ReportedApproximations()


@bpy.app.handlers.persistent
def forget_reported(*_args):
    REPORTED.forget()


class RenderReuse:
    """What one F12 or animation render leaves for the next (Blender renders one at a time): the core's
    output arrays, written in place, and a GeometryCache, so that moving a light or the frame of a
    light animation does not set the meshes up again. Dropped when another file loads."""

    def __init__(self):
        self.clear()

    def clear(self, *_args) -> None:
        self.geometry, self.arrays, self.passes = None, FrameArrays(), PassPixels()

    def take(self, width: int, height: int, reference: bool):
        if self.geometry is None:
            self.geometry = core().GeometryCache()
        return (self.geometry, self.arrays.get(width, height),
                self.arrays.get(width, height, "reference") if reference else None)


RENDER_REUSE = RenderReuse()


@bpy.app.handlers.persistent
def drop_render_reuse(*_args):
    RENDER_REUSE.clear()


class FinishedStats:
    """A render's figures on their way into scene.adaptive_shading.stats. An interactive render runs in
    a job thread, which must neither write Blender data nor register timers (Blender's timer list
    has no lock): the job thread queues them, and a timer that the main thread registered stores
    them once no render job runs."""

    interval = 0.25

    def __init__(self):
        self.waiting = queue.SimpleQueue()

    def put(self, scene_name: str, frame_number: int, stats: dict) -> None:
        if bpy.app.background:
            self.store(scene_name, frame_number, stats)
        else:
            self.waiting.put((scene_name, frame_number, stats))

    @staticmethod
    def store(scene_name: str, frame_number: int, stats: dict) -> None:
        scene = bpy.data.scenes.get(scene_name)
        if scene is not None:
            scene.adaptive_shading.stats.store(frame_number, stats)

    def __call__(self):
        """The main thread's timer."""
        while not self.waiting.empty() and not bpy.app.is_job_running("RENDER"):
            item = self.waiting.get()
            try:
                write_blender_data(self.store, *item)
            except Exception as error:  # a timer that raises is never called again
                print(f"Adaptive Sample Shading: the figures of frame {item[1]} were not kept: {error}")
        return self.interval


FINISHED_STATS = FinishedStats()


class AdaptiveShadingRenderEngine(bpy.types.RenderEngine):
    bl_idname = "ADAPTIVE_SAMPLE_SHADING"
    bl_label = "Adaptive Shading"  # fits the Render Engine menu at the default width
    bl_use_preview = False

    # ---- the Rendered viewport (viewport.py): rendered off the UI thread, the newest request wins

    def view_update(self, context, depsgraph):
        from .viewport import ViewportDrawing

        if getattr(self, "_viewport", None) is None:
            self._viewport = ViewportDrawing(self)
        self._viewport.request(context, depsgraph, updated=True)

    def view_draw(self, context, depsgraph):
        if getattr(self, "_viewport", None) is None:
            self.view_update(context, depsgraph)
        self._viewport.request(context, depsgraph)  # a view that moved or resized asks for a new frame
        self._viewport.draw(context)
        self._viewport.draw_stats(context)

    def update_render_passes(self, scene=None, renderlayer=None):
        self.register_pass(scene, renderlayer, "Combined", 4, "RGBA", "COLOR")
        for name, channels, chan_id, kind in render_passes(scene):
            self.register_pass(scene, renderlayer, name, channels, chan_id, kind)

    def render(self, depsgraph):
        scene = depsgraph.scene
        props = scene.adaptive_shading
        width, height = render_size(scene)
        passes = render_passes(scene)
        for name, channels, chan_id, _ in passes:
            self.add_pass(name, channels, chan_id)

        def progress(fraction, label):
            if self.test_break():
                raise Cancelled()
            self.update_progress(0.1 + 0.8 * fraction)
            self.update_stats("", f"Adaptive Sample Shading: {label}")

        render_started = time.perf_counter()
        wall_ms = {}
        try:
            self.update_stats("", "Adaptive Sample Shading: exporting the scene")
            started = time.perf_counter()
            scene_dict, report = export_scene(depsgraph, width, height,
                                              purpose=f"F12 render, frame {scene.frame_current}")
            wall_ms["export"] = 1000 * (time.perf_counter() - started)
            for warning in report.warnings:
                self.report({"WARNING"}, warning)
            REPORTED.report(self, report.approximations)
            geometry, out, reference_out = RENDER_REUSE.take(width, height, props.reference)
            frame = shade_frame(scene_dict, props.core_settings(), reference=props.reference, progress=progress,
                                geometry=geometry, out=out, reference_out=reference_out)
        except ExportError as e:
            self.report({"ERROR"}, str(e))
            return
        except ValueError as e:  # the core names the bad field or setting
            self.report({"ERROR"}, f"Adaptive Sample Shading: {e}")
            return
        except Cancelled:
            return
        wall_ms.update(frame.wall_ms)

        started = time.perf_counter()
        result = self.begin_result(0, 0, width, height, layer=depsgraph.view_layer.name)
        layer = result.layers[0]
        for name, pixels in RENDER_REUSE.passes.fill(frame, width, height).items():
            write_pass(layer.passes[name], pixels)
        self.end_result(result)
        wall_ms["passes"] = 1000 * (time.perf_counter() - started)
        wall_ms["total"] = 1000 * (time.perf_counter() - render_started)
        stats = dict(frame.stats, render_wall_ms=wall_ms)
        if frame.reference is not None:  # the core's own time for the per-pixel Phong frame
            stats["reference_time_ms"] = frame.reference["stats"]["time_ms"]["total"]
        FINISHED_STATS.put(scene.name, scene.frame_current, stats)
        self.update_stats("", stats_line(stats, report.approximations))
        if not bpy.app.background and hasattr(self, "error_set"):
            # Once a render ends, Blender rebuilds the render window's line from the frame, time and
            # memory, plus the render result's "error" text only: the one place the figures stay.
            # It raises no report (3.4 to 5.3; checked in a window and from scripts).
            self.error_set(stats_line(stats, report.approximations))
        self.update_progress(1.0)


_register, _unregister = registration([AdaptiveShadingRenderEngine],
                                      [("load_pre", drop_render_reuse), ("render_init", forget_reported)])


def register():
    _register()
    if not bpy.app.background:
        bpy.app.timers.register(FINISHED_STATS, first_interval=FinishedStats.interval, persistent=True)


def unregister():
    if bpy.app.timers.is_registered(FINISHED_STATS):
        bpy.app.timers.unregister(FINISHED_STATS)
    RENDER_REUSE.clear()
    _unregister()
