"""Operators (uses bpy): adaptive_shading.render_frame renders the current frame into the four Image
Editor images of SPEC 11 and stores its stats in scene.adaptive_shading.stats; render_animation and
jitter_check render the frame range into a folder, as the batch tool does, and show per-frame stats."""

from __future__ import annotations

import re
import tempfile
from pathlib import Path

import bpy

from ..io import animation
from ..io.frame import add_reference, shade_frame
from ..io.plots import plot_pipe_timeline
from . import images
from .extraction import ExportError, export_scene
from .sequence import FrameSequence
from .registration import registration
from .writes import write_blender_data


def frame_stages(context, props):
    """Renders the current frame in stages, yielding (fraction, label) between them; returns the Frame."""
    yield 0.0, "exporting the scene"
    depsgraph = context.evaluated_depsgraph_get()
    scene_dict, report = export_scene(depsgraph, purpose="Render Frame (Adaptive Shading)")
    yield 0.15, "shading"
    # The inspection shows the frame on the paper's lighting pipe too (SPEC 10: only when asked).
    settings = dict(props.core_settings(), hardware={})
    frame = shade_frame(scene_dict, settings)
    if props.reference:
        yield 0.5, "per-pixel Phong reference"
        add_reference(frame, scene_dict, settings)
    yield 0.85, "updating images"
    shown = images.update_images(frame, props.overlay_opacity, context.scene.name, props.shown_classes())
    props.stats.store(context.scene.frame_current, frame.stats)
    hardware = frame.stats.get("hardware")
    if hardware and hardware["timeline"]:
        plot = Path(bpy.app.tempdir or tempfile.gettempdir()) / "adaptive_shading_pipe.png"
        plot_pipe_timeline(plot, hardware)
        load_image(PIPE_IMAGE, plot)
    return frame, report, shown


class StagedModal:
    """An operator whose work is `stages(context)`, a generator yielding (fraction, label) between
    stages and returning its outcome: all at once when executed (scripts, background mode), a stage
    per timer tick when invoked from the UI, with progress, and Esc to cancel between stages."""

    FAILURES = (ExportError, ValueError, animation.OutputError)
    _timer = None
    _stages = None

    def stages(self, context):
        raise NotImplementedError

    def finish(self, context, outcome, cancelled=False):
        raise NotImplementedError

    def abort(self, context):
        """After a failure: let go of whatever the stages hold."""

    def fail(self, context, error):
        self.abort(context)
        self.report({"ERROR"}, str(error))
        return {"CANCELLED"}

    def execute(self, context):
        wm = context.window_manager
        wm.progress_begin(0, 100)
        try:
            stages = self.stages(context)
            while True:
                fraction, _ = next(stages)
                wm.progress_update(int(100 * fraction))
        except StopIteration as done:
            self.finish(context, done.value)
            return {"FINISHED"}
        except self.FAILURES as e:
            return self.fail(context, e)
        finally:
            wm.progress_end()

    def invoke(self, context, event):
        self._stages = self.stages(context)
        wm = context.window_manager
        wm.progress_begin(0, 100)
        self._timer = wm.event_timer_add(0.01, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def modal(self, context, event):
        if event.type == "ESC":
            self._stop(context)
            self.finish(context, None, cancelled=True)
            # Frames kept are work done: FINISHED, so that Blender shows the "Stopped: ... kept" report.
            return {"FINISHED"} if getattr(self, "done", 0) else {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        try:
            fraction, label = next(self._stages)
            context.window_manager.progress_update(int(100 * fraction))
            context.workspace.status_text_set(f"Adaptive Sample Shading: {label} (Esc to cancel)")
            return {"RUNNING_MODAL"}
        except StopIteration as done:
            self._stop(context)
            self.finish(context, done.value)
            return {"FINISHED"}
        except self.FAILURES as e:
            self._stop(context)
            return self.fail(context, e)

    def _stop(self, context):
        wm = context.window_manager
        if self._timer is not None:
            wm.event_timer_remove(self._timer)
            self._timer = None
        wm.progress_end()
        if context.workspace is not None:
            context.workspace.status_text_set(None)


class ADAPTIVE_SHADING_OT_render_frame(StagedModal, bpy.types.Operator):
    """Render the current frame with Adaptive Sample Shading into the Image Editor: result, sample
    classes, per-pixel Phong reference and error"""

    bl_idname = "adaptive_shading.render_frame"
    bl_label = "Render Frame (Adaptive Shading)"
    bl_options = {"REGISTER"}

    def stages(self, context):
        return frame_stages(context, context.scene.adaptive_shading)

    def finish(self, context, outcome, cancelled=False):
        if cancelled:
            self.report({"WARNING"}, "Adaptive shading render cancelled")
            return
        frame, report, shown = outcome
        for warning in report.warnings:
            self.report({"WARNING"}, warning)
        for approximation in report.approximations:
            self.report({"WARNING"}, f"Approximation: {approximation.text()}")
        images.show_in_image_editors(context, shown[1] if len(shown) > 1 else shown[0], keep_inspection=True)
        stats = frame.stats
        self.report({"INFO"}, f"Sampled {100 * stats['sampled_fraction']:.2f} %, cost ratio "
                              f"{stats['cost_ratio']:.2f}, {stats['time_ms']['total']:.0f} ms")


PLOT_IMAGE = "Adaptive Shading Frame Stats"
FRAMES_IMAGE = "Adaptive Shading Frames"  # the rendered frames, as an image sequence
PIPE_IMAGE = "Adaptive Shading Pipe"


def animation_folder(props) -> Path:
    path = props.animation_output
    if path.startswith("//") and not bpy.data.filepath:
        raise ExportError("Save the .blend file first, or set an absolute Animation Output folder")
    return Path(bpy.path.abspath(path))


def clear_folder(out: Path) -> None:
    """Removes what an earlier run of ours left in the folder (and nothing else)."""
    if not out.is_dir():
        return
    frame_file = re.compile(r"^-?\d+(_classes)?\.(png|exr|json)$")
    for path in list(out.glob("*")) + list((out / animation.RECORDS).glob("*.json")):
        ours = frame_file.match(path.name) or path.name in (
            "stats.json", "stats.csv", "stats.png", "timings.json", "flicker_worst.png")
        if path.is_file() and ours:
            path.unlink()


def show_animation_stats(context, props, out: Path, stats: dict) -> None:
    props.frames.clear()
    for record in stats["frames"]:
        item = props.frames.add()
        item.frame = record["frame"]
        item.sampled_fraction = record["sampled_fraction"]
        item.cost_ratio = record["cost_ratio"]
        item.mean_error = record.get("mean_error") or 0.0
        item.max_error = record.get("max_error") or 0.0
        item.has_flicker = record.get("flicker_p99") is not None
        item.flicker_p99 = record.get("flicker_p99") or 0.0
        item.popping = bool(record.get("popping"))
    if (out / "stats.png").exists():
        load_image(PLOT_IMAGE, out / "stats.png")
    if stats["frames"]:
        show_frame_sequence(context, out, [r["frame"] for r in stats["frames"]])


def show_frame_sequence(context, out: Path, frames: list) -> None:
    """The rendered frames as one image sequence (FRAMES_IMAGE) that follows the timeline in every
    Image Editor that is not pinned, from the folder's NNNN.png files."""
    first = out / f"{animation.stem(frames[0])}.png"
    image = bpy.data.images.get(FRAMES_IMAGE)
    if image is None:
        image = bpy.data.images.load(str(first))
        image.name = FRAMES_IMAGE
    image.source = "SEQUENCE"
    image.filepath = str(first)
    image.colorspace_settings.name = "sRGB"
    image.reload()
    screen = getattr(context, "screen", None)
    for area in screen.areas if screen else ():
        if area.type == "IMAGE_EDITOR" and not area.spaces.active.use_image_pin:
            space = area.spaces.active
            space.image = image
            user = space.image_user
            user.frame_start, user.frame_offset = frames[0], frames[0] - 1
            user.frame_duration = frames[-1] - frames[0] + 1
            user.use_auto_refresh = True
            area.tag_redraw()


def load_image(name: str, path: Path) -> None:
    """Creates or updates the image `name` with a PNG file's pixels (a plot), kept through save and
    reopen as the inspection images are: a fake user, and the pixels packed into the .blend (the
    file itself lives in a temporary folder)."""
    image = bpy.data.images.get(name)
    if image is None:
        image = bpy.data.images.load(str(path))
        image.name = name
    else:  # the same datablock, so the Image Editors showing it follow
        if image.packed_file is not None:
            image.unpack(method="REMOVE")  # drop the old pixels: reload reads the new file
        image.filepath = str(path)
        image.reload()
    image.colorspace_settings.name = "sRGB"
    image.use_fake_user = True
    image.pack()


class FrameRangeRun(StagedModal):
    """What render_animation and jitter_check share: the frame range into the Animation Output
    folder, a frame a stage; stopping keeps the frames done and merges them."""

    bl_options = {"REGISTER"}
    jitter = False  # jitter_check renders with the reference and popping analysis, and judges

    def stages(self, context):
        props = context.scene.adaptive_shading
        props.jitter_verdict, props.jitter_passed = "", False  # an old verdict never stands above new frames
        self.out = animation_folder(props)
        clear_folder(self.out)
        self.scene = context.scene
        self.frame_before = self.scene.frame_current
        numbers = list(range(self.scene.frame_start, self.scene.frame_end + 1, self.scene.frame_step))
        self.sequence = FrameSequence(self.scene, self.out, props.core_settings(),
                                      reference=props.reference or self.jitter, popping=self.jitter, overwrite=True)
        self.done = 0
        said = set()
        for index, number in enumerate(numbers, 1):
            yield (index - 1) / len(numbers), f"frame {index}/{len(numbers)}"
            done = self.sequence.render_frame(index, number)
            self.done = index
            for warning in done.warnings:
                self.report({"WARNING"}, f"frame {number}: {warning}")
            for approximation in done.approximations:
                if approximation not in said:  # each once a run
                    said.add(approximation)
                    self.report({"WARNING"}, f"Approximation (frame {number}): {approximation.text()}")

    def abort(self, context):
        if getattr(self, "sequence", None) is not None:
            self.sequence.finish()  # the frames already rendered keep their files
            self.scene.frame_set(self.frame_before)

    def finish(self, context, outcome, cancelled=False):
        props = context.scene.adaptive_shading
        if getattr(self, "sequence", None) is None:
            return
        self.abort(context)
        if self.done == 0:
            return
        tolerance = props.jitter_tolerance if self.jitter else None
        stats = animation.merge(self.out, tolerance)
        show_animation_stats(context, props, self.out, stats)
        done = f"{stats['summary']['frames']} frame(s) in {self.out}"
        if cancelled:
            self.report({"WARNING"}, f"Stopped: {done} kept")
        if self.jitter:
            jitter = stats["jitter"]
            props.jitter_passed = bool(jitter["passed"]) and not cancelled
            worst = jitter["worst_frames"][0] if jitter["worst_frames"] else None
            worst_text = f"; worst frame {worst['frame']} at {255 * worst['flicker_p99']:.2f}/255" if worst else ""
            if jitter["flicker_max"]:
                worst_text += f"; largest single-pixel flicker {255 * jitter['flicker_max']['max']:.1f}/255"
            if jitter["passed"]:
                props.jitter_verdict = (f"Passed: 99th-percentile flicker within {255 * tolerance:.2f}/255 over "
                                        f"{jitter['frames_checked']} frame pairs{worst_text}")
            else:
                props.jitter_verdict = (f"Failed: frames {jitter['frames_over_tolerance']} over "
                                        f"{255 * tolerance:.2f}/255{worst_text}")
            if jitter["popping_frames"]:
                props.jitter_verdict += f"; popping in frames {jitter['popping_frames']}"
            self.report({"INFO"} if props.jitter_passed else {"WARNING"}, props.jitter_verdict)
        elif not cancelled:
            self.report({"INFO"}, f"Rendered {done}")


class ADAPTIVE_SHADING_OT_render_animation(FrameRangeRun, bpy.types.Operator):
    """Render the scene's frame range with Adaptive Sample Shading into the Animation Output folder,
    with per-frame stats, errors and flicker (Esc stops and keeps the frames already done)"""

    bl_idname = "adaptive_shading.render_animation"
    bl_label = "Render Animation (Adaptive Shading)"


class ADAPTIVE_SHADING_OT_jitter_check(FrameRangeRun, bpy.types.Operator):
    """Check the frame range for flicker, popping and crawling under moving lights against per-pixel
    Phong; the verdict appears in the Image Editor sidebar"""

    bl_idname = "adaptive_shading.jitter_check"
    bl_label = "Jitter Check (Adaptive Shading)"
    jitter = True


class ADAPTIVE_SHADING_OT_show_image(bpy.types.Operator):
    """Show one of the add-on's images in the Image Editor"""

    bl_idname = "adaptive_shading.show_image"
    bl_label = "Show Image"
    name: bpy.props.StringProperty()

    def execute(self, context):
        image = bpy.data.images.get(self.name)
        if image is None:
            self.report({"ERROR"}, f"No image named '{self.name}'")
            return {"CANCELLED"}
        images.show_in_image_editors(context, image)
        return {"FINISHED"}


CLASSES = (ADAPTIVE_SHADING_OT_render_frame, ADAPTIVE_SHADING_OT_render_animation, ADAPTIVE_SHADING_OT_jitter_check,
           ADAPTIVE_SHADING_OT_show_image)


AUTO_REFRESH_DELAY = 0.3  # seconds without a change before Auto Refresh renders (debounce)
_refresh_due = {}  # scene name -> perf_counter time when its refresh may run


# The add-on's own images: updating them (the Samples image blended again for a display toggle)
# changes no frame.
OWN_IMAGES = (images.RESULT, images.SAMPLES, images.REFERENCE, images.ERROR, PIPE_IMAGE, PLOT_IMAGE)


def frame_may_change(update, display_only: bool) -> bool:
    """display_only: a display option of the scene's changed (Blender tags the whole scene for it)."""
    if isinstance(update.id, bpy.types.Scene):
        return not display_only and (update.is_updated_geometry or update.is_updated_transform)
    return not (isinstance(update.id, bpy.types.Image) and update.id.name.startswith(OWN_IMAGES))


@bpy.app.handlers.persistent
def mark_stale(scene, depsgraph) -> None:
    """Any change that can alter the frame (not just a selection or the UI) marks the inspection images
    and the Latest Frame figures as out of date; with Auto Refresh, a render follows once the changes
    pause."""
    stats = scene.adaptive_shading.stats
    display_only = scene.name in images.display_changed_scenes
    images.display_changed_scenes.discard(scene.name)
    if not stats.valid or not any(frame_may_change(u, display_only) for u in depsgraph.updates):
        return
    if not stats.stale:
        write_blender_data(setattr, stats, "stale", True)
    if scene.adaptive_shading.auto_refresh and not bpy.app.background:
        import time

        _refresh_due[scene.name] = time.perf_counter() + AUTO_REFRESH_DELAY
        if not bpy.app.timers.is_registered(_auto_refresh):
            bpy.app.timers.register(_auto_refresh, first_interval=AUTO_REFRESH_DELAY)


def _auto_refresh():
    """Renders the inspection images of every scene whose changes have paused (a timer, main thread)."""
    import time

    now = time.perf_counter()
    for name, due in list(_refresh_due.items()):
        if now < due:
            continue
        del _refresh_due[name]
        scene = bpy.data.scenes.get(name)
        windows = bpy.context.window_manager.windows
        if scene is None or not windows:
            continue
        with bpy.context.temp_override(window=windows[0], scene=scene):
            write_blender_data(bpy.ops.adaptive_shading.render_frame)
    return min((due - now for due in _refresh_due.values()), default=None)


register, unregister = registration(CLASSES, [("depsgraph_update_post", mark_stale)])
