"""The Rendered viewport (uses bpy and gpu): the 3D view rendered by the core at the region's size,
off the UI thread, and drawn through Blender's display transform.

view_update and view_draw run on the main thread. They export the view (fast: arrays) and hand it
to a worker thread; the core releases the GIL, so navigation never waits for a frame. A newer
request supersedes the one waiting; the frame in flight finishes and is shown only if nothing newer
has been drawn. A timer redraws the region when a frame lands.
"""

from __future__ import annotations

import threading
import time
import weakref

import bpy
import numpy as np

from ..io.frame import FrameArrays, core
from ..io.overlay import blend_over, class_overlay, error_heatmap
from .extraction import ExportError, export_scene
from .materials import TextureCache


GEOMETRY = "geometry"
MATERIALS = "materials"


def what_changed(updates) -> str | None:
    """What depsgraph updates can touch: GEOMETRY (meshes, their placement, modifiers, geometry
    nodes), MATERIALS (materials and shader trees only) or None (lights, the world, the view, scene
    settings). Blender 4.x and 5.x also flag every object using an edited material with a geometry
    update, which a modifier change sets too; there the mesh data's own geometry flag tells them
    apart (Blender 3.4 flags only the material)."""
    materials_edited = any(isinstance(u.id, (bpy.types.Material, bpy.types.ShaderNodeTree)) for u in updates)
    change = None
    for update in updates:
        data = update.id
        if isinstance(data, (bpy.types.Light, bpy.types.World)) or \
                (isinstance(data, bpy.types.Object) and data.type == "LIGHT"):
            continue
        if isinstance(data, bpy.types.Scene):
            if update.is_updated_geometry:
                return GEOMETRY
            continue
        if isinstance(data, (bpy.types.Material, bpy.types.ShaderNodeTree, bpy.types.Image)):
            change = MATERIALS
            continue
        if isinstance(data, bpy.types.Object):
            if update.is_updated_transform or (update.is_updated_geometry and not materials_edited):
                return GEOMETRY
            continue
        if update.is_updated_geometry or not materials_edited:  # mesh data, geometry nodes, curves...
            return GEOMETRY
    return change


def updated_images(updates) -> list:
    """The names of the images a depsgraph update says were edited (painted, reloaded, replaced)."""
    return [u.id.name_full for u in updates if isinstance(u.id, bpy.types.Image)]


def view_camera(context, width: int, height: int) -> dict:
    """The SPEC 7 camera of the 3D view: its view matrix and its OpenGL projection (perspective,
    orthographic or through the scene camera, as the view shows it)."""
    rv3d = context.region_data
    return {"world_to_camera": [list(row) for row in rv3d.view_matrix],
            "projection": [list(row) for row in rv3d.window_matrix], "width": width, "height": height}


class ViewportFrame:
    """One finished viewport frame: what it shows (linear RGBA float32, row 0 at the bottom, as the
    GPU wants it), its stats and the request it answers."""

    def __init__(self, generation: int, rgba: np.ndarray, stats: dict, seconds: float, shown: str = "RESULT",
                 figures: dict | None = None):
        self.generation, self.rgba, self.stats, self.seconds = generation, rgba, stats, seconds
        self.shown, self.figures = shown, figures or {}
        self.preview, self.landed_at = False, None


def error_full_scale(stats: dict) -> float:
    """The Error view's full scale: the threshold the frame used (1/255 at threshold 0)."""
    return float(stats["threshold"]) or 1.0 / 255.0


def shown_rgba(result: dict, reference: dict | None, shown: str, opacity: float) -> tuple:
    """(what the view draws: linear RGBA, rows bottom-up; the figures of that view)."""
    image, figures = result["image"], {}
    if shown == "SAMPLES":
        image = blend_over(image, class_overlay(image, result["sample_class"]), opacity)
    elif shown == "REFERENCE" and reference is not None:
        image = reference["image"]
        figures = {"reference_ms": float(reference["stats"]["time_ms"]["total"])}
    elif shown == "ERROR" and reference is not None:
        error = np.abs(image - reference["image"]).max(axis=-1)
        full_scale = error_full_scale(result["stats"])
        figures = {"max_error": float(error.max()), "mean_error": float(error.mean()), "full_scale": full_scale,
                   "over_full_scale": float((error > full_scale).mean())}
        image = error_heatmap(error, full_scale)
    alpha = np.ones(image.shape[:2] + (1,), np.float32)
    return np.ascontiguousarray(np.flipud(np.concatenate([image, alpha], axis=-1)), dtype=np.float32), figures


# A frame slower than this gets a half-size preview first, drawn stretched until the full one lands.
PREVIEW_AFTER_S = 0.1


def preview_scene(scene: dict) -> dict:
    """The same view at half the width and height (the projection is the same; only the pixels are
    fewer, so the core takes about a quarter of the time)."""
    camera = dict(scene["camera"], width=max(1, int(scene["camera"]["width"]) // 2),
                  height=max(1, int(scene["camera"]["height"]) // 2))
    return dict(scene, camera=camera)


class ViewportRenderer:
    """Renders requests on one worker thread, newest first; `latest()` is the newest frame done. A
    request replaces whatever is still waiting (a preview and its full frame alike)."""

    def __init__(self, on_frame):
        self._lock = threading.Lock()
        self._pending = []
        self._latest = None
        self._generation = 0
        self._busy = False
        self._on_frame = on_frame
        self.last_full_seconds = 0.0  # how long the latest full-size frame took
        # A moving light does not set the mesh up again; the preview size keeps its own cache and arrays.
        self._geometry = {False: core().GeometryCache(), True: core().GeometryCache()}
        # The core's output arrays, written in place frame after frame: the worker turns them into the
        # frame's RGBA before it renders the next, so one set each for the result and the reference.
        self._arrays = {False: FrameArrays(), True: FrameArrays()}

    def request(self, scene: dict, settings: dict, shown: str, opacity: float) -> list:
        """Queues the frame (after a half-size preview if the last full frame was slow); the
        generations queued."""
        with self._lock:
            self._generation += 1
            full = (self._generation, scene, settings, shown, opacity, False)
            if self.last_full_seconds > PREVIEW_AFTER_S:
                self._generation += 1
                preview = (self._generation - 1, preview_scene(scene), settings, shown, opacity, True)
                full = (self._generation,) + full[1:]
                self._pending = [preview, full]
            else:
                self._pending = [full]
            if not self._busy:
                self._busy = True
                threading.Thread(target=self._work, name="adaptive-shading-viewport", daemon=True).start()
            return [job[0] for job in self._pending]

    def wait(self, generation: int, timeout: float) -> bool:
        """Blocks up to `timeout` seconds until a frame of `generation` or newer is done."""
        deadline = time.perf_counter() + timeout
        while True:
            with self._lock:
                if self._latest is not None and self._latest.generation >= generation:
                    return True
                if not self._busy:
                    return False
            if time.perf_counter() >= deadline:
                return False
            time.sleep(0.002)

    def latest(self):
        with self._lock:
            return self._latest

    def in_flight(self) -> bool:
        with self._lock:
            return self._busy

    def _output_arrays(self, scene: dict, which: str, preview: bool) -> dict:
        return self._arrays[preview].get(int(scene["camera"]["width"]), int(scene["camera"]["height"]), which)

    def _work(self):
        while True:
            with self._lock:
                if not self._pending:
                    self._busy = False
                    return
                job = self._pending.pop(0)
            generation, scene, settings, shown, opacity, preview = job
            start = time.perf_counter()
            geometry = self._geometry[preview]
            try:
                result = core().render(scene, settings, geometry, out=self._output_arrays(scene, "result", preview))
                reference = None
                if shown in ("ERROR", "REFERENCE"):
                    reference = core().render(scene, {"mode": "phong", "local_lighting": False,
                                                      "threads": settings.get("threads", 0)}, geometry,
                                              out=self._output_arrays(scene, "reference", preview))
                rgba, figures = shown_rgba(result, reference, shown, opacity)
                frame = ViewportFrame(generation, rgba, result["stats"], time.perf_counter() - start, shown, figures)
            except ValueError as e:  # the core names the bad field or setting
                frame = ViewportFrame(generation, None, {"error": str(e)}, time.perf_counter() - start)
            frame.preview = preview
            frame.landed_at = time.perf_counter()
            with self._lock:
                if not preview:
                    self.last_full_seconds = frame.seconds
                if self._latest is None or frame.generation > self._latest.generation:
                    self._latest = frame
            self._on_frame()


# When the viewport last showed a new frame, for scripts and tests that measure how fast it follows a
# change: {"generation", "requested_at", "drawn_at", "width", "height"} (time.perf_counter seconds).
latest_draw: dict = {}
# The overlay's text as last drawn ({"lines", "x", "top_baseline", "line_height", "blender_lines"},
# region pixels), for the same scripts and tests.
latest_overlay: dict = {}

# Where Blender never draws its info text: floating regions (the redo panel).
FLOATING_REGIONS = ("HUD",)


def visible_rect(area, region) -> tuple:
    """(xmin, ymin, xmax, ymax) of `region` in its own pixels, less the regions that overlap it (the
    toolbar, the sidebar and, with region overlap, the headers): Blender's ED_region_visible_rect."""
    xmin, ymin, xmax, ymax = 0, 0, region.width, region.height
    for other in area.regions:
        if other == region or other.type in FLOATING_REGIONS or other.width <= 1 or other.height <= 1:
            continue
        left, bottom = other.x - region.x, other.y - region.y
        right, top = left + other.width, bottom + other.height
        if right <= 0 or left >= region.width or top <= 0 or bottom >= region.height:
            continue  # beside the region, not over it
        if other.height >= region.height / 2:  # a side region
            if left + other.width / 2 < region.width / 2:
                xmin = max(xmin, right)
            else:
                xmax = min(xmax, left)
        elif bottom + other.height / 2 > region.height / 2:  # a header
            ymax = min(ymax, bottom)
        else:
            ymin = max(ymin, top)
    return xmin, ymin, xmax, ymax


def blender_info_lines(context) -> int:
    """How many lines of text Blender itself draws at the top left of this 3D view: the view's name
    and the active object's (Preferences > Interface), and the statistics overlay's."""
    space = context.space_data
    overlay = getattr(space, "overlay", None)
    if overlay is None or not overlay.show_overlays:
        return 0
    lines = 0
    if getattr(overlay, "show_text", True):
        view = context.preferences.view
        lines += int(view.show_view_name) + int(view.show_object_info)
    if getattr(overlay, "show_stats", False):
        lines += 6  # Objects, Vertices, Edges, Faces, Triangles (and Blender's spacing)
    return lines


def overlay_layout(context) -> dict:
    """Where the overlay's text goes, as Blender places its own info text (view3d_draw.cc,
    view3d_draw_region_info): from the visible rect's top left, half a widget unit in and a tenth
    down, one line height a line, under Blender's own lines; sized by the UI scale."""
    scale = context.preferences.system.ui_scale
    unit = 20.0 * scale  # U.widget_unit
    points = context.preferences.ui_styles[0].widget.points
    line_height = 0.9 * unit if bpy.app.version < (4, 0, 0) else points * scale * 1.6
    xmin, _ymin, _xmax, ymax = visible_rect(context.area, context.region)
    blender_lines = blender_info_lines(context)
    return {"x": xmin + 0.5 * unit, "top_baseline": ymax - 0.1 * unit - line_height * (blender_lines + 1),
            "line_height": line_height, "points": points * scale, "blender_lines": blender_lines}


class ViewportDrawing:
    """The viewport side of the engine: requests on change, draws the newest frame."""

    def __init__(self, engine):
        self._engine = weakref.ref(engine)
        self._landed = threading.Event()
        self.renderer = ViewportRenderer(self._landed.set)
        self._texture = None
        self._texture_generation = -1
        self._scale_texture = None  # the Error view's colour scale
        self._key = None
        self._waiting = None  # changes not exported yet: {"change", "images", "camera", "size", "scene"}
        self._scene = None  # the last exported view, whose meshes a light or material change reuses
        self._material_keys = []  # which material each of its materials is
        self.approximations = []  # the last export's, listed in the overlay
        self.textures = TextureCache(trust_dirty=True)  # images packed again only when an update names them
        self.requested_at = {}  # generation -> perf_counter when requested, until it or a newer one is drawn
        bpy.app.timers.register(self._poll, first_interval=0.02)

    def _poll(self):
        engine = self._engine()
        if engine is None:
            return None  # the engine is gone: stop
        if self._waiting is not None and not self.renderer.in_flight():
            self._export_waiting()  # the newest state, once the frame in flight is done
        if self._landed.is_set():
            self._landed.clear()
            try:
                engine.tag_redraw()
            except ReferenceError:
                return None
        return 0.02

    # How much a change needs exported again, least first: the view only, lights and the world,
    # materials, geometry.
    CHANGE_ORDER = ("VIEW", None, MATERIALS, GEOMETRY)

    def request(self, context, depsgraph, updated: bool = False) -> None:
        """A new frame when the scene changed (`updated`: from view_update, with the depsgraph's updates)
        or the view did; meshes are exported again only when they may have changed. While a frame is
        in flight, changes only accumulate: the newest state is exported once it lands (a request
        superseded before its export costs nothing)."""
        region, rv3d = context.region, context.region_data
        props = context.scene.adaptive_shading
        key = (region.width, region.height, tuple(tuple(r) for r in rv3d.perspective_matrix), props.viewport_shows,
               round(props.overlay_opacity, 4))
        if key == self._key and not updated:
            return
        self._key = key
        if self._scene is None:
            change, images = GEOMETRY, []
        elif updated:
            change, images = what_changed(depsgraph.updates), updated_images(depsgraph.updates)
        else:
            change, images = "VIEW", []
        waiting = self._waiting or {"change": "VIEW", "images": set()}
        if self.CHANGE_ORDER.index(change) > self.CHANGE_ORDER.index(waiting["change"]):
            waiting["change"] = change
        waiting["images"].update(images)
        waiting.update(camera=view_camera(context, region.width, region.height), size=(region.width, region.height),
                       scene=context.scene.name)
        self._waiting = waiting
        # Deferred only where the timer's context has the same scene to export.
        if self._scene is not None and self.renderer.in_flight() and context.scene == bpy.context.scene:
            return
        self._export_waiting(depsgraph)

    def _export_waiting(self, depsgraph=None) -> None:
        waiting, self._waiting = self._waiting, None
        scene_data = bpy.data.scenes.get(waiting["scene"])
        if scene_data is None:
            return
        depsgraph = depsgraph or bpy.context.evaluated_depsgraph_get()
        previous, change, camera = self._scene, waiting["change"], waiting["camera"]
        try:
            if previous is not None and change == "VIEW":
                scene = dict(previous, camera=camera)  # only the view moved
            else:
                keep = None if change == GEOMETRY else previous
                self.textures.invalidate(list(waiting["images"]))
                scene, report = export_scene(depsgraph, *waiting["size"], camera=camera, geometry_from=keep,
                                             material_keys=self._material_keys if change == MATERIALS else None,
                                             textures=self.textures, purpose="Rendered viewport")
                self.approximations = list(report.approximations)
                if report.material_keys:
                    self._material_keys = report.material_keys
        except ExportError as e:
            engine = self._engine()
            if engine is not None:
                engine.report({"WARNING"}, str(e))
            return
        self._scene = scene
        props = scene_data.adaptive_shading
        now = time.perf_counter()
        for generation in self.renderer.request(scene, props.core_settings(), props.viewport_shows,
                                                props.overlay_opacity):
            self.requested_at[generation] = now

    # A redraw of the view costs the UI thread a lot under a software GL (about 150 ms with llvmpipe on
    # 2 cores): one that would show the old frame while the new one is a few ms away waits for it.
    FRESH_REQUEST_S = 0.2  # a request this recent (a change just made) is worth waiting for...
    WAIT_AT_MOST_S = 0.06  # ...this long, at most

    def _wait_for_fresh_frame(self) -> None:
        if not self.requested_at:
            return
        newest = max(self.requested_at)
        if newest <= self._texture_generation or time.perf_counter() - self.requested_at[newest] > self.FRESH_REQUEST_S:
            return
        # Only for a frame likely to land in time (a slow one's half-size preview takes about a quarter).
        last = self.renderer.last_full_seconds
        if (last / 4 if last > PREVIEW_AFTER_S else last) > self.WAIT_AT_MOST_S:
            return
        self.renderer.wait(self._texture_generation + 1, self.WAIT_AT_MOST_S)

    def draw(self, context) -> None:
        import gpu
        from gpu_extras.presets import draw_texture_2d

        self._wait_for_fresh_frame()
        frame = self.renderer.latest()
        if frame is None or frame.rgba is None:
            return
        height, width = frame.rgba.shape[:2]
        if self._texture is None or self._texture_generation != frame.generation:
            start = time.perf_counter()
            buffer = gpu.types.Buffer("FLOAT", width * height * 4, frame.rgba.ravel())
            self._texture = gpu.types.GPUTexture((width, height), format="RGBA16F", data=buffer)
            self._texture_generation = frame.generation
            requested = self.requested_at.pop(frame.generation, None)
            for superseded in [g for g in self.requested_at if g < frame.generation]:
                del self.requested_at[superseded]
            latest_draw.update(generation=frame.generation, requested_at=requested,
                               drawn_at=time.perf_counter(), width=width, height=height,
                               upload_ms=1000 * (time.perf_counter() - start), render_ms=1000 * frame.seconds,
                               landed_at=frame.landed_at, preview=frame.preview)
        gpu.state.blend_set("ALPHA_PREMULT")
        engine = self._engine()
        engine.bind_display_space_shader(context.scene)
        draw_texture_2d(self._texture, (0, 0), context.region.width, context.region.height)
        engine.unbind_display_space_shader()
        gpu.state.blend_set("NONE")

    def stats_text(self) -> str:
        frame = self.renderer.latest()
        if frame is None:
            return "Adaptive Sample Shading: rendering..."
        if frame.rgba is None:
            return f"Adaptive Sample Shading: {frame.stats['error']}"
        s, figures = frame.stats, frame.figures
        if frame.shown == "ERROR" and figures:
            text = (f"Error vs per-pixel Phong: max {255 * figures['max_error']:.1f}/255, mean "
                    f"{255 * figures['mean_error']:.2f}/255 | over t {100 * figures['over_full_scale']:.2f} % | "
                    f"{1000 * frame.seconds:.0f} ms")
        elif frame.shown == "REFERENCE" and figures:
            text = f"Per-pixel Phong (reference) | {figures['reference_ms']:.0f} ms in the core"
        else:
            text = (f"Sampled {100 * s['sampled_fraction']:.1f} % | Cost ratio {s['cost_ratio']:.1f} | "
                    f"{1000 * frame.seconds:.0f} ms")
        if frame.preview:
            text += " | preview at half size"
        return text + (" | updating" if self.renderer.in_flight() else "")

    overlay_approximations = 6  # lines listed before "and N more"

    def overlay_lines(self) -> list:
        """The overlay's text: the stats line, then the approximations of the frame shown."""
        lines = [self.stats_text()]
        shown = self.approximations[:self.overlay_approximations]
        lines += [f"Approximation: {a.text()}" for a in shown]
        if len(self.approximations) > len(shown):
            lines.append(f"... and {len(self.approximations) - len(shown)} more: Render Properties > Scene Check")
        return lines

    def draw_stats(self, context) -> None:
        import blf

        font = 0
        place = overlay_layout(context)
        blf.size(font, place["points"])
        blf.enable(font, blf.SHADOW)  # readable over a bright frame, as Blender's own info text
        blf.shadow(font, 5, 0.0, 0.0, 0.0, 1.0)
        blf.shadow_offset(font, 1, -1)
        lines = self.overlay_lines()
        for row, line in enumerate(lines):
            if row == 1:
                blf.color(font, 1.0, 0.8, 0.3, 0.9)  # approximations in amber, under the white stats
            elif row == 0:
                blf.color(font, 1.0, 1.0, 1.0, 0.9)
            blf.position(font, place["x"], place["top_baseline"] - place["line_height"] * row, 0)
            blf.draw(font, line)
        scale = None
        frame = self.renderer.latest()
        if frame is not None and frame.shown == "ERROR" and frame.figures:
            top = place["top_baseline"] - place["line_height"] * len(lines)
            scale = self.draw_error_scale(context, place, top, frame.figures["full_scale"])
        blf.disable(font, blf.SHADOW)
        latest_overlay.clear()
        latest_overlay.update(place, lines=lines, error_scale=scale)

    SCALE_STEPS = 32

    def draw_error_scale(self, context, place: dict, top: float, full_scale: float) -> dict:
        """The Error view's colour scale under the text: the heat map from 0 to the threshold, drawn
        through the same display transform as the view's frame (so its colours are the frame's),
        labelled at both ends."""
        import blf
        import gpu
        from gpu_extras.presets import draw_texture_2d

        unit = 20.0 * context.preferences.system.ui_scale
        width, height = int(10 * unit), int(0.5 * unit)
        x0, y0 = int(place["x"]), int(top - height)
        if self._scale_texture is None:
            ramp = error_heatmap(np.linspace(0.0, 1.0, self.SCALE_STEPS)[None], 1.0)
            rgba = np.concatenate([ramp, np.ones(ramp.shape[:2] + (1,), np.float32)], axis=-1)
            buffer = gpu.types.Buffer("FLOAT", rgba.size, np.ascontiguousarray(rgba, np.float32).ravel())
            self._scale_texture = gpu.types.GPUTexture((self.SCALE_STEPS, 1), format="RGBA16F", data=buffer)
        engine = self._engine()
        engine.bind_display_space_shader(context.scene)
        draw_texture_2d(self._scale_texture, (x0, y0), width, height)
        engine.unbind_display_space_shader()
        font = 0
        blf.color(font, 1.0, 1.0, 1.0, 0.9)
        blf.position(font, x0, y0 - place["line_height"], 0)
        blf.draw(font, "0")
        label = f"t = {255 * full_scale:.1f}/255"
        blf.position(font, x0 + width - blf.dimensions(font, label)[0], y0 - place["line_height"], 0)
        blf.draw(font, label)
        return {"x": x0, "y": y0, "width": width, "height": height, "steps": self.SCALE_STEPS}
