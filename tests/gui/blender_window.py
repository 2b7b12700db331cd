"""A real Blender window for tests and README screenshots: Debian's Blender 3.4 under Xvfb (Mesa's
llvmpipe), a temporary HOME, the add-on symlinked into BLENDER_USER_SCRIPTS and enabled by the
driver as a user would in Preferences, and a saved .blend opened (so no splash screen covers the
view). docs/development.md lists what is known about Blender under Xvfb."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
SYSTEM_PATH = "/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin"
# The window: a full-window 3D view of 960 x 572 below Blender's top bar and above its status bar.
WIDTH, HEIGHT = 960, 620


class WindowError(RuntimeError):
    pass


def run_viewport_driver(work: Path) -> tuple[dict, Path]:
    """Runs tests/gui/viewport_driver.py in a Blender window on sphere_4lights; (its report, its folder)."""
    for tool in ("Xvfb", "import", "blender"):
        if shutil.which(tool) is None:
            raise WindowError(f"{tool} is missing: `python3 build.py setup` installs it with apt")
    work.mkdir(parents=True, exist_ok=True)
    home, scripts = work / "home", work / "scripts"
    (scripts / "addons").mkdir(parents=True, exist_ok=True)
    home.mkdir(exist_ok=True)
    link = scripts / "addons" / "adaptive_sample_shading"
    if not link.exists():
        link.symlink_to(ROOT / "addon")
    number = 90 + os.getpid() % 9
    server = subprocess.Popen(["Xvfb", f":{number}", "-screen", "0", f"{WIDTH}x{HEIGHT}x24", "-nolisten", "tcp"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        time.sleep(1.0)
        if server.poll() is not None:
            raise WindowError(f"Xvfb :{number} did not start (another server on that display?)")
        env = {"HOME": str(home), "PATH": SYSTEM_PATH, "DISPLAY": f":{number}", "LIBGL_ALWAYS_SOFTWARE": "1",
               "BLENDER_USER_SCRIPTS": str(scripts)}
        made = subprocess.run(["blender", "-b", "--python-use-system-env", "--python",
                               str(ROOT / "blend_scenes" / "make_scenes.py"), "--", "--out", str(work), "sphere_4lights"],
                              capture_output=True, text=True, env={**env, "PYTHONPATH": str(ROOT)},
                              timeout=300)
        if made.returncode != 0:
            raise WindowError(made.stdout[-2000:] + made.stderr[-2000:])
        out = work / "out"
        try:
            run = subprocess.run(["blender", "--window-geometry", "0", "0", str(WIDTH), str(HEIGHT),
                                  "--no-window-focus", str(work / "sphere_4lights.blend"), "--python",
                                  str(ROOT / "tests" / "gui" / "viewport_driver.py"), "--", str(out)],
                                 capture_output=True, text=True, env=env, timeout=400)
        except subprocess.TimeoutExpired as stuck:
            raise WindowError("Blender did not finish in 400 s:\n" + (stuck.stdout or b"")[-3000:].decode()
                              + (stuck.stderr or b"")[-3000:].decode()) from None
        (out / "blender.log").write_text(run.stdout + run.stderr)
        result = out / "result.json"
        if not result.exists():
            raise WindowError("the driver wrote no result:\n" + run.stdout[-3000:] + run.stderr[-3000:])
        report = json.loads(result.read_text())
        if "error" in report:
            raise WindowError(report["error"] + run.stdout[-2000:])
        return report, out
    finally:
        server.terminate()
        server.wait(timeout=10)
