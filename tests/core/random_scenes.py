"""Random scenes for property tests, drawn from a seed (hypothesis picks the seeds and the knobs)."""

from __future__ import annotations

import numpy as np

from blend_scenes import procedural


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
    """Triangles (some smooth spheres, some random with wild normals) under random lights. The first
    sphere sits near where every camera looks, so that something always shows."""
    rng = np.random.default_rng(seed)
    parts_t, parts_n = [], []
    for k in range(rng.integers(1, 3)):
        box = ([-0.5, -0.5, -4.5], [0.5, 0.5, -3.5]) if k == 0 else ([-2, -1.5, -6], [2, 1.5, -2])
        t, n = procedural.uv_sphere(float(rng.uniform(0.3, 1.5)), int(rng.integers(6, 20)), int(rng.integers(4, 10)),
                                    center=tuple(rng.uniform(*box)))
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


def wild_triangles(rng, count, eye):
    """Triangles of every awkward kind, around the eye at `eye`."""
    kinds = rng.choice(["normal", "degenerate", "huge", "tiny", "behind", "through_eye", "near"], count)
    out = []
    for kind in kinds:
        centre = rng.uniform(-3, 3, 3) + np.array([0, 0, -4])
        if kind == "normal":
            tri = centre + rng.normal(0, 1, (3, 3))
        elif kind == "degenerate":
            a, b = rng.normal(0, 1, 3), rng.normal(0, 1, 3)
            tri = centre + np.array([a, b, a if rng.random() < 0.5 else 0.5 * (a + b)])
        elif kind == "huge":
            tri = rng.normal(0, 1e5, (3, 3)) + np.array([0, 0, -10])
        elif kind == "tiny":
            tri = centre + rng.normal(0, 1e-6, (3, 3))
        elif kind == "behind":
            tri = rng.normal(0, 1, (3, 3)) + np.array([0, 0, 4])
        elif kind == "through_eye":
            tri = np.array([eye, eye + rng.normal(0, 1, 3), eye + rng.normal(0, 1, 3)])
        else:  # straddling the near plane
            tri = np.array([[0, 0, -0.001], [1, 0, 2], [-1, 1, -3]]) + rng.normal(0, 0.2, (3, 3))
        out.append(tri)
    return np.array(out, dtype=np.float64).reshape(-1, 3, 3)


def wild_scene(seed: int, size, tame: bool):
    """A random scene; `tame` keeps it where a float64 ray caster is a fair reference, inside a room
    whose walls fill the rest of the view so that most of the frame can be compared."""
    rng = np.random.default_rng(seed)
    width, height = size
    eye = np.zeros(3)
    parts = []
    if rng.random() < 0.4:
        t, n = procedural.uv_sphere(float(rng.uniform(0.3, 2.0)), int(rng.integers(4, 16)), int(rng.integers(3, 8)),
                                    center=(0, 0, 0) if rng.random() < 0.2 and not tame else (0, 0, -4))
        parts.append((t.astype(np.float64), n.astype(np.float64)))  # sometimes the camera sits inside it
    count = int(rng.integers(0, 16))
    tris = wild_triangles(rng, count, eye) if not tame else (rng.uniform(-2, 2, (count, 1, 3)) + np.array([0, 0, -4])
                                                            + rng.normal(0, 0.8, (count, 3, 3)))
    normals = rng.normal(0, 1, tris.shape)
    normals[rng.random(tris.shape[:2]) < 0.2] = 0.0  # zero: the face normal
    parts.append((tris, normals))
    triangles = np.concatenate([p[0] for p in parts]).astype(np.float32)
    normals = np.concatenate([p[1] for p in parts]).astype(np.float32)
    materials = [{"ambient": tuple(rng.uniform(0, 1, 3)), "diffuse": tuple(rng.uniform(0, 2, 3)),
                  "specular": tuple(rng.uniform(0, 2, 3)), "emission": tuple(rng.uniform(0, 0.2, 3)),
                  "shininess": float(rng.choice([0.0, 1.0, 30.0, 500.0, 5000.0 if not tame else 200.0]))}
                 for _ in range(int(rng.integers(1, 4)))]
    lights = []
    for _ in range(int(rng.integers(0, 6))):
        kind = str(rng.choice(["point", "spot", "sun"]))
        place = rng.choice(["random", "eye", "inside", "far"])
        position = {"random": rng.uniform(-5, 5, 3), "eye": eye, "far": rng.normal(0, 1e4, 3),
                    "inside": triangles[0].mean(axis=0) if len(triangles) else eye}[place]
        light = {"type": kind, "position": tuple(float(v) for v in position),
                 "direction": tuple(float(v) for v in rng.normal(0, 1, 3) + [0, 0, -0.5]),
                 "diffuse": tuple(rng.uniform(0, 2, 3)), "specular": tuple(rng.uniform(0, 2, 3)),
                 "ambient": tuple(rng.uniform(0, 0.3, 3)),
                 "attenuation": (float(rng.choice([0.0, 1.0])) if not tame else 1.0, float(rng.uniform(0, 0.5)),
                                 float(rng.uniform(0, 0.5)))}
        if sum(light["attenuation"]) == 0:
            light["attenuation"] = (0.0, 0.0, 1.0)
        if kind == "spot":
            light["spot_cutoff"] = float(rng.choice([0.0, 1.0, 15.0, 60.0, 90.0, 180.0]))
            light["spot_exponent"] = float(rng.choice([0.0, 2.0, 100.0]))
        lights.append(light)
    if rng.random() < 0.25:
        cam = procedural.camera((0, 0, 0), (0, 0, -1), width, height,
                                ortho_half_height=float(rng.choice([1e-3, 1.0, 5.0, 1e4])) if not tame else 3.0)
    else:
        fov = float(rng.choice([0.5, 10.0, 60.0, 120.0, 179.0])) if not tame else float(rng.uniform(20, 100))
        cam = procedural.camera((0, 0, 0), tuple(rng.normal(0, 0.3, 3) + [0, 0, -1]), width, height, fov=fov,
                                near=float(rng.choice([1e-4, 0.1, 1.0])))
    if tame:  # a room around everything, made after the lights so that none is placed "inside" a wall
        walls, wall_normals = procedural.box(size=(60.0, 60.0, 60.0), center=(0.0, 0.0, -4.0))
        triangles = np.concatenate([triangles, walls.astype(np.float32)])
        normals = np.concatenate([normals, -wall_normals.astype(np.float32)])  # facing in
    return {"triangles": triangles, "normals": normals,
            "material": rng.integers(0, len(materials), len(triangles)).astype(np.int32),
            "object": rng.integers(0, 3, len(triangles)).astype(np.int32), "materials": materials,
            "lights": lights, "camera": cam, "ambient": tuple(rng.uniform(0, 0.3, 3))}
