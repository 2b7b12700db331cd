"""Benchmark scenes (SPEC-7 dicts, numpy only)."""

from __future__ import annotations

import math

import numpy as np

from blend_scenes import procedural


def ring_lights(count: int, radius: float = 3.5, height: float = 2.0):
    """`count` coloured lights around the view axis: points, spots and a sun, overlapping on the object."""
    lights = []
    for i in range(count):
        angle = 2 * math.pi * i / count
        colour = tuple(0.35 + 0.3 * math.cos(angle + k * 2.1) for k in range(3))
        position = (radius * math.cos(angle), height * math.sin(2 * angle), 2.5 + radius * math.sin(angle) * 0.5)
        if i % 4 == 3:
            lights.append({"type": "spot", "position": position, "direction": tuple(-np.array(position)),
                           "spot_cutoff": 25.0, "spot_exponent": 6.0, "diffuse": colour, "specular": colour,
                           "attenuation": (1.0, 0.0, 0.01)})
        elif i % 4 == 2 and i == 2:
            lights.append({"type": "sun", "direction": tuple(-np.array(position)), "diffuse": colour,
                           "specular": colour})
        else:
            lights.append({"type": "point", "position": position, "diffuse": colour, "specular": colour,
                           "attenuation": (1.0, 0.0, 0.01)})
    return lights


def sphere(lights: int, width: int, height: int) -> dict:
    tris, normals = procedural.uv_sphere(1.0, 96, 48)
    return {"triangles": tris, "normals": normals, "material": np.zeros(len(tris), np.int32),
            "materials": [{"ambient": (0.2, 0.2, 0.2), "diffuse": (0.55, 0.55, 0.6), "specular": (0.7, 0.7, 0.7),
                           "shininess": 40.0}],
            "lights": ring_lights(lights), "ambient": (0.05, 0.05, 0.05),
            "camera": procedural.camera((0, 0, 3.2), (0, 0, 0), width, height, fov=40)}


def terrain(width: int, height: int, cells: int = 708) -> dict:
    """About a million smooth triangles: a rolling height field seen at a slant."""
    tris, norms = procedural.rolling_heightfield(cells)
    return {"triangles": tris, "normals": norms, "material": np.zeros(len(tris), np.int32),
            "materials": [{"ambient": (0.2, 0.2, 0.2), "diffuse": (0.5, 0.6, 0.45), "specular": (0.4, 0.4, 0.4),
                           "shininess": 20.0}],
            "lights": ring_lights(8, radius=4.0, height=3.0), "ambient": (0.05, 0.05, 0.05),
            "camera": procedural.camera((0, 3.0, 5.5), (0, -0.3, 0), width, height, fov=55)}


def room(width: int, height: int) -> dict:
    from blend_scenes.paper_scenes import cube_room

    return cube_room(width, height)


RESOLUTIONS = {"720p": (1280, 720), "1080p": (1920, 1080), "4K": (3840, 2160)}
