"""Analogs of the paper's test scenes (its Figs. 7-17), as SPEC-7 dicts (numpy only).

The paper gives pictures and captions, not geometry; these rebuild what the captions say.
"""

from __future__ import annotations

import numpy as np

from . import procedural as p

GLOSSY = {"ambient": (0.2, 0.2, 0.2), "diffuse": (0.6, 0.55, 0.5), "specular": (0.8, 0.8, 0.8), "shininess": 40.0}
MATTE = {"ambient": (0.25, 0.25, 0.25), "diffuse": (0.55, 0.6, 0.65), "specular": (0.15, 0.15, 0.15), "shininess": 6.0}
RED = {"ambient": (0.2, 0.05, 0.05), "diffuse": (0.7, 0.15, 0.1), "specular": (0.6, 0.6, 0.6), "shininess": 25.0}


def _spots(count):
    spots = [
        {"type": "spot", "position": (-2.5, 3.0, 1.0), "direction": (0.6, -1.0, -0.6), "spot_cutoff": 30.0,
         "spot_exponent": 6.0, "diffuse": (1.0, 0.85, 0.7), "specular": (1, 1, 1), "attenuation": (1, 0.05, 0.02)},
        {"type": "spot", "position": (2.5, 3.0, 0.5), "direction": (-0.6, -1.0, -0.5), "spot_cutoff": 25.0,
         "spot_exponent": 4.0, "diffuse": (0.6, 0.7, 1.0), "specular": (0.8, 0.8, 1), "attenuation": (1, 0.05, 0.02)},
        {"type": "point", "position": (0.0, 2.5, 2.5), "diffuse": (0.5, 0.5, 0.45), "specular": (0.7, 0.7, 0.7),
         "attenuation": (1, 0.1, 0.03)},
        {"type": "spot", "position": (0.0, 4.0, -3.5), "direction": (0.0, -1.0, 0.3), "spot_cutoff": 35.0,
         "spot_exponent": 10.0, "diffuse": (0.8, 0.5, 0.5), "specular": (1, 0.8, 0.8), "attenuation": (1, 0.0, 0.02)},
    ]
    return spots[:count]


def _rotation(axis: str, degrees: float) -> np.ndarray:
    c, s = np.cos(np.radians(degrees)), np.sin(np.radians(degrees))
    i, j = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}[axis]
    m = np.eye(4)
    m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
    return m


def teapot(width=640, height=480):
    """Fig. 7: a teapot-like body (a squashed sphere), spout, handle and lid knob: many small curved triangles."""
    body = p.transform(*p.uv_sphere(1.0, 48, 24), p.scale_translate((1.0, 0.75, 1.0)))
    spout = p.transform(*p.tube(1.0, 0.22, 0.08, 24, 8), p.scale_translate(offset=(0.75, -0.25, 0)) @ _rotation("z", -50))
    handle = p.transform(*p.torus(0.45, 0.08, 32, 12, np.pi),
                         p.scale_translate(offset=(-0.9, 0.05, 0)) @ _rotation("z", 90) @ _rotation("x", 90))
    knob = p.uv_sphere(0.12, 16, 8, center=(0, 0.8, 0))
    lights = [{"type": "point", "position": (3, 3, 4), "diffuse": (0.9, 0.85, 0.8), "specular": (1, 1, 1),
               "attenuation": (1, 0, 0.005)},
              {"type": "sun", "direction": (0.5, -0.3, -1), "diffuse": (0.25, 0.3, 0.4), "specular": (0.4, 0.4, 0.5)}]
    cam = p.camera((0.3, 1.2, 4.6), (0, -0.05, 0), width, height, fov=40)
    return p.assemble([(*body, 0, 0), (*spout, 0, 1), (*handle, 0, 2), (*knob, 0, 3)], [GLOSSY], lights, cam)


def four_light_sphere(width=640, height=480):
    """Figs. 10-12: a sphere under four lights whose overlaps make large gradients."""
    return p.demo_scene(width, height)


def cube_room(width=640, height=480):
    """Fig. 13: a simple scene with a cube; four lights; relatively large triangles."""
    floor = p.quad_grid((-4, -1, 2), (8, 0, 0), (0, 0, -8), 2, 2)
    wall = p.quad_grid((-4, -1, -6), (8, 0, 0), (0, 5, 0), 2, 1)
    cube = p.box((1.4, 1.4, 1.4), (0.3, -0.3, -2.5))
    cam = p.camera((0, 1.5, 4.5), (0, 0, -2), width, height, fov=50)
    return p.assemble([(*floor, 1, 0), (*wall, 1, 1), (*cube, 2, 2)], [GLOSSY, MATTE, RED], _spots(4), cam)


def objects_scene(lights: int, width=640, height=480):
    """Figs. 14 and 15 (and Fig. 9's data): spheres, a box and a floor under two or four lights."""
    floor = p.quad_grid((-4, -1, 2), (8, 0, 0), (0, 0, -8), 8, 8)
    big = p.uv_sphere(0.9, 40, 20, center=(-1.2, -0.1, -2.5))
    small = p.uv_sphere(0.5, 32, 16, center=(1.0, -0.5, -1.5))
    far = p.uv_sphere(0.6, 32, 16, center=(1.6, -0.4, -4.0))
    cube = p.box((0.9, 0.9, 0.9), (0.2, -0.55, -3.6))
    cam = p.camera((0, 1.2, 3.5), (0, -0.4, -2.5), width, height, fov=50)
    return p.assemble([(*floor, 1, 0), (*big, 0, 1), (*small, 2, 2), (*far, 0, 3), (*cube, 2, 4)], [GLOSSY, MATTE, RED],
                     _spots(lights), cam)


# name -> (builder, the paper's figure and figure, its caption's numbers)
PAPER_SCENES = {
    "teapot": (teapot, "Fig. 7 (1D, D = 16)", "31.4 % sampled"),
    "four_light_sphere": (four_light_sphere, "Figs. 11-12 (2D, t = 8.5 %, D = 16)", "19.25 % sampled"),
    "cube_room": (cube_room, "Fig. 13 (t = 8.5 %)", "5.12 % sampled"),
    "two_lights": (lambda w=640, h=480: objects_scene(2, w, h), "Fig. 14 (t = 8.5 %)", "17.32 % sampled"),
    "four_lights": (lambda w=640, h=480: objects_scene(4, w, h), "Figs. 15-17 (t = 8.5 %)",
                    "18.01 % sampled; 6 % of pixels with all components"),
}
