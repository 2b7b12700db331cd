"""The same input gives the same bytes for any thread count and from run to run (SPEC 7)."""

import numpy as np
import pytest

import adaptive_shading
from .scenes import heightfield_scene, random_triangles_scene, sphere_scene, spot_quads_scene

MODES = [{"mode": "phong"}, {"mode": "adaptive_1d"}, {"mode": "adaptive_1d", "threshold_on": "per_light"}]


@pytest.mark.parametrize("settings", MODES, ids=lambda s: "-".join(s.values()))
@pytest.mark.parametrize("make_scene", [sphere_scene, spot_quads_scene, random_triangles_scene])
def test_same_bytes_for_threads_1_2_and_all(make_scene, settings):
    scene = make_scene(width=203, height=117)  # odd sizes: rows do not split evenly
    outputs = []
    for threads in (1, 2, 0, 7, 1):
        result = adaptive_shading.render(scene, {**settings, "threads": threads})
        stats = {k: v for k, v in result["stats"].items() if k != "time_ms"}
        outputs.append((result["image"].tobytes(), result["sample_class"].tobytes(),
                        result["triangle_id"].tobytes(), stats))
    assert all(o == outputs[0] for o in outputs[1:])


LARGE_MESH_SETTINGS = [{"mode": "adaptive_1d", "span": "surface"}, {"mode": "adaptive_2d", "span": "surface"},
                       {"mode": "adaptive_1d", "span": "triangle", "certify": True}]


@pytest.mark.parametrize("settings", LARGE_MESH_SETTINGS, ids=lambda s: "-".join(str(v) for v in s.values()))
def test_same_bytes_for_any_thread_count_on_a_mesh_large_enough_to_share_its_passes(settings):
    """Past 16 chunks of triangles (65,536) the light passes of setup, visibility and local light
    analysis (the topology's counting sorts, the binning into bands, the shown list, the masks) run on
    every thread: the bytes must not move."""
    scene = heightfield_scene(width=203, height=117, cells=190)
    assert len(scene["triangles"]) > 65536
    outputs = []
    for threads in (1, 2, 7):
        result = adaptive_shading.render(scene, {**settings, "threads": threads})
        stats = {k: v for k, v in result["stats"].items() if k != "time_ms"}
        outputs.append((result["image"].tobytes(), result["sample_class"].tobytes(),
                        result["triangle_id"].tobytes(), stats))
    assert outputs[0][3]["covered_pixels"] > 0.5 * 203 * 117
    assert all(o == outputs[0] for o in outputs[1:])


ORDER_SETTINGS = [{"mode": "phong"}, {"mode": "phong", "local_lighting": False}] + [
    {"mode": mode, "span": span, "threshold_on": on, **extra}
    for mode in ("adaptive_1d", "adaptive_2d") for span in ("triangle", "surface") for on in ("final", "per_light")
    for extra in ({}, {"certify": True, "highlight_guard": True})]


@pytest.mark.parametrize("settings", ORDER_SETTINGS, ids=lambda s: "-".join(str(v) for v in s.values()))
@pytest.mark.parametrize("make_scene", [lambda: random_triangles_scene(count=60), sphere_scene, spot_quads_scene],
                         ids=["random", "sphere", "spot_quads"])
def test_result_does_not_depend_on_triangle_order(make_scene, settings):
    scene = make_scene()
    result = adaptive_shading.render(scene, settings)
    order = np.random.default_rng(5).permutation(len(scene["triangles"]))
    shuffled = dict(scene, triangles=scene["triangles"][order], normals=scene["normals"][order],
                    material=scene["material"][order])
    if "object" in scene:
        shuffled["object"] = scene["object"][order]
    again = adaptive_shading.render(shuffled, settings)
    ids = np.where(again["triangle_id"] >= 0, order[np.maximum(again["triangle_id"], 0)], -1)
    assert (ids >= 0).any()
    assert np.array_equal(ids, result["triangle_id"])
    assert np.array_equal(again["image"], result["image"])
    assert np.array_equal(again["sample_class"], result["sample_class"])
    drop = ("time_ms", "hardware")  # the pipe's timeline lists samples in the walk's order, which is the same
    assert {k: v for k, v in again["stats"].items() if k not in drop} == \
        {k: v for k, v in result["stats"].items() if k not in drop}


def test_gil_is_released_while_rendering():
    import threading
    import time

    # 4K: long enough (about 150 ms on one thread) for the counter to tick many times during it.
    scene = sphere_scene(width=3840, height=2160, segments=64, rings=32)
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    counter = threading.Thread(target=count)
    counter.start()
    try:
        time.sleep(0.01)
        start = time.perf_counter()
        adaptive_shading.render(scene, {"mode": "phong", "threads": 1})
        end = time.perf_counter()
    finally:
        done.set()
        counter.join()
    during = [t for t in ticks if start < t < end]
    # Had the render held the GIL, the counter could not have ticked while it ran.
    assert end - start > 0.05
    assert len(during) >= 10, f"{len(during)} ticks in {1000 * (end - start):.0f} ms"


TILED_SETTINGS = [{"mode": "adaptive_2d", "span": "surface", "sample_distance": 4},
                  {"mode": "adaptive_2d", "threshold_on": "per_light", "certify": True, "sample_distance": 4}]


@pytest.mark.parametrize("settings", TILED_SETTINGS, ids=lambda s: "-".join(str(v) for v in s.values()))
@pytest.mark.parametrize("make_scene", [sphere_scene, spot_quads_scene])
def test_2d_bands_give_the_same_bytes_for_any_thread_count(make_scene, settings):
    """2D shades its bands of tile rows chunk by chunk, each once the band above has shaded that chunk
    (a cell takes the border points its upper and left neighbours lit). With cells of 4 at 640 x 360
    there are 90 tile rows, more than the ring of border-point slots at any of these thread counts,
    so slots are reused while other bands run."""
    scene = make_scene(width=640, height=360)
    outputs = []
    for threads in (1, 2, 3, 7, 2):
        result = adaptive_shading.render(scene, {**settings, "threads": threads})
        stats = {k: v for k, v in result["stats"].items() if k != "time_ms"}
        outputs.append((result["image"].tobytes(), result["sample_class"].tobytes(), stats))
    stats = outputs[0][2]
    assert stats["covered_pixels"] > 0.2 * 640 * 360 and stats["adaptive_samples"] > 0
    # Every border point lit is taken by the cell it belongs to, and nothing is lit off its triangle.
    assert stats["border_evaluations"] == 0 and stats["outside_evaluations"] == 0
    assert all(o == outputs[0] for o in outputs[1:])
