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
import subprocess
import sys
import time
import traceback
from pathlib import Path

import addon_utils
import bpy
import numpy as np

OUT = Path(sys.argv[sys.argv.index("--") + 1])
STATS_BAND = 70  # rows at the top of the view that carry the viewport's stats line
OUT.mkdir(parents=True, exist_ok=True)
report = {"steps": []}


def log(message):
    report["steps"].append(message)
    print(f"driver: {message}", flush=True)


def finish():
    (OUT / "result.json").write_text(json.dumps(report, indent=1))
    bpy.ops.wm.quit_blender()


def view3d():
    window = bpy.context.window_manager.windows[0]
    for area in window.screen.areas:
        if area.type in ("VIEW_3D", "IMAGE_EDITOR") and area.width > 600:
            region = next(r for r in area.regions if r.type == "WINDOW")
            return window, area, region
    raise RuntimeError("no 3D view on screen")


def screenshot(name):
    path = OUT / name
    subprocess.run(["import", "-window", "root", str(path)], check=True, timeout=30)
    return path


def screen_pixels(path, window, region):
    import OpenImageIO as oiio

    shot = oiio.ImageBuf(str(path)).get_pixels(oiio.UINT8)[..., :3]
    top = window.height - (region.y + region.height)
    return shot[top:top + region.height, region.x:region.x + region.width]


class Steps:
    def __init__(self):
        self.queue = [self.enable, self.full_area, self.rendered, self.wait_first_frame, self.compare,
                      self.move_light, self.sidebar, self.image_editor, self.f12, self.done]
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
        if now - self.started > 240:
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

    def full_area(self):
        window, area, region = view3d()
        with bpy.context.temp_override(window=window, area=area, region=region):
            bpy.ops.screen.screen_full_area()
        self.pause(0.5)

    def rendered(self):
        window, area, region = view3d()
        space = area.spaces.active
        space.show_region_toolbar = False
        space.show_region_ui = False
        space.show_region_header = False
        if hasattr(space, "show_region_tool_header"):
            space.show_region_tool_header = False
        space.overlay.show_overlays = False
        space.show_gizmo = False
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
        difference = difference[STATS_BAND:]  # the stats line is drawn over the top of the view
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

    def f12(self):
        """F12, as a user presses it: Blender's render window, then its picture."""
        bpy.context.preferences.view.render_display_type = "WINDOW"
        bpy.context.scene.render.resolution_percentage = 50
        window, area, region = view3d()
        with bpy.context.temp_override(window=window, area=area, region=region):
            bpy.ops.render.render("INVOKE_DEFAULT")
        self.f12_started = time.perf_counter()
        self.queue.insert(1, self.wait_f12)

    def wait_f12(self):
        result = bpy.data.images.get("Render Result")
        stats = bpy.context.scene.adaptive_shading.stats
        if result is None or not stats.valid or stats.stale or time.perf_counter() - self.f12_started < 2.0:
            if time.perf_counter() - self.f12_started > 60:
                report["f12"] = None
                return None
            return False
        report["f12"] = {"windows": len(bpy.context.window_manager.windows)}
        self.pause(1.0)
        self.queue.insert(1, lambda: screenshot("f12.png") and None)

    def done(self):
        finish()


bpy.app.timers.register(Steps(), first_interval=1.0)
