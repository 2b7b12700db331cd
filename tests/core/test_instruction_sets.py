"""settings['instruction_set']: each vector path the CPU offers renders the same bytes as the
baseline x86-64 one, and a set it lacks (or an unknown name) is refused with the setting's name."""

import numpy as np
import pytest

import adaptive_shading as core

from .builds_cases import cases
from .scenes import near_plane_scene, orthographic_scene, random_triangles_scene


def outputs(result):
    return [result[k].tobytes() for k in ("image", "sample_class", "triangle_id")]


def test_every_supported_instruction_set_gives_the_baseline_bytes():
    supported = core.instruction_sets()
    assert supported[0] == "baseline" and set(supported) <= {"baseline", "avx2", "avx512"}
    probe = core.render(next(cases())[1], {"instruction_set": "auto"})["stats"]["instruction_set"]
    assert probe == supported[-1]
    compared = {isa: 0 for isa in supported[1:]}
    for name, scene, settings in cases():
        baseline = core.render(scene, {**settings, "instruction_set": "baseline"})
        assert baseline["stats"]["instruction_set"] == "baseline"
        for isa in ["auto"] + supported[1:]:
            other = core.render(scene, {**settings, "instruction_set": isa})
            assert other["stats"]["instruction_set"] == (probe if isa == "auto" else isa)
            assert outputs(other) == outputs(baseline), (name, isa)
            if isa != "auto":
                compared[isa] += 1
    assert all(n >= 14 for n in compared.values()), compared


def test_sixteen_lane_lighting_gives_the_bytes_of_the_scalar_code_for_any_light_count():
    """AVX-512 lights sixteen at a time while more than eight are left, then eight; AVX2 lights two
    samples at once eight lights a step, in two registers a value (and certification bounds eight
    lights a block, in lanes of 8, 4 or 1): light counts around those widths, spot cones and suns
    among them, through every kind of step, on every vector set this CPU has."""
    vector_sets = core.instruction_sets()[1:]
    if not vector_sets:
        pytest.skip("this CPU has no vector instruction set to compare")
    scene = next(cases())[1]
    kinds = [{"type": "point", "position": (2.0, 1.0, 3.0)},
             {"type": "spot", "position": (-1.0, 2.0, 2.0), "direction": (0.3, -0.6, -1.0), "spot_cutoff": 35.0,
              "spot_exponent": 12.0},
             {"type": "sun", "direction": (-0.2, -0.5, -1.0)}]
    for count in (7, 8, 9, 15, 16, 17, 24, 25, 33):
        lights = []
        for i in range(count):
            light = dict(kinds[i % 3], diffuse=(0.1 + 0.02 * i, 0.3, 0.2), specular=(0.4, 0.1 * (i % 5), 0.3),
                         attenuation=(1.0, 0.05 * (i % 4), 0.01))
            if "position" in light:
                x, y, z = light["position"]
                light["position"] = (x + 0.15 * i, y - 0.1 * i, z)
            lights.append(light)
        lit = dict(scene, lights=lights)
        for settings in ({"mode": "phong", "local_lighting": False}, {"mode": "adaptive_1d", "span": "surface"},
                         {"mode": "adaptive_1d", "span": "surface", "certify": True},
                         {"mode": "adaptive_2d", "certify": True, "threshold_on": "per_light"}):
            baseline = core.render(lit, {**settings, "instruction_set": "baseline"})
            for isa in vector_sets:
                assert outputs(core.render(lit, {**settings, "instruction_set": isa})) == outputs(baseline), (count, isa)


def test_certification_bounds_agree_across_instruction_sets_at_their_edges():
    """Certification bounds eight lights a block, in lanes of 8 (AVX-512), 4 (AVX2) or 1: lights on
    and just off the surface (no cone of directions: the lanes' "no cone" flags), suns and spots,
    in two blocks; thresholds from tight to loose, so that many segments and cells sit at the edge
    of passing and any lane that bounded differently would change a decision."""
    supported = core.instruction_sets()
    if len(supported) == 1:
        pytest.skip("this CPU has no vector instruction set to compare")
    scene = next(cases())[1]
    corner = [float(v) for v in np.asarray(scene["triangles"], np.float64).reshape(-1, 3, 3)[0, 0]]
    lights = [{"type": "point", "position": corner, "attenuation": (1.0, 0.0, 0.3)},
              {"type": "point", "position": [v * 1.02 for v in corner]},
              {"type": "spot", "position": [v * 1.3 for v in corner], "direction": [-v for v in corner],
               "spot_cutoff": 25.0, "spot_exponent": 8.0},
              {"type": "sun", "direction": (-0.2, -0.5, -1.0)}]
    for i in range(7):
        lights.append({"type": ("point", "spot", "sun")[i % 3], "position": (2.0 - 0.5 * i, 1.0 + 0.2 * i, 3.0),
                       "direction": (0.1 * i - 0.3, -0.6, -1.0), "spot_cutoff": 40.0, "spot_exponent": 4.0,
                       "diffuse": (0.2, 0.25, 0.1 * (i % 3)), "specular": (0.3, 0.2, 0.3)})
    lit = dict(scene, lights=lights)
    splits = 0
    for threshold in (0.01, 0.03, 0.085, 0.2):
        for settings in ({"mode": "adaptive_1d", "span": "surface"}, {"mode": "adaptive_1d", "span": "triangle"},
                         {"mode": "adaptive_2d"}, {"mode": "adaptive_1d", "threshold_on": "per_light"}):
            settings = {**settings, "certify": True, "threshold": threshold}
            baseline = core.render(lit, {**settings, "instruction_set": "baseline"})
            splits += baseline["stats"]["certify_splits"]
            for isa in supported[1:]:
                other = core.render(lit, {**settings, "instruction_set": isa})
                assert outputs(other) == outputs(baseline), (threshold, settings, isa)
                assert other["stats"]["certify_splits"] == baseline["stats"]["certify_splits"]
    assert splits > 0  # certification decided something


def test_unknown_or_unsupported_instruction_sets_are_refused():
    scene = next(cases())[1]
    with pytest.raises(ValueError, match="settings.instruction_set: must be 'auto', 'baseline', 'avx2' or 'avx512'"):
        core.render(scene, {"instruction_set": "sse9"})
    with pytest.raises(ValueError, match="settings.instruction_set"):
        core.render(scene, {"instruction_set": 2})
    supported = core.instruction_sets()
    for isa in ("avx2", "avx512"):
        if isa in supported:
            assert np.array_equal(core.render(scene, {"instruction_set": isa})["image"], core.render(scene)["image"])
        else:
            with pytest.raises(ValueError, match=f"settings.instruction_set: {isa} is not supported by this CPU"):
                core.render(scene, {"instruction_set": isa})


def test_local_light_analysis_culls_the_same_on_every_instruction_set():
    """Local light analysis tests a triangle against a block of lights in vector lanes: every cull
    reason, counted per (triangle, light), and the highlight guard's flags come out the same on
    every path, for light counts around the lane widths and for each kind of light."""
    supported = core.instruction_sets()
    scene = next(cases())[1]
    kinds = [{"type": "point", "position": (2.0, 1.0, 3.0), "attenuation": (1.0, 0.0, 0.3)},
             {"type": "spot", "position": (-1.0, 2.0, 2.0), "direction": (0.3, -0.6, -1.0), "spot_cutoff": 20.0,
              "spot_exponent": 12.0},
             {"type": "sun", "direction": (-0.2, -0.5, -1.0)},
             {"type": "point", "position": (0.0, -3.0, -2.0), "specular": (0.0, 0.0, 0.0)},
             {"type": "point", "position": (0.0, 2.0, 30.0), "attenuation": (1.0, 1.0, 1.0)}]
    totals = {}
    for count in (1, 3, 4, 5, 8, 9, 13):
        lights = [dict(kinds[i % len(kinds)], diffuse=(0.2 + 0.05 * i, 0.3, 0.2)) for i in range(count)]
        for i, light in enumerate(lights):
            if "position" in light:
                x, y, z = light["position"]
                light["position"] = (x + 0.3 * i, y, z - 0.2 * i)
        lit = dict(scene, lights=lights)
        for settings in ({"mode": "adaptive_1d", "cull_tolerance": 0.05}, {"mode": "adaptive_2d", "highlight_guard": True},
                         {"mode": "adaptive_1d", "local_lighting": False, "highlight_guard": True}):
            baseline = core.render(lit, {**settings, "instruction_set": "baseline"})
            for reason, n in baseline["stats"]["culled"].items():
                totals[reason] = totals.get(reason, 0) + n
            for isa in supported[1:]:
                other = core.render(lit, {**settings, "instruction_set": isa})
                assert other["stats"]["culled"] == baseline["stats"]["culled"], (count, isa)
                assert outputs(other) == outputs(baseline), (count, isa)
    assert set(totals) == {"outside_spot_cone", "attenuation", "behind_surface", "specular_cone", "zero_coefficient"}
    assert all(n > 0 for n in totals.values()), totals


def test_triangle_setup_gives_the_baseline_bytes_for_every_block_tail_and_odd_triangle():
    """The triangle setup runs eight triangles a block (four a lane group with AVX2): meshes of 1 to
    17 triangles end in every tail, among them triangles that are degenerate (a repeated corner,
    collinear corners), edge-on (their plane through the eye: not projectable), reaching behind the
    eye, long and thin, and with zero corner normals (the face normal's)."""
    if len(core.instruction_sets()) == 1:
        pytest.skip("this CPU offers no vector set beside the baseline")
    near = near_plane_scene()
    cam = near["camera"]
    odd = np.array([
        [[-1, -1, -3], [1, -1, -3], [1, -1, -3]],            # a repeated corner
        [[-1, 0, -3], [0, 0.5, -3.5], [1, 1, -4]],           # collinear
        [[0, -1, -2], [0, 1, -5], [0, 0, -3]],               # in the plane x = 0, through the eye
        [[-3, -0.2, -4], [3, -0.19, -4.001], [-3, -0.21, -4.002]],  # long and thin
        [[-0.5, 0.3, -0.2], [1.5, 0.6, -3], [-1.5, 1.2, -4]],  # a corner between the eye and the near plane
    ], np.float32)
    rng = np.random.default_rng(11)
    extra = (rng.uniform([-2, -1.5, -6], [2, 1.5, -2], (12, 1, 3)) + rng.normal(0, 0.7, (12, 3, 3))).astype(np.float32)
    triangles = np.concatenate([near["triangles"], odd, extra])
    normals = np.tile(np.array([0.2, 0.3, 0.93], np.float32), (len(triangles), 3, 1))
    normals[::3, 1] = 0.0  # zero corner normals: the face normal's
    compared = 0
    for count in range(1, 18):
        scene = dict(near, triangles=triangles[:count], normals=normals[:count],
                     material=np.zeros(count, np.int32), object=np.zeros(count, np.int32), camera=cam)
        for settings in ({"mode": "phong"}, {"mode": "adaptive_1d", "span": "surface", "certify": True},
                         {"mode": "adaptive_2d", "span": "surface"}):
            baseline = core.render(scene, {**settings, "instruction_set": "baseline"})
            for isa in core.instruction_sets()[1:]:
                assert outputs(core.render(scene, {**settings, "instruction_set": isa})) == outputs(baseline), (count, isa)
                compared += 1
    assert compared == 17 * 3 * (len(core.instruction_sets()) - 1)


def test_paired_surface_points_fall_back_as_one_point_does_where_the_corner_normals_give_no_direction():
    """Samples are lit two at a time with a vector set, their surface points side by side in
    lanes. Where the interpolated corner normal has no length (its squares underflow) or an
    infinite one (they overflow), a sample takes the face normal instead: those lanes must give
    the one-point bits, with a perspective and an orthographic camera."""
    vector_sets = core.instruction_sets()[1:]
    if not vector_sets:
        pytest.skip("this CPU has no vector instruction set to compare")
    for base in (random_triangles_scene(zero_normals=False), orthographic_scene()):
        scene = dict(base, normals=np.array(base["normals"], np.float32))
        count = len(scene["normals"])
        tiny, huge = np.arange(0, count, 3), np.arange(1, count, 3)
        scene["normals"][tiny] *= np.float32(1e-30)  # x * x underflows: length 0
        scene["normals"][huge] *= np.float32(1e30)   # x * x overflows: length inf
        for settings in ({"mode": "phong", "local_lighting": False}, {"mode": "adaptive_1d", "span": "triangle"},
                         {"mode": "adaptive_2d", "span": "triangle"}):
            baseline = core.render(scene, {**settings, "instruction_set": "baseline"})
            shown = np.unique(baseline["triangle_id"][baseline["triangle_id"] >= 0])
            assert np.isin(shown, tiny).any() and np.isin(shown, huge).any()  # both kinds are on screen
            assert np.isfinite(baseline["image"]).all()
            for isa in vector_sets:
                assert outputs(core.render(scene, {**settings, "instruction_set": isa})) == outputs(baseline), (settings, isa)
