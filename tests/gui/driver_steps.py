"""What the window drivers (labels_driver.py, latency_driver.py) share, inside Blender: the output
folder from the command line, the report they write, and a queue of steps run from a bpy.app.timers
callback (a step returning False runs again at the next tick; `pause` holds the queue)."""

import json
import os
import sys
import time
import traceback
from pathlib import Path

ARGS = sys.argv[sys.argv.index("--") + 1:]
OUT = Path(ARGS[0])
OUT.mkdir(parents=True, exist_ok=True)
report = {"steps": []}


def log(message):
    report["steps"].append(message)
    print(f"driver: {message}", flush=True)


class StepQueue:
    tick = 0.05  # seconds between the timer's calls
    time_limit = 240.0

    def __init__(self, steps):
        self.queue = list(steps)
        self.started = time.perf_counter()
        self.wait_until = 0.0

    def __call__(self):
        now = time.perf_counter()
        if now - self.started > self.time_limit:
            report["error"] = f"timed out at {self.queue[0].__name__ if self.queue else 'the end'}"
            return self.finish()
        if now < self.wait_until:
            return self.tick
        try:
            if self.queue[0]() is not False:
                self.queue.pop(0)
        except Exception:
            report["error"] = traceback.format_exc()
            return self.finish()
        return self.tick if self.queue else self.finish()

    def pause(self, seconds):
        self.wait_until = time.perf_counter() + seconds

    def finish(self):
        """Writes the report and leaves Blender at once (nothing of the session is kept)."""
        (OUT / "result.json").write_text(json.dumps(report, indent=1))
        print("driver: done", flush=True)
        os._exit(0)


def fill_window(window, area, region):
    """The area becomes the whole window (Blender's Toggle Maximize Area, full screen)."""
    import bpy

    with bpy.context.temp_override(window=window, area=area, region=region):
        bpy.ops.screen.screen_full_area()


def bare_view(space):
    """A 3D view with nothing over its picture: no header, toolbar, sidebar, overlays or gizmos."""
    space.show_region_toolbar = space.show_region_ui = space.show_region_header = False
    if hasattr(space, "show_region_tool_header"):
        space.show_region_tool_header = False
    space.overlay.show_overlays = False
    space.show_gizmo = False
