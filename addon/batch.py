"""Headless batch renders and jitter checks (SPEC 9).

    blender -b SCENE.blend --python addon/batch.py -- --out DIR [options]   # a real Blender
    .venv/bin/python addon/batch.py SCENE.blend --out DIR [options]         # the bpy module

Per frame it writes DIR/NNNN.png (the result, display-encoded as the Image Editor shows it),
DIR/NNNN_classes.png (the sample-class overlay), DIR/NNNN.exr (linear: result, reference, error,
sample class, flicker) and DIR/frames/NNNN.json (its figures; written last), then rebuilds
DIR/stats.json, stats.csv, timings.json, stats.png and, with a reference, flicker_worst.png from every
frame in DIR. Frames already in DIR with the same settings are kept, so a killed run resumes and runs
on disjoint chunks of frames merge into one stats.json.

Exit status: 0 done; 2 bad input or settings (one line on stderr); 3 the jitter check failed (the
report is still written); 1 an internal error (with its traceback).
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
from pathlib import Path

EXIT_OK, EXIT_BAD_INPUT, EXIT_JITTER = 0, 2, 3
SETTINGS_LINE = "batch.py settings: "  # --print-settings: this, then the JSON
HERE = Path(__file__).resolve().parent


class BadInput(Exception):
    """Bad input or settings: exit 2 with this one line."""


def _package():
    """The add-on package this file belongs to (`addon` in a checkout, `adaptive_sample_shading` as an
    installed extension), imported by folder name so its relative imports work."""
    # Run as a script, this folder is sys.path[0]: drop it, so that its io/ never stands for Python's io.
    if sys.path and sys.path[0] and Path(sys.path[0]).resolve() == HERE:
        sys.path.pop(0)
    if str(HERE.parent) not in sys.path:
        sys.path.insert(0, str(HERE.parent))
    return importlib.import_module(HERE.name)


def _package_module(name: str):
    return importlib.import_module(f"{_package().__name__}.{name}")


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise BadInput(message)


def parse_frames(spec: str | None, start: int, end: int, current: int) -> list[int]:
    """--frames: N, A-B, all, or a comma-separated list of those."""
    if spec is None:
        return [current]
    frames = set()
    for part in spec.split(","):
        part = part.strip()
        try:
            if part == "all":
                frames.update(range(start, end + 1))
            elif "-" in part[1:]:
                first, last = part[0] + part[1:].split("-", 1)[0], part[1:].split("-", 1)[1]
                a, b = int(first), int(last)
                if a > b:
                    raise BadInput(f"--frames: the range {part} runs backwards")
                frames.update(range(a, b + 1))
            else:
                frames.add(int(part))
        except ValueError:
            raise BadInput(f"--frames: '{part}' is not a frame number, a range A-B or 'all'") from None
    if not frames:
        raise BadInput("--frames: no frames given")
    return sorted(frames)


def parse_explicit_frames(spec: str, option: str) -> list[int]:
    """Frames given as numbers and ranges only, for what runs without the scene opened (a merge, a farm
    submit): 'all' would need its frame range."""
    if "all" in spec:
        raise BadInput(f"{option}: give the frames as numbers and ranges A-B, not 'all' (that needs the scene opened)")
    return parse_frames(spec, 0, -1, None)


def check_options(args) -> None:
    """What the parser cannot judge on its own; slurm.py asks the same before it submits anything."""
    if args.jitter_tolerance is not None and not args.jitter_tolerance >= 0:
        raise BadInput("--jitter-tolerance must be a non-negative number")
    if args.resolution_percent is not None and not 1 <= args.resolution_percent <= 1000:
        raise BadInput("--resolution-percent must lie in [1, 1000]")


def build_parser(with_scene: bool) -> argparse.ArgumentParser:
    p = _Parser(prog="batch.py", description="Adaptive Sample Shading: batch renders and jitter checks.")
    if with_scene:
        p.add_argument("scene", help="the .blend file to render")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--frames", help="N, A-B, all, or a comma-separated list (default: the scene's current frame)")
    add_setting_options(p)
    p.add_argument("--hardware", action="store_true",
                   help="also run the frames through the paper's lighting pipe (SPEC 10): per-frame figures and "
                        "pipe_timeline.png")
    p.add_argument("--reference", action="store_true", help="also render per-pixel Phong; report the errors")
    p.add_argument("--jitter-tolerance", type=float,
                   help="implies --reference; exit 3 when any frame's 99th-percentile flicker exceeds it")
    p.add_argument("--resolution-percent", type=int, help="override the scene's resolution percentage")
    p.add_argument("--overwrite", action="store_true", help="render frames again even if DIR has them")
    p.add_argument("--print-settings", action="store_true",
                   help="render nothing: print the settings the frames would use, and where each came from, as "
                        "one JSON line (slurm.py asks this before it submits)")
    p.add_argument("--merge-only", action="store_true",
                   help="render nothing: rebuild the stats files from the frames in DIR (after farm chunks); "
                        "with --frames, refuse unless every one of them is there")
    return p


def add_setting_options(parser) -> None:
    """An option per row of the settings table. Each defaults to None: the .blend's own value."""
    table = _package_module("io.settings_table")
    group = parser.add_argument_group("render settings (default: the .blend's scene.adaptive_shading; a flag "
                                      "overrides only its own setting)")
    for setting in table.SETTINGS:
        # argparse formats help with %: a literal one (the threshold's "8.5 %") must be doubled.
        help_text = f"{setting.help} (add-on default {setting.default!r})".replace("%", "%%")
        flag = f"--{setting.flag}"
        if setting.kind == "bool":
            group.add_argument(flag, dest=setting.name, action=argparse.BooleanOptionalAction, default=None,
                               help=help_text)
        elif setting.kind == "enum":
            group.add_argument(flag, dest=setting.name, choices=setting.choices, default=None, help=help_text)
        else:
            group.add_argument(flag, dest=setting.name, type=int if setting.kind == "int" else float, default=None,
                               help=help_text)


def setting_values(args, file_values: dict | None) -> tuple[dict, dict]:
    """({name: value as the property holds it}, {name: "flag" | "file" | "default"}): a flag's value where
    one was given, else the .blend's (file_values, read from scene.adaptive_shading), else, without a
    file, the settings table's default."""
    table = _package_module("io.settings_table")
    values, sources = {}, {}
    for setting in table.SETTINGS:
        given = getattr(args, setting.name)
        if given is not None:
            values[setting.name], sources[setting.name] = given, "flag"
        elif file_values is not None:
            values[setting.name], sources[setting.name] = file_values[setting.name], "file"
        else:
            values[setting.name], sources[setting.name] = setting.default, "default"
    return values, sources


def core_settings(args, file_values: dict | None = None) -> dict:
    """The core's settings dict: see setting_values; plus the hardware model with --hardware."""
    table = _package_module("io.settings_table")
    values, _ = setting_values(args, file_values)
    return {**table.core_settings(values), **({"hardware": {}} if args.hardware else {})}


def file_setting_values(scene) -> dict:
    """The .blend's own settings: {name: value} of scene.adaptive_shading."""
    table = _package_module("io.settings_table")
    return {setting.name: getattr(scene.adaptive_shading, setting.name) for setting in table.SETTINGS}


def check_settings(core, settings: dict) -> None:
    """Lets the core judge the settings on an empty 1x1 frame before anything is rendered or written."""
    empty = {"triangles": [], "normals": [], "material": [], "materials": [], "lights": [],
             "camera": {"world_to_camera": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]],
                        "projection": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], "width": 1, "height": 1}}
    import numpy as np

    empty.update(triangles=np.zeros((0, 3, 3), np.float32), normals=np.zeros((0, 3, 3), np.float32),
                 material=np.zeros(0, np.int32))
    try:
        core.render(empty, settings)
    except ValueError as e:
        raise BadInput(str(e)) from None


def describe(number, index, count, record, time_ms) -> str:
    line = (f"[{index}/{count}] frame {number}: sampled {100 * record['sampled_fraction']:.2f} %, "
            f"cost ratio {record['cost_ratio']:.2f}")
    if record.get("mean_error") is not None:
        line += f", mean error {255 * record['mean_error']:.2f}/255, max {255 * record['max_error']:.1f}/255"
    if record.get("flicker_p99") is not None:
        line += f", flicker p99 {255 * record['flicker_p99']:.2f}/255"
    if record.get("popping"):
        line += f", POPPING {record['popping_pixels']} px"
    return line + f", {time_ms:.0f} ms"


def run(argv: list[str], blender_binary: bool) -> int:
    pkg = _package()
    animation = importlib.import_module(f"{pkg.__name__}.io.animation")
    parser = build_parser(with_scene=not blender_binary)
    args = parser.parse_args(argv)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise BadInput(f"--out {out} exists and is not a folder")
    check_options(args)
    if args.jitter_tolerance is not None:
        args.reference = True

    if args.merge_only:
        # With --frames, every one of them must be in DIR (a farm's chunks).
        expected = parse_explicit_frames(args.frames, "--merge-only --frames") if args.frames else None
        return finish(animation, out, args.jitter_tolerance, expected)

    frame_mod = importlib.import_module(f"{pkg.__name__}.io.frame")
    try:
        core = frame_mod.core()
    except ImportError as e:
        raise BadInput(str(e)) from None
    check_settings(core, core_settings(args))  # the flags, before the file is opened

    import bpy

    engines = {getattr(e, "bl_idname", "") for e in bpy.types.RenderEngine.__subclasses__()}
    if "ADAPTIVE_SAMPLE_SHADING" not in engines:
        pkg.register()  # the engine and its settings, so the .blend's own are read as they were saved
    if not blender_binary:
        scene_path = Path(args.scene)
        if not scene_path.is_file():
            raise BadInput(f"{scene_path}: no such .blend file")
        try:
            bpy.ops.wm.open_mainfile(filepath=str(scene_path.resolve()))
        except RuntimeError as e:
            raise BadInput(f"{scene_path}: cannot open it ({str(e).strip().splitlines()[-1]})") from None
    elif not bpy.data.filepath:
        raise BadInput("no .blend file was opened: run blender -b SCENE.blend --python addon/batch.py -- --out DIR")
    extraction = importlib.import_module(f"{pkg.__name__}.blender.extraction")
    sequence = importlib.import_module(f"{pkg.__name__}.blender.sequence")

    scene = bpy.context.scene
    file_values = file_setting_values(scene)
    settings, sources = core_settings(args, file_values), setting_values(args, file_values)[1]
    check_settings(core, settings)
    if args.print_settings:
        print(SETTINGS_LINE + json.dumps({"settings": settings, "settings_source": sources}), flush=True)
        return EXIT_OK
    if args.resolution_percent is not None:
        scene.render.resolution_percentage = args.resolution_percent
    frames = parse_frames(args.frames, scene.frame_start, scene.frame_end, scene.frame_current)
    out.mkdir(parents=True, exist_ok=True)
    image_files = importlib.import_module(f"{pkg.__name__}.io.image_files")
    stale = image_files.remove_stale_partials(out) + image_files.remove_stale_partials(out / animation.RECORDS)
    if stale:
        print(f"batch.py: removed {stale} unfinished file(s) a stopped run left in {out}", flush=True)

    run_of = sequence.FrameSequence(scene, out, settings, reference=args.reference,
                                    popping=args.jitter_tolerance is not None, overwrite=args.overwrite,
                                    settings_source=sources)
    name = Path(bpy.data.filepath).name
    print(f"batch.py: {name}, {len(frames)} frame(s) {frames[0]}..{frames[-1]} into {out}", flush=True)
    flagged = [name for name, source in sources.items() if source == "flag"]
    print("batch.py: settings from the .blend" + (f", but {', '.join(flagged)} from flags" if flagged else ""),
          flush=True)
    said = set()  # each approximation once a run
    try:
        for index, number in enumerate(frames, 1):
            try:
                done = run_of.render_frame(index, number)
            except extraction.ExportError as e:
                raise BadInput(f"{name}: {e}") from None
            if done.kept:
                print(f"[{index}/{len(frames)}] frame {number}: already in {out} with these settings, kept", flush=True)
                continue
            for warning in done.warnings:
                print(f"  frame {number}: {warning}", flush=True)
            for approximation in done.approximations:
                if approximation not in said:
                    said.add(approximation)
                    print(f"batch.py: approximation (frame {number}): {approximation.text()}", file=sys.stderr,
                          flush=True)
            print(describe(number, index, len(frames), done.record, done.wall_ms), flush=True)
    finally:
        run_of.finish()  # the frames already rendered keep their files, whatever stopped the run
    return finish(animation, out, args.jitter_tolerance)


def finish(animation, out: Path, jitter_tolerance, expected_frames=None) -> int:
    try:
        stats = animation.merge(out, jitter_tolerance, expected_frames)
    except animation.OutputError as e:
        raise BadInput(str(e)) from None
    jitter = stats["jitter"]
    print(f"batch.py: {stats['summary']['frames']} frame(s) in {out}/stats.json", flush=True)
    if jitter["passed"] is None:
        return EXIT_OK
    # In display levels (/255), with the largest single-pixel flicker beside the 99th percentile.
    worst = (f"largest p99 {255 * jitter['flicker_p99']['max']:.2f}/255, largest single-pixel flicker "
             f"{255 * jitter['flicker_max']['max']:.1f}/255") if jitter["flicker_p99"] else "no frame pairs"
    tolerance = f"{jitter_tolerance} ({255 * jitter_tolerance:.2f}/255)"
    if jitter["passed"] is False:
        print(f"batch.py: jitter check FAILED: 99th-percentile flicker above {tolerance} in frames "
              f"{jitter['frames_over_tolerance']}; {worst}", file=sys.stderr, flush=True)
        return EXIT_JITTER
    print(f"batch.py: jitter check passed ({jitter['frames_checked']} frame pairs, tolerance {tolerance}; {worst})",
          flush=True)
    return EXIT_OK


def main() -> int:
    blender_binary = "--" in sys.argv
    argv = sys.argv[sys.argv.index("--") + 1:] if blender_binary else sys.argv[1:]
    try:
        return run(argv, blender_binary)
    except BadInput as e:
        print(f"batch.py: error: {e}", file=sys.stderr, flush=True)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("batch.py: interrupted; the frames already written are kept", file=sys.stderr, flush=True)
        return 130
    except Exception:  # a bug, not bad input: say so, and never let Blender exit 0 after it
        import traceback

        traceback.print_exc()
        print("batch.py: internal error (the traceback above); the frames already written are kept",
              file=sys.stderr, flush=True)
        return 1


if __name__ == "__main__":
    status = main()
    sys.stdout.flush()
    sys.stderr.flush()
    # Exit without tearing the interpreter down: Blender and OpenImageIO's bindings otherwise print
    # reference-leak noise at shutdown, which is no concern of a finished batch run.
    os._exit(status)
