"""The shadowed scene in the bench (SPEC 13): the 9k-triangle sphere over a ground plane under eight
shadow-casting lights at 1920 x 1080 (bench/scenes.py), beside the same scene with every light's shadow
off, each variant alternating with it. Then Intel Embree 4 (embreex) on the same shadow rays as
per-pixel Phong traces, for the throughput of the core's own BVH, and an animated-light sequence for
the acceleration structure's reuse.
"""

from __future__ import annotations

import statistics
import time

import numpy as np

import adaptive_shading

from bench import scenes
from bench.twins import time_twins

SIZE = (1920, 1080)
VARIANTS = {
    "phong": {"mode": "phong"},
    "1d_surface": {"mode": "adaptive_1d", "span": "surface"},
    "1d_surface_certify": {"mode": "adaptive_1d", "span": "surface", "certify": True},
    "2d_surface": {"mode": "adaptive_2d", "span": "surface"},
}


def surface_points(scene: dict, triangle_id: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(points (N, 3) float64, their triangles (N,)): each covered pixel centre's ray from the eye met
    with its triangle's plane, in NumPy."""
    camera = scene["camera"]
    width, height = camera["width"], camera["height"]
    rows, columns = np.nonzero(triangle_id >= 0)
    ndc = np.stack([(columns + 0.5) / width * 2 - 1, 1 - (rows + 0.5) / height * 2, np.ones(len(rows)),
                    np.ones(len(rows))], axis=1)
    clip_to_world = np.linalg.inv(np.asarray(camera["projection"]) @ np.asarray(camera["world_to_camera"]))
    far = ndc @ clip_to_world.T
    far = far[:, :3] / far[:, 3:]
    eye = np.linalg.inv(np.asarray(camera["world_to_camera"]))[:3, 3]
    tris = np.asarray(scene["triangles"], np.float64)[triangle_id[rows, columns]]
    normal = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    direction = far - eye
    t = np.einsum("ij,ij->i", tris[:, 0] - eye, normal) / np.einsum("ij,ij->i", direction, normal)
    return eye + t[:, None] * direction, triangle_id[rows, columns]


def shadow_rays(scene: dict, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(origins, unit directions, lengths) float32 of every point's ray to every shadowed light, the
    SPEC 13 band (1e-4 of the scene's diagonal) taken off both ends."""
    tris = np.asarray(scene["triangles"], np.float64).reshape(-1, 3)
    band = 1e-4 * np.linalg.norm(tris.max(axis=0) - tris.min(axis=0))
    origins, directions, lengths = [], [], []
    for light in scene["lights"]:
        if not light.get("shadow"):
            continue
        if light["type"] == "sun":
            d = -np.asarray(light["direction"], np.float64)
            d = np.broadcast_to(d / np.linalg.norm(d), points.shape)
            length = np.full(len(points), 1e30)
        else:
            to_light = np.asarray(light["position"], np.float64) - points
            length = np.linalg.norm(to_light, axis=1)
            d = to_light / length[:, None]
        origins.append(points + band * d), directions.append(d), lengths.append(np.maximum(length - 2 * band, 0.0))
    return (np.concatenate(origins).astype(np.float32), np.concatenate(directions).astype(np.float32),
            np.concatenate(lengths).astype(np.float32))


def embree_throughput(scene: dict, triangle_id: np.ndarray, repeats: int) -> dict:
    """Rays per second of embreex's occlusion query (rtcOccluded) over the shadow rays of per-pixel
    Phong, on one thread, and the fraction it found blocked."""
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    points, _ = surface_points(scene, triangle_id)
    origins, directions, lengths = shadow_rays(scene, points)
    embree = rtcore_scene.EmbreeScene()
    TriangleMesh(embree, np.asarray(scene["triangles"], np.float32))
    seconds, blocked = [], 0.0
    for _ in range(repeats):
        start = time.perf_counter()
        hits = embree.run(origins, directions, query="OCCLUDED", dists=lengths)
        seconds.append(time.perf_counter() - start)
        blocked = float(np.mean(np.asarray(hits) >= 0))
    return {"rays": int(len(origins)), "seconds": statistics.median(seconds),
            "rays_per_second": len(origins) / statistics.median(seconds), "blocked_fraction": blocked}


def static_geometry(repeats: int) -> dict:
    """Three frames with the first light moving: the BVH is built once (geometry_reused after the first)."""
    first, later, reused = [], [], []
    for _ in range(repeats):
        cache = adaptive_shading.GeometryCache()
        for frame in range(3):
            scene = scenes.shadowed(*SIZE)
            x, y, z = scene["lights"][0]["position"]
            scene["lights"][0]["position"] = (x + 0.2 * frame, y, z)
            stats = adaptive_shading.render(scene, VARIANTS["1d_surface"], cache)["stats"]
            (first if frame == 0 else later).append(stats["time_ms"]["setup"])
            if frame > 0:
                reused.append(bool(stats["geometry_reused"]))
    return {"first_setup_ms": statistics.median(first), "later_setup_ms": statistics.median(later),
            "geometry_reused": all(reused)}


def bench_shadowed(repeats: int) -> dict:
    twins = {"shadows": scenes.shadowed(*SIZE), "no_shadows": scenes.shadowed(*SIZE, shadows=False)}
    phong_ids = {}

    def keep(variant, name, result, entry):
        entry["shadows_ms"] = result["stats"]["time_ms"]["shadows"]
        if variant == "phong" and name == "shadows":
            phong_ids["triangle_id"] = result["triangle_id"].copy()

    ms, stats = time_twins(twins, VARIANTS, SIZE, repeats, ("light_evaluations", "cost_ratio", "sampled_fraction",
                                                            "shadow_rays", "shadow_rays_blocked", "shadow_certify_splits"),
                           keep)
    triangle_id = phong_ids["triangle_id"]
    phong = stats["phong"]["shadows"]
    core_rate = phong["shadow_rays"] / max(phong["shadows_ms"] / 1000.0, 1e-9)  # per thread: summed worker time
    return {"scene": "shadowed_8", "resolution": "1080p", "triangles": len(twins["shadows"]["triangles"]),
            "lights": len(twins["shadows"]["lights"]),
            "ms": ms, "stats": stats, "core_rays_per_second": core_rate,
            "embree": embree_throughput(twins["shadows"], triangle_id, repeats),
            "static_geometry": static_geometry(repeats)}


def goals(shadowed: dict, goal) -> None:
    """#32's goals, per variant."""
    for v in ("1d_surface", "1d_surface_certify"):
        s = shadowed["stats"][v]["shadows"]
        goal("shadow rays / light evaluations, shadowed_8, 1080p", v, s["shadow_rays"] / s["light_evaluations"], 1.2)
    cost = {name: s["cost_ratio"] for name, s in shadowed["stats"]["1d_surface_certify"].items()}
    goal("certified cost ratio with shadows / without, shadowed_8, 1080p", "1d_surface_certify",
         cost["shadows"] / cost["no_shadows"], 0.6, at_most=False)
    for v in ("1d_surface", "1d_surface_certify"):
        goal("per-pixel Phong with shadows / adaptive with shadows, shadowed_8, 1080p", v,
             shadowed["ms"]["phong"]["shadows"] / shadowed["ms"][v]["shadows"], 5.0, at_most=False)
    goal("core shadow rays per second (per thread) / Embree 4's rtcOccluded, shadowed_8, 1080p", "phong",
         shadowed["core_rays_per_second"] / shadowed["embree"]["rays_per_second"], 0.5, at_most=False)
    g = shadowed["static_geometry"]
    goal("setup of later frames / first frame with shadows (BVH reused), shadowed_8, 1080p", "1d_surface",
         g["later_setup_ms"] / g["first_setup_ms"] if g["geometry_reused"] else float("inf"), 0.1)


def markdown(shadowed: dict) -> str:
    lines = [f"Shadowed scene ({shadowed['scene']}, {shadowed['resolution']}, {shadowed['triangles']} triangles, "
             f"{shadowed['lights']} shadowed lights), median ms with and without shadows, alternating:", "",
             "| variant | shadows | no shadows | light evaluations | shadow rays | blocked | certify splits by "
             "shadow edges | cost ratio (shadows / none) |", "|---|---|---|---|---|---|---|---|"]
    for v, ms in shadowed["ms"].items():
        s, n = shadowed["stats"][v]["shadows"], shadowed["stats"][v]["no_shadows"]
        lines.append(f"| {v} | {ms['shadows']:.1f} | {ms['no_shadows']:.1f} | {s['light_evaluations']} | "
                     f"{s['shadow_rays']} | {s['shadow_rays_blocked']} | {s['shadow_certify_splits']} | "
                     f"{s['cost_ratio']:.2f} / {n['cost_ratio']:.2f} |")
    e = shadowed["embree"]
    lines += ["", f"Shadow-ray throughput on per-pixel Phong's rays: the core's BVH "
                  f"{shadowed['core_rays_per_second'] / 1e6:.2f} M rays/s per thread, Embree 4 (embreex, rtcOccluded, one "
                  f"thread) {e['rays_per_second'] / 1e6:.2f} M rays/s over the same {e['rays']} rays "
                  f"({100 * e['blocked_fraction']:.1f} % blocked)."]
    return "\n".join(lines)
