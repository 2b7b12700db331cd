"""Scenes and settings whose outputs every build of the core must agree on: the cp311 and cp313
wheels, and the shipped manylinux wheel against a build with the system compiler. Shadows, textures
and a scene far from the origin are among them: the core tests of those paths run in the primary
runtime only (buildtools/environment.py), and these cases carry their bytes to the other one.

`python -m tests.core.builds_cases` prints one digest per case, from whichever adaptive_shading
is first on sys.path."""

import hashlib
import json

import numpy as np

from .random_scenes import random_scene
from .scenes import random_triangles_scene, shadow_scene, sphere_scene, spot_quads_scene, translated

SETTINGS = {"phong": {"mode": "phong"}, "1d": {"mode": "adaptive_1d", "span": "surface"},
            "2d_per_light": {"mode": "adaptive_2d", "threshold_on": "per_light"},
            "budget": {"mode": "adaptive_1d", "budget": 4.0, "highlight_guard": True},
            "1d_certify": {"mode": "adaptive_1d", "span": "surface", "certify": True},
            "2d_certify": {"mode": "adaptive_2d", "certify": True},
            "hardware": {"mode": "adaptive_1d", "hardware": {}}}


def cases():
    scenes = {"sphere": sphere_scene(), "spot_quads": spot_quads_scene(), "random": random_triangles_scene(),
              "fuzz": random_scene(7, 64, 48, lights=4)}
    for scene_name, scene in scenes.items():
        for settings_name, settings in SETTINGS.items():
            yield f"{scene_name}/{settings_name}", scene, settings


def textured_sphere(texture, interpolation, extension, corner_color=False):
    """The sphere with planar uv from world x and y and `texture` on its diffuse (SPEC 12)."""
    scene = sphere_scene()
    triangles = np.asarray(scene["triangles"], np.float64)
    scene["uv"] = (triangles[..., :2] * 1.5).astype(np.float32)
    scene["textures"] = [texture]
    material = dict(scene["materials"][0], diffuse_texture={"texture": 0, "interpolation": interpolation,
                                                            "extension": extension})
    if corner_color:
        scene["corner_color"] = np.random.default_rng(5).uniform(0.2, 1.0, (len(triangles), 3, 3)).astype(np.float32)
        material["use_corner_color"] = True
    scene["materials"] = [material] + scene["materials"][1:]
    return scene


def primary_only_cases():
    """The paths whose core tests run in the primary runtime only: shadows (SPEC 13), textures (SPEC 12:
    bytes and floats, both interpolations, corner colours) and camera-relative shading far away."""
    rng = np.random.default_rng(3)
    scenes = {"shadow_spot": shadow_scene("spot"), "shadow_sun_box": shadow_scene("sun", occluder="box"),
              "texture_bytes": textured_sphere(rng.integers(0, 256, (8, 12, 3), dtype=np.uint8), "linear", "repeat"),
              "texture_floats": textured_sphere(rng.uniform(0, 1, (7, 13, 4)).astype(np.float32), "closest", "clip",
                                                corner_color=True),
              "far": translated(sphere_scene(), (6e5, -4.8e5, 6.4e5))}
    for scene_name, scene in scenes.items():
        for settings_name in ("phong", "1d_certify", "2d_certify", "2d_per_light"):
            yield f"{scene_name}/{settings_name}", scene, SETTINGS[settings_name]


def digests() -> dict:
    """Case name -> SHA-256 of the image, sample classes, triangle ids and every stat but the time."""
    import adaptive_shading

    out = {}
    for name, scene, settings in [*cases(), *primary_only_cases()]:
        r = adaptive_shading.render(scene, settings)
        h = hashlib.sha256()
        for key in ("image", "sample_class", "triangle_id"):
            h.update(r[key].tobytes())
        stats = {k: v for k, v in r["stats"].items() if k != "time_ms"}
        h.update(json.dumps(stats, sort_keys=True, default=str).encode())
        out[name] = h.hexdigest()
    return out


if __name__ == "__main__":
    import adaptive_shading

    print(json.dumps({"core": adaptive_shading.__file__, "digests": digests()}))
