"""SPEC 2 renormalises the interpolated normal, so a common scale of a triangle's corner normals
changes nothing: not the image, nor what certify costs (a hole an attack found: per pixel the float
squared length overflowed at 1e20 and the face normal stood in, 0.57 off, and certify refused every
piece, 4.6-5.1x the cost)."""

import numpy as np
import pytest

import adaptive_shading


def sphere_scene():
    th, ph = np.meshgrid(np.linspace(0, np.pi, 9), np.linspace(0, 2 * np.pi, 17), indexing="ij")
    u = np.stack([np.sin(th) * np.cos(ph), np.cos(th), np.sin(th) * np.sin(ph)], -1)
    tris = np.array([[u[i, j], u[i, j + 1], u[i + 1, j]] for i in range(8) for j in range(16)] +
                    [[u[i, j + 1], u[i + 1, j + 1], u[i + 1, j]] for i in range(8) for j in range(16)], np.float32)
    f = 1 / np.tan(np.radians(20))
    world_to_camera = np.eye(4)
    world_to_camera[2, 3] = -3.5
    return {"triangles": tris, "normals": tris.copy(), "material": np.zeros(len(tris), np.int32),
            "materials": [{"diffuse": (0.8, 0.7, 0.6), "specular": (1, 1, 1), "shininess": 60.0}],
            "lights": [{"type": "point", "position": (2, 2, 2), "diffuse": (1, 1, 1), "specular": (1, 1, 1)}],
            "camera": {"world_to_camera": world_to_camera,
                       "projection": np.array([[f / 1.5, 0, 0, 0], [0, f, 0, 0], [0, 0, -1.002, -0.2002], [0, 0, -1, 0]]),
                       "width": 96, "height": 64}}


@pytest.mark.parametrize("scale", [1e20, 1e30, 1e-20, 1e-30, 2.0 ** 40])
@pytest.mark.parametrize("settings", [{"mode": "phong"}, {"mode": "adaptive_1d", "span": "surface", "certify": True},
                                      {"mode": "adaptive_2d", "span": "surface", "certify": True},
                                      {"mode": "adaptive_1d", "span": "triangle"}], ids=["phong", "1d_certify", "2d_certify", "1d"])
def test_corner_normals_at_any_common_scale_shade_the_same(scale, settings):
    """Normals scaled by `scale` give the same bytes as normals scaled by its mantissa (the same scale
    short of a power of two, in [1, 2)): the power of two changes nothing, however large or small.
    Per-pixel Phong matches the unit normals' image, and certify stays within t of it."""
    scene = sphere_scene()
    normals = scene["normals"].astype(np.float64)
    mantissa = scale / 2.0 ** np.floor(np.log2(scale))
    scaled = adaptive_shading.render(dict(scene, normals=(normals * scale).astype(np.float32)), settings)
    moderate = adaptive_shading.render(dict(scene, normals=(normals * mantissa).astype(np.float32)), settings)
    assert (scaled["triangle_id"] >= 0).sum() > 1000
    for key in ("image", "sample_class", "triangle_id"):
        assert np.array_equal(scaled[key], moderate[key]), key
    assert scaled["stats"]["light_evaluations"] == moderate["stats"]["light_evaluations"]
    exact = adaptive_shading.render(scene, {"mode": "phong"})
    if settings["mode"] == "phong":
        assert np.abs(scaled["image"] - exact["image"]).max() <= 1e-4
    if settings.get("certify"):
        covered = exact["triangle_id"] >= 0
        assert np.abs(scaled["image"] - exact["image"]).max(axis=-1)[covered].max() <= 0.085 + 1e-5 + 1 / 512
