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
