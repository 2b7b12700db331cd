"""Scenes and settings whose outputs the cp311 and cp313 builds must agree on."""

from .random_scenes import random_scene
from .scenes import random_triangles_scene, sphere_scene, spot_quads_scene

SETTINGS = {"phong": {"mode": "phong"}, "1d": {"mode": "adaptive_1d", "span": "surface"},
            "2d_per_light": {"mode": "adaptive_2d", "threshold_on": "per_light"},
            "budget": {"mode": "adaptive_1d", "budget": 4.0, "highlight_guard": True}}


def cases():
    scenes = {"sphere": sphere_scene(), "spot_quads": spot_quads_scene(), "random": random_triangles_scene(),
              "fuzz": random_scene(7, 64, 48, lights=4)}
    for scene_name, scene in scenes.items():
        for settings_name, settings in SETTINGS.items():
            yield f"{scene_name}/{settings_name}", scene, settings
