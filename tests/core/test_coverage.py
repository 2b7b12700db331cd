"""Coverage (SPEC 2): the top-left rule gives every pixel of a mesh to exactly one triangle, with no
cracks, also where triangles are clipped by the near plane, and depth picks the nearest surface."""

import numpy as np
import pytest

import adaptive_shading
from blend_scenes import procedural

NO_LIGHTS = {"mode": "phong", "local_lighting": False}


def scene_of(tris, normals, cam):
    return {"triangles": np.asarray(tris, np.float32), "normals": np.asarray(normals, np.float32),
            "material": np.zeros(len(tris), np.int32), "materials": [{}], "lights": [], "camera": cam}


def coverage_count(tris, normals, cam):
    """How many triangles, each rendered alone, cover each pixel."""
    count = np.zeros((cam["height"], cam["width"]), np.int32)
    for i in range(len(tris)):
        ids = adaptive_shading.render(scene_of(tris[i:i + 1], normals[i:i + 1], cam), NO_LIGHTS)["triangle_id"]
        count += ids >= 0
    return count


PLANAR_MESHES = {
    # A jittered grid seen at a slant in perspective.
    "jittered_perspective": (lambda: procedural.quad_grid((-2, -1.5, -3), (4, 0.5, -1), (0.3, 3, 0.5), 6, 5,
                                                          jitter=0.3, seed=3),
                             lambda: procedural.camera((0, 0, 2), (0, 0, -3), 96, 72)),
    # Vertices exactly on pixel centres and pixel corners: every tie of the fill rule occurs.
    "on_pixel_centres": (lambda: procedural.quad_grid((-16.5, -12.5, 0), (32, 0, 0), (0, 24, 0), 8, 6),
                         lambda: procedural.camera((0, 0, 5), (0, 0, 0), 48, 32, ortho_half_height=16)),
    "on_pixel_corners": (lambda: procedural.quad_grid((-16, -12, 0), (32, 0, 0), (0, 24, 0), 8, 6),
                         lambda: procedural.camera((0, 0, 5), (0, 0, 0), 48, 32, ortho_half_height=16)),
    # A floor reaching from behind the camera: its shared edges are clipped at the near plane.
    "clipped_by_near_plane": (lambda: procedural.quad_grid((-3, -1, 4), (6, 0, 0), (0, 0, -12), 5, 7, jitter=0.2),
                              lambda: procedural.camera((0, 0, 0), (0, -0.3, -1), 96, 72, fov=80, near=0.3)),
}


@pytest.mark.parametrize("name", sorted(PLANAR_MESHES))
def test_planar_mesh_pixels_belong_to_exactly_one_triangle(name):
    make_mesh, make_camera = PLANAR_MESHES[name]
    tris, normals = make_mesh()
    cam = make_camera()
    count = coverage_count(tris, normals, cam)
    whole = adaptive_shading.render(scene_of(tris, normals, cam), NO_LIGHTS)["triangle_id"] >= 0
    assert count.max() == 1, "a pixel is covered twice"
    assert np.array_equal(count == 1, whole)
    # No cracks: the mesh's outline is convex on screen, so its pixels form one solid run on every
    # row and every column.
    assert_solid(whole)
    assert whole.sum() > 0.2 * whole.size


def assert_solid(covered):
    for lines in (covered, covered.T):
        for line in lines:
            xs = np.flatnonzero(line)
            if len(xs):
                assert xs[-1] - xs[0] + 1 == len(xs), "a crack: an uncovered pixel between covered ones"


def test_closed_sphere_has_no_cracks_and_no_double_cover():
    tris, normals = procedural.uv_sphere(1.0, 16, 8)
    cam = procedural.camera((0, 0.5, 3), (0, 0, 0), 64, 64, fov=50)
    count = coverage_count(tris, normals, cam)
    ids = adaptive_shading.render(scene_of(tris, normals, cam), NO_LIGHTS)["triangle_id"]
    # Front faces of a closed convex mesh tile its silhouette exactly once; all faces at most twice.
    eye = np.array([0, 0.5, 3])
    front = np.einsum("tc,tc->t", np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]),
                      eye - tris.mean(axis=1)) > 0
    front_count = coverage_count(tris[front], normals[front], cam)
    covered = ids >= 0
    assert np.array_equal(front_count >= 1, covered)
    assert front_count.max() == 1
    assert (count[covered] >= 1).all() and count.max() <= 2
    assert front[ids[covered]].all(), "only front faces are visible on a closed convex mesh"
    assert_solid(covered)


def test_nearest_surface_wins_and_ties_go_to_the_lower_index():
    quad, n = procedural.quad_grid((-1, -1, -3), (2, 0, 0), (0, 2, 0), 1, 1)
    behind = quad + np.float32([0, 0, -1])
    cam = procedural.camera((0, 0, 0), (0, 0, -1), 32, 32, fov=60)
    both = np.concatenate([behind, quad])  # far one first: order must not matter
    ids = adaptive_shading.render(scene_of(both, np.concatenate([n, n]), cam), NO_LIGHTS)["triangle_id"]
    assert set(np.unique(ids[ids >= 0])) == {2, 3}
    same = np.concatenate([quad, quad])
    ids = adaptive_shading.render(scene_of(same, np.concatenate([n, n]), cam), NO_LIGHTS)["triangle_id"]
    assert set(np.unique(ids[ids >= 0])) == {0, 1}


@pytest.mark.parametrize("ulps", [-3, -1, 1, 3])
def test_faces_turned_away_win_wherever_they_are_nearer_even_by_an_ulp(ulps):
    # Faces turned away from the camera are merged after the others and skipped where everything
    # already there is nearer: a turned-away copy of a facing sheet, a few float steps in front of
    # it or behind it, must still win exactly where it is nearer.
    sheet, n = procedural.quad_grid((-1.5, -1.5, -3), (3, 0, 0), (0, 3, 0), 4, 4, jitter=0.2, seed=5)
    cam = procedural.camera((0, 0, 0), (0, 0, -1), 48, 48, fov=60)
    shift = np.float32(ulps) * np.spacing(np.float32(3.0))  # towards the camera for ulps > 0
    turned_away = (sheet + np.float32([0, 0, 1]) * shift)[:, ::-1]
    facing = np.einsum("tc,tc->t", np.cross(sheet[:, 1] - sheet[:, 0], sheet[:, 2] - sheet[:, 0]), -sheet.mean(axis=1))
    assert (facing > 0).all()
    for order in ("facing_first", "turned_away_first"):
        parts = [sheet, turned_away] if order == "facing_first" else [turned_away, sheet]
        ids = adaptive_shading.render(scene_of(np.concatenate(parts), np.concatenate([n, n]), cam), NO_LIGHTS)["triangle_id"]
        covered = ids >= 0
        assert covered.mean() > 0.5
        is_turned_away = (ids[covered] >= len(sheet)) == (order == "facing_first")
        assert is_turned_away.all() if ulps > 0 else not is_turned_away.any()


def test_triangle_behind_the_camera_is_not_drawn():
    quad, n = procedural.quad_grid((-1, -1, 3), (2, 0, 0), (0, 2, 0), 1, 1)
    cam = procedural.camera((0, 0, 0), (0, 0, -1), 32, 32, fov=60)
    ids = adaptive_shading.render(scene_of(quad, n, cam), NO_LIGHTS)["triangle_id"]
    assert (ids == -1).all()


@pytest.mark.parametrize("winding", ["ccw", "cw"])
def test_top_left_rule_on_a_pixel_aligned_square(winding):
    # Ortho, one world unit per pixel, pixel (row i, column j) centred at (j + 0.5, i + 0.5).
    # The square's edges run through pixel centres: its left and top edges own them, its right
    # and bottom edges do not.
    w = h = 16
    cam = procedural.camera((0, 0, 5), (0, 0, 0), w, h, ortho_half_height=h / 2)
    to_world = lambda px, py: (px - w / 2, h / 2 - py, 0.0)
    a, b, c, d = to_world(4.5, 4.5), to_world(8.5, 4.5), to_world(8.5, 8.5), to_world(4.5, 8.5)
    tris = [[a, d, c], [a, c, b]] if winding == "ccw" else [[a, c, d], [a, b, c]]
    normals = np.zeros((2, 3, 3))
    ids = adaptive_shading.render(scene_of(tris, normals, cam), NO_LIGHTS)["triangle_id"]
    expected = np.zeros((h, w), bool)
    expected[4:8, 4:8] = True
    assert np.array_equal(ids >= 0, expected)


@pytest.mark.parametrize("column", [5, 20, 41])
def test_a_vertex_half_a_subpixel_step_from_a_pixel_centre_snaps_away_from_it(column):
    """Screen positions snap to 1/256 pixel, rounding half away from zero as llround does. A vertical
    edge at a pixel column's centre plus half a step (a tie) snaps a whole step right of the centres,
    so they lie strictly left of it: outside the triangle to its right, inside the one to its left,
    whatever the top-left rule says of a centre on an edge. (Ties rounded down put the edge on the
    centres; the rule then drops them from one side.) Orthographic 64 x 64 over [-32, 32]^2: world x
    maps to pixel x + 32 exactly."""
    cam = procedural.camera((0, 0, 10), (0, 0, 0), 64, 64, ortho_half_height=32.0)
    x = -32.0 + column + 0.5 + 0.5 / 256  # exact in float32
    normal = [(0, 0, 1)] * 3
    right_of_edge = [[(x, -20, 0), (x + 10, 0, 0), (x, 20, 0)]]
    left_of_edge = [[(x, -20, 0), (x, 20, 0), (x - 10, 0, 0)]]
    for tris in (right_of_edge, left_of_edge):
        ids = adaptive_shading.render(scene_of(tris, [normal], cam), NO_LIGHTS)["triangle_id"]
        assert (ids >= 0).any()
        if tris is right_of_edge:
            assert not (ids[:, column] >= 0).any() and (ids[:, column + 1] >= 0).any()
        else:
            assert (ids[16:48, column] >= 0).all()
