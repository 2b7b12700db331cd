"""GeometryCache: frames whose triangle arrays and camera have not changed reuse the triangle setup, the
smooth adjacency and the visibility; frames whose positions alone have not reuse the surface topology;
every frame renders the same bytes as without the cache."""

import threading

import numpy as np
import pytest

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


def reuse_of(result):
    return result["stats"]["geometry_reused"], result["stats"]["surface_topology_reused"]


def test_a_light_animation_sets_the_geometry_up_once_and_any_array_or_camera_change_sets_it_up_again():
    base = sphere_scene(120, 90)
    cache = core.GeometryCache()
    for mode in ("adaptive_1d", "adaptive_2d", "phong"):
        for span in ("surface", "triangle"):
            settings = {"mode": mode, "span": span}
            for step in range(3):
                scene = moved_light(base, step)
                cached = core.render(scene, settings, cache)
                assert same_output(cached, core.render(scene, settings)), (mode, span, step)
    # Every frame after the very first found its geometry kept (the lights moved, nothing else).
    assert reuse_of(core.render(moved_light(base, 5), SURFACE, cache)) == (True, True)

    def changed(**arrays):
        return dict(base, **{k: v for k, v in arrays.items()})

    normals = np.array(base["normals"], np.float32)
    normals[3, 0] = -normals[3, 0]
    material = np.array(base["material"], np.int32)
    material[::2] = 1
    two_materials = base["materials"] + [dict(base["materials"][0], diffuse=(0.1, 0.9, 0.2))]
    camera = dict(base["camera"], world_to_camera=np.array(base["camera"]["world_to_camera"], np.float64))
    camera["world_to_camera"][0, 3] += 0.05
    cases = [("normals", changed(normals=normals)),
             ("material indices", changed(material=material, materials=two_materials)),
             ("object indices", changed(object=np.arange(len(material), dtype=np.int32) % 3)),
             ("camera", changed(camera=camera)),
             ("resolution", sphere_scene(100, 90))]
    for what, scene in cases:
        core.render(base, SURFACE, cache)
        first = core.render(scene, SURFACE, cache)
        assert reuse_of(first) == (False, True), what  # the positions stayed: the topology is kept
        assert same_output(first, core.render(scene, SURFACE)), what
        again = core.render(moved_light(scene, 1), SURFACE, cache)
        assert reuse_of(again) == (True, True), what
        assert same_output(again, core.render(moved_light(scene, 1), SURFACE)), what


def test_kept_triangles_are_checked_against_the_frames_materials():
    base = sphere_scene(80, 60)
    material = np.array(base["material"], np.int32)
    material[7] = 1
    two = dict(base, material=material, materials=base["materials"] * 2)
    cache = core.GeometryCache()
    assert not reuse_of(core.render(two, SURFACE, cache))[0]
    # The same arrays with one material fewer: index 1 at triangle 7 is out of range, cache or not.
    with pytest.raises(ValueError, match=r"scene\.material: index 1 at triangle 7 is outside \[0, 1\)"):
        core.render(dict(two, materials=base["materials"]), SURFACE, cache)
    assert reuse_of(core.render(two, SURFACE, cache)) == (True, True)


def test_reused_visibility_is_copied_into_the_callers_arrays_and_kept_apart_from_them():
    base = sphere_scene(120, 90)
    expected = core.render(moved_light(base, 1), SURFACE)
    cache = core.GeometryCache()
    out = core.frame_arrays(120, 90)
    core.render(base, SURFACE, cache, out=out)
    for key in ("image", "sample_class", "triangle_id"):
        out[key].fill(7)  # the caller scribbles over its arrays between frames
    result = core.render(moved_light(base, 1), SURFACE, cache, out=out)
    assert reuse_of(result) == (True, True)
    assert result["triangle_id"] is out["triangle_id"] and same_output(result, expected)
    # Without out, each frame gets arrays of its own: changing one leaves the cache as it was.
    fresh = core.render(moved_light(base, 1), SURFACE, cache)
    fresh["triangle_id"][:] = -1
    assert same_output(core.render(moved_light(base, 1), SURFACE, cache), expected)


def test_a_camera_moving_over_static_geometry_far_from_the_origin_is_shaded_from_where_it_is():
    """SPEC 2: the kept triangles and shadow casters are camera-relative, so a frame whose camera moved
    sets them up again from its own position (the topology, from the world positions, is kept); every
    frame matches the same frame without the cache, float32 or float64 positions, shadows on."""
    from .scenes import shadow_scene, translated

    for dtype in (np.float32, np.float64):
        base = shadow_scene("point", 64, 48)
        if dtype is np.float64:
            base = translated(base, (3e5, -2e5, 1e6))
        base = dict(base, triangles=np.asarray(base["triangles"], dtype))
        cache = core.GeometryCache()
        for step in range(4):
            camera = dict(base["camera"], world_to_camera=np.array(base["camera"]["world_to_camera"], np.float64))
            camera["world_to_camera"][:3, 3] += (0.04 * step, -0.03 * step, 0.02 * step)  # the camera moves
            scene = dict(base, camera=camera)
            cached = core.render(scene, SURFACE, cache)
            assert same_output(cached, core.render(scene, SURFACE)), (dtype, step)
            assert cached["stats"]["shadow_rays"] > 0
            assert reuse_of(cached) == (False, step > 0), (dtype, step)
        # The same camera again: everything is kept, and it still matches.
        again = core.render(scene, SURFACE, cache)
        assert reuse_of(again) == (True, True) and same_output(again, core.render(scene, SURFACE))
