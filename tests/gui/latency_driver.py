"""Runs inside a real Blender window (Debian's 3.4 under Xvfb), driven by bpy.app.timers:
    blender --window-geometry 0 0 W H SCENE.blend --python latency_driver.py -- OUT_DIR [MOVES]

The 3D view fills the window (no header, toolbar or sidebar) and shows the Rendered viewport; a light
moves MOVES times (default 14), a step every 0.35 s as a user nudging it would, and each move's
latency is the time from the move to the drawing of the first frame requested after it at the
region's full size (a half-size preview before it is counted apart). OUT_DIR/result.json has the
region's size, every latency and the previews'."""

import json
import math
import os
import sys
import time
import traceback
from pathlib import Path

import addon_utils
import bpy

OUT = Path(sys.argv[sys.argv.index("--") + 1])
MOVES = int(sys.argv[sys.argv.index("--") + 2]) if len(sys.argv) > sys.argv.index("--") + 2 else 14
OUT.mkdir(parents=True, exist_ok=True)
report = {"steps": []}


def log(message):
    report["steps"].append(message)
    print(f"latency driver: {message}", flush=True)


def view3d():
    window = bpy.context.window_manager.windows[0]
    area = max(window.screen.areas, key=lambda a: a.width * a.height)
    return window, area, next(r for r in area.regions if r.type == "WINDOW")


class Steps:
    def __init__(self):
        self.queue = [self.enable, self.full_area, self.rendered, self.wait_first_frame, self.move]
        self.started = time.perf_counter()
        self.wait_until = 0.0
        self.moved_at = None
        self.latencies, self.previews, self.breakdown = [], [], []

    def __call__(self):
        now = time.perf_counter()
        if now - self.started > 200:
            report["error"] = "timed out"
            return self.finish()
        if now < self.wait_until:
            return 0.005
        try:
            if self.queue[0]() is not False:
                self.queue.pop(0)
        except Exception:
            report["error"] = traceback.format_exc()
            return self.finish()
        return 0.005 if self.queue else self.finish()

    def pause(self, seconds):
        self.wait_until = time.perf_counter() + seconds

    def viewport(self):
        return sys.modules["adaptive_sample_shading.blender.viewport"]

    def enable(self):
        addon_utils.enable("adaptive_sample_shading", default_set=True)
        import adaptive_sample_shading  # noqa: F401

        bpy.context.scene.render.engine = "ADAPTIVE_SAMPLE_SHADING"
        extra = sys.argv[sys.argv.index("--") + 3:]
        if extra:
            bpy.context.scene.adaptive_shading.threads = int(extra[0])
        if len(extra) > 1:
            bpy.context.scene.view_settings.view_transform = extra[1]
        report["view_transform"] = bpy.context.scene.view_settings.view_transform
        log("add-on enabled")

    def full_area(self):
        window, area, region = view3d()
        with bpy.context.temp_override(window=window, area=area, region=region):
            bpy.ops.screen.screen_full_area()
        self.pause(0.5)

    def rendered(self):
        window, area, region = view3d()
        space = area.spaces.active
        space.show_region_toolbar = space.show_region_ui = space.show_region_header = False
        if hasattr(space, "show_region_tool_header"):
            space.show_region_tool_header = False
        space.overlay.show_overlays = False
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

    def finish(self):
        (OUT / "result.json").write_text(json.dumps(report, indent=1))
        print("latency driver: done", flush=True)
        os._exit(0)


bpy.app.timers.register(Steps(), first_interval=1.0)
