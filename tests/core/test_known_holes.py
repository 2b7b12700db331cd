"""Holes an attack on the certificate found (2026-12-24) that are not closed yet, kept as strict
expected failures so that the fix shows: each test states the contract and fails today."""

import numpy as np
import pytest

import adaptive_shading


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="#33: local lighting's spot-cone cull is not conservative 8e5 from the origin")
def test_the_spot_cone_cull_is_conservative_far_from_the_origin():
    """One triangle 8e5 from the origin inside a spot's cone: local light analysis culls the spot
    ("outside_spot_cone"), so per-pixel Phong with local lighting on is 0.516 off the same frame
    without it, against SPEC 5's allowance of cull_tolerance (1/512) per light."""
    scene = {
        "triangles": np.array([[[56436.875, -130950.6484375, -798163.3125], [56436.9140625, -130950.6484375, -798163.25],
                                [56436.9140625, -130950.6484375, -798163.3125]]], np.float32),
        "normals": np.array([[[-0.10940772294998169, 0.9939476847648621, 0.009894249029457569],
                              [-0.12101812660694122, 0.9926485419273376, -0.0018720984226092696],
                              [-0.10991300642490387, 0.9939388036727905, -0.0021743271499872208]]], np.float32),
        "material": np.zeros(1, np.int32),
        "materials": [{"ambient": (0.2751, 0.1498, 0.0683), "diffuse": (0.6891, 0.9986, 0.7626),
                       "specular": (0.8861, 0.8257, 0.6314), "shininess": 50.0}],
        "lights": [{"type": "spot", "position": (56435.836253665904, -130949.49052757028, -798163.8739853858),
                    "direction": (2.1192000949951293, -1.1558558704053599, -0.23098089829583124),
                    "spot_cutoff": 30.0, "spot_exponent": 0.0, "attenuation": (1.0, 0.0, 0.0),
                    "diffuse": (0.9371, 0.4768, 0.6820), "specular": (0.6477, 0.5461, 0.9528)}],
        "ambient": (0.1844, 0.0479, 0.1774),
        "camera": {"world_to_camera": np.array([[0.9520852267837229, 0.0, -0.30583283169108405, -297838.5319934219],
                                                [-0.20258243652959734, 0.7491539048778078, -0.6306574214389806, -393832.5897101892],
                                                [0.22911586010121301, 0.6623959743282959, 0.7132583654214992, 643100.6266589082],
                                                [0, 0, 0, 1.0]]),
                   "projection": np.array([[1.4366806354354005, 0, 0, 0], [0, 2.155020953153101, 0, 0],
                                           [0, 0, -1.0017499093614588, -0.13909122001464128], [0, 0, -1.0, 0]]),
                   "width": 48, "height": 32},
    }
    off = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    on = adaptive_shading.render(scene, {"mode": "phong"})
    assert (off["triangle_id"] >= 0).any()
    assert np.abs(on["image"] - off["image"]).max() <= 1 / 512 + 1e-5


@pytest.mark.xfail(strict=True, raises=AssertionError, reason="scaled corner normals: their squared lengths overflow float per pixel")
def test_corner_normals_at_any_common_scale_shade_the_same():
    """SPEC 2 renormalises the interpolated normal, so scaling every corner normal by 1e20 must not
    change the image; per pixel the float length overflows and the face normal stands in (0.57 off)."""
    th, ph = np.meshgrid(np.linspace(0, np.pi, 9), np.linspace(0, 2 * np.pi, 17), indexing="ij")
    u = np.stack([np.sin(th) * np.cos(ph), np.cos(th), np.sin(th) * np.sin(ph)], -1)
    tris = np.array([[u[i, j], u[i, j + 1], u[i + 1, j]] for i in range(8) for j in range(16)] +
                    [[u[i, j + 1], u[i + 1, j + 1], u[i + 1, j]] for i in range(8) for j in range(16)], np.float32)
    f = 1 / np.tan(np.radians(20))
    world_to_camera = np.eye(4)
    world_to_camera[2, 3] = -3.5
    scene = {"triangles": tris, "normals": tris.copy(), "material": np.zeros(len(tris), np.int32),
             "materials": [{"diffuse": (0.8, 0.7, 0.6), "specular": (1, 1, 1), "shininess": 60.0}],
             "lights": [{"type": "point", "position": (2, 2, 2), "diffuse": (1, 1, 1), "specular": (1, 1, 1)}],
             "camera": {"world_to_camera": world_to_camera,
                        "projection": np.array([[f / 1.5, 0, 0, 0], [0, f, 0, 0], [0, 0, -1.002, -0.2002], [0, 0, -1, 0]]),
                        "width": 96, "height": 64}}
    unit = adaptive_shading.render(scene, {"mode": "phong"})["image"]
    scaled = adaptive_shading.render(dict(scene, normals=(tris.astype(np.float64) * 1e20).astype(np.float32)),
                                     {"mode": "phong"})["image"]
    assert np.abs(scaled - unit).max() <= 1e-4


def sun_self_shadow_scene():
    """The attack's find (seed 1014699 of its random search): a low sun with shadows over a smooth
    rolling height field 1e4 from the origin, textured (tests/core/data/sun_self_shadow_1e4.*)."""
    import json
    from pathlib import Path

    data = Path(__file__).parent / "data"
    arrays = dict(np.load(data / "sun_self_shadow_1e4.npz"))
    described = json.loads((data / "sun_self_shadow_1e4.json").read_text())
    camera = {k: np.array(v) if isinstance(v, list) else v for k, v in described["camera"].items()}
    scene = {k: v for k, v in arrays.items() if k != "textures_0"}
    scene.update(described["rest"], camera=camera, textures=[arrays["textures_0"]])
    scene["materials"] = [dict(m, diffuse_texture=dict(m["diffuse_texture"])) if m.get("diffuse_texture") else m
                          for m in scene["materials"]]
    scene["lights"] = [dict(light, diffuse=tuple(light["diffuse"]), specular=tuple(light["specular"]),
                            direction=tuple(light["direction"])) for light in scene["lights"]]
    return scene


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="#32/#33: per-pixel Phong's shadow ray leaks 1e4 from the origin")
def test_certified_shadows_of_a_sun_over_a_height_field_far_from_the_origin():
    """A pixel lit in per-pixel Phong is interpolated as shadowed between two shadowed neighbours on
    other triangles of its surface span: 0.088 off at t = 0.03. The float64 NumPy reference
    (tests/core/reference.py) shades that pixel shadowed, as the certified frame does: it is
    Phong's own ray that leaks, so the certificate is right about the geometry and wrong against
    Phong. The cause is not found: a shaded point rounded to float32 (about 1e-3 at 1e4, above the
    6e-4 band) is the suspect, but starting the ray from the point's projection onto its
    triangle's plane in double does not change the pixel. (The watertight-set proof is the one
    that proves the segment blocked: without it the error is 0.008.)"""
    scene = sun_self_shadow_scene()
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False, "threads": 1})
    result = adaptive_shading.render(scene, {"mode": "adaptive_1d", "span": "surface", "certify": True,
                                             "sample_distance": 0, "threshold": 0.03, "local_lighting": False,
                                             "threads": 1})
    covered = exact["triangle_id"] >= 0
    assert covered.any()
    assert np.abs(result["image"] - exact["image"]).max(axis=-1)[covered].max() <= 0.03 + 1e-5


@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="#33: 2D's edge samples (every boundary pixel) and quadtree splits cost more than 1D's runs")
def test_certified_2d_costs_no_more_than_1d_on_a_teapot():
    """#33's goal: the 2D certified cost ratio at least 1D's. Border and outside evaluations are gone
    (test_sampling_2d), but at 160 x 120 the teapot's 2D ratio is 1.03 against 1.16 in 1D (triangle
    spans, t = 0.085): half its covered pixels are edge samples in 2D, a third in 1D."""
    from blend_scenes import paper_scenes

    scene = paper_scenes.teapot(160, 120)
    for span in ("triangle", "surface"):
        for threshold in (0.085, 4 / 255):
            ratio = {mode: adaptive_shading.render(scene, {"mode": mode, "span": span, "sample_distance": 16,
                                                           "threshold": threshold, "local_lighting": False,
                                                           "certify": True})["stats"]["cost_ratio"]
                     for mode in ("adaptive_1d", "adaptive_2d")}
            assert ratio["adaptive_2d"] >= ratio["adaptive_1d"], (span, threshold, ratio)
