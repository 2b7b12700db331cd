"""Surface spans (span="surface"): runs continue across smooth shared edges of one object and material,
and end at creases, material and object changes, silhouettes and occlusion boundaries."""

import numpy as np
import pytest

import adaptive_shading
from blend_scenes import procedural
from .scenes import sphere_scene

MODES = ["adaptive_1d", "adaptive_2d"]


def errors(result, exact, threshold=0.085):
    covered = exact["triangle_id"] >= 0
    e = np.abs(result["image"] - exact["image"]).max(axis=-1)[covered]
    return {"max": float(e.max()), "mean": float(e.mean()), "over_threshold": float((e > threshold).mean())}


def samples(stats):
    return stats["edge_samples"] + stats["regular_samples"] + stats["adaptive_samples"]


@pytest.mark.parametrize("mode", MODES)
def test_tessellated_sphere_needs_half_the_samples_at_the_same_error_bounds(mode):
    scene = sphere_scene(640, 480, 64, 32)
    exact = adaptive_shading.render(scene, {"mode": "phong"})
    per_triangle = adaptive_shading.render(scene, {"mode": mode, "span": "triangle"})
    per_surface = adaptive_shading.render(scene, {"mode": mode, "span": "surface"})
    assert samples(per_triangle["stats"]) >= 2 * samples(per_surface["stats"])
    for result in (per_triangle, per_surface):
        e = errors(result, exact)
        assert e["mean"] <= 1 / 255 and e["over_threshold"] <= 0.005


def roof_scene(materials=(0, 0), objects=(0, 0), flat=True, half_crease=False, width=96, height=48):
    """Two grids meeting at a vertical ridge at x = 0, seen from the front. With flat normals the ridge is a
    crease; with smooth ones (the same normal on both sides of the ridge) it is not. A half crease is smooth
    ones except at the ridge's top and bottom corners on the right, so each of the ridge's two edges has one
    smooth end and one creased end."""
    left, ln = procedural.quad_grid((-2, -1, -4), (2, 0, 0.6), (0, 2, 0), 4, 2)
    right, rn = procedural.quad_grid((0, -1, -3.4), (2, 0, -0.6), (0, 2, 0), 4, 2)
    if not flat:
        ln[:] = rn[:] = (0, 0, 1)
    if half_crease:
        ridge_ends = (right[..., 0] == 0) & (right[..., 1] != 0)
        assert ridge_ends.sum() >= 2 and ((right[..., 0] == 0) & (right[..., 1] == 0)).sum() >= 2
        rn[ridge_ends] = np.float32([0.6, 0, 0.8])
    tris = np.concatenate([left, right])
    normals = np.concatenate([ln, rn])
    side = np.repeat([0, 1], len(left))
    lights = [{"type": "point", "position": (0.5, 1, 0), "diffuse": (0.8, 0.8, 0.8), "specular": (0.5, 0.5, 0.5)}]
    return {"triangles": tris, "normals": normals, "material": np.array(materials, np.int32)[side],
            "object": np.array(objects, np.int32)[side], "lights": lights,
            "materials": [{"diffuse": (0.6, 0.6, 0.6), "specular": (0.3, 0.3, 0.3), "shininess": 8.0},
                          {"diffuse": (0.3, 0.6, 0.6), "specular": (0.3, 0.3, 0.3), "shininess": 8.0}],
            "camera": procedural.camera((0, 0, 1), (0, 0, -3.7), width, height, fov=50)}, side


def ridge_pixels(scene, side):
    """Per row, the columns on either side of the ridge (where the side of the visible triangle changes)."""
    ids = adaptive_shading.render(scene, {"mode": "phong"})["triangle_id"]
    sides = np.where(ids >= 0, side[np.maximum(ids, 0)], -1)
    left = (sides[:, :-1] == 0) & (sides[:, 1:] == 1)
    rows, cols = np.nonzero(left)
    assert len(rows) > 10
    return rows, cols, ids


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("case", ["crease", "half_crease", "material", "object"])
def test_runs_end_at_creases_material_and_object_boundaries(mode, case):
    kwargs = {"crease": {"flat": True}, "half_crease": {"flat": False, "half_crease": True},
              "material": {"flat": False, "materials": (0, 1)}, "object": {"flat": False, "objects": (0, 3)}}[case]
    scene, side = roof_scene(**kwargs)
    rows, cols, ids = ridge_pixels(scene, side)
    classes = adaptive_shading.render(scene, {"mode": mode, "span": "surface"})["sample_class"]
    assert (classes[rows, cols] == 1).all() and (classes[rows, cols + 1] == 1).all()


@pytest.mark.parametrize("mode", MODES)
def test_runs_cross_a_smooth_ridge(mode):
    scene, side = roof_scene(flat=False)
    rows, cols, ids = ridge_pixels(scene, side)
    classes = adaptive_shading.render(scene, {"mode": mode, "span": "surface"})["sample_class"]
    not_border = (cols > 0) & (cols + 1 < ids.shape[1] - 1) & (rows > 0) & (rows < ids.shape[0] - 1)
    assert not_border.sum() > 10
    assert (classes[rows, cols][not_border] != 1).any()
    if mode == "adaptive_1d":
        # One run a row: edge samples only where the roof meets the background.
        edges = [np.flatnonzero(row == 1) for row in classes]
        covered = [np.flatnonzero(row >= 0) for row in ids]
        for e, c in zip(edges, covered):
            if len(c):
                assert set(e) == {c[0], c[-1]}


def test_silhouette_and_occlusion_boundaries_end_runs():
    # A sphere in front of a smooth wall: every boundary between them ends a run on both sides.
    sphere, sn = procedural.uv_sphere(0.8, 32, 16, center=(0, 0, -3))
    wall, wn = procedural.quad_grid((-3, -2, -5), (6, 0, 0), (0, 4, 0), 6, 4)
    scene = {"triangles": np.concatenate([sphere, wall]), "normals": np.concatenate([sn, wn]),
             "material": np.zeros(len(sphere) + len(wall), np.int32),
             "object": np.repeat(np.int32([0, 0]), [len(sphere), len(wall)]), "materials": [{}],
             "lights": [{"type": "point", "position": (1, 1, 0)}],
             "camera": procedural.camera((0, 0, 0), (0, 0, -3), 96, 72)}
    result = adaptive_shading.render(scene, {"mode": "adaptive_1d", "span": "surface"})
    ids, classes = result["triangle_id"], result["sample_class"]
    on_sphere = (ids >= 0) & (ids < len(sphere))
    change = on_sphere[:, :-1] != on_sphere[:, 1:]
    rows, cols = np.nonzero(change)
    assert len(rows) > 20
    assert (classes[rows, cols] == 1).all() and (classes[rows, cols + 1] == 1).all()



def fan_scene(spokes, width=96, height=96):
    """A flat disc of `spokes` triangles around one centre vertex, seen from above a patch of its rim
    where a few of them cross the view, several pixels wide each."""
    angles = np.linspace(0.0, 2.0 * np.pi, spokes + 1)
    rim = np.stack([10.0 * np.cos(angles), np.zeros_like(angles), -10.0 * np.sin(angles)], axis=-1)
    rim[-1] = rim[0]
    triangles = np.array([[(0.0, 0.0, 0.0), rim[i], rim[i + 1]] for i in range(spokes)], np.float32)
    normals = np.tile(np.array([0.0, 1.0, 0.0], np.float32), (spokes, 3, 1))
    return {"triangles": triangles, "normals": normals, "material": np.zeros(spokes, np.int32),
            "materials": [{"diffuse": (0.7, 0.6, 0.5), "specular": (0.3, 0.3, 0.3), "shininess": 20.0}],
            "lights": [{"type": "point", "position": (8.0, 2.0, -1.0)}],
            "camera": procedural.camera((8.0, 2.0, -0.6), (8.0, 0.0, -0.6), width, height, fov=60.0)}


def test_runs_cross_every_spoke_of_a_fan_where_many_edges_meet_one_vertex():
    """400 spoke edges share the centre vertex: far more than the short-bucket search handles, so
    the sorted path pairs them. Every spoke is a smooth edge, so each row is one run whose only
    edge samples are at the image border."""
    scene = fan_scene(400)
    result = adaptive_shading.render(scene, {"mode": "adaptive_1d", "span": "surface"})
    classes, ids = result["sample_class"], result["triangle_id"]
    assert (ids >= 0).all()
    shown = len(np.unique(ids))
    assert shown >= 10
    for row in classes:
        assert set(np.flatnonzero(row == 1)) <= {0, len(row) - 1}
    # With triangle spans every spoke ends a run.
    per_triangle = adaptive_shading.render(scene, {"mode": "adaptive_1d", "span": "triangle"})
    assert (per_triangle["sample_class"] == 1).sum() > 2 * (classes == 1).sum()

def test_a_large_mesh_welds_and_pairs_its_edges_the_same_on_any_thread_count():
    """Above 2^16 corners the corner grouping counts and scatters on every thread: the frame is the
    same bytes on one, two and three threads."""
    scene = sphere_scene(160, 120, 160, 80)
    assert 3 * len(scene["triangles"]) > 2 ** 16
    results = [adaptive_shading.render(scene, {"mode": "adaptive_1d", "span": "surface", "threads": n}) for n in (1, 2, 3)]
    for other in results[1:]:
        for key in ("image", "sample_class", "triangle_id"):
            assert np.array_equal(other[key], results[0][key]), key
    assert results[0]["stats"]["edge_samples"] < 0.5 * adaptive_shading.render(
        scene, {"mode": "adaptive_1d", "span": "triangle"})["stats"]["edge_samples"]


def shallow_roof(crease_degrees: float, width=96, height=48):
    """roof_scene's two flat-shaded halves, their ridge a crease of only `crease_degrees`."""
    rise = 2.0 * np.tan(np.radians(crease_degrees) / 2)  # each half tilts by half the crease
    left, ln = procedural.quad_grid((-2, -1, -4), (2, 0, rise), (0, 2, 0), 4, 2)
    right, rn = procedural.quad_grid((0, -1, -4 + rise), (2, 0, -rise), (0, 2, 0), 4, 2)
    scene, side = roof_scene(width=width, height=height)
    scene["triangles"], scene["normals"] = np.concatenate([left, right]), np.concatenate([ln, rn])
    angle = np.degrees(np.arccos(np.clip(np.dot(ln[0, 0], rn[0, 0]), -1, 1)))
    assert abs(angle - crease_degrees) < 0.05, angle
    return scene, side


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("degrees", [1.0, 2.0, 3.0])
def test_runs_end_at_a_shallow_crease(mode, degrees):
    # Normals are joined only when equal: a crease of 1 to 3 degrees ends runs as a sharp one does
    # (shading across it changes slope, which a run's interpolation would smear).
    scene, side = shallow_roof(degrees)
    rows, cols, ids = ridge_pixels(scene, side)
    classes = adaptive_shading.render(scene, {"mode": mode, "span": "surface"})["sample_class"]
    assert (classes[rows, cols] == 1).all() and (classes[rows, cols + 1] == 1).all()


def faceted_heightfield(cells=24):
    """rolling_heightfield flat-shaded: each triangle's corners carry its face normal, so neighbouring
    facets meet at creases of a few degrees, and a quad's two triangles (coplanar only by chance) too."""
    tris, _ = procedural.rolling_heightfield(cells, extent=2.0)
    face = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]).astype(np.float64)
    face /= np.linalg.norm(face, axis=1, keepdims=True)
    face *= np.sign(face[:, 1:2])  # upwards
    normals = np.repeat(face[:, None].astype(np.float32), 3, axis=1)
    lights = [{"type": "point", "position": (1.0, 3.0, 2.0), "diffuse": (0.8, 0.8, 0.8), "specular": (0.6, 0.6, 0.6)},
              {"type": "sun", "direction": (-0.3, -1.0, -0.2), "diffuse": (0.3, 0.3, 0.4), "specular": (0.2, 0.2, 0.2)}]
    return {"triangles": tris, "normals": normals, "material": np.zeros(len(tris), np.int32), "lights": lights,
            "materials": [{"diffuse": (0.5, 0.6, 0.45), "specular": (0.4, 0.4, 0.4), "shininess": 20.0}],
            "camera": procedural.camera((0, 2.2, 3.6), (0, -0.2, 0), 160, 120, fov=50)}


def test_on_a_faceted_mesh_every_run_ends_at_every_crease():
    scene = faceted_heightfield()
    ids = adaptive_shading.render(scene, {"mode": "phong"})["triangle_id"]
    result = adaptive_shading.render(scene, {"mode": "adaptive_1d", "span": "surface"})
    classes = result["sample_class"]
    normals = scene["normals"][:, 0].astype(np.float64)
    a, b = ids[:, :-1], ids[:, 1:]
    both = (a >= 0) & (b >= 0) & (a != b)
    differ = np.zeros_like(both)
    differ[both] = np.any(normals[a[both]] != normals[b[both]], axis=1)
    rows, cols = np.nonzero(differ)
    angles = np.degrees(np.arccos(np.clip(np.sum(normals[a[differ]] * normals[b[differ]], axis=1), -1, 1)))
    assert len(rows) > 500 and np.median(angles) < 6.0  # many creases, most of them shallow
    assert (classes[rows, cols] == 1).all() and (classes[rows, cols + 1] == 1).all()
    # and the runs' interpolation never spans a facet: the image is within the threshold everywhere
    exact = adaptive_shading.render(scene, {"mode": "phong"})
    assert errors(result, exact)["max"] <= 0.085
