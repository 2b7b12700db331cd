"""Scenes and settings whose outputs every build of the core must agree on: the cp311 and cp313
wheels, and the shipped manylinux wheel against a build with the system compiler.

`python -m tests.core.builds_cases` prints one digest per case, from whichever adaptive_shading
is first on sys.path."""

import hashlib
import json

from .random_scenes import random_scene
from .scenes import random_triangles_scene, sphere_scene, spot_quads_scene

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


def digests() -> dict:
    """Case name -> SHA-256 of the image, sample classes, triangle ids and every stat but the time."""
    import adaptive_shading

    out = {}
    for name, scene, settings in cases():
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
