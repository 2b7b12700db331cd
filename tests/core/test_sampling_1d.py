"""The 1D rule of SPEC 4: classes, sample values and interpolation against a rebuild from the exact image,
and hand-made ramps and steps whose sample positions are predicted by hand."""

import numpy as np
import pytest

import adaptive_shading
from blend_scenes import procedural
from . import rule_1d
from .scenes import random_triangles_scene, sphere_scene, spot_quads_scene

SCENES = {"sphere": sphere_scene, "spot_quads": spot_quads_scene, "random": random_triangles_scene}


def exact_and_adaptive(scene, **settings):
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    adaptive = adaptive_shading.render(scene, {"mode": "adaptive_1d", "local_lighting": False, **settings})
    assert np.array_equal(exact["triangle_id"], adaptive["triangle_id"])
    return exact, adaptive


@pytest.mark.parametrize("name", sorted(SCENES))
@pytest.mark.parametrize("distance,threshold,levels", [(16, 0.085, None), (8, 0.02, None), (12, 0.05, None),
                                                       (16, 0.01, 2), (4, 0.0, None), (1, 0.1, None)])
def test_final_mode_equals_rule_rebuilt_from_exact_image(name, distance, threshold, levels):
    scene = SCENES[name]()
    exact, adaptive = exact_and_adaptive(scene, sample_distance=distance, threshold=threshold,
                                         max_subdivisions=levels)
    ids = exact["triangle_id"]
    classes, computed = rule_1d.rebuild_final(exact["image"], ids, distance, threshold, levels)
    assert np.array_equal(adaptive["sample_class"], classes)
    # Samples are lit exactly like per-pixel Phong, to the bit...
    assert np.array_equal(adaptive["image"][computed], exact["image"][computed])
    # ...and every other pixel is the linear interpolation of the samples around it.
    expected = rule_1d.interpolate_rows(exact["image"], computed, ids)
    assert np.array_equal(adaptive["image"], expected)


def dim_and_without_global_terms(scene):
    # No emission or global ambient, and lights dim enough that no single light clamps.
    scene = dict(scene, ambient=(0, 0, 0))
    scene["materials"] = [dict(m, emission=(0, 0, 0)) for m in scene["materials"]]
    dim = lambda c: tuple(0.4 * v for v in c)
    scene["lights"] = [dict(l, **{k: dim(l.get(k, (1, 1, 1) if k != "ambient" else (0, 0, 0)))
                                  for k in ("ambient", "diffuse", "specular")}) for l in scene["lights"]]
    return scene


@pytest.mark.parametrize("name", sorted(SCENES))
def test_per_light_mode_keeps_a_sample_set_per_light(name):
    scene = dim_and_without_global_terms(SCENES[name]())
    distance, threshold = 16, 0.03
    lights = scene["lights"]
    singles = []
    for light in lights:
        single = adaptive_shading.render(dict(scene, lights=[light]), {"mode": "phong", "local_lighting": False})
        singles.append(single["image"])
    contributions = np.stack(singles)
    assert contributions.max() < 1.0, "the test needs unclamped single-light images"
    result = adaptive_shading.render(scene, {"mode": "adaptive_1d", "threshold_on": "per_light", "local_lighting": False,
                                             "sample_distance": distance, "threshold": threshold})
    ids = result["triangle_id"]
    classes, computed = rule_1d.rebuild_per_light(contributions, ids, distance, threshold)
    assert np.array_equal(result["sample_class"], classes)

    stats = result["stats"]
    base = ((classes == rule_1d.EDGE) | (classes == rule_1d.REGULAR)).sum()
    per_light = computed.reshape(len(lights), -1).sum(axis=1)
    assert stats["light_evaluations_per_light"] == per_light.tolist()
    assert stats["adaptive_light_samples"] == int(per_light.sum() - base * len(lights))
    assert stats["light_evaluations"] == int(per_light.sum())
    assert stats["adaptive_samples"] == int((classes == rule_1d.ADAPTIVE).sum())
    assert stats["adaptive_light_samples"] >= stats["adaptive_samples"]

    # Interpolated per light, then summed and clamped.
    total = np.zeros_like(result["image"])
    for l in range(len(lights)):
        total = total + rule_1d.interpolate_rows(contributions[l], computed[l], ids)
    assert np.array_equal(result["image"], np.clip(total, 0, 1))


# ---- hand-made scenes: an orthographic camera where one world unit is one pixel, looking at
# z = 0, and one large triangle whose left edge runs between pixels 15 and 16 on every row.

WIDTH, HEIGHT = 161, 8


def strip_scene(normal_at, lights, material=None):
    """A triangle covering columns 16..WIDTH-1 (16..160) of every row; normal_at(px) gives the (unnormalised)
    corner normal for a corner at pixel x, so normals are affine in x."""
    left = 15.75 - WIDTH / 2
    far = 20000.0
    tris = np.array([[[left, -1000, 0], [far, 0, 0], [left, 1000, 0]]], np.float32)
    px = lambda x: x + WIDTH / 2
    normals = np.array([[normal_at(px(left)), normal_at(px(far)), normal_at(px(left))]], np.float32)
    cam = procedural.camera((0, 0, 10), (0, 0, 0), WIDTH, HEIGHT, ortho_half_height=HEIGHT / 2)
    return {"triangles": tris, "normals": normals, "material": np.zeros(1, np.int32),
            "materials": [material or {"ambient": (0, 0, 0), "diffuse": (1, 1, 1), "specular": (0, 0, 0)}],
            "lights": lights, "camera": cam, "ambient": (0, 0, 0)}


def columns_of(classes, code):
    return [sorted(np.flatnonzero(row == code).tolist()) for row in classes]


def ramp_scene():
    # N(px) = (u(px), 0, 1) with u running from -0.2 to 0.2 over the run; a sun from (1, 0, 1).
    u = lambda x: -0.2 + 0.4 * (x - 16) / (WIDTH - 1 - 16)
    return strip_scene(lambda x: (u(x), 0.0, 1.0), [{"type": "sun", "direction": (-1, 0, -1), "specular": (0, 0, 0)}])


def test_ramp_runs_are_where_predicted():
    scene = ramp_scene()
    exact = adaptive_shading.render(scene, {"mode": "phong"})
    assert (exact["triangle_id"][:, 16:] == 0).all() and (exact["triangle_id"][:, :16] == -1).all()
    row = exact["image"][0, 16:, 0].astype(np.float64)
    slope = np.diff(row)
    assert (slope > 0).all()
    s_min, s_max = slope.min(), slope.max()
    assert s_max < 2 * s_min  # near-linear, so a gap's difference is about slope x gap

    # Gentle: no gap of 16 differs by more than the threshold: only edge and regular samples.
    gentle = adaptive_shading.render(scene, {"sample_distance": 16, "threshold": 16 * s_max * 1.01})
    assert columns_of(gentle["sample_class"], 1) == [[16, WIDTH - 1]] * HEIGHT
    assert columns_of(gentle["sample_class"], 2) == [list(range(32, WIDTH - 1, 16))] * HEIGHT
    assert gentle["stats"]["adaptive_samples"] == 0

    # Steep: gaps of 8 still differ by more than t, gaps of 4 do not, so every gap of 16 ends up
    # sampled every 4 pixels.
    t = float((4 * s_max + 8 * s_min) / 2)
    assert 8 * s_min > t >= 4 * s_max
    steep = adaptive_shading.render(scene, {"sample_distance": 16, "threshold": t})
    predicted = [x for x in range(20, WIDTH - 1, 4) if x % 16]
    assert columns_of(steep["sample_class"], 3) == [predicted] * HEIGHT


def step_scene():
    # A far spot light straight above x = 300 whose disc of light on z = 0 reaches left to x = 70.5:
    # columns up to 70 are dark, 71 and beyond lit.
    height, radius = 1000.0, 300 - 70.5
    cutoff = float(np.degrees(np.arctan(radius / height)))
    centre = 300 - WIDTH / 2
    spot = {"type": "spot", "position": (centre, 0, height), "direction": (0, 0, -1), "spot_cutoff": cutoff,
            "spot_exponent": 0.0, "specular": (0, 0, 0)}
    return strip_scene(lambda x: (0.0, 0.0, 1.0), [spot],
                       {"ambient": (0, 0, 0), "diffuse": (0.8, 0.8, 0.8), "specular": (0, 0, 0),
                        "emission": (0.1, 0.1, 0.1)})


@pytest.mark.parametrize("levels,predicted", [(None, [68, 70, 71, 72]), (2, [68, 72]), (1, [72]), (0, [])])
def test_step_is_found_by_bisection(levels, predicted):
    scene = step_scene()
    exact = adaptive_shading.render(scene, {"mode": "phong"})
    lit = exact["image"][:, :, 0] > 0.5
    assert (~lit[:, :71]).all() and lit[:, 71:].all(), "the step should lie between columns 70 and 71"
    result = adaptive_shading.render(scene, {"sample_distance": 16, "threshold": 0.085, "max_subdivisions": levels})
    assert columns_of(result["sample_class"], 3) == [predicted] * HEIGHT
    if levels is None:
        # Sampled down to neighbouring pixels, the step stays sharp: 70 dark, 71 lit, exactly.
        assert np.array_equal(result["image"][:, 68:73], exact["image"][:, 68:73])


@pytest.mark.parametrize("mode", ["adaptive_1d", "adaptive_2d"])
def test_per_light_interpolation_survives_overflowing_contributions(mode):
    """A light with attenuation near 1e30 overflows float32 to inf; the final colour there is white, and
    per-light interpolation must not turn inf - inf into NaN (which shows as black)."""
    from .scenes import sphere_scene
    scene = sphere_scene()
    blinding = {"type": "point", "position": (0.0, 3.0, 3.0), "diffuse": (1e9, 1e9, 1e9), "specular": (0, 0, 0),
                "attenuation": (1e-30, 0.0, 0.0)}
    scene["lights"] = scene["lights"][:1] + [blinding]
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    result = adaptive_shading.render(scene, {"mode": mode, "threshold_on": "per_light", "local_lighting": False})
    white = (exact["image"] == 1.0).all(axis=-1)
    interpolated = white & (result["sample_class"] == 4)
    assert white.sum() > 1000 and interpolated.sum() > 500
    assert np.isfinite(result["image"]).all()
    assert (result["image"][white] == 1.0).all()
