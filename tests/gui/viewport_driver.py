"""Runs inside a real Blender window (Debian's 3.4 under Xvfb), driven by bpy.app.timers:
    blender --window-geometry 0 0 W H SCENE.blend --python viewport_driver.py -- OUT_DIR

It enables the add-on (symlinked into BLENDER_USER_SCRIPTS/addons), turns the 3D view into a
full-window Rendered view through the scene camera, and writes OUT_DIR/result.json:
- the view's pixels on screen (`import -window root`) against the core's own render of the same
  view at the region's size, display-encoded;
- how long after a light moves the viewport shows a new frame (five moves);
- the longest gap between UI timer ticks while frames were in flight (is the UI responsive?);
- screenshots: viewport.png, and sidebar.png with the 3D view's sidebar open.
Then it quits Blender."""

import json
import math
import os
import subprocess
import sys
import time
import traceback
from pathlib import Path

import addon_utils
import bpy
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from driver_steps import OUT, bare_view, fill_window, log, report  # noqa: E402

STATS_BAND = 70  # rows at the top of the view that carry the viewport's stats line


def finish():
    (OUT / "result.json").write_text(json.dumps(report, indent=1))
    started = time.perf_counter()

    def quit_when_allowed():
        # Through the add-on's own way past Blender bug #114455 (see blender/writes.py), which can
        # leave bpy.ops refused after F12.
        from adaptive_sample_shading.blender.writes import write_blender_data

        try:
            write_blender_data(bpy.ops.wm.quit_blender)
        except RuntimeError as refused:  # e.g. while a render job still runs
            if time.perf_counter() - started < 60:
                return 0.25
            print(f"driver: Blender refused to quit for 60 s ({refused})", flush=True)
            os._exit(3)
        return None

    bpy.app.timers.register(quit_when_allowed, first_interval=0.0)


def view3d():
    window = bpy.context.window_manager.windows[0]
    for area in window.screen.areas:
        if area.type in ("VIEW_3D", "IMAGE_EDITOR") and area.width > 600:
            region = next(r for r in area.regions if r.type == "WINDOW")
            return window, area, region
    raise RuntimeError("no 3D view on screen")


def _registered_panels():
    found, stack = [], list(bpy.types.Panel.__subclasses__())
    while stack:
        panel = stack.pop()
        stack += panel.__subclasses__()
        if getattr(panel, "is_registered", False):
            found.append(panel)
    return found


def screenshot(name):
    path = OUT / name
    subprocess.run(["import", "-window", "root", str(path)], check=True, timeout=30)
    return path


def screen_pixels(path, window, region):
    import OpenImageIO as oiio

    shot = oiio.ImageBuf(str(path)).get_pixels(oiio.UINT8)[..., :3]
    top = window.height - (region.y + region.height)
    return shot[top:top + region.height, region.x:region.x + region.width]


def aligned_crop(shown, image, search=24):
    """The part of the region's pixels `shown` where `image` lies, at the best offset within `search`
    pixels of centred (the editor centres an image at 1:1 zoom); None if it does not fit."""
    h, w = image.shape[:2]
    top0, left0 = (shown.shape[0] - h) // 2, (shown.shape[1] - w) // 2
    grey_image = image.astype(np.float32).mean(axis=-1)[::4, ::4]
    best = None
    for dy in range(-search, search + 1):
        for dx in range(-search, search + 1):
            top, left = top0 + dy, left0 + dx
            if top < 0 or left < 0 or top + h > shown.shape[0] or left + w > shown.shape[1]:
                continue
            crop = shown[top:top + h:4, left:left + w:4].astype(np.float32).mean(axis=-1)
            score = float(np.abs(crop - grey_image).mean())
            if best is None or score < best[0]:
                best = (score, top, left)
    return None if best is None else shown[best[1]:best[1] + h, best[2]:best[2] + w]


def frame_differences(shown, files: dict) -> dict:
    """For each frame file, the mean difference (levels of 255) between the screen and that file,
    over the pixels where the files differ by more than 8 levels (the moved light's highlights)."""
    first, second = files.values()
    moved = np.abs(first.astype(int) - second.astype(int)).max(axis=-1) > 8
    result = {}
    for frame, image in files.items():
        crop = aligned_crop(shown, image)
        result[str(frame)] = 255.0 if crop is None else \
            float(np.abs(crop.astype(int) - image.astype(int)).max(axis=-1)[moved].mean())
    result["moved_pixels"] = int(moved.sum())
    return result


def info_reports(window) -> list:
    """The reports as the Info editor lists them: a small area becomes an Info editor for a moment,
    every report is selected and copied, and the clipboard read."""
    area = min(window.screen.areas, key=lambda a: a.width * a.height)
    kind = area.type
    area.type = "INFO"
    try:
        region = next(r for r in area.regions if r.type == "WINDOW")
        with bpy.context.temp_override(window=window, area=area, region=region):
            bpy.ops.info.select_all(action="SELECT")
            bpy.ops.info.report_copy()
        return bpy.context.window_manager.clipboard.splitlines()
    finally:
        area.type = kind


class Steps:
    def __init__(self):
        self.queue = [self.enable, self.panel_order, self.full_area, self.rendered, self.wait_first_frame, self.compare,
                      self.move_light, self.overlay_placement, self.error_view, self.sidebar, self.image_editor, self.animation, self.scrub, self.stop_with_esc, self.f12,
                      self.done]
        self.started = time.perf_counter()
        self.wait_until = 0.0
        self.moves = []
        self.gaps = []
        self.last_tick = None

    def __call__(self):
        now = time.perf_counter()
        if self.last_tick is not None and self.queue and self.queue[0] == self.move_light:
            self.gaps.append(now - self.last_tick)  # while frames are in flight (no screenshot blocks)
        self.last_tick = now
        if now - self.started > 300:
            report["error"] = "timed out"
            finish()
            return None
        if now < self.wait_until:
            return 0.01
        try:
            step = self.queue[0]
            if step() is not False:
                self.queue.pop(0)
        except Exception:
            report["error"] = traceback.format_exc()
            finish()
            return None
        return 0.01 if self.queue else None

    def pause(self, seconds):
        self.wait_until = time.perf_counter() + seconds

    def enable(self):
        addon_utils.enable("adaptive_sample_shading", default_set=True)
        import adaptive_sample_shading  # noqa: F401

        scene = bpy.context.scene
        scene.render.engine = "ADAPTIVE_SAMPLE_SHADING"
        # Compare bytes: the Standard view transform, no dither noise.
        scene.view_settings.view_transform = "Standard"
        scene.view_settings.look = "None"
        scene.view_settings.exposure, scene.view_settings.gamma = 0.0, 1.0
        scene.render.dither_intensity = 0.0
        log("add-on enabled")
        # Blender's own panels, polled in a real Properties editor of this window, in every context.
        window = bpy.context.window_manager.windows[0]
        properties = next(a for a in window.screen.areas if a.type == "PROPERTIES")
        light = next(o for o in scene.objects if o.type == "LIGHT")
        bpy.context.view_layer.objects.active = light
        shown, polled = [], 0
        for context_name in ("RENDER", "OUTPUT", "WORLD", "DATA", "MATERIAL"):
            properties.spaces.active.context = context_name
            with bpy.context.temp_override(window=window, area=properties,
                                           region=next(r for r in properties.regions if r.type == "WINDOW")):
                for panel in bpy.types.Panel.__subclasses__():
                    name = panel.__name__.upper()
                    if not any(word in name for word in ("EEVEE", "WORKBENCH", "OPENGL")):
                        continue
                    if getattr(panel, "bl_space_type", "") != "PROPERTIES" or not hasattr(panel, "poll"):
                        continue
                    polled += 1
                    try:
                        if panel.poll(bpy.context):
                            shown.append(panel.__name__)
                    except Exception as e:  # a poll that needs what this context lacks does not show either
                        pass
        report["foreign_panels_polled"], report["foreign_panels_shown"] = polled, shown

    def panel_order(self):
        """Which panels the Properties editor lays out, in its own order: every panel's poll is wrapped
        to record its calls while the editor redraws one tab at a time: Blender polls a region's
        panel types from the last to the first of the list it lays them out by."""
        window = bpy.context.window_manager.windows[0]
        properties = next(a for a in window.screen.areas if a.type == "PROPERTIES")
        scene = bpy.context.scene
        calls, wrapped = [], []

        def recording_poll(panel):
            original, name = panel.poll, panel.__name__

            # Exactly (cls, context): Blender 3.4 sizes the call by the function's argument count
            # and crashes on a wrapper with extra defaulted arguments.
            def poll(cls, context):
                shown = original(context)
                calls.append((name, bool(shown)))
                return shown
            return classmethod(poll)

        for panel in _registered_panels():
            if getattr(panel, "bl_space_type", "") == "PROPERTIES" and "poll" in dir(panel):
                wrapped.append((panel, panel.__dict__.get("poll")))
                panel.poll = recording_poll(panel)
        tabs = [("RENDER", "MESH"), ("MATERIAL", "MESH"), ("WORLD", "MESH"), ("DATA", "LIGHT")]
        report["panel_order"] = {}

        def show(index):
            tab, active = tabs[index]
            obj = next(o for o in scene.objects if o.type == active and (active != "LIGHT" or o.data.type == "SPOT"))
            bpy.context.view_layer.objects.active = obj
            properties.spaces.active.context = tab
            calls.clear()
            properties.tag_redraw()

        def read(index):
            # Blender polls a region's panel types from the last to the first; a redraw may poll twice.
            order = []
            for name, shown in reversed(calls):
                if shown and name not in order:
                    order.append(name)
            report["panel_order"][tabs[index][0]] = order
            if index + 1 < len(tabs):
                show(index + 1)
                self.queue.insert(1, lambda: read(index + 1))
                self.pause(0.5)
            else:
                for panel, poll in wrapped:
                    if poll is None:
                        del panel.poll
                    else:
                        panel.poll = poll

        show(0)
        self.queue.insert(1, lambda: read(0))
        self.pause(0.5)

    def full_area(self):
        fill_window(*view3d())
        self.pause(0.5)

    def rendered(self):
        window, area, region = view3d()
        space = area.spaces.active
        bare_view(space)
        # A free perspective view of the sphere (a camera view would add Blender's frame and passepartout).
        rv3d = space.region_3d
        rv3d.view_perspective = "PERSP"
        rv3d.view_location = (0.0, 0.0, 0.0)
        rv3d.view_distance = 6.0
        space.shading.type = "RENDERED"
        log(f"rendered view {region.width}x{region.height}")
        report["region"] = [region.width, region.height]
        self.pause(0.3)

    def viewport(self):
        return sys.modules["adaptive_sample_shading.blender.viewport"]

    def wait_first_frame(self):
        draw = self.viewport().latest_draw
        window, area, region = view3d()
        if not draw or (draw["width"], draw["height"]) != (region.width, region.height):
            return False
        self.pause(1.0)  # let the drawn frame reach the screen

    def compare(self):
        from adaptive_sample_shading.blender.extraction import export_scene
        from adaptive_sample_shading.io.frame import core
        from adaptive_sample_shading.io.overlay import to_display_uint8

        window, area, region = view3d()
        rv3d = area.spaces.active.region_3d
        camera = {"world_to_camera": [list(r) for r in rv3d.view_matrix],
                  "projection": [list(r) for r in rv3d.window_matrix], "width": region.width, "height": region.height}
        scene_dict, _ = export_scene(bpy.context.evaluated_depsgraph_get(), region.width, region.height, camera=camera)
        expected = to_display_uint8(core().render(scene_dict, bpy.context.scene.adaptive_shading.core_settings())
                                    ["image"])
        shown = screen_pixels(screenshot("viewport.png"), window, region)
        difference = np.abs(shown.astype(int) - expected.astype(int)).max(axis=-1)
        # The stats line, and a line for each approximation under it, are drawn over the top of the view.
        lines = self.viewport().latest_overlay.get("lines", [])
        line_height = self.viewport().latest_overlay["line_height"]
        band = int(round(STATS_BAND + line_height * max(len(lines) - 1, 0)))
        report["overlay_lines"], report["stats_band"], report["overlay_line_height"] = lines, band, line_height
        difference = difference[band:]
        np.save(OUT / "expected.npy", expected)
        np.save(OUT / "shown.npy", shown)
        report["upload_ms"] = self.viewport().latest_draw.get("upload_ms")
        report["compare"] = {"pixels": int(difference.size), "within_2": float((difference <= 2).mean()),
                             "max": int(difference.max()), "mean": float(difference.mean()),
                             "lit_fraction": float((expected.max(axis=-1) > 20).mean())}
        log(f"compared {report['compare']}")

    def move_light(self):
        viewport = self.viewport()
        drawn = viewport.latest_draw
        if self.moves and not (drawn.get("requested_at") or 0) >= self.moves[-1]:
            return False  # no frame requested after the move is drawn yet
        if self.moves:
            self.moves[-1] = viewport.latest_draw["drawn_at"] - self.moves[-1]
        if len(self.moves) == 5:
            report["light_move_ms"] = [1000 * m for m in self.moves]
            report["longest_timer_gap_ms"] = 1000 * max(self.gaps) if self.gaps else None
            log(f"light moves shown after {report['light_move_ms']} ms")
            return None
        light = next(o for o in bpy.context.scene.objects if o.type == "LIGHT")
        angle = math.radians(25 * (len(self.moves) + 1))
        light.location.x, light.location.y = 4 * math.cos(angle), 4 * math.sin(angle) - 2
        self.moves.append(time.perf_counter())
        return False

    def settled(self):
        """The view's newest frame is drawn at the region's size and nothing is in flight."""
        window, area, region = view3d()
        viewport = self.viewport()
        draw = viewport.latest_draw
        lines = viewport.latest_overlay.get("lines") or [""]
        return bool(draw) and (draw["width"], draw["height"]) == (region.width, region.height) and \
            not lines[0].endswith("updating")  # the overlay says so while a frame is in flight

    def overlay_placement(self):
        """Blender's header, toolbar and info text on, as a new user has them; three screenshots tell
        which pixels are the overlay's text and which are Blender's own (view name, object name)."""
        window, area, region = view3d()
        space = area.spaces.active
        space.show_region_header = True
        space.show_region_toolbar = True
        space.overlay.show_overlays = True
        space.overlay.show_text = True
        bpy.context.preferences.view.show_view_name = True
        bpy.context.preferences.view.show_object_info = True
        self.placement = {}
        drawing_class = self.viewport().ViewportDrawing
        original_lines = drawing_class.overlay_lines

        def shoot(name):
            def step():
                if not self.settled():
                    return False
                window, area, region = view3d()
                self.placement[name] = screen_pixels(screenshot(f"overlay_{name}.png"), window, region).astype(int)
                if name == "ours_and_blenders":
                    report["overlay_layout"] = dict(self.viewport().latest_overlay)
                    drawing_class.overlay_lines = lambda drawing: []  # Blender's text alone
                elif name == "blenders":
                    area.spaces.active.overlay.show_text = False  # neither
                else:
                    drawing_class.overlay_lines = original_lines
                    area.spaces.active.overlay.show_text = True
                    self.measure_placement()
                area.tag_redraw()
                self.pause(1.0)
            return step

        self.queue[1:1] = [shoot("ours_and_blenders"), shoot("blenders"), shoot("neither")]
        self.pause(1.5)

    def measure_placement(self):
        import numpy as np

        def box(a, b):
            rows, columns = np.nonzero(np.abs(a - b).max(axis=-1) > 40)
            if rows.size == 0:
                return None
            return {"top": int(rows.min()), "bottom": int(rows.max()), "left": int(columns.min()),
                    "right": int(columns.max())}

        window, area, region = view3d()
        shots = self.placement
        tools = next((r for r in area.regions if r.type == "TOOLS"), None)
        header = [r for r in area.regions if r.type in ("HEADER", "TOOL_HEADER") and r.height > 1]
        report["overlay_placement"] = {
            "ours": box(shots["ours_and_blenders"], shots["blenders"]),
            "blenders": box(shots["blenders"], shots["neither"]),
            "toolbar_right": (tools.x + tools.width - region.x) if tools is not None and tools.width > 1 else 0,
            "header_rows": sum(r.height for r in header if r.y >= region.y + region.height - r.height - 1
                               and r.y < region.y + region.height),
            "region": [region.width, region.height]}
        log(f"overlay placement: {report['overlay_placement']}")

    def error_view(self):
        """The viewport's Error view: its own figures and a colour scale, on screen."""
        props = bpy.context.scene.adaptive_shading
        props.viewport_shows = "ERROR"
        self.pause(0.5)

        def shoot():
            viewport = self.viewport()
            lines = viewport.latest_overlay.get("lines", [])
            if not self.settled() or not lines or not lines[0].startswith("Error"):
                return False
            window, area, region = view3d()
            shown = screen_pixels(screenshot("viewport_error.png"), window, region).astype(int)
            scale = viewport.latest_overlay["error_scale"]
            top = region.height - (scale["y"] + scale["height"])
            band = shown[top + 2:top + scale["height"] - 2, scale["x"]:scale["x"] + scale["width"]]
            report["error_view"] = {"lines": lines, "scale": scale,
                                    "scale_left": band[:, 2:6].reshape(-1, 3).mean(axis=0).tolist(),
                                    "scale_right": band[:, -6:-2].reshape(-1, 3).mean(axis=0).tolist()}
            log(f"error view: {report['error_view']}")
            props.viewport_shows = "RESULT"

        self.queue.insert(1, shoot)

    def sidebar(self):
        window, area, region = view3d()
        space = area.spaces.active
        space.show_region_ui = True
        space.show_region_header = True
        self.pause(1.0)
        self.queue.insert(1, self.open_tab)
        self.queue.insert(2, lambda: screenshot("sidebar.png") and None)

    def open_tab(self):
        """Clicks the sidebar's Adaptive Shading tab, as a user would (the tabs run down its right edge)."""
        window, area, region = view3d()
        ui = next(r for r in area.regions if r.type == "UI")
        x = ui.x + ui.width - 9
        y = window.height - (ui.y + ui.height) + 250
        subprocess.run(["xdotool", "mousemove", str(x), str(y), "click", "1"], check=True, timeout=10)
        self.pause(1.0)

    def image_editor(self):
        """The view becomes an Image Editor; Render Frame fills it; its sidebar tab is opened."""
        window, area, region = view3d()
        area.type = "IMAGE_EDITOR"
        space = area.spaces.active
        space.show_region_ui = True
        region = next(r for r in area.regions if r.type == "WINDOW")
        with bpy.context.temp_override(window=window, area=area, region=region):
            bpy.ops.adaptive_shading.render_frame()
            bpy.ops.image.view_all(fit_view=True)
        from adaptive_sample_shading.blender import images

        report["image_editor_shows"] = space.image.name if space.image else None
        report["samples_image"] = images.SAMPLES in bpy.data.images
        # Auto Refresh: a moved light renders the images again by itself, once the change pauses.
        props = bpy.context.scene.adaptive_shading
        props.auto_refresh = True
        self.refresh_from = props.stats.time_total_ms, props.stats.json
        light = next(o for o in bpy.context.scene.objects if o.type == "LIGHT")
        light.location.z += 0.5
        self.refresh_started = time.perf_counter()
        self.queue.insert(1, self.wait_refresh)
        self.queue.insert(2, lambda: self.click_tab(area) and False or None)
        self.queue.insert(3, lambda: screenshot("image_editor.png") and None)
        self.pause(0.1)

    def wait_refresh(self):
        stats = bpy.context.scene.adaptive_shading.stats
        if stats.stale or stats.json == self.refresh_from[1]:
            if time.perf_counter() - self.refresh_started > 20:
                report["auto_refresh_s"] = None
                return None
            return False
        report["auto_refresh_s"] = time.perf_counter() - self.refresh_started
        self.pause(1.0)

    def click_tab(self, area):
        window = bpy.context.window_manager.windows[0]
        ui = next(r for r in area.regions if r.type == "UI")
        x, y = ui.x + ui.width - 9, window.height - (ui.y + ui.height) + 265  # the last tab: ours
        subprocess.run(["xdotool", "mousemove", str(x), str(y), "click", "1"], check=True, timeout=10)
        self.pause(1.0)

    def animation(self):
        """Render Animation from the Image Editor, as its sidebar button does, over three frames of a
        moving light."""
        window, area, region = view3d()
        scene = bpy.context.scene
        props = scene.adaptive_shading
        props.auto_refresh = False
        props.animation_output = str(OUT / "animation")
        scene.render.resolution_percentage = 50
        light = next(o for o in scene.objects if o.type == "LIGHT")
        for frame, x in ((1, -3.0), (3, 3.0)):
            light.location.x = x
            light.keyframe_insert("location", frame=frame)
        scene.frame_start, scene.frame_end = 1, 3
        scene.frame_set(1)
        with bpy.context.temp_override(window=window, area=area, region=region):
            bpy.ops.adaptive_shading.render_animation("INVOKE_DEFAULT")
        self.animation_started = time.perf_counter()
        self.queue.insert(1, self.wait_animation)

    def wait_animation(self):
        from adaptive_sample_shading.blender.operators import FRAMES_IMAGE

        window, area, region = view3d()
        image = area.spaces.active.image
        if not (OUT / "animation" / "stats.json").exists() or image is None or image.name != FRAMES_IMAGE:
            if time.perf_counter() - self.animation_started > 60:
                raise RuntimeError("Render Animation did not finish in 60 s")
            return False
        report["animation"] = {"image": image.name, "source": image.source,
                               "seconds": time.perf_counter() - self.animation_started}
        area.spaces.active.show_region_ui = False
        with bpy.context.temp_override(window=window, area=area, region=region):
            bpy.ops.image.view_zoom_ratio(ratio=1.0)  # 1:1, so the screen holds the file's pixels

    def scrub(self):
        """The timeline moves to frames 3, 1 and 3 again; each time the editor must show that frame's file."""
        import OpenImageIO as oiio

        self.scrub_frames = getattr(self, "scrub_frames", [3, 1, 3])
        if not hasattr(self, "scrub_shown"):
            self.scrub_shown = []
            self.files = {f: oiio.ImageBuf(str(OUT / "animation" / f"{f:04d}.png")).get_pixels(oiio.UINT8)[..., :3]
                          for f in (1, 3)}
        elif len(self.scrub_shown) < len(self.scrub_frames) and getattr(self, "scrub_set", False):
            window, area, region = view3d()
            shown = screen_pixels(screenshot(f"scrub_{len(self.scrub_shown)}.png"), window, region)
            self.scrub_shown.append(frame_differences(shown, self.files))
            self.scrub_set = False
        if len(self.scrub_shown) == len(self.scrub_frames):
            report["scrub"] = [{"frame": f, "mean_difference": d} for f, d in zip(self.scrub_frames, self.scrub_shown)]
            log(f"scrubbed {report['scrub']}")
            return None
        bpy.context.scene.frame_set(self.scrub_frames[len(self.scrub_shown)])
        self.scrub_set = True
        self.pause(1.0)
        return False

    def stop_with_esc(self):
        """A long Render Animation, stopped with Esc on the keyboard after two frames: the frames done
        are kept, merged and reported."""
        window, area, region = view3d()
        scene = bpy.context.scene
        scene.frame_end = 60
        with bpy.context.temp_override(window=window, area=area, region=region):
            bpy.ops.adaptive_shading.render_animation("INVOKE_DEFAULT")
        self.esc_started = time.perf_counter()
        self.queue.insert(1, self.press_esc)
        self.queue.insert(2, self.wait_stopped)

    def press_esc(self):
        records = list((OUT / "animation" / "frames").glob("*.json"))
        if len(records) < 2:
            if time.perf_counter() - self.esc_started > 60:
                raise RuntimeError("no two frames of the long animation in 60 s")
            return False
        window, area, region = view3d()
        x, y = region.x + region.width // 2, window.height - (region.y + region.height // 2)
        subprocess.run(["xdotool", "mousemove", str(x), str(y), "key", "Escape"], check=True, timeout=10)
        self.esc_pressed = time.perf_counter()

    def wait_stopped(self):
        lines = info_reports(view3d()[0])
        stopped = [line for line in lines if "Stopped:" in line]
        if not stopped:
            if time.perf_counter() - self.esc_pressed > 30:
                report["esc"] = {"reports": lines[-10:]}
                return None
            return False
        stats = json.loads((OUT / "animation" / "stats.json").read_text())
        report["esc"] = {"message": stopped[-1], "frames_merged": stats["summary"]["frames"],
                         "frames_asked": bpy.context.scene.frame_end}
        log(f"Esc: {report['esc']}")

    def f12(self):
        """F12, as a user presses it: Blender's render window, then its picture."""
        bpy.context.preferences.view.render_display_type = "WINDOW"
        bpy.context.scene.render.resolution_percentage = 100
        window, area, region = view3d()
        with bpy.context.temp_override(window=window, area=area, region=region):
            self.stats_before = bpy.context.scene.adaptive_shading.stats.json
            report["f12_invoked"] = sorted(bpy.ops.render.render("INVOKE_DEFAULT"))
        self.f12_started = time.perf_counter()
        self.queue.insert(1, self.wait_f12)

    def wait_f12(self):
        result = bpy.data.images.get("Render Result")
        stats = bpy.context.scene.adaptive_shading.stats
        if result is None or bpy.app.is_job_running("RENDER") or stats.json == self.stats_before or \
                time.perf_counter() - self.f12_started < 2.0:
            if time.perf_counter() - self.f12_started > 60:
                report["f12"] = None
                report["f12_waited_for"] = {"render_result": result is not None,
                                            "render_job_running": bpy.app.is_job_running("RENDER"),
                                            "stats_stored": stats.json != self.stats_before,
                                            "windows": len(bpy.context.window_manager.windows)}
                log(f"F12 did not finish: {report['f12_waited_for']}")
                return None
            return False
        try:  # Blender bug #114455 may have left Python writes refused (see blender/writes.py)
            bpy.context.scene.frame_current = bpy.context.scene.frame_current
            refused = False
        except AttributeError:
            refused = True
        report["f12"] = {"windows": len(bpy.context.window_manager.windows),
                         "seconds": time.perf_counter() - self.f12_started, "direct_writes_refused": refused}
        log(f"F12: {report['f12']}")
        self.pause(1.0)
        self.queue[1:1] = [lambda: screenshot("f12.png") and None, self.f12_zoom_out, self.f12_line]

    def f12_zoom_out(self):
        window = bpy.context.window_manager.windows[1]
        area = next(a for a in window.screen.areas if a.type == "IMAGE_EDITOR")
        region = next(r for r in area.regions if r.type == "WINDOW")
        from adaptive_sample_shading.blender.writes import write_blender_data

        with bpy.context.temp_override(window=window, area=area, region=region):
            # The picture away from the info line; past Blender bug #114455, as the add-on goes.
            write_blender_data(bpy.ops.image.view_zoom_ratio, ratio=0.25)
        self.pause(0.5)

    def f12_line(self):
        """How far the render window's info line runs: with the figures (Sampled, Cost ratio, ms,
        Mean error) after Frame, Time and Mem it is far longer than those three alone."""
        import OpenImageIO as oiio

        window = bpy.context.window_manager.windows[1]
        area = next(a for a in window.screen.areas if a.type == "IMAGE_EDITOR")
        region = next(r for r in area.regions if r.type == "WINDOW")
        header = next(r for r in area.regions if r.type == "HEADER")
        shot = oiio.ImageBuf(str(screenshot("f12_line.png"))).get_pixels(oiio.UINT8)[..., :3]
        top = shot.shape[0] - (window.y + header.y)  # the line sits just below the header
        band = shot[top:top + 24, window.x + region.x:window.x + region.x + region.width]
        columns = np.flatnonzero((band.min(axis=-1) > 170).any(axis=0))
        end = columns[0] if columns.size else 0
        for column in columns:  # the line's characters, up to the first wide gap (the navigation gizmos)
            if column - end > 40:
                break
            end = column
        report["f12_line"] = {"region_width": region.width,
                              "text_extent": int(end - columns[0]) if columns.size else 0}
        log(f"F12 line: {report['f12_line']}")

    def done(self):
        finish()


bpy.app.timers.register(Steps(), first_interval=1.0)
