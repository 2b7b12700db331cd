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


# Eye distances at which the 8-light sphere covers about 25, 50 and 90 % of a 16:9 frame (fov 40):
# measured 0.25, 0.50 and 0.90 of 1080p's pixels.
SPHERE_COVERAGE = {25: 3.78, 50: 2.78, 90: 1.90}


def sphere_covering(percent: int):
    """A builder (width, height) of the 8-light sphere seen from the distance that covers `percent` of
    the frame."""
    def build(width: int, height: int) -> dict:
        scene = sphere(8, width, height)
        return dict(scene, camera=procedural.camera((0, 0, SPHERE_COVERAGE[percent]), (0, 0, 0), width, height, fov=40))
    return build


def utah_teapot(width: int, height: int) -> dict:
    """The Utah teapot of blend_scenes/paper_scenes (Newell's patches), two lights."""
    from blend_scenes.paper_scenes import teapot

    return teapot(width, height)


def overhead_lights(count: int, shadows: bool) -> list:
    """`count` coloured lights on a ring above the ground: points, every fourth a spot at the sphere,
    the third a sun."""
    lights = []
    for i in range(count):
        angle = 2 * math.pi * (i + 0.5) / count
        colour = tuple(0.3 + 0.25 * math.cos(angle + k * 2.1) for k in range(3))
        position = (4.0 * math.cos(angle), 3.0 + 0.6 * math.sin(2 * angle), 4.0 * math.sin(angle))
        light = {"diffuse": colour, "specular": colour, "shadow": shadows}
        if i == 2:
            light.update(type="sun", direction=tuple(-np.array(position)))
        elif i % 4 == 3:
            light.update(type="spot", position=position, direction=tuple(-np.array(position)), spot_cutoff=30.0,
                         spot_exponent=4.0, attenuation=(1.0, 0.0, 0.02))
        else:
            light.update(type="point", position=position, attenuation=(1.0, 0.0, 0.02))
        lights.append(light)
    return lights


def shadowed(width: int, height: int, shadows: bool = True) -> dict:
    """SPEC 13's bench scene: the 9k-triangle sphere over a ground plane, under 8 shadow-casting ring
    lights (with `shadows` False, the same scene with every light's shadow off)."""
    sphere_tris, sphere_normals = procedural.uv_sphere(1.0, 96, 48, center=(0.0, 0.2, 0.0))
    ground_tris, ground_normals = procedural.quad_grid((-6.0, -1.0, 6.0), (12.0, 0.0, 0.0), (0.0, 0.0, -12.0), 8, 8)
    scene = procedural.assemble(
        [(sphere_tris, sphere_normals, 0, 0), (ground_tris, ground_normals, 1, 1)],
        [{"ambient": (0.2, 0.2, 0.2), "diffuse": (0.55, 0.55, 0.6), "specular": (0.7, 0.7, 0.7), "shininess": 40.0},
         {"ambient": (0.2, 0.2, 0.2), "diffuse": (0.5, 0.5, 0.45), "specular": (0.2, 0.2, 0.2), "shininess": 10.0}],
        overhead_lights(8, shadows),
        procedural.camera((0.0, 2.2, 4.6), (0.0, -0.2, 0.0), width, height, fov=45))
    return scene


def room(width: int, height: int) -> dict:
    from blend_scenes.paper_scenes import cube_room

    return cube_room(width, height)


RESOLUTIONS = {"720p": (1280, 720), "1080p": (1920, 1080), "4K": (3840, 2160)}
