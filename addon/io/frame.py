"""One frame through the core: the adaptive render, optionally the per-pixel Phong reference, and the
errors of SPEC 8 (numpy only; the engine, the operators and the batch tool all use it)."""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .metrics import image_errors, pixel_error


class Cancelled(Exception):
    """The user stopped the render between two stages."""


@dataclass
class Frame:
    result: dict                       # adaptive_shading.render's output
    reference: dict | None = None      # the same frame in per-pixel Phong, when asked for
    errors: dict | None = None         # SPEC 8 image errors against the reference
    error_map: np.ndarray | None = None  # (H, W) float32: max_c |A - R| per pixel
    wall_ms: dict = field(default_factory=dict)  # the wall time of each stage run: "core", "reference"

    @property
    def stats(self) -> dict:
        """The core's stats, with the errors merged in when there is a reference."""
        merged = dict(self.result["stats"])
        if self.errors:
            merged.update(self.errors)
        return merged


CORE_PATH_VARIABLE = "ADAPTIVE_SHADING_CORE_PATH"


def core():
    """The native core. Found on sys.path (a virtual environment, or an extension's bundled wheel),
    else in $ADAPTIVE_SHADING_CORE_PATH, else in a checkout's build/blender-site/pythonX.Y (where
    build.py puts it for a Blender whose own Python has none, such as Debian's Blender 3.4)."""
    try:
        import adaptive_shading
    except ImportError:
        version = f"python{sys.version_info.major}.{sys.version_info.minor}"
        checkout = Path(__file__).resolve().parents[2]  # addon/io/frame.py in a checkout
        places = [os.environ.get(CORE_PATH_VARIABLE), checkout / "build" / "blender-site" / version]
        for place in places:
            if place and Path(place).is_dir():
                module = _load_core_from(Path(place))
                if module is not None:
                    return module
        raise ImportError(f"the Adaptive Sample Shading core (adaptive_shading) is not installed for this "
                          f"Python ({version}): install the extension's wheel, or point "
                          f"{CORE_PATH_VARIABLE} at a folder that holds it") from None
    return adaptive_shading


def _load_core_from(folder: Path):
    """adaptive_shading from the extension module in folder, if one there loads in this Python."""
    import importlib.machinery
    import importlib.util

    for suffix in importlib.machinery.EXTENSION_SUFFIXES:
        path = folder / f"adaptive_shading{suffix}"
        if path.is_file():
            spec = importlib.util.spec_from_file_location("adaptive_shading", path)
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            sys.modules["adaptive_shading"] = module
            return module
    return None


class FrameArrays:
    """One set of the core's output arrays (core.frame_arrays), reused frame after frame: the result's
    and, once asked for, the reference's; made anew when the frame size changes. The add-on only reads
    them, so frames with unchanged coverage leave their background as it is (skip_unchanged)."""

    def __init__(self):
        self.size, self.sets = None, {}

    def get(self, width: int, height: int, which: str = "result") -> dict:
        if self.size != (width, height):
            self.size, self.sets = (width, height), {}
        if which not in self.sets:
            self.sets[which] = core().frame_arrays(width, height, skip_unchanged=True)
        return self.sets[which]


def shade_frame(scene: dict, settings: dict, reference: bool = False, progress=None, geometry=None,
                out: dict | None = None, reference_out: dict | None = None) -> Frame:
    """`progress(fraction, label)` is called between stages; it may raise Cancelled. `geometry`: a
    core.GeometryCache kept across the frames of a sequence (the same bytes, less setup). `out` and
    `reference_out`: output arrays (core.frame_arrays) to write in place instead of new ones."""
    step = progress or (lambda fraction, label: None)
    step(0.0, "shading")
    started = time.perf_counter()
    frame = Frame(core().render(scene, settings, geometry, out=out))
    frame.wall_ms["core"] = 1000 * (time.perf_counter() - started)
    if reference:
        step(0.5, "per-pixel Phong reference")
        started = time.perf_counter()
        add_reference(frame, scene, settings, reference_out)
        frame.wall_ms["reference"] = 1000 * (time.perf_counter() - started)
    step(1.0, "done")
    return frame


def add_reference(frame: Frame, scene: dict, settings: dict, out: dict | None = None) -> None:
    """Renders the same frame in per-pixel Phong (every light, every component) and measures the errors."""
    reference_settings = {"mode": "phong", "local_lighting": False, "threads": settings.get("threads", 0)}
    frame.reference = core().render(scene, reference_settings, out=out)
    result = frame.result
    covered = result["triangle_id"] >= 0
    threshold = float(result["stats"]["threshold"])
    frame.errors = image_errors(result["image"], frame.reference["image"], covered, threshold)
    frame.error_map = pixel_error(result["image"], frame.reference["image"], np.float32)
