"""GeometryCache: frames whose triangle positions have not changed reuse the surface topology, and
every frame renders the same bytes as without the cache."""

import threading

import numpy as np

import adaptive_shading as core

from .scenes import sphere_scene, spot_quads_scene

SURFACE = {"mode": "adaptive_1d", "span": "surface"}


def same_output(a, b):
    return all(np.array_equal(a[k], b[k]) for k in ("image", "sample_class", "triangle_id"))


def moved_light(scene, step):
    lights = [dict(light) for light in scene["lights"]]
    x, y, z = lights[0]["position"]
    lights[0]["position"] = [x + 0.3 * step, y - 0.2 * step, z]
    return dict(scene, lights=lights)


def test_a_sequence_reuses_the_topology_only_while_positions_stay_and_matches_uncached_frames():
    base = sphere_scene(120, 90)
    cache = core.GeometryCache()
    frames = [moved_light(base, step) for step in range(3)]
    # The camera turns a little: silhouettes change, the topology does not.
    turned = dict(frames[-1], camera=dict(frames[-1]["camera"]))
    view = np.array(turned["camera"]["world_to_camera"], np.float64)
    c, s = np.cos(0.05), np.sin(0.05)
    turned["camera"]["world_to_camera"] = (view @ np.array([[c, 0, s, 0], [0, 1, 0, 0], [-s, 0, c, 0], [0, 0, 0, 1]]))
    frames.append(turned)
    reused = []
    for settings in (SURFACE, {"mode": "adaptive_2d", "span": "surface"}):
        for scene in frames:
            cached = core.render(scene, settings, cache)
            assert same_output(cached, core.render(scene, settings))
            reused.append(cached["stats"]["surface_topology_reused"])
    assert reused == [False, True, True, True, True, True, True, True]

    # Positions changed in place, in the same array: the cache sees it.
    triangles = np.array(base["triangles"], np.float32)
    scene = dict(base, triangles=triangles)
    assert core.render(scene, SURFACE, cache)["stats"]["surface_topology_reused"]
    triangles[5, 1, 2] += 0.01
    moved = core.render(scene, SURFACE, cache)
    assert not moved["stats"]["surface_topology_reused"] and same_output(moved, core.render(scene, SURFACE))

    # Another scene entirely, and triangle spans (which need no topology).
    other = spot_quads_scene()
    first = core.render(other, SURFACE, cache)
    assert not first["stats"]["surface_topology_reused"] and same_output(first, core.render(other, SURFACE))
    assert not core.render(other, {"mode": "adaptive_1d", "span": "triangle"}, cache)["stats"]["surface_topology_reused"]


def test_one_cache_shared_by_threads_gives_each_frame_its_own_bytes():
    scenes = [sphere_scene(100, 80), spot_quads_scene(100, 80)]
    expected = [core.render(s, SURFACE) for s in scenes]
    cache = core.GeometryCache()
    failures = []

    def work(index):
        for _ in range(6):
            if not same_output(core.render(scenes[index], SURFACE, cache), expected[index]):
                failures.append(index)

    threads = [threading.Thread(target=work, args=(i % 2,)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert failures == []
