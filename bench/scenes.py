"""Benchmark scenes (SPEC-7 dicts, numpy only)."""

from __future__ import annotations

import math

import numpy as np

from blend_scenes import procedural


# The sphere lives with the scenes (blend_scenes.procedural), as the goals measure it too.
ring_lights = procedural.ring_lights
sphere = procedural.ring_lit_sphere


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
