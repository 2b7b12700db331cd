"""`python3 build.py bench`: the benchmark suite. Writes bench/results.json, bench/results.md and
bench/results.png.

For every scene at 1080p (and sphere_8 at 4K) it times, in one run and alternating (so that machine
noise hits every variant alike): per-pixel Phong with and without local lighting, adaptive 1D and 2D
with triangle and surface spans, 1D with certify, the no-light floors (1D and 2D: the same frame with
no lights, so setup, visibility, sampling and output only), the peer (the same per-pixel Phong as a
GLSL shader on Mesa's llvmpipe) with and without lights, and numpy filling arrays of the frame's output
bytes; min, median and max over repeats. Every core frame writes into the same frame_arrays (output
arrays and FrameMemory), as the frames of a batch render do. Then the setup of an animation's later frames against its
first while the geometry stands still (GeometryCache), the export of a 1M-triangle Blender mesh and a
250-frame 720p batch run. Every goal is a ratio within this run, reported per variant.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

# numpy's OpenBLAS keeps its idle threads spinning for a while after every matrix product (the
# scenes are built with them), and on two cores they took time from whichever renderer ran next:
# the harness's own numpy runs on one thread.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]

import adaptive_shading  # noqa: E402

from bench import exported, scenes, shadows, textures  # noqa: E402

SURFACE_1D = {"mode": "adaptive_1d", "span": "surface"}
VARIANTS = {
    "phong": {"mode": "phong"},
    "phong_no_local": {"mode": "phong", "local_lighting": False},
    "1d_triangle": {"mode": "adaptive_1d", "span": "triangle"},
    "1d_surface": SURFACE_1D,
    "1d_surface_certify": {**SURFACE_1D, "certify": True},
    "2d_triangle": {"mode": "adaptive_2d", "span": "triangle"},
    "2d_surface": {"mode": "adaptive_2d", "span": "surface"},
    # The no-light floor: the same frame with no lights (setup, visibility, sampling, output).
    "floor_1d": {"mode": "adaptive_1d", "span": "surface", "lights": []},
    "floor_2d": {"mode": "adaptive_2d", "span": "surface", "lights": []},
    "llvmpipe": None,            # the GL peer: per-pixel Phong
    "llvmpipe_no_lights": None,  # the GL peer's no-light frame
    "numpy_write": None,         # numpy filling arrays of the frame's output bytes, reused
}
ADAPTIVE = ("1d_triangle", "1d_surface", "1d_surface_certify", "2d_triangle", "2d_surface")
FLOORS = ("floor_1d", "floor_2d")
CONFIGS = [("sphere_4", lambda w, h: scenes.sphere(4, w, h)), ("sphere_8", lambda w, h: scenes.sphere(8, w, h)),
           ("sphere_16", lambda w, h: scenes.sphere(16, w, h)), ("terrain_1M", scenes.terrain),
           ("room_spots", scenes.room), ("sphere_8_cover25", scenes.sphere_covering(25)),
           ("sphere_8_cover50", scenes.sphere_covering(50)), ("sphere_8_cover90", scenes.sphere_covering(90)),
           ("utah_teapot", exported.builder("utah_teapot")), ("textured_8lights", exported.builder("textured_8lights")),
           ("shadowed_8", scenes.shadowed)]
# The family every speed goal is reported on, scene by scene (never the best of them): the sphere at
# three coverages and at the bench's own view, the Utah teapot, the room, the terrain, the textured and
# the shadowed scenes.
FAMILY = ("sphere_8", "sphere_8_cover25", "sphere_8_cover50", "sphere_8_cover90", "utah_teapot", "room_spots",
          "terrain_1M", "textured_8lights", "shadowed_8")
# (scene, resolution) pairs timed; 4K only where a goal needs it (the floor's growth with pixels).
RUNS = [(name, "1080p") for name, _ in CONFIGS] + [("sphere_8", "4K")]


def machine() -> dict:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
        memory = int(Path("/proc/meminfo").read_text().split()[1]) // (1024 * 1024)
    except OSError:
        memory = 0
    return {"cpu": cpu, "cores": os.cpu_count(), "memory_gib": memory, "os": platform.platform(),
            "python": platform.python_version(), "core_version": getattr(adaptive_shading, "__version__", "?")}


def time_core(scene, settings, out=None):
    """One render's wall time; `out`: output arrays reused from frame to frame, as the batch tool does."""
    start = time.perf_counter()
    result = adaptive_shading.render(scene, settings, **({} if out is None else {"out": out}))
    return 1000 * (time.perf_counter() - start), result["stats"]


def bench_config(name, build, resolution, size, repeats, peer):
    scene = build(*size)
    no_lights = dict(scene, lights=[])
    times = {v: [] for v in VARIANTS}
    stages = {v: [] for v in VARIANTS}
    stats = {}
    if peer is not None:
        peer.load(scene)
    width, height = size
    written = {"image": np.empty((height, width, 3), np.float32), "sample_class": np.empty((height, width), np.uint8),
               "triangle_id": np.empty((height, width), np.int32)}
    # The core's output arrays and its FrameMemory (frame_arrays' 'memory'), reused as the batch tool's
    # sequences do (builds from before `out` existed: none; from before FrameMemory: the arrays alone).
    reused = adaptive_shading.frame_arrays(width, height) if hasattr(adaptive_shading, "frame_arrays") else None
    for _ in range(repeats):
        for variant, settings in VARIANTS.items():
            st = None
            if variant.startswith("llvmpipe"):
                if peer is None:
                    continue
                peer.set_lights([] if variant == "llvmpipe_no_lights" else scene["lights"])
                start = time.perf_counter()
                peer.render()
                ms = 1000 * (time.perf_counter() - start)
            elif variant == "numpy_write":
                start = time.perf_counter()
                for array in written.values():
                    array.fill(1)
                ms = 1000 * (time.perf_counter() - start)
            else:
                core_settings = {k: v for k, v in settings.items() if k != "lights"}
                ms, st = time_core(no_lights if "lights" in settings else scene, core_settings, reused)
            times[variant].append(ms)
            if st is not None:
                stages[variant].append(st["time_ms"])
                stats[variant] = {k: st.get(k) for k in ("sampled_fraction", "cost_ratio", "light_evaluations",
                                                         "covered_pixels", "instruction_set")}
    if peer is not None:
        peer.set_lights(scene["lights"])
    agreement = None
    if peer is not None:
        # The peer draws no shadows (nor textures): it is compared with our frame without them.
        unshadowed = exported.without_shadows(textures.untextured_twin(scene))
        ours = adaptive_shading.render(unshadowed, {"mode": "phong", "local_lighting": False})
        peer.render()
        theirs = peer.image()
        both = (ours["triangle_id"] >= 0) & (theirs.sum(axis=-1) > 0)
        error = np.abs(theirs - ours["image"]).max(axis=-1)[both]
        agreement = {"p99_9": float(np.percentile(error, 99.9)) if error.size else 0.0,
                     "mean": float(error.mean()) if error.size else 0.0}
    summary = {v: {"min": min(t), "median": statistics.median(t), "max": max(t)} for v, t in times.items() if t}
    stage_medians = {v: {k: statistics.median(s[k] for s in runs) for k in runs[0]} for v, runs in stages.items() if runs}
    return {"scene": name, "resolution": resolution, "width": size[0], "height": size[1],
            "triangles": len(scene["triangles"]), "lights": len(scene["lights"]), "ms": summary, "stats": stats,
            "stages_ms": stage_medians,
            "peer_agreement": agreement}


def bench_static_geometry(repeats: int) -> dict:
    """An animation whose geometry and camera stand still while its first light moves: the setup stage
    and the whole frame of the first frame (fresh GeometryCache) against the frames after it, which
    reuse the triangle setup, adjacency and visibility (terrain_1M, 1080p, adaptive 1D surface)."""
    scene = scenes.terrain(1920, 1080)
    first, later, first_total, later_total = [], [], [], []
    for _ in range(repeats):
        cache = adaptive_shading.GeometryCache()
        for frame in range(3):
            lights = [dict(light) for light in scene["lights"]]
            if "position" in lights[0]:
                x, y, z = lights[0]["position"]
                lights[0]["position"] = (x + 0.2 * frame, y, z)
            stats = adaptive_shading.render(dict(scene, lights=lights), SURFACE_1D, cache)["stats"]
            (first if frame == 0 else later).append(stats["time_ms"]["setup"])
            (first_total if frame == 0 else later_total).append(stats["time_ms"]["total"])
            assert stats["surface_topology_reused"] == (frame > 0)
            assert stats.get("geometry_reused", frame > 0) == (frame > 0)
    return {"scene": "terrain_1M", "resolution": "1080p", "variant": "1d_surface",
            "first_setup_ms": statistics.median(first), "later_setup_ms": statistics.median(later),
            "first_frame_ms": statistics.median(first_total), "later_frame_ms": statistics.median(later_total)}


def bench_light_scaling(repeats: int) -> dict:
    """Each adaptive variant on sphere_4 and sphere_16 at 1080p, the two frames one right after the other
    (alternating), so that the 16-to-4 ratio is not moved by the machine's speed drifting between the
    two scenes' turns in the main loop (measured: llvmpipe's sphere_4 frame 100 against 131 ms in two
    runs, its sphere_16 frame 325 against 346)."""
    size = scenes.RESOLUTIONS["1080p"]
    pair = {"sphere_4": scenes.sphere(4, *size), "sphere_16": scenes.sphere(16, *size)}
    reused = adaptive_shading.frame_arrays(*size) if hasattr(adaptive_shading, "frame_arrays") else None
    times = {v: {name: [] for name in pair} for v in ADAPTIVE}
    for _ in range(repeats):
        for v in ADAPTIVE:
            for name, scene in pair.items():
                times[v][name].append(time_core(scene, VARIANTS[v], reused)[0])
    return {v: {name: statistics.median(t) for name, t in by_scene.items()} for v, by_scene in times.items()}


EXPORT_SCRIPT = r"""
import json, sys, time
import numpy as np
import bpy
from addon.blender.extraction import export_scene
bpy.ops.wm.read_factory_settings(use_empty=True)
n = 708
x, y = np.meshgrid(np.arange(n + 1, dtype=np.float32), np.arange(n + 1, dtype=np.float32), indexing="ij")
verts = np.stack([x.ravel(), y.ravel(), np.sin(x.ravel() * 0.1) * np.cos(y.ravel() * 0.1)], 1)
i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
a = (i * (n + 1) + j).ravel()
quads = np.stack([a, a + n + 1, a + n + 2, a + 1], 1)
mesh = bpy.data.meshes.new("grid")
mesh.vertices.add(len(verts)); mesh.vertices.foreach_set("co", verts.ravel())
mesh.loops.add(quads.size); mesh.loops.foreach_set("vertex_index", quads.ravel().astype(np.int32))
mesh.polygons.add(len(quads)); mesh.polygons.foreach_set("loop_start", np.arange(0, quads.size, 4, dtype=np.int32))
mesh.polygons.foreach_set("use_smooth", np.ones(len(quads), bool))
mesh.update(); mesh.validate()
obj = bpy.data.objects.new("grid", mesh); bpy.context.scene.collection.objects.link(obj)
cam = bpy.data.objects.new("cam", bpy.data.cameras.new("cam")); cam.location = (354, 354, 600)
bpy.context.scene.collection.objects.link(cam); bpy.context.scene.camera = cam
bpy.context.scene.render.resolution_x, bpy.context.scene.render.resolution_y = 1920, 1080
times = []
for _ in range(5):
    dg = bpy.context.evaluated_depsgraph_get()
    start = time.perf_counter(); scene, report = export_scene(dg); times.append(time.perf_counter() - start)
print("RESULT " + json.dumps({"triangles": report.triangles, "seconds": times}))
"""

ANIMATION_SCRIPT = r"""
import math, sys
import bpy
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 1280, 720, 100
scene.frame_start, scene.frame_end = 1, 250
bpy.ops.mesh.primitive_uv_sphere_add(segments=64, ring_count=32, radius=1.0)
bpy.ops.object.shade_smooth()
bpy.ops.mesh.primitive_plane_add(size=10, location=(0, 0, -1))
lamp = bpy.data.objects.new("Lamp", bpy.data.lights.new("Lamp", "POINT")); lamp.data.energy = 600
scene.collection.objects.link(lamp)
for f in (1, 125, 250):
    a = 2 * math.pi * f / 250
    lamp.location = (3 * math.cos(a), 3 * math.sin(a), 2.5); lamp.keyframe_insert("location", frame=f)
cam = bpy.data.objects.new("cam", bpy.data.cameras.new("cam")); cam.location = (0, -6, 2.5)
cam.rotation_euler = (math.radians(70), 0, 0); scene.collection.objects.link(cam); scene.camera = cam
bpy.ops.wm.save_as_mainfile(filepath=sys.argv[-1])
"""


def bench_export(work: Path) -> dict:
    run = subprocess.run([sys.executable, "-c", EXPORT_SCRIPT], capture_output=True, text=True,
                         env=dict(os.environ, HOME=str(work)))
    line = [l for l in run.stdout.splitlines() if l.startswith("RESULT ")]
    if run.returncode != 0 or not line:
        raise RuntimeError(f"the export benchmark failed: {run.stderr[-2000:]}")
    data = json.loads(line[0][7:])
    s = data["seconds"]
    return {"triangles": data["triangles"], "seconds": {"min": min(s), "median": statistics.median(s), "max": max(s)}}


def bench_batch(work: Path) -> dict:
    blend = work / "orbit.blend"
    env = dict(os.environ, HOME=str(work))
    made = subprocess.run([sys.executable, "-c", ANIMATION_SCRIPT, str(blend)], capture_output=True, text=True, env=env)
    if made.returncode != 0:
        raise RuntimeError(f"could not build the animation: {made.stderr[-2000:]}")
    start = time.perf_counter()
    run = subprocess.run([sys.executable, str(ROOT / "addon" / "batch.py"), str(blend), "--out", str(work / "frames"),
                          "--frames", "all"], capture_output=True, text=True, env=env)
    seconds = time.perf_counter() - start
    if run.returncode != 0:
        raise RuntimeError(f"the batch run failed: {run.stderr[-2000:]}")
    frames = len(json.loads((work / "frames" / "stats.json").read_text())["frames"])
    return {"frames": frames, "width": 1280, "height": 720, "seconds": seconds}


def goals(results: dict) -> list:
    """Every goal for every variant on its own (no best-of), each naming its scene and resolution."""
    by = {(r["scene"], r["resolution"]): r for r in results["configs"]}
    med = lambda scene, variant, res="1080p": by[(scene, res)]["ms"][variant]["median"]
    has = lambda scene, variant, res="1080p": variant in by.get((scene, res), {}).get("ms", {})
    out = []

    def goal(text, variant, value, limit, at_most=True):
        scene = next((name for name in FAMILY if f", {name}," in text), None)
        out.append({"goal": text, "variant": variant, "value": value, "limit": limit, "at_most": at_most,
                    "met": value <= limit if at_most else value >= limit, "scene": scene})

    for scene in FAMILY:
        if not has(scene, "1d_surface"):
            continue
        if has(scene, "llvmpipe"):
            goal(f"llvmpipe per-pixel Phong / adaptive, {scene}, 1080p", "1d_surface",
                 med(scene, "llvmpipe") / med(scene, "1d_surface"), 8.0, at_most=False)
            goal(f"llvmpipe per-pixel Phong / adaptive with certify, {scene}, 1080p", "1d_surface_certify",
                 med(scene, "llvmpipe") / med(scene, "1d_surface_certify"), 6.0, at_most=False)
            for v in FLOORS:
                goal(f"no-light floor / llvmpipe no-light frame, {scene}, 1080p", v,
                     med(scene, v) / med(scene, "llvmpipe_no_lights"), 0.25)
            goal(f"per-pixel Phong, local lighting off / llvmpipe, {scene}, 1080p", "phong_no_local",
                 med(scene, "phong_no_local") / med(scene, "llvmpipe"), 0.5)
        goal(f"2D floor / 1D floor, {scene}, 1080p", "floor_2d", med(scene, "floor_2d") / med(scene, "floor_1d"), 1.2)
    for v in FLOORS:
        goal("no-light floor / numpy writing the output bytes, sphere_8, 1080p", v,
             med("sphere_8", v) / med("sphere_8", "numpy_write"), 4.0)
    for v in ADAPTIVE:
        if "light_scaling" in results:  # the two scenes alternated frame by frame
            scaling = results["light_scaling"][v]
            goal("16 lights / 4 lights, sphere_16 / sphere_4, 1080p, alternated", v,
                 scaling["sphere_16"] / scaling["sphere_4"], 1.5)
        else:
            goal("16 lights / 4 lights, sphere_16 / sphere_4, 1080p", v, med("sphere_16", v) / med("sphere_4", v), 1.5)
    if has("sphere_8", "floor_1d", "4K"):
        for v in FLOORS:
            goal("4K floor / 1080p floor (4x the pixels), sphere_8", v, med("sphere_8", v, "4K") / med("sphere_8", v),
                 4.8)
    if "static_geometry" in results:
        g = results["static_geometry"]
        goal("setup of later frames / first frame, static geometry, terrain_1M, 1080p", g["variant"],
             g["later_setup_ms"] / g["first_setup_ms"], 0.1)
    if has("terrain_1M", "llvmpipe"):
        for v in ADAPTIVE:
            goal("adaptive / llvmpipe per-pixel Phong, terrain_1M, 1080p", v,
                 med("terrain_1M", v) / med("terrain_1M", "llvmpipe"), 0.5)
    if "textured" in results:
        textures.goals(results["textured"], goal)
    if "shadowed" in results:
        shadows.goals(results["shadowed"], goal)
    if "export" in results:
        goal("1M-triangle Blender mesh export (s)", "", results["export"]["seconds"]["median"], 0.5)
    if "batch" in results:
        goal("250-frame 720p batch (s), adaptive 1D, triangle spans", "1d_triangle", results["batch"]["seconds"], 60.0)
    return out


# What the latest round of speed work changed, for the before/after table (say it anew each round).
LATEST_ROUND = ("from commit ab96980, on the same AVX2 CPU: 2D tile rows shaded in bands, chunk by chunk, by "
                "workers that claim whichever band is ready; the albedo in lanes from a decoded RGBA copy and "
                "the two parts composed in SSE2; shadow proofs with stored boxes, two-axis SSE2 tests and a "
                "shared-edge hash table; lanes that no light reaches skip their surface points")


def before_after(before: dict, after: dict) -> str:
    """Each goal measured on two builds of the core, each run with `--save-as` (bench/results_before.json
    and bench/results_after.json): the same compiler, each value a ratio within its own run."""
    earlier = {(g["goal"], g["variant"]): g["value"] for g in before["goals"]}
    lines = [f"Before and after the latest round of speed work ({LATEST_ROUND}), goal by goal (both builds "
             "compiled with the system's g++, each run `bench/run.py --quick --save-as`, each value a ratio within "
             "its own run):", "",
             "| goal | variant | before | after | limit |", "|---|---|---|---|---|"]
    for g in after["goals"]:
        old = earlier.get((g["goal"], g["variant"]))
        lines.append(f"| {g['goal']} | {g['variant'] or '-'} | {'-' if old is None else f'{old:.3f}'} | "
                     f"{g['value']:.3f} | {'≤' if g['at_most'] else '≥'} {g['limit']} |")
    return "\n".join(lines)


def worst_per_goal(goals: list) -> list:
    """The family's goals grouped by goal and variant (the scene left out of the text): for each, the
    worst scene's entry and how many scenes met it."""
    groups = {}
    for g in goals:
        if g.get("scene") is None:
            continue
        groups.setdefault((g["goal"].replace(f", {g['scene']},", ", every scene,"), g["variant"]), []).append(g)
    rows = []
    for (text, variant), entries in groups.items():
        if len(entries) == 1:  # a goal of one scene keeps its name
            text = entries[0]["goal"]
        worst = max(entries, key=lambda g: g["value"]) if entries[0]["at_most"] else min(entries, key=lambda g: g["value"])
        rows.append({"goal": text, "variant": variant, "worst": worst, "met": sum(g["met"] for g in entries),
                     "scenes": len(entries)})
    return rows


def summary_markdown(results: dict) -> str:
    """The README's summary: each speed goal over the scene family, its worst scene named."""
    lines = [f"From `python3 build.py bench` on {results['machine']['cpu']} ({results['machine']['cores']} cores), "
             "each goal a ratio within the run, over the family of scenes (docs/performance.md has every scene):",
             "", "| goal | variant | worst scene | its value | limit | scenes meeting it |", "|---|---|---|---|---|---|"]
    for row in worst_per_goal(results["goals"]):
        w = row["worst"]
        lines.append(f"| {row['goal']} | {row['variant']} | {w['scene']} | {w['value']:.3f} | "
                     f"{'≤' if w['at_most'] else '≥'} {w['limit']} | {row['met']} of {row['scenes']} |")
    return "\n".join(lines)


def readme_markdown(results: dict) -> str:
    """The README's part: the goals, the 1080p table and the one-line figures."""
    lines = markdown(results).splitlines()
    keep = [l for l in lines if not (l.startswith("| ") and ("| 720p |" in l or "| 4K |" in l))]
    text = "\n".join(keep).replace("| scene | res |", "1080p (all resolutions in `bench/results.md`):\n\n| scene | res |", 1)
    sphere = next(r for r in results["configs"] if r["scene"] == "sphere_8" and r["resolution"] == "1080p")
    keys = ("setup", "visibility", "local_lighting", "lighting", "interpolation", "total")
    stages = ["", ("Where the time goes: stage medians in ms (`stats[\"time_ms\"]`), sphere_8 at 1080p. With surface spans "
              "a small mesh's topology is built on a second thread beside visibility; setup counts its time, so "
              "the stages add up to more than the total:"), "",
              "| variant | " + " | ".join(keys) + " |", "|---|" + "---|" * len(keys)]
    for variant, times in sphere.get("stages_ms", {}).items():
        stages.append(f"| {variant} | " + " | ".join(f"{times.get(k, 0):.1f}" for k in keys) + " |")
    runs = [ROOT / "bench" / f"results_{name}.json" for name in ("before", "after")]
    comparison = ["", before_after(*(json.loads(p.read_text()) for p in runs))] if all(p.is_file() for p in runs) else []
    return text + "\n" + "\n".join(stages + comparison)


def markdown(results: dict) -> str:
    m = results["machine"]
    lines = [f"Machine: {m['cpu']}, {m['cores']} cores, {m['memory_gib']} GiB, {m['os']}; Python {m['python']}.",
             f"Command: `python3 build.py bench` (repeats: {results['repeats']}, alternating). Times in ms, "
             "median (min-max) of the wall time of one `adaptive_shading.render` call; llvmpipe: draw and finish.", ""]
    lines += ["Worst scene of the family per goal:", "", "| goal | variant | worst scene | value | limit | met |",
              "|---|---|---|---|---|---|"]
    for row in worst_per_goal(results["goals"]):
        w = row["worst"]
        lines.append(f"| {row['goal']} | {row['variant']} | {w['scene']} | {w['value']:.3f} | "
                     f"{'≤' if w['at_most'] else '≥'} {w['limit']} | {row['met']} of {row['scenes']} |")
    lines += ["", "Every goal:", ""]
    lines += ["| goal | variant | measured | limit | met |", "|---|---|---|---|---|"]
    for g in results["goals"]:
        lines.append(f"| {g['goal']} | {g['variant'] or '-'} | {g['value']:.3f} | {'≤' if g['at_most'] else '≥'} "
                     f"{g['limit']} | {'yes' if g['met'] else 'NO'} |")
    lines.append("")
    names = list(VARIANTS)
    lines.append("| scene | res | tris | lights | " + " | ".join(names) + " | sampled (1D surf) | cost ratio (1D surf) |")
    lines.append("|---|---|---|---|" + "---|" * len(names) + "---|---|")
    for r in results["configs"]:
        cells = []
        for v in names:
            t = r["ms"].get(v)
            cells.append(f"{t['median']:.1f} ({t['min']:.1f}-{t['max']:.1f})" if t else "-")
        s = r["stats"].get("1d_surface", {})
        lines.append(f"| {r['scene']} | {r['resolution']} | {r['triangles']} | {r['lights']} | " + " | ".join(cells) +
                     f" | {100 * s.get('sampled_fraction', 0):.1f} % | {s.get('cost_ratio', 0):.1f} |")
    if results.get("export"):
        e = results["export"]
        lines += ["", f"Blender export of a {e['triangles']}-triangle mesh: {e['seconds']['median']:.3f} s median "
                      f"({e['seconds']['min']:.3f}-{e['seconds']['max']:.3f})."]
    if results.get("batch"):
        b = results["batch"]
        lines += [f"Batch tool, {b['frames']} frames at {b['width']}x{b['height']} (adaptive 1D, PNG + EXR + records, "
                  f"stats merge and plot): {b['seconds']:.1f} s."]
    if results.get("textured"):
        lines += ["", textures.markdown(results["textured"])]
    if results.get("shadowed"):
        lines += ["", shadows.markdown(results["shadowed"])]
    agreement = [r["peer_agreement"]["p99_9"] for r in results["configs"] if r.get("peer_agreement")]
    if agreement:
        lines += [f"The llvmpipe peer's image agrees with ours: 99.9th-percentile pixel difference at most "
                  f"{max(agreement):.2e} over every configuration."]
    return "\n".join(lines) + "\n"


def plot(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in results["configs"] if r["resolution"] == "1080p"]
    names = [v for v in VARIANTS if any(v in r["ms"] for r in rows)]
    fig, ax = plt.subplots(figsize=(10, 4.5), constrained_layout=True)
    width = 0.8 / len(names)
    for i, v in enumerate(names):
        values = [r["ms"][v]["median"] if v in r["ms"] else 0 for r in rows]
        ax.bar(np.arange(len(rows)) + i * width, values, width, label=v)
    ax.set_xticks(np.arange(len(rows)) + 0.4 - width / 2, [r["scene"] for r in rows])
    ax.set_ylabel("ms per frame (median), 1080p")
    ax.set_yscale("log")
    ax.legend(ncol=4, fontsize=8)
    ax.set_title("Adaptive Sample Shading benchmark, 1080p")
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="skip the Blender export and the 250-frame batch")
    parser.add_argument("--save-as", help="write only this JSON file (say, a run of another build of the core, "
                                          "on PYTHONPATH, for the README's before/after columns)")
    args = parser.parse_args(argv)
    try:
        from bench.peer_gl import GLPeer

        peer = GLPeer()
    except Exception as e:  # no EGL: the peer is reported missing, the rest still runs
        print(f"bench: no llvmpipe peer ({e})", flush=True)
        peer = None
    results = {"machine": machine(), "repeats": args.repeats, "configs": [],
               "peer": peer.renderer if peer is not None else None}
    builders = dict(CONFIGS)
    for name, resolution in RUNS:
        r = bench_config(name, builders[name], resolution, scenes.RESOLUTIONS[resolution], args.repeats, peer)
        results["configs"].append(r)
        print(f"bench: {name} {resolution}: " + ", ".join(f"{v} {t['median']:.1f} ms" for v, t in r["ms"].items()),
              flush=True)
    results["static_geometry"] = bench_static_geometry(args.repeats)
    print(f"bench: static geometry {results['static_geometry']}", flush=True)
    results["light_scaling"] = bench_light_scaling(args.repeats)
    print(f"bench: light scaling {results['light_scaling']}", flush=True)
    results["textured"] = textures.bench_textured(args.repeats)
    print(f"bench: textured {results['textured']['ms']}", flush=True)
    results["shadowed"] = shadows.bench_shadowed(args.repeats)
    print(f"bench: shadowed {results['shadowed']['ms']}", flush=True)
    if not args.quick:
        with tempfile.TemporaryDirectory() as work:
            results["export"] = bench_export(Path(work))
            print(f"bench: export {results['export']}", flush=True)
            results["batch"] = bench_batch(Path(work))
            print(f"bench: batch {results['batch']}", flush=True)
    results["goals"] = goals(results)
    results["core_file"] = adaptive_shading.__file__
    if args.save_as:
        Path(args.save_as).write_text(json.dumps(results, indent=2) + "\n")
        return 0
    out = ROOT / "bench"
    (out / "results.json").write_text(json.dumps(results, indent=2) + "\n")
    (out / "results.md").write_text(markdown(results))
    plot(results, out / "results.png")
    for g in results["goals"]:
        print(f"bench: {'met' if g['met'] else 'NOT MET'}: {g['goal']} [{g['variant'] or '-'}]: {g['value']:.3f} "
              f"(limit {g['limit']})", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
