"""The 2D rule of SPEC 4: a quadtree on the screen-aligned grid, bilinear interpolation, exact samples on
every span boundary, and every lighting evaluation counted."""

import numpy as np
import pytest

import adaptive_shading
from blend_scenes import paper_scenes, procedural
from . import rule_2d
from .scenes import random_triangles_scene, sphere_scene, spot_quads_scene


def one_surface_scene(width=96, height=72):
    """One triangle far larger than the view, with tilted corner normals, under a spot and a point light."""
    tris = np.array([[[-40, -30, -3], [40, -30, -3], [0, 50, -3]]], np.float32)
    normals = np.array([[[-2, -1, 1], [2, -1.5, 1], [0.5, 3, 1]]], np.float32)
    lights = [{"type": "spot", "position": (0.3, 0.2, 0), "direction": (0.1, 0, -1), "spot_cutoff": 25.0,
               "spot_exponent": 5.0, "diffuse": (0.9, 0.7, 0.5), "specular": (1, 1, 1)},
              {"type": "point", "position": (-1.5, 1, -1), "diffuse": (0.2, 0.4, 0.8), "attenuation": (1, 0, 0.2)}]
    return {"triangles": tris, "normals": normals, "material": np.zeros(1, np.int32),
            "materials": [{"diffuse": (0.7, 0.7, 0.7), "specular": (0.8, 0.8, 0.8), "shininess": 60.0}],
            "lights": lights, "camera": procedural.camera((0, 0, 0), (0, 0, -1), width, height, fov=60),
            "ambient": (0.05, 0.05, 0.05)}


@pytest.mark.parametrize("distance,threshold,levels", [(16, 0.085, None), (8, 0.02, None), (16, 0.01, 2),
                                                       (12, 0.04, None), (4, 0.0, None)])
def test_one_surface_equals_rule_rebuilt_from_exact_image(distance, threshold, levels):
    scene = one_surface_scene()
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    assert (exact["triangle_id"] == 0).all()
    result = adaptive_shading.render(scene, {"mode": "adaptive_2d", "local_lighting": False, "sample_distance": distance,
                                             "threshold": threshold, "max_subdivisions": levels})
    classes, image = rule_2d.rebuild(exact["image"], distance, threshold, levels)
    assert np.array_equal(result["sample_class"], classes)
    assert np.array_equal(result["image"], image)
    assert result["stats"]["adaptive_samples"] > 0 or threshold > 0.05
    assert result["stats"]["outside_evaluations"] == 0


def bumpy_surface_scene(width=96, height=72, cells=(14, 10)):
    """A smooth height field of many triangles (one object, one material, equal normals at shared
    corners, no silhouette) that fills the view: with surface spans every tile is one span over
    several triangles, and every quadtree point is a pixel of it."""
    xs = np.linspace(-5.0, 5.0, cells[0] + 1)
    ys = np.linspace(-4.0, 4.0, cells[1] + 1)
    gx, gy = np.meshgrid(xs, ys)
    z = -4.0 + 0.4 * np.sin(0.9 * gx) * np.cos(0.7 * gy)
    dzdx = 0.4 * 0.9 * np.cos(0.9 * gx) * np.cos(0.7 * gy)
    dzdy = -0.4 * 0.7 * np.sin(0.9 * gx) * np.sin(0.7 * gy)
    points = np.stack([gx, gy, z], -1)
    normals = np.stack([-dzdx, -dzdy, np.ones_like(z)], -1)
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    tris, norms = procedural._grid_mesh(points, normals)
    lights = [{"type": "spot", "position": (0.5, 0.3, -1.0), "direction": (0.1, 0, -1), "spot_cutoff": 30.0,
               "spot_exponent": 8.0, "diffuse": (0.9, 0.7, 0.5), "specular": (1, 1, 1)},
              {"type": "point", "position": (-2, 1.5, -2), "diffuse": (0.2, 0.4, 0.8), "attenuation": (1, 0, 0.1)},
              {"type": "sun", "direction": (0.3, -0.2, -1), "diffuse": (0.2, 0.2, 0.1), "specular": (0.5, 0.5, 0.5)}]
    return {"triangles": tris, "normals": norms, "material": np.zeros(len(tris), np.int32),
            "materials": [{"diffuse": (0.7, 0.7, 0.7), "specular": (0.8, 0.8, 0.8), "shininess": 40.0}],
            "lights": lights, "camera": procedural.camera((0, 0, 0), (0, 0, -1), width, height, fov=60),
            "ambient": (0.05, 0.05, 0.05)}


@pytest.mark.parametrize("distance,threshold,levels", [(16, 0.085, None), (8, 0.02, None), (16, 0.01, 2), (4, 0.0, None)])
def test_many_triangles_of_one_surface_equal_the_rule_rebuilt_from_exact_image(distance, threshold, levels):
    scene = bumpy_surface_scene()
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    ids = exact["triangle_id"]
    assert (ids >= 0).all()
    # Most tiles hold several triangles.
    tiles = [np.unique(ids[y:y + distance, x:x + distance]).size
             for y in range(0, ids.shape[0], distance) for x in range(0, ids.shape[1], distance)]
    assert sum(t >= 2 for t in tiles) >= len(tiles) / 2 and max(tiles) >= 3
    result = adaptive_shading.render(scene, {"mode": "adaptive_2d", "local_lighting": False, "sample_distance": distance,
                                             "threshold": threshold, "max_subdivisions": levels, "span": "surface"})
    classes, image = rule_2d.rebuild(exact["image"], distance, threshold, levels)
    assert np.array_equal(result["sample_class"], classes)
    assert np.array_equal(result["image"], image)
    assert result["stats"]["outside_evaluations"] == 0
    assert result["stats"]["adaptive_samples"] > 0


def boundary_of(ids):
    """Covered pixels with a 4-neighbour of another triangle or the background, or on the image border."""
    h, w = ids.shape
    padded = np.pad(ids, 1, constant_values=-2)
    boundary = np.zeros((h, w), bool)
    for dy, dx in ((0, 1), (0, -1), (1, 0), (-1, 0)):
        boundary |= padded[1 + dy:1 + dy + h, 1 + dx:1 + dx + w] != ids
    border = np.zeros((h, w), bool)
    border[0, :] = border[-1, :] = border[:, 0] = border[:, -1] = True
    return (boundary | border) & (ids >= 0)


@pytest.mark.parametrize("threshold_on", ["final", "per_light"])
@pytest.mark.parametrize("make_scene", [sphere_scene, spot_quads_scene, random_triangles_scene])
def test_invariants_on_many_triangles(make_scene, threshold_on):
    scene = make_scene()
    d = 8
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    result = adaptive_shading.render(scene, {"mode": "adaptive_2d", "sample_distance": d, "local_lighting": False,
                                             "threshold_on": threshold_on})
    ids, classes, stats = result["triangle_id"], result["sample_class"], result["stats"]
    assert np.array_equal(classes == 0, ids < 0) and (result["image"][ids < 0] == 0).all()
    boundary = boundary_of(ids)
    # Every triangle boundary pixel is an exact edge sample: no interpolation crosses an edge.
    assert np.array_equal(classes == 1, boundary)
    rows, cols = np.indices(ids.shape)
    grid = (rows % d == 0) & (cols % d == 0) & (ids >= 0) & ~boundary
    assert np.array_equal(classes == 2, grid)
    sampled = (classes >= 1) & (classes <= 3)
    if threshold_on == "final":
        assert np.array_equal(result["image"][sampled], exact["image"][sampled])
    else:
        # Per light, a pixel sampled for one light is interpolated for the others.
        exact_samples = sampled & (classes != 3)
        assert np.array_equal(result["image"][exact_samples], exact["image"][exact_samples])
    # A corner point off the span takes its nearest sample's value, and a point of the next cell is
    # lit once, for that cell's sample: every evaluation is a sample's.
    assert stats["outside_evaluations"] == 0 and stats["border_evaluations"] == 0
    lights = stats["lights"]
    if threshold_on == "final":
        assert stats["light_evaluations"] == (stats["edge_samples"] + stats["regular_samples"]
                                              + stats["adaptive_samples"]) * lights
    assert sum(stats["light_evaluations_per_light"]) == stats["light_evaluations"]
    assert stats["edge_samples"] + stats["regular_samples"] + stats["adaptive_samples"] + \
        stats["interpolated_pixels"] == stats["covered_pixels"]
    error = np.abs(result["image"] - exact["image"]).max(axis=-1)[ids >= 0]
    assert error.mean() < 2 / 255


@pytest.mark.parametrize("distance", [8, 16])
def test_background_tiles_after_covered_tiles_stay_background(distance):
    """Tiles are shaded in rows, one worker's after another's: an all-background tile that follows
    tiles of one span (a surface that continues everywhere across them) is written as background,
    black, with nothing counted."""
    scene = sphere_scene(192, 144)
    result = adaptive_shading.render(scene, {"mode": "adaptive_2d", "span": "surface", "sample_distance": distance,
                                             "threads": 1})
    ids, classes, stats = result["triangle_id"], result["sample_class"], result["stats"]
    covered = ids >= 0
    assert 0.2 < covered.mean() < 0.9
    tiles = covered.reshape(ids.shape[0] // distance, distance, ids.shape[1] // distance, distance).any(axis=(1, 3))
    assert (~tiles).sum() > 4 and tiles.sum() > 4  # both kinds of tile, side by side in rows
    assert np.array_equal(classes == 0, ~covered)
    assert (result["image"][~covered] == 0).all()
    assert stats["covered_pixels"] == covered.sum()
    assert stats["edge_samples"] + stats["regular_samples"] + stats["adaptive_samples"] + \
        stats["interpolated_pixels"] == covered.sum()


def test_threshold_zero_samples_down_to_single_pixels():
    scene = sphere_scene()
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    result = adaptive_shading.render(scene, {"mode": "adaptive_2d", "threshold": 0.0, "local_lighting": False})
    covered = exact["triangle_id"] >= 0
    error = np.abs(result["image"] - exact["image"]).max(axis=-1)[covered]
    assert error.max() < 0.01
    assert result["stats"]["sampled_fraction"] > 0.5


def test_two_d_is_deterministic_across_threads():
    scene = spot_quads_scene(203, 117)
    outs = []
    for threads in (1, 2, 0, 5):
        r = adaptive_shading.render(scene, {"mode": "adaptive_2d", "span": "surface", "threshold_on": "per_light",
                                            "threads": threads})
        outs.append((r["image"].tobytes(), r["sample_class"].tobytes(),
                     {k: v for k, v in r["stats"].items() if k != "time_ms"}))
    assert all(o == outs[0] for o in outs[1:])


def two_quads_three_lights(width=96, height=64):
    quads = [procedural.quad_grid((-2.2, -1, -4), (2, 0, 0), (0, 2, 0.3)),
             procedural.quad_grid((0.3, -1.2, -4.5), (2, 0.2, 0), (0, 2.2, 0))]
    lights = [{"type": "point", "position": (-1, 1, -2), "diffuse": (0.8, 0.6, 0.4), "specular": (1, 1, 1)},
              {"type": "spot", "position": (1, 0.5, -2), "direction": (0, -0.2, -1), "spot_cutoff": 20.0,
               "spot_exponent": 4.0, "diffuse": (0.3, 0.6, 0.9)},
              {"type": "sun", "direction": (0.3, -0.5, -1), "diffuse": (0.2, 0.2, 0.2), "specular": (0.4, 0.4, 0.4)}]
    return {"triangles": np.concatenate([q[0] for q in quads]).astype(np.float32),
            "normals": np.concatenate([q[1] for q in quads]).astype(np.float32),
            "material": np.zeros(4, np.int32), "lights": lights,
            "materials": [{"diffuse": (0.7, 0.7, 0.7), "specular": (0.6, 0.6, 0.6), "shininess": 20.0}],
            "camera": procedural.camera((0, 0, 0), (0, 0, -1), width, height, fov=60), "ambient": (0.05, 0.05, 0.05)}


@pytest.mark.parametrize("threshold", [0.0, 0.085])
@pytest.mark.parametrize("span", ["triangle", "surface"])
def test_every_evaluation_is_one_sample_or_one_counted_extra(span, threshold):
    """A grid point is lit once per frame, not again by each of the four cells around it; a point on a
    cell's right or bottom border is lit once, by that cell, and becomes a sample of the cell it belongs
    to; a corner point the span does not cover takes the value of the span's nearest pixel. So every
    evaluation is one sample's: light_evaluations = samples x lights + outside + border, both zero."""
    scene = two_quads_three_lights()
    result = adaptive_shading.render(scene, {"mode": "adaptive_2d", "local_lighting": False, "threshold": threshold,
                                             "span": span, "sample_distance": 8})
    stats = result["stats"]
    samples = stats["edge_samples"] + stats["regular_samples"] + stats["adaptive_samples"]
    assert samples > 0 and stats["outside_evaluations"] == 0 and stats["border_evaluations"] == 0
    assert stats["light_evaluations"] == samples * 3 + stats["outside_evaluations"] + stats["border_evaluations"]


def certified_2d_stats(scene, span, threshold, **options):
    settings = {"mode": "adaptive_2d", "span": span, "sample_distance": 16, "threshold": threshold,
                "local_lighting": False, "certify": True, **options}
    return adaptive_shading.render(scene, settings)


@pytest.mark.parametrize("threshold", [0.085, 4 / 255])
@pytest.mark.parametrize("span", ["triangle", "surface"])
def test_certified_2d_lights_nothing_but_samples_on_a_teapot(span, threshold):
    """Many small triangles: cells meet points of their neighbours' borders and corners off their spans
    everywhere. A border point is lit once and becomes a sample of the cell it belongs to; a corner off
    the span takes the value of the span's nearest pixel: light_evaluations = samples x lights, with no
    outside or border evaluation, and certify's bound still holds."""
    scene = paper_scenes.teapot(160, 120)
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    result = certified_2d_stats(scene, span, threshold)
    stats = result["stats"]
    samples = stats["edge_samples"] + stats["regular_samples"] + stats["adaptive_samples"]
    assert stats["adaptive_samples"] > 0 and stats["interpolated_pixels"] > 0
    assert stats["outside_evaluations"] == 0 and stats["border_evaluations"] == 0
    assert stats["light_evaluations"] == samples * stats["lights"]
    covered = exact["triangle_id"] >= 0
    assert np.abs(result["image"] - exact["image"]).max(axis=-1)[covered].max() <= threshold + 1e-5


@pytest.mark.parametrize("threshold_on", ["final", "per_light"])
def test_shared_border_points_are_the_same_for_any_thread_count(threshold_on):
    """Tile rows wait for the cell above, which lights the points of their first row: whichever worker
    shades which row, every cell finds the same points lit for it."""
    scene = paper_scenes.teapot(203, 117)
    outs = []
    for threads in (1, 2, 3, 8):
        r = certified_2d_stats(scene, "triangle", 4 / 255, threads=threads, threshold_on=threshold_on)
        outs.append((r["image"].tobytes(), r["sample_class"].tobytes(),
                     {k: v for k, v in r["stats"].items() if k != "time_ms"}))
    assert all(o == outs[0] for o in outs[1:])
