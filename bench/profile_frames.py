"""Frames to profile: 21 renders of sphere_8 at 1080p in one variant (or 7 of terrain_1M, the
million-triangle mesh, with a second argument `terrain_1M`), with reused output arrays where the core
has them. Under perf, for the README's profile tables:

    PYTHONPATH=<unstripped build> perf record -F 499 -o perf.data .venv/bin/python bench/profile_frames.py 1d_surface
    perf report -i perf.data --no-children --sort dso,symbol --percent-limit 3

(An unstripped Release build: cmake -S native -B DIR -DCMAKE_BUILD_TYPE=Release -DCMAKE_STRIP=/bin/true ...)
Variants: 1d_surface, 1d_triangle, 1d_surface_certify, floor (1D surface spans without lights), floor_2d (adaptive 2D
without lights), phong_no_local."""

import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as bench/run.py: no spinning OpenBLAS threads

import adaptive_shading as core  # noqa: E402
from bench import scenes  # noqa: E402

VARIANTS = {"1d_surface": {"mode": "adaptive_1d", "span": "surface"},
            "1d_triangle": {"mode": "adaptive_1d", "span": "triangle"},
            "floor": {"mode": "adaptive_1d", "span": "surface"},
            "floor_2d": {"mode": "adaptive_2d", "span": "surface"},
            "1d_surface_certify": {"mode": "adaptive_1d", "span": "surface", "certify": True},
            "phong_no_local": {"mode": "phong", "local_lighting": False}}


SCENES = {"sphere_8": (lambda: scenes.sphere(8, 1920, 1080), 20), "terrain_1M": (lambda: scenes.terrain(1920, 1080), 6)}


def main(variant: str, scene_name: str = "sphere_8") -> None:
    if variant not in VARIANTS:
        raise SystemExit(f"profile_frames: unknown variant '{variant}' (expected {', '.join(VARIANTS)})")
    if scene_name not in SCENES:
        raise SystemExit(f"profile_frames: unknown scene '{scene_name}' (expected {', '.join(SCENES)})")
    build, frames = SCENES[scene_name]
    scene = build()
    if variant.startswith("floor"):
        scene = dict(scene, lights=[])
    out = {"out": core.frame_arrays(1920, 1080)} if hasattr(core, "frame_arrays") else {}
    core.render(scene, VARIANTS[variant], **out)
    start = time.perf_counter()
    for _ in range(frames):
        core.render(scene, VARIANTS[variant], **out)
    print(f"{variant}, {scene_name}: {1000 * (time.perf_counter() - start) / frames:.1f} ms a frame")


if __name__ == "__main__":
    main(*sys.argv[1:3]) if len(sys.argv) > 1 else main("1d_surface")
