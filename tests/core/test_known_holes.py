"""Holes an attack on the certificate found (2026-12-24) that are not closed yet, kept as strict
expected failures so that the fix shows: each test states the contract and fails today."""

import numpy as np
import pytest

import adaptive_shading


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
