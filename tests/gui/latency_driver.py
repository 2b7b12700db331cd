"""Runs inside a real Blender window (Debian's 3.4 under Xvfb), driven by bpy.app.timers:
    blender --window-geometry 0 0 W H SCENE.blend --python latency_driver.py -- OUT_DIR [MOVES]

The 3D view fills the window (no header, toolbar or sidebar) and shows the Rendered viewport; a light
moves MOVES times (default 14), a step every 0.35 s as a user nudging it would, and each move's
latency is the time from the move to the drawing of the first frame requested after it at the
region's full size (a half-size preview before it is counted apart). OUT_DIR/result.json has the
region's size, every latency and the previews'."""

import math
import sys
import time
from pathlib import Path

import addon_utils
import bpy

sys.path.insert(0, str(Path(__file__).resolve().parent))
from driver_steps import ARGS, StepQueue, bare_view, fill_window, log, report  # noqa: E402

MOVES = int(ARGS[1]) if len(ARGS) > 1 else 14


def view3d():
    window = bpy.context.window_manager.windows[0]
    area = max(window.screen.areas, key=lambda a: a.width * a.height)
    return window, area, next(r for r in area.regions if r.type == "WINDOW")


class Steps(StepQueue):
    tick = 0.005  # the draw is noticed within 5 ms
    time_limit = 200.0

    def __init__(self):
        super().__init__([self.enable, self.full_area, self.rendered, self.wait_first_frame, self.move])
        self.moved_at = None
        self.latencies, self.previews, self.breakdown = [], [], []

    def viewport(self):
        return sys.modules["adaptive_sample_shading.blender.viewport"]

    def enable(self):
        addon_utils.enable("adaptive_sample_shading", default_set=True)
        import adaptive_sample_shading  # noqa: F401

        bpy.context.scene.render.engine = "ADAPTIVE_SAMPLE_SHADING"
        report["view_transform"] = bpy.context.scene.view_settings.view_transform
        log("add-on enabled")

    def full_area(self):
        fill_window(*view3d())
        self.pause(0.5)

    def rendered(self):
        space = view3d()[1].spaces.active
        bare_view(space)
        space.shading.type = "RENDERED"
        self.pause(0.5)

    def wait_first_frame(self):
        draw = self.viewport().latest_draw
        window, area, region = view3d()
        if not draw or (draw["width"], draw["height"]) != (region.width, region.height):
            return False
        report["region"] = [region.width, region.height]
        log(f"rendered view {region.width}x{region.height}")
        self.pause(1.0)

    def move(self):
        viewport = self.viewport()
        draw = viewport.latest_draw
        window, area, region = view3d()
        if self.moved_at is not None:
            requested = draw.get("requested_at") or 0.0
            if requested < self.moved_at:
                return False  # nothing requested after the move drawn yet
            if (draw["width"], draw["height"]) != (region.width, region.height):
                if not self.previews or self.previews[-1][0] != len(self.latencies):
                    self.previews.append((len(self.latencies), 1000 * (draw["drawn_at"] - self.moved_at)))
                return False  # a preview: the full frame follows
            self.latencies.append(1000 * (draw["drawn_at"] - self.moved_at))
            self.breakdown.append({"to_request_ms": round(1000 * (requested - self.moved_at), 1),
                                   "render_ms": round(draw.get("render_ms") or 0, 1),
                                   "upload_ms": round(draw.get("upload_ms") or 0, 1),
                                   "request_to_draw_ms": round(1000 * (draw["drawn_at"] - requested), 1),
                                   "landed_ms": round(1000 * ((draw.get("landed_at") or 0) - requested), 1)})
            self.moved_at = None
            if len(self.latencies) == MOVES:
                report["light_move_ms"] = self.latencies
                report["preview_ms"] = [ms for _, ms in self.previews]
                report["breakdown"] = self.breakdown
                report["frame_ms"] = draw.get("render_ms")
                log(f"light moves shown after {[round(m) for m in self.latencies]} ms")
                return None
            self.pause(0.35)
            return False
        light = next(o for o in bpy.context.scene.objects if o.type == "LIGHT")
        angle = math.radians(20 * (len(self.latencies) + 1))
        light.location.x, light.location.y = 4 * math.cos(angle), 4 * math.sin(angle) - 2
        self.moved_at = time.perf_counter()
        return False


bpy.app.timers.register(Steps(), first_interval=1.0)
