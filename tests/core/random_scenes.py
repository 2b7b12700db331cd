"""Random scenes for property tests, drawn from a seed (hypothesis picks the seeds and the knobs)."""

from __future__ import annotations

import numpy as np

from addon import procedural


def random_light(rng, kind=None):
    kind = kind or rng.choice(["point", "spot", "sun"])
    colour = lambda: tuple(rng.uniform(0, 1.5, 3))
    light = {"type": str(kind), "diffuse": colour(), "specular": colour(), "ambient": tuple(rng.uniform(0, 0.2, 3))}
    if kind != "sun":
        light["position"] = tuple(rng.uniform([-4, -3, -8], [4, 4, 2]))
        light["attenuation"] = (float(rng.uniform(0.2, 1.5)), float(rng.choice([0, rng.uniform(0, 0.5)])),
                                float(rng.choice([0, rng.uniform(0, 0.5), rng.uniform(0, 5)])))
    if kind != "point":
        light["direction"] = tuple(rng.normal(0, 1, 3) + np.array([0, -0.3, -1]))
    if kind == "spot":
        light["spot_cutoff"] = float(rng.choice([rng.uniform(2, 20), rng.uniform(20, 90), 180.0]))
        light["spot_exponent"] = float(rng.choice([0, rng.uniform(0, 60)]))
    return light


def random_material(rng):
    return {"ambient": tuple(rng.uniform(0, 0.5, 3)), "diffuse": tuple(rng.uniform(0, 1.2, 3)),
            "specular": tuple(rng.uniform(0, 1.2, 3)) if rng.random() < 0.8 else (0, 0, 0),
            "emission": tuple(rng.uniform(0, 0.1, 3)),
            "shininess": float(rng.choice([0, rng.uniform(1, 20), rng.uniform(20, 200), rng.uniform(200, 3000)]))}


def random_scene(seed: int, width: int = 48, height: int = 36, lights: int = 3):
    """Triangles (some smooth spheres, some random with wild normals) under random lights."""
    rng = np.random.default_rng(seed)
    parts_t, parts_n = [], []
    for _ in range(rng.integers(1, 3)):
        t, n = procedural.uv_sphere(float(rng.uniform(0.3, 1.5)), int(rng.integers(6, 20)), int(rng.integers(4, 10)),
                                    center=tuple(rng.uniform([-2, -1.5, -6], [2, 1.5, -2])))
        parts_t.append(t)
        parts_n.append(n)
    count = int(rng.integers(0, 20))
    centres = rng.uniform([-3, -2, -8], [3, 2, -1], (count, 1, 3))
    tris = centres + rng.normal(0, rng.uniform(0.1, 1.5), (count, 3, 3))
    normals = rng.normal(0, 1, (count, 3, 3))
    normals[rng.random((count, 3)) < 0.1] = 0.0  # zero: the face normal
    parts_t.append(tris.astype(np.float32))
    parts_n.append(normals.astype(np.float32))
    triangles = np.concatenate(parts_t).astype(np.float32)
    materials = [random_material(rng) for _ in range(int(rng.integers(1, 4)))]
    if rng.random() < 0.3:
        cam = procedural.camera((0, 0, 2), (0, 0, -4), width, height, ortho_half_height=float(rng.uniform(1, 4)))
    else:
        cam = procedural.camera(tuple(rng.uniform([-1, -1, 0], [1, 1, 2])), (0, 0, -4), width, height,
                                fov=float(rng.uniform(20, 100)))
    return {
        "triangles": triangles,
        "normals": np.concatenate(parts_n).astype(np.float32),
        "material": rng.integers(0, len(materials), len(triangles)).astype(np.int32),
        "materials": materials,
        "lights": [random_light(rng) for _ in range(lights)],
        "camera": cam,
        "ambient": tuple(rng.uniform(0, 0.2, 3)),
    }
