"""Textures and corner colours (SPEC 12): the lighting is sampled and interpolated, the albedo is
read at every pixel. Per-pixel Phong against the NumPy reference, certify's guarantee with textures,
the texture never forcing a sample, bytes unchanged without the keys, and bad input by name."""

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import adaptive_shading
from blend_scenes import procedural
from . import reference
from .random_scenes import random_scene
from .scenes import assemble, sphere_scene, spot_quads_scene

EXAMPLES = int(os.environ.get("ASS_FUZZ_EXAMPLES", "300"))
FUZZ = settings(max_examples=max(30, EXAMPLES // 4), deadline=None, derandomize=EXAMPLES <= 300,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
FLOAT_SLACK = 1e-5


def checker(rows=8, columns=12, dark=(30, 40, 200), light=(230, 210, 70), alpha=False):
    """uint8 sRGB checkerboard, non-square; row 0 the top row."""
    cells = np.indices((rows, columns)).sum(0) % 2
    tex = np.where(cells[..., None] == 1, np.array(light), np.array(dark)).astype(np.uint8)
    if alpha:
        tex = np.concatenate([tex, np.full((rows, columns, 1), 17, np.uint8)], -1)
    return tex


def gradient(rows=7, columns=13):
    """float32 linear ramp: red along u, green along v (up)."""
    u = np.linspace(0, 1, columns, dtype=np.float32)[None, :].repeat(rows, 0)
    v = np.linspace(1, 0, rows, dtype=np.float32)[:, None].repeat(columns, 1)
    return np.stack([u, v, np.full_like(u, 0.4)], -1)


def textured(base, texture, interpolation="linear", extension="repeat", uv_scale=1.5, uv_offset=0.0,
             corner_color=False, material=0, seed=1):
    """`base` with planar uv from world x and y, the texture on material `material`'s diffuse."""
    s = dict(base)
    tris = np.asarray(s["triangles"], np.float64)
    s["uv"] = (tris[..., :2] * uv_scale + uv_offset).astype(np.float32)
    s["textures"] = [texture]
    mats = [dict(m) for m in s["materials"]]
    mats[material]["diffuse_texture"] = {"texture": 0, "interpolation": interpolation, "extension": extension}
    if corner_color:
        s["corner_color"] = np.random.default_rng(seed).uniform(0.2, 1.0, (len(tris), 3, 3)).astype(np.float32)
        mats[material]["use_corner_color"] = True
    s["materials"] = mats
    return s


_CASTS = {}


def compared(scene, result, key=None):
    """Per-pixel differences from the reference at robust pixels (interior, away from rounding). The
    ray cast of a scene's geometry is kept under `key` (the textures change only the shading)."""
    if key is None or key not in _CASTS:
        _CASTS[key] = reference.cast(scene)
    ids, bary = _CASTS[key]
    ref, stable = reference.shade(scene, ids, bary)
    mask = reference.interior_mask(ids) & stable & (result["triangle_id"] == ids)
    assert mask.sum() >= 0.3 * (ids >= 0).sum()
    return np.abs(result["image"] - ref).max(-1)[mask]


BASES = {"sphere": lambda: sphere_scene(320, 240), "spot_quads": spot_quads_scene}
TEXTURES = {"checker": checker, "checker_rgba": lambda: checker(alpha=True), "gradient": gradient}


@pytest.mark.parametrize("base", sorted(BASES))
@pytest.mark.parametrize("texture", sorted(TEXTURES))
@pytest.mark.parametrize("interpolation", ["linear", "closest"])
@pytest.mark.parametrize("extension", ["repeat", "extend", "clip"])
def test_phong_matches_the_reference_with_textures(base, texture, interpolation, extension):
    # uv offset so that part of every scene lies outside [0, 1]^2, where the extensions differ.
    scene = textured(BASES[base](), TEXTURES[texture](), interpolation, extension, uv_offset=0.4)
    result = adaptive_shading.render(scene, {"mode": "phong"})
    errors = compared(scene, result, base)
    if interpolation == "closest":
        # A texel boundary between the float32 and the float64 uv is a step: tolerate a sliver of those.
        assert np.mean(errors <= 2e-3) >= 0.995
    else:
        assert errors.max() <= 2e-3
    assert result["stats"]["texture_lookups"] > 0 or extension == "clip"


def test_corner_colours_and_a_texture_multiply():
    scene = textured(spot_quads_scene(), gradient(), corner_color=True)
    result = adaptive_shading.render(scene, {"mode": "phong"})
    assert compared(scene, result).max() <= 2e-3
    only_colours = dict(scene, uv=None, textures=[])
    only_colours["materials"] = [dict(m) for m in scene["materials"]]
    del only_colours["materials"][0]["diffuse_texture"]
    plain = adaptive_shading.render(only_colours, {"mode": "phong"})
    assert compared(only_colours, plain).max() <= 2e-3
    assert plain["stats"]["texture_lookups"] == 0


def test_a_texture_is_read_as_its_own_image_on_a_facing_quad():
    """Closest lookup of a 2 x 2 texture on a quad that fills uv [0, 1]^2: each quarter of the quad is
    one texel, the texel of row 0 at the top; bytes go through the sRGB EOTF."""
    quad = procedural.quad_grid((-1, -1, -3), (2, 0, 0), (0, 2, 0), 1, 1)
    cam = procedural.camera((0, 0, 0), (0, 0, -1), 64, 48, fov=60)
    scene = assemble([(*quad, 0)], [{"ambient": (0, 0, 0), "diffuse": (1, 1, 1)}], [{"type": "sun", "direction": (0, 0, -1)}],
                     cam, ambient=(0, 0, 0))
    scene["uv"] = ((np.asarray(scene["triangles"])[..., :2] + 1) / 2).astype(np.float32)
    tex = np.array([[[255, 0, 0], [0, 255, 0]], [[0, 0, 255], [128, 128, 128]]], np.uint8)
    scene["textures"] = [tex]
    scene["materials"][0]["diffuse_texture"] = {"texture": 0, "interpolation": "closest"}
    image = adaptive_shading.render(scene, {"mode": "adaptive_1d"})["image"]
    ids = adaptive_shading.render(scene, {"mode": "phong"})["triangle_id"]
    rows, columns = np.nonzero(ids >= 0)
    top, left = rows.min() + 2, columns.min() + 2
    bottom, right = rows.max() - 2, columns.max() - 2
    grey = ((128 / 255 + 0.055) / 1.055) ** 2.4
    np.testing.assert_allclose(image[top, left], (1, 0, 0), atol=1e-6)
    np.testing.assert_allclose(image[top, right], (0, 1, 0), atol=1e-6)
    np.testing.assert_allclose(image[bottom, left], (0, 0, 1), atol=1e-6)
    np.testing.assert_allclose(image[bottom, right], (grey, grey, grey), atol=1e-6)


def test_bytes_and_floats_of_one_texture_agree():
    tex8 = checker()
    c = tex8.astype(np.float64) / 255
    linear = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4).astype(np.float32)
    a = adaptive_shading.render(textured(sphere_scene(), tex8), {"mode": "adaptive_1d"})
    b = adaptive_shading.render(textured(sphere_scene(), linear), {"mode": "adaptive_1d"})
    assert np.abs(a["image"] - b["image"]).max() <= 1e-6
    double = adaptive_shading.render(textured(sphere_scene(), linear.astype(np.float64)), {"mode": "adaptive_1d"})
    assert np.array_equal(double["image"], b["image"])


MODES = [(mode, span, on) for mode in ("adaptive_1d", "adaptive_2d") for span in ("triangle", "surface")
         for on in ("final", "per_light")]


@pytest.mark.parametrize("mode,span,threshold_on", MODES)
@pytest.mark.parametrize("threshold", [0.085, 4 / 255])
def test_certified_textured_pixels_stay_within_the_threshold(mode, span, threshold_on, threshold):
    for base in (sphere_scene(), spot_quads_scene()):
        scene = textured(base, checker(), corner_color=True)
        exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
        result = adaptive_shading.render(scene, {"mode": mode, "span": span, "threshold_on": threshold_on,
                                                 "threshold": threshold, "certify": True, "local_lighting": False})
        covered = exact["triangle_id"] >= 0
        assert np.abs(result["image"] - exact["image"]).max(-1)[covered].max() <= threshold + FLOAT_SLACK


@FUZZ
@given(seed=st.integers(0, 2 ** 32 - 1), size=st.sampled_from([(24, 18), (40, 30), (33, 47)]),
       mode=st.sampled_from(["adaptive_1d", "adaptive_2d"]), span=st.sampled_from(["triangle", "surface"]),
       threshold_on=st.sampled_from(["final", "per_light"]), threshold=st.sampled_from([0.085, 4 / 255]),
       texture=st.sampled_from(sorted(TEXTURES)), interpolation=st.sampled_from(["linear", "closest"]),
       extension=st.sampled_from(["repeat", "extend", "clip"]), corner_color=st.booleans(),
       budget=st.sampled_from([None, None, 3.0]), uv_scale=st.sampled_from([0.3, 2.0, 9.0]))
def test_certify_holds_on_random_textured_scenes(seed, size, mode, span, threshold_on, threshold, texture,
                                                 interpolation, extension, corner_color, budget, uv_scale):
    base = random_scene(seed, *size)
    assume(len(base["triangles"]) > 0 and len(base["materials"]) > 0)
    scene = textured(base, TEXTURES[texture](), interpolation, extension, uv_scale=uv_scale, corner_color=corner_color,
                     seed=seed)
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    covered = exact["triangle_id"] >= 0
    assume(covered.any())
    result = adaptive_shading.render(scene, {"mode": mode, "span": span, "threshold_on": threshold_on, "threshold": threshold,
                                             "certify": True, "local_lighting": False, "budget": budget})
    bound = result["stats"]["threshold"] + FLOAT_SLACK
    assert np.abs(result["image"] - exact["image"]).max(-1)[covered].max() <= bound


@pytest.mark.parametrize("mode", ["adaptive_1d", "adaptive_2d"])
@pytest.mark.parametrize("certify", [False, True])
def test_the_texture_never_forces_a_sample(mode, certify):
    """spot_quads clamps nowhere: with or without a high-frequency checker (or with a different one),
    the same samples are taken."""
    base = spot_quads_scene()
    settings = {"mode": mode, "certify": certify}
    plain = adaptive_shading.render(base, settings)
    assert plain["image"].max() < 1.0
    fine = adaptive_shading.render(textured(base, checker(64, 96), uv_scale=7.0), settings)
    coarse = adaptive_shading.render(textured(base, gradient(), uv_scale=0.5), settings)
    for r in (fine, coarse):
        assert r["stats"]["light_evaluations"] == plain["stats"]["light_evaluations"]
        assert np.array_equal(r["sample_class"], plain["sample_class"])
    assert fine["stats"]["texture_lookups"] > 0


def test_without_the_keys_nothing_changes():
    """Empty textures and untextured materials: the frame is the untextured one, byte for byte."""
    base = sphere_scene()
    for settings in ({"mode": "adaptive_1d"}, {"mode": "adaptive_2d", "certify": True}, {"mode": "phong"}):
        a = adaptive_shading.render(base, settings)
        b = adaptive_shading.render(dict(base, textures=[], corner_color=np.ones((len(base["triangles"]), 3, 3), np.float32)),
                                    settings)
        for key in ("image", "sample_class", "triangle_id"):
            assert np.array_equal(a[key], b[key])
        assert a["stats"]["light_evaluations"] == b["stats"]["light_evaluations"]
        assert b["stats"]["texture_lookups"] == 0


@pytest.mark.parametrize("threads", [1, 2])
def test_textured_frames_are_the_same_bytes_for_any_thread_count(threads):
    scene = textured(sphere_scene(), checker(), corner_color=True)
    for settings in ({"mode": "adaptive_1d", "certify": True}, {"mode": "adaptive_2d", "threshold_on": "per_light"}):
        one = adaptive_shading.render(scene, dict(settings, threads=1))
        many = adaptive_shading.render(scene, dict(settings, threads=threads))
        assert np.array_equal(one["image"], many["image"])
        assert one["stats"]["texture_lookups"] == many["stats"]["texture_lookups"]


def bad(scene, field):
    with pytest.raises(ValueError, match=field.replace("[", r"\[").replace("]", r"\]")):
        adaptive_shading.render(scene, {"mode": "adaptive_1d"})


def test_bad_texture_input_is_refused_by_name():
    good = textured(sphere_scene(), checker(), corner_color=True)
    adaptive_shading.render(good, {"mode": "adaptive_1d"})
    mats = [dict(m) for m in good["materials"]]
    mats[0]["diffuse_texture"] = {"texture": 3}
    bad(dict(good, materials=mats), "scene.materials[0].diffuse_texture.texture")
    bad(dict(good, textures=[checker().astype(np.int16)]), "scene.textures[0]")
    bad(dict(good, textures=[checker()[..., :2]]), "scene.textures[0]")
    bad(dict(good, textures=[np.zeros((4, 4), np.uint8)]), "scene.textures[0]")
    nan = gradient()
    nan[2, 3, 1] = np.nan
    bad(dict(good, textures=[nan]), "scene.textures[0]")
    untextured = sphere_scene()
    bad(dict(untextured, uv=good["uv"]), "scene.uv")
    bad(dict(good, uv=None), "scene.uv")
    bad(dict(good, uv=good["uv"][:, :, :1]), "scene.uv")
    nan_uv = good["uv"].copy()
    nan_uv[5, 1, 0] = np.inf
    bad(dict(good, uv=nan_uv), "scene.uv")
    bad(dict(good, corner_color=good["corner_color"][:, :2]), "scene.corner_color")
    bad(dict(good, corner_color=None), "scene.materials[0].use_corner_color")
    mats = [dict(m) for m in good["materials"]]
    mats[0]["diffuse_texture"] = {"texture": 0, "extension": "mirror"}
    bad(dict(good, materials=mats), "scene.materials[0].diffuse_texture.extension")
    mats[0]["diffuse_texture"] = {"texture": 0, "interpolation": "cubic"}
    bad(dict(good, materials=mats), "scene.materials[0].diffuse_texture.interpolation")


def big_texture(rows=520, columns=509, channels=3, floats=False):
    """Random texels, more than the core copies into RGBA floats (2^18 texels): the vector albedo
    gathers them texel by texel instead."""
    rng = np.random.default_rng(7)
    if floats:
        return rng.uniform(0, 1, (rows, columns, channels)).astype(np.float32)
    return rng.integers(0, 256, (rows, columns, channels), dtype=np.uint8)


TEXTURES_BY_PATH = {"checker": checker, "checker_rgba": lambda: checker(alpha=True), "gradient": gradient,
                    "big_bytes": big_texture, "big_floats": lambda: big_texture(floats=True),
                    "big_bytes_rgba": lambda: big_texture(channels=4)}


@pytest.mark.parametrize("texture", sorted(TEXTURES_BY_PATH))
@pytest.mark.parametrize("interpolation", ["linear", "closest"])
def test_textured_frames_are_the_same_bytes_on_every_instruction_set(texture, interpolation):
    supported = adaptive_shading.instruction_sets()
    if len(supported) < 2:
        pytest.skip("this CPU has no vector instruction set to compare")
    for extension in ("repeat", "extend", "clip"):
        # uv past [0, 1]^2 on both sides: repeat wraps, and reads the texels beyond the last row and column.
        scene = textured(sphere_scene(200, 150), TEXTURES_BY_PATH[texture](), interpolation, extension, uv_scale=2.3,
                         uv_offset=-0.6, corner_color=True)
        for settings in ({"mode": "phong"}, {"mode": "adaptive_1d", "span": "surface"}, {"mode": "adaptive_2d"}):
            baseline = adaptive_shading.render(scene, dict(settings, instruction_set="baseline"))
            assert baseline["stats"]["texture_lookups"] > 0
            for isa in supported[1:]:
                other = adaptive_shading.render(scene, dict(settings, instruction_set=isa))
                for key in ("image", "sample_class", "triangle_id"):
                    assert np.array_equal(baseline[key], other[key]), (extension, settings, isa, key)
                assert other["stats"]["texture_lookups"] == baseline["stats"]["texture_lookups"]
