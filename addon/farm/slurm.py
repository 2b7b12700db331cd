"""Farm renders on SLURM: one array job (a task per chunk of frames) and a merge job that depends on it.

    .venv/bin/python addon/farm/slurm.py submit SCENE.blend --out DIR --frames A-B --chunk N
        [--blender PATH [--blender-threads N] | --python PATH] [--partition P] [--time T]
        [--cpus-per-task C] [--wait]
        [any batch.py option]
    .venv/bin/python addon/farm/slurm.py status DIR

Each task runs the batch tool (SPEC 9) on its chunk, in `blender -b SCENE --python addon/batch.py`
(default: the `blender` on PATH) or, with --python, in a Python with bpy. The merge job runs after
every task succeeded (`--dependency=afterok`) and writes the same stats.json as one direct run.
SCENE, DIR and this add-on must be on storage that every node sees: DIR must be an absolute path.

Tasks are requeueable: a task killed mid-chunk runs again and keeps the frames it had finished.
Submitting again to a DIR that holds every frame submits only the merge. With --wait, submit blocks
until the merge ends and exits with its status: 0 done, 2 bad input or missing frames, 3 the jitter
check failed. Bad input exits 2 with one line before anything is submitted.

Job scripts, task logs and per-task exit records go to DIR/slurm/; `status DIR` reads them.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT = 0, 1, 2
ADDON = Path(__file__).resolve().parent.parent
FARM = "slurm"  # DIR/slurm/: this tool's own files
BLEND_MAGIC = (b"BLENDER", b"\x28\xb5\x2f\xfd", b"\x1f\x8b")  # plain, zstd (3.0+) and gzip (before 3.0)


class BadInput(Exception):
    """Exit 2 with this one line, before anything is submitted."""


def _addon_module(name: str):
    """A module of this add-on (`addon` in a checkout, the extension's package once installed)."""
    if str(ADDON.parent) not in sys.path:
        sys.path.insert(0, str(ADDON.parent))
    return importlib.import_module(f"{ADDON.name}.{name}")


class _Parser(argparse.ArgumentParser):
    def error(self, message):
        raise BadInput(message)


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="slurm.py", description="Adaptive Sample Shading on SLURM: chunked batch renders and their merge.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    # No abbreviations: every option slurm.py does not know goes to the batch tool as it is.
    s = sub.add_parser("submit", help="submit the chunks of an animation and their merge", allow_abbrev=False)
    s.add_argument("scene", help="the .blend file, on storage every node sees")
    s.add_argument("--out", required=True, help="output folder: an absolute path every node sees")
    s.add_argument("--frames", required=True, help="N, A-B, or a comma-separated list of those")
    s.add_argument("--chunk", type=int, required=True, help="frames per task")
    worker = s.add_mutually_exclusive_group()
    worker.add_argument("--blender", help="the Blender binary the tasks run (default: blender on PATH)")
    worker.add_argument("--python", help="a Python with bpy the tasks run instead of Blender")
    s.add_argument("--blender-threads", type=int, default=1,
                   help="Blender's own threads (blender -t), default 1: Blender 3.x sums smooth normals in an order "
                        "that depends on thread timing, so only one thread gives the same bits in every run")
    s.add_argument("--partition", help="the SLURM partition (default: the cluster's default)")
    s.add_argument("--time", help="time limit per task, as sbatch --time reads it")
    s.add_argument("--cpus-per-task", type=int, default=1, help="cores per task (default 1); the render threads")
    s.add_argument("--wait", action="store_true", help="block until the merge ends; exit with its status")
    st = sub.add_parser("status", help="frames done, missing and failed in DIR")
    st.add_argument("out", help="the output folder of a submit")
    return p


# ---- checks before anything is submitted


def check_scene(path: str) -> Path:
    scene = Path(path).resolve()
    if not scene.is_file():
        raise BadInput(f"{path}: no such .blend file")
    try:
        with open(scene, "rb") as f:
            head = f.read(8)
    except OSError as e:
        raise BadInput(f"{path}: cannot read it ({e.strerror})") from None
    if not head.startswith(BLEND_MAGIC):
        raise BadInput(f"{path}: not a .blend file")
    return scene


def check_out(path: str) -> Path:
    out = Path(path)
    if not out.is_absolute():
        raise BadInput(f"--out {path}: give an absolute path, on storage that every node sees (a relative "
                       "path would name a different folder on each node)")
    if out.exists() and not out.is_dir():
        raise BadInput(f"--out {path} exists and is not a folder")
    return out


def worker_command(args, scene: Path) -> tuple[list[str], bool]:
    """(the command up to the batch tool's own options, whether it is a Blender binary)."""
    batch = str(ADDON / "batch.py")
    if args.python:
        python = shutil.which(args.python)
        if python is None:
            raise BadInput(f"--python {args.python}: no such executable")
        return [python, batch, str(scene)], False
    blender = shutil.which(args.blender or "blender")
    if blender is None:
        raise BadInput(f"--blender {args.blender}: no such executable" if args.blender else
                       "no blender on PATH: give --blender PATH or --python PATH")
    if args.blender_threads < 1:
        raise BadInput("--blender-threads must be at least 1")
    return [blender, "-t", str(args.blender_threads), "-b", str(scene), "--python", batch, "--"], True


def check_batch_options(options: list[str], out: Path, frames: str):
    """The batch tool's own parser and the core judge the options, as each task will."""
    batch = _addon_module("batch")
    for forbidden in ("--merge-only", "--frames", "--out"):
        if forbidden in options or any(o.startswith(forbidden + "=") for o in options):
            raise BadInput(f"{forbidden} is slurm.py's to set, not an option to pass through")
    try:
        parsed = batch.build_parser(with_scene=False).parse_args(["--out", str(out), "--frames", frames, *options])
        batch.check_options(parsed)
        try:
            core = _addon_module("io.frame").core()
        except ImportError as e:
            raise batch.BadInput(f"the core does not load here, so the options cannot be checked ({e}): run "
                                 "slurm.py with the project's Python (.venv/bin/python)") from None
        batch.check_settings(core, batch.core_settings(parsed))
    except batch.BadInput as e:
        raise BadInput(f"batch option: {e}") from None
    return parsed


def scene_settings(command: list[str], out: Path, options: list[str]) -> dict:
    """The settings the tasks will render with: the .blend's own, with the flags over them, as the worker
    itself reads them (batch.py --print-settings)."""
    batch = _addon_module("batch")
    run = subprocess.run([*command, "--out", str(out), "--print-settings", *options], capture_output=True, text=True,
                         env=os.environ)
    line = next((l for l in run.stdout.splitlines() if l.startswith(batch.SETTINGS_LINE)), None)
    if run.returncode != 0 or line is None:
        ours = [l for l in run.stderr.splitlines() if l.startswith("batch.py")]
        raise BadInput(f"the worker could not read the scene's settings: {ours[-1] if ours else run.returncode}")
    return json.loads(line[len(batch.SETTINGS_LINE):])["settings"]


def expected_file_settings(parsed, scene: Path, settings: dict) -> dict:
    """The file settings a task's frames are stored with (but the resolution, unless --resolution-percent
    fixes it: the .blend's own is covered by its hash)."""
    animation = _addon_module("io.animation")
    checked = parsed.jitter_tolerance is not None
    expected = animation.file_settings(settings, parsed.reference or checked,
                                       checked and settings.get("local_lighting", True), parsed.resolution_percent,
                                       scene.name, animation.file_sha256(scene))
    if parsed.resolution_percent is None:
        expected.pop("resolution_percent")
    return expected


# ---- SLURM


def slurm_tool(name: str) -> str:
    found = shutil.which(name)
    if found is None:
        raise BadInput(f"{name} not found: run this where SLURM's commands are installed (on this machine, "
                       "`python3 build.py cluster` starts a one-node cluster; then export SLURM_CONF as it says)")
    return found


def sbatch(options: list[str], script: Path) -> int:
    run = subprocess.run([slurm_tool("sbatch"), "--parsable", *options, str(script)], capture_output=True, text=True)
    if run.returncode != 0:
        raise BadInput(f"sbatch refused the job: {run.stderr.strip().splitlines()[-1] if run.stderr.strip() else run.returncode}")
    return int(run.stdout.strip().split(";")[0])


def job_state(job: int) -> dict | None:
    """scontrol's view of a job (every task of an array): {"states": [...], "reason": ...}, or None once
    slurmctld has forgotten it."""
    run = subprocess.run([slurm_tool("scontrol"), "show", "job", "-o", str(job)], capture_output=True, text=True)
    if run.returncode != 0 or not run.stdout.strip():
        return None
    states, reasons = [], []
    for line in run.stdout.strip().splitlines():
        fields = dict(f.split("=", 1) for f in line.split() if "=" in f)
        states.append(fields.get("JobState", "UNKNOWN"))
        reasons.append(fields.get("Reason", "None"))
    return {"states": states, "reason": next((r for r in reasons if r != "None"), "None")}


def write_atomically(path: Path, text: str, mode: int = 0o644) -> None:
    partial = path.with_name(path.name + ".partial")
    partial.write_text(text)
    partial.chmod(mode)
    os.replace(partial, path)


def exit_record_lines(record: str, code_var: str) -> list[str]:
    """Shell lines that write DIR/slurm/<record> ({"exit", "restarts", "host", "started", "ended"}) whole, then
    exit with the status in code_var (the script sets $started at its top)."""
    fields = '{"exit": %d, "restarts": %d, "host": "%s", "started": %s, "ended": %s}'
    return [f'printf \'{fields}\\n\' "${code_var}" "${{SLURM_RESTART_COUNT:-0}}" "$(hostname -s)" "$started" '
            f'"$(date +%s.%N)" > "$FARM/{record}.partial" && mv "$FARM/{record}.partial" "$FARM/{record}"',
            f'exit "${code_var}"']


def chunk_script(farm: Path, command: list[str], chunks: list[str], options: list[str], out: Path) -> str:
    quoted = " ".join(shlex.quote(c) for c in chunks)
    run = " ".join(shlex.quote(c) for c in [*command, "--out", str(out)])
    rest = " ".join(shlex.quote(o) for o in options)
    return "\n".join([
        "#!/bin/bash",
        "# Written by slurm.py submit: array task K renders chunk K of the frames with the batch tool.",
        "started=$(date +%s.%N)",
        f"FARM={shlex.quote(str(farm))}",
        f"CHUNKS=({quoted})",
        'mkdir -p "$FARM/tasks"',
        f'{run} --frames "${{CHUNKS[$SLURM_ARRAY_TASK_ID]}}" {rest}',
        "code=$?",
        *exit_record_lines("tasks/$SLURM_ARRAY_TASK_ID.json", "code"),
        ""])


def merge_script(farm: Path, command: list[str], frames: str, out: Path, jitter_tolerance) -> str:
    run = [*command, "--out", str(out), "--merge-only", "--frames", frames]
    if jitter_tolerance is not None:
        run += ["--jitter-tolerance", repr(jitter_tolerance)]
    return "\n".join([
        "#!/bin/bash",
        "# Written by slurm.py submit: merges every chunk's frames into DIR/stats.json.",
        "started=$(date +%s.%N)",
        f"FARM={shlex.quote(str(farm))}",
        " ".join(shlex.quote(c) for c in run),
        "code=$?",
        *exit_record_lines("merge.json", "code"),
        ""])


def submit(args, batch_options: list[str]) -> int:
    animation = _addon_module("io.animation")
    batch = _addon_module("batch")
    scene = check_scene(args.scene)
    out = check_out(args.out)
    if args.chunk < 1:
        raise BadInput("--chunk must be at least 1")
    if args.cpus_per_task < 1:
        raise BadInput("--cpus-per-task must be at least 1")
    try:
        frames = batch.parse_explicit_frames(args.frames, "--frames")
    except batch.BadInput as e:
        raise BadInput(str(e)) from None
    command, _ = worker_command(args, scene)
    parsed = check_batch_options(batch_options, out, args.frames)
    if parsed.threads is None:  # the render threads are the task's cores (they change no byte of the output)
        batch_options = [*batch_options, "--threads", str(args.cpus_per_task)]
    slurm_tool("sbatch")

    chunks = [frames[i:i + args.chunk] for i in range(0, len(frames), args.chunk)]
    # Frames already in DIR count only with the settings the tasks will use (the .blend's, under the
    # flags): the worker reads them, once DIR holds any frame at all.
    holds_frames = (out / animation.RECORDS).is_dir() and any((out / animation.RECORDS).glob("*.json"))
    done = set() if parsed.overwrite or not holds_frames else set(animation.frames_done(
        out, frames, expected_file_settings(parsed, scene, scene_settings(command, out, batch_options))))
    to_render = [k for k, chunk in enumerate(chunks) if not set(chunk) <= done]
    farm = out / FARM
    (farm / "tasks").mkdir(parents=True, exist_ok=True)
    for k in to_render:  # a task's old exit record must not speak for its new run
        (farm / "tasks" / f"{k}.json").unlink(missing_ok=True)
    (farm / "merge.json").unlink(missing_ok=True)
    chunk_strings = [animation.frame_ranges(c) for c in chunks]
    write_atomically(farm / "chunk.sh", chunk_script(farm, command, chunk_strings, batch_options, out), 0o755)
    # The merge runs where the tasks run, with the same worker.
    write_atomically(farm / "merge.sh", merge_script(farm, command, animation.frame_ranges(frames), out,
                                                     parsed.jitter_tolerance), 0o755)
    common = ([f"--partition={args.partition}"] if args.partition else []) + (
        [f"--time={args.time}"] if args.time else [])
    array_job = None
    if to_render:
        array_job = sbatch([*common, "--job-name=adaptive-shading-chunks", f"--array={','.join(map(str, to_render))}",
                            "--requeue", f"--cpus-per-task={args.cpus_per_task}",
                            f"--output={farm}/chunk-%A_%a.log"], farm / "chunk.sh")
    merge_options = [*common, "--job-name=adaptive-shading-merge", "--cpus-per-task=1", f"--output={farm}/merge-%j.log"]
    if array_job is not None:
        merge_options += [f"--dependency=afterok:{array_job}", "--kill-on-invalid-dep=yes"]
    merge_job = sbatch(merge_options, farm / "merge.sh")
    write_atomically(farm / "job.json", json.dumps({
        "scene": str(scene), "out": str(out), "frames": animation.frame_ranges(frames), "chunks": chunk_strings,
        "tasks": to_render, "array_job": array_job, "merge_job": merge_job, "command": command,
        "options": batch_options, "submitted": time.strftime("%Y-%m-%dT%H:%M:%S%z")}, indent=1) + "\n")
    if array_job is None:
        print(f"slurm.py: all {len(frames)} frames are already in {out}: submitted only the merge, job {merge_job}",
              flush=True)
    else:
        kept = len(chunks) - len(to_render)
        print(f"slurm.py: array job {array_job} ({len(to_render)} task(s) of up to {args.chunk} frames"
              + (f"; {kept} chunk(s) already done" if kept else "") + f"), merge job {merge_job}", flush=True)
    return wait_for(out, merge_job, len(frames), frames) if args.wait else EXIT_OK


# ---- waiting and status


def read_json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def frames_recorded(out: Path, frames) -> list[int]:
    animation = _addon_module("io.animation")
    return [n for n in frames if (out / animation.RECORDS / f"{animation.stem(n)}.json").exists()]


def failed_tasks(farm: Path, tasks) -> dict[int, int]:
    """Task -> exit status, for the tasks whose last run failed."""
    failed = {}
    for k in tasks:
        record = read_json(farm / "tasks" / f"{k}.json")
        if record is not None and record.get("exit") != 0:
            failed[k] = int(record["exit"])
    return failed


def wait_for(out: Path, merge_job: int, total: int, frames) -> int:
    farm = out / FARM
    job = read_json(farm / "job.json") or {}
    shown = -1
    while True:
        done = len(frames_recorded(out, frames))
        if done != shown:
            print(f"slurm.py: {done}/{total} frames done", flush=True)
            shown = done
        merged = read_json(farm / "merge.json")
        state = job_state(merge_job)
        if merged is not None and (state is None or all(s not in ("PENDING", "RUNNING") for s in state["states"])):
            for log in sorted(farm.glob(f"merge-{merge_job}.log")):
                for line in log.read_text(errors="replace").splitlines():
                    if line.startswith("batch.py"):
                        print(line, file=sys.stderr if "error" in line or "FAILED" in line else sys.stdout)
            return int(merged["exit"])
        if state is None or any(s in ("CANCELLED", "FAILED", "TIMEOUT", "NODE_FAIL", "OUT_OF_MEMORY")
                                for s in state["states"]):
            failed = failed_tasks(farm, job.get("tasks", []))
            missing = sorted(set(frames) - set(frames_recorded(out, frames)))
            animation = _addon_module("io.animation")
            what = ", ".join(f"chunk {k} ({job['chunks'][k]}) exit {code}" for k, code in sorted(failed.items()))
            print(f"slurm.py: error: the merge did not run ({'; '.join(state['states']) if state else 'gone'}): "
                  f"{what or 'a task failed'}; missing frames {animation.frame_ranges(missing) or 'none'}; "
                  f"see {farm}/chunk-*.log", file=sys.stderr, flush=True)
            return max(failed.values(), default=EXIT_INTERNAL) if set(failed.values()) <= {1, 2} else EXIT_INTERNAL
        time.sleep(1.0)


def status(out_arg: str) -> int:
    out = Path(out_arg)
    farm = out / FARM
    job = read_json(farm / "job.json")
    if job is None:
        raise BadInput(f"{out}: no slurm.py submission here ({farm}/job.json is missing)")
    animation, batch = _addon_module("io.animation"), _addon_module("batch")
    frames = batch.parse_frames(job["frames"], 0, -1, None)
    done = set(frames_recorded(out, frames))
    failed = failed_tasks(farm, job["tasks"])
    failed_frames = {n for k in failed for n in batch.parse_frames(job["chunks"][k], 0, -1, None)} - done
    missing = set(frames) - done - failed_frames
    print(f"{out}: {len(frames)} frames {job['frames']} in {len(job['chunks'])} chunk(s); "
          f"array job {job['array_job'] or 'none (every chunk was already done)'}, merge job {job['merge_job']}")
    for label, group in (("done", done), ("missing", missing), ("failed", failed_frames)):
        print(f"  {label:8s}{len(group):5d}  {animation.frame_ranges(group) or '-'}")
    for k, code in sorted(failed.items()):
        print(f"  chunk {k} ({job['chunks'][k]}) exited {code}: {farm}/chunk-{job['array_job']}_{k}.log")
    if shutil.which("squeue") and job["array_job"] is not None:
        queue = subprocess.run(["squeue", "-h", "-j", f"{job['array_job']},{job['merge_job']}", "-o", "%i|%T|%R|%r"],
                               capture_output=True, text=True)
        for line in queue.stdout.strip().splitlines():
            task, state, shown_reason, reason = line.split("|", 3)
            # A held task (a requeue of a suspended task, a failed launch) waits for ever unless someone acts.
            hint = f"; held: scontrol release {task} lets it run" if reason.startswith("JobHeld") else ""
            print(f"  queued   {task} {state} {shown_reason}{hint}")
    merged = read_json(farm / "merge.json")
    stats = read_json(out / "stats.json")
    if merged is None:
        print("  merge    not run yet")
    else:
        verdict = (stats or {}).get("jitter", {}).get("passed")
        print(f"  merge    exit {merged['exit']}" + ("" if verdict is None else f", jitter check "
                                                     f"{'passed' if verdict else 'FAILED'}"))
    return EXIT_OK


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    try:
        args, rest = build_parser().parse_known_args(argv)
        if args.command == "status":
            if rest:
                raise BadInput(f"unrecognized arguments: {' '.join(rest)}")
            return status(args.out)
        return submit(args, rest)
    except BadInput as e:
        print(f"slurm.py: error: {e}", file=sys.stderr, flush=True)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("slurm.py: interrupted; the jobs already submitted keep running (scancel to stop them)",
              file=sys.stderr, flush=True)
        return 130
    except Exception:  # a bug, not bad input: say so with the traceback
        import traceback

        traceback.print_exc()
        print("slurm.py: internal error (the traceback above)", file=sys.stderr, flush=True)
        return EXIT_INTERNAL


if __name__ == "__main__":
    status_code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status_code)  # no interpreter teardown: OpenImageIO's bindings print leak noise at exit
