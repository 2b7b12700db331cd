"""certified_range: SPEC 4.1's bound on its own, checked against the float64 reference shading at many
points of the patch it covers: it must hold everywhere (soundness), and on smooth patches it must be
close to the true range (the tighter it is, the fewer samples certification adds)."""

import numpy as np
import pytest

import adaptive_shading
from blend_scenes import procedural
from . import reference


def patch_scene(rng, spread_degrees, light_distance, orthographic=False):
    """One triangle about 1 unit across, its corner normals up to `spread_degrees` from its face
    normal, under a point light, a spot and a sun at random places."""
    corners = np.array([[-0.5, -0.4, 0.0], [0.6, -0.3, 0.1], [0.0, 0.5, -0.1]]) + rng.normal(0, 0.08, (3, 3))
    face = np.cross(corners[1] - corners[0], corners[2] - corners[0])
    face /= np.linalg.norm(face)
    normals = []
    for _ in range(3):
        tilt = rng.normal(0, 1, 3)
        tilt -= tilt.dot(face) * face
        tilt /= np.linalg.norm(tilt)
        angle = np.radians(rng.uniform(0, spread_degrees))
        normals.append(np.cos(angle) * face + np.sin(angle) * tilt)

    def towards(distance):
        d = rng.normal(0, 1, 3)
        d = d / np.linalg.norm(d) + 1.2 * face  # mostly in front, sometimes grazing or behind
        return distance * d / np.linalg.norm(d)

    lights = [{"type": "point", "position": tuple(towards(light_distance)), "diffuse": (0.8, 0.6, 0.5),
               "specular": (0.9, 0.8, 0.7), "attenuation": (1.0, 0.1, 0.05)},
              {"type": "sun", "direction": tuple(-towards(1.0)), "diffuse": (0.3, 0.4, 0.6), "specular": (0.5, 0.5, 0.5)}]
    spot_at = towards(light_distance)
    lights.append({"type": "spot", "position": tuple(spot_at), "direction": tuple(-spot_at + rng.normal(0, 0.2, 3)),
                   "spot_cutoff": float(rng.uniform(10, 60)), "spot_exponent": float(rng.uniform(0, 8)),
                   "diffuse": (0.5, 0.7, 0.3), "specular": (0.6, 0.7, 0.4), "attenuation": (1.0, 0.0, 0.02)})
    material = {"ambient": (0.1, 0.1, 0.1), "diffuse": tuple(rng.uniform(0.2, 0.7, 3)),
                "specular": tuple(rng.uniform(0.2, 0.9, 3)), "shininess": float(rng.choice([1.0, 8.0, 40.0, 150.0]))}
    eye = towards(4.0)
    camera = procedural.camera(tuple(eye), (0, 0, 0), 64, 48, fov=40, ortho_half_height=1.0 if orthographic else None)
    return {"triangles": corners[None].astype(np.float32), "normals": np.array(normals)[None].astype(np.float32),
            "material": np.zeros(1, np.int32), "materials": [material], "lights": lights,
            "ambient": (0.05, 0.05, 0.05), "camera": camera}


def shaded(scene, barycentrics):
    """The reference colour (float64) at barycentric points of triangle 0."""
    image, _ = reference.shade(scene, np.zeros((1, len(barycentrics)), np.int64), barycentrics[None])
    return image[0]


def assert_within(values, bound, channel=0):
    """Every reference value inside the bound's channel (1e-9: the float32 base colour the renderer
    computes, against the reference's float64 one)."""
    assert (values >= bound["low"][channel] - 1e-9).all() and (values <= bound["high"][channel] + 1e-9).all()


def points_in(hull, rng, count=3000):
    """Points of the convex hull of barycentric points: random blends near its rim and inside it, the
    hull's points and midpoints."""
    weights = np.concatenate([rng.dirichlet(np.full(len(hull), 0.3), count // 2),
                              rng.dirichlet(np.full(len(hull), 3.0), count // 2)])
    middles = [(a + b) / 2 for i, a in enumerate(hull) for b in hull[i + 1:]]
    return np.concatenate([weights @ hull, hull, np.array(middles).reshape(-1, 3)])


def hulls(rng):
    """The whole triangle, a random sub-triangle, a random segment and a single point."""
    inner = rng.dirichlet(np.ones(3), 3)
    return [np.eye(3), inner, inner[:2], inner[:1]]


@pytest.mark.parametrize("orthographic", [False, True])
@pytest.mark.parametrize("seed", range(40))
def test_the_bound_holds_at_every_point_of_the_patch(seed, orthographic):
    rng = np.random.default_rng(seed)
    scene = patch_scene(rng, spread_degrees=rng.choice([2.0, 15.0, 45.0]), light_distance=rng.choice([0.8, 2.0, 10.0]),
                        orthographic=orthographic)
    settings = {"local_lighting": False}
    for hull in hulls(rng):
        bound = adaptive_shading.certified_range(scene, settings, 0, hull)
        values = shaded(scene, points_in(hull, rng))
        assert_within(values, bound)


@pytest.mark.parametrize("spread", [20.0, 45.0])
@pytest.mark.parametrize("seed", range(10))
def test_the_bound_holds_where_the_light_peaks_inside_the_patch(seed, spread):
    # The sun along the patch's mean normal, the eye along its mirror direction: N.L and M.L reach
    # their largest values inside the triangle, beyond any of its corners' (normalised blends of the
    # corner normals bulge outwards), so the bound must allow for the blends' length.
    rng = np.random.default_rng(500 + seed)
    scene = patch_scene(rng, spread_degrees=spread, light_distance=2.0)
    normals = scene["normals"][0].astype(float)
    mean = normals.sum(axis=0) / np.linalg.norm(normals.sum(axis=0))
    scene["lights"] = [{"type": "sun", "direction": tuple(-mean), "diffuse": (0.7, 0.7, 0.7), "specular": (0.8, 0.8, 0.8)}]
    scene["materials"] = [dict(scene["materials"][0], shininess=float(rng.choice([1.0, 30.0])))]
    scene["camera"] = procedural.camera(tuple(4.0 * mean), (0, 0, 0), 64, 48, fov=40)
    for hull in [np.eye(3), rng.dirichlet(np.ones(3), 3)]:
        bound = adaptive_shading.certified_range(scene, {"local_lighting": False}, 0, hull)
        values = shaded(scene, points_in(hull, rng))
        assert_within(values, bound)


@pytest.mark.parametrize("seed", range(12))
def test_per_light_bounds_hold_for_each_light(seed):
    rng = np.random.default_rng(1000 + seed)
    scene = patch_scene(rng, spread_degrees=20.0, light_distance=rng.choice([0.8, 3.0]))
    hull = rng.dirichlet(np.ones(3), 3)
    bound = adaptive_shading.certified_range(scene, {"local_lighting": False, "threshold_on": "per_light"}, 0, hull)
    assert bound["low"].shape == (len(scene["lights"]), 3)
    points = points_in(hull, rng)
    for index, light in enumerate(scene["lights"]):
        # The light's own contribution: the colour of a scene with it alone and nothing else.
        alone = dict(scene, lights=[light], ambient=(0.0, 0.0, 0.0))
        values = shaded(alone, points)
        assert_within(values, bound, index)


def test_on_smooth_patches_the_bound_is_close_to_the_true_range():
    # Normals 2 to 6 degrees apart, lights a few patch sizes away: the bound's width, summed over many
    # patches, about twice the widths the reference shows (2.0 when written; cones of N, V, L and M
    # alone gave 3.1, and 1.8 for the diffuse part where pairs of points give 1.03).
    rng = np.random.default_rng(7)
    bound_width = true_width = 0.0
    for _ in range(60):
        scene = patch_scene(rng, spread_degrees=rng.uniform(2, 6), light_distance=rng.uniform(4, 8))
        scene["triangles"] = scene["triangles"] * np.float32(0.25)  # a smaller patch: about 1/4 unit
        hull = np.eye(3)
        bound = adaptive_shading.certified_range(scene, {"local_lighting": False}, 0, hull)
        values = shaded(scene, points_in(hull, rng))
        bound_width += float((bound["high"][0] - bound["low"][0]).max())
        true_width += float((values.max(axis=0) - values.min(axis=0)).max())
    assert true_width > 0.5  # the patches vary: something to bound
    assert bound_width <= 2.25 * true_width


def test_bad_input_names_the_field():
    rng = np.random.default_rng(0)
    scene = patch_scene(rng, 10.0, 2.0)
    for triangle, points, field in [(1, np.eye(3), "triangle"), (-1, np.eye(3), "triangle"),
                                    (0, np.zeros((0, 3)), "barycentrics"), (0, np.full((9, 3), 1 / 3), "barycentrics"),
                                    (0, [[0.5, 0.6, 0.0]], "barycentrics[0]"), (0, [[np.nan, 0.5, 0.5]], "barycentrics[0]"),
                                    (0, [[1.0, 0.0]], "barycentrics")]:
        with pytest.raises(ValueError, match=field.replace("[", r"\[").replace("]", r"\]")):
            adaptive_shading.certified_range(scene, {}, triangle, points)
    with pytest.raises(ValueError, match="threshold_on"):
        adaptive_shading.certified_range(scene, {"threshold_on": "sideways"}, 0, np.eye(3))


def test_every_instruction_set_gives_the_same_bound():
    rng = np.random.default_rng(3)
    for _ in range(10):
        scene = patch_scene(rng, spread_degrees=20.0, light_distance=1.5)
        hull = rng.dirichlet(np.ones(3), int(rng.integers(1, 4)))
        bounds = [adaptive_shading.certified_range(scene, {"instruction_set": name, "threshold_on": "per_light"}, 0, hull)
                  for name in adaptive_shading.instruction_sets()]
        for other in bounds[1:]:
            assert np.array_equal(other["low"], bounds[0]["low"]) and np.array_equal(other["high"], bounds[0]["high"])


def assert_float32_pixels_within_the_bound(scene, width, least_pixels):
    """The renderer's own float32 pixels of triangle 0 (phong) inside the bound over the whole
    triangle, which is at most `width` wide relative to its high end (tight: rounding matters)."""
    settings = {"local_lighting": False}
    bound = adaptive_shading.certified_range(scene, settings, 0, np.eye(3))
    low, high = bound["low"][0], bound["high"][0]
    assert ((high - low) <= width * high).all(), "the bound should be tight here"
    rendered = adaptive_shading.render(scene, {**settings, "mode": "phong"})
    pixels = rendered["image"][rendered["triangle_id"] == 0]
    assert len(pixels) > least_pixels
    assert (pixels >= low).all() and (pixels <= high).all()


@pytest.mark.parametrize("seed", range(30))
def test_the_bound_holds_the_float32_render_where_rounding_is_all_that_varies(seed):
    # A flat triangle, a sun and an orthographic eye: N, L and V are the same everywhere, so the exact
    # range is a single colour and the bound is only as wide as its float32 padding. The renderer's
    # float32 pixels (phong, the same lighting code as any sample) differ from the exact colour by
    # rounding alone; with no padding at all they would fall outside the bound.
    rng = np.random.default_rng(2000 + seed)
    corners = np.array([[-0.8, -0.7, 0.0], [0.9, -0.6, 0.0], [0.0, 0.9, 0.0]]) + rng.normal(0, 0.05, (3, 3))
    face = np.cross(corners[1] - corners[0], corners[2] - corners[0])
    face /= np.linalg.norm(face)
    towards_light = rng.normal(0, 1, 3)
    towards_light = towards_light / np.linalg.norm(towards_light) + 1.5 * face
    towards_light /= np.linalg.norm(towards_light)
    scene = {"triangles": corners[None].astype(np.float32), "normals": np.repeat(face[None, None], 3, 1).astype(np.float32),
             "material": np.zeros(1, np.int32), "ambient": (0.05, 0.05, 0.05),
             "materials": [{"ambient": (0.1, 0.1, 0.1), "diffuse": tuple(rng.uniform(0.2, 0.7, 3)),
                            "specular": tuple(rng.uniform(0.2, 0.9, 3)), "shininess": float(rng.choice([1.0, 8.0, 40.0]))}],
             "lights": [{"type": "sun", "direction": tuple(-towards_light), "diffuse": tuple(rng.uniform(0.3, 0.9, 3)),
                         "specular": tuple(rng.uniform(0.3, 0.9, 3))}],
             "camera": procedural.camera(tuple(3.0 * face + rng.normal(0, 0.3, 3)), (0, 0, 0), 48, 48, fov=40,
                                         ortho_half_height=1.2)}
    assert_float32_pixels_within_the_bound(scene, width=1e-3, least_pixels=300)


@pytest.mark.parametrize("seed", range(20))
def test_the_bound_holds_float32_sums_of_many_lights(seed):
    # Ambient terms alone, from many suns: no direction enters, so the bound is the exact sum but for
    # its float32 padding, and the renderer's float32 sum of a dozen terms differs from the exact one
    # by a few roundings. Without the padding on the sums the pixels fall outside.
    rng = np.random.default_rng(3000 + seed)
    scene = patch_scene(rng, spread_degrees=10.0, light_distance=2.0)
    scene["materials"] = [{"ambient": tuple(rng.uniform(0.01, 0.2, 3)), "diffuse": (0.0, 0.0, 0.0),
                           "specular": (0.0, 0.0, 0.0), "shininess": 1.0}]
    scene["ambient"] = tuple(rng.uniform(0.0, 0.1, 3))
    scene["lights"] = [{"type": "sun", "direction": tuple(rng.normal(0, 1, 3)), "ambient": tuple(rng.uniform(0.01, 0.4, 3)),
                        "diffuse": (0.0, 0.0, 0.0), "specular": (0.0, 0.0, 0.0)} for _ in range(12)]
    assert_float32_pixels_within_the_bound(scene, width=1e-5, least_pixels=20)
