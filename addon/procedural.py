"""Built-in scenes as plain SPEC-7 dicts (numpy only, no bpy): the demo, tests and benchmarks.

Cameras follow Blender's conventions: the camera looks down its -Z axis with +Y up, and the
projection is OpenGL style, as ``Object.calc_matrix_camera`` returns it.
"""

from __future__ import annotations

import math

import numpy as np


def look_at(eye, target, up=(0.0, 1.0, 0.0)) -> np.ndarray:
    """World-to-camera matrix of a camera at ``eye`` looking at ``target``."""
    eye = np.asarray(eye, dtype=np.float64)
    forward = np.asarray(target, dtype=np.float64) - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.asarray(up, dtype=np.float64))
    if np.linalg.norm(right) < 1e-9:  # looking along `up`: pick another
        right = np.cross(forward, np.array([0.0, 0.0, 1.0]) if abs(forward[2]) < 0.9 else np.array([1.0, 0.0, 0.0]))
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    camera_to_world = np.eye(4)
    camera_to_world[:3, 0] = right
    camera_to_world[:3, 1] = true_up
    camera_to_world[:3, 2] = -forward
    camera_to_world[:3, 3] = eye
    return np.linalg.inv(camera_to_world)


def perspective(vertical_fov_degrees: float, aspect: float, near: float = 0.1, far: float = 100.0) -> np.ndarray:
    """OpenGL perspective projection (clip.w = -z_camera)."""
    f = 1.0 / math.tan(math.radians(vertical_fov_degrees) / 2.0)
    p = np.zeros((4, 4))
    p[0, 0] = f / aspect
    p[1, 1] = f
    p[2, 2] = (far + near) / (near - far)
    p[2, 3] = 2.0 * far * near / (near - far)
    p[3, 2] = -1.0
    return p


def orthographic(half_height: float, aspect: float, near: float = 0.1, far: float = 100.0) -> np.ndarray:
    """OpenGL orthographic projection showing [-half_height * aspect, ...] x [-half_height, half_height]."""
    p = np.eye(4)
    p[0, 0] = 1.0 / (half_height * aspect)
    p[1, 1] = 1.0 / half_height
    p[2, 2] = -2.0 / (far - near)
    p[2, 3] = -(far + near) / (far - near)
    return p


def camera(eye, target, width: int, height: int, fov: float = 40.0, near: float = 0.1, ortho_half_height=None) -> dict:
    aspect = width / height
    projection = (
        orthographic(ortho_half_height, aspect, near) if ortho_half_height else perspective(fov, aspect, near)
    )
    return {"world_to_camera": look_at(eye, target), "projection": projection, "width": width, "height": height}


def uv_sphere(radius: float = 1.0, segments: int = 64, rings: int = 32, center=(0.0, 0.0, 0.0)):
    """A smooth UV sphere with its poles on the Y axis: (triangles, normals) as float32 (T, 3, 3),
    outward normals, counter-clockwise seen from outside."""
    theta = np.linspace(0.0, math.pi, rings + 1)  # from +Y down
    phi = np.linspace(0.0, 2.0 * math.pi, segments + 1)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    unit = np.stack([np.sin(t) * np.cos(p), np.cos(t), -np.sin(t) * np.sin(p)], axis=-1)
    unit[:, -1] = unit[:, 0]  # close the seam exactly, so shared edges are bit-identical
    unit[0, :] = (0.0, 1.0, 0.0)
    unit[-1, :] = (0.0, -1.0, 0.0)
    tris = []
    for i in range(rings):
        for j in range(segments):
            a, b, c, d = (i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)
            if i != 0:
                tris.append((a, b, d))
            if i != rings - 1:
                tris.append((d, b, c))
    idx = np.array(tris)  # (T, 3, 2)
    normals = unit[idx[..., 0], idx[..., 1]]
    positions = normals * radius + np.asarray(center)
    return positions.astype(np.float32), normals.astype(np.float32)


def quad_grid(corner, edge_u, edge_v, divisions_u: int = 1, divisions_v: int = 1, jitter: float = 0.0, seed: int = 0):
    """A planar parallelogram split into 2 * du * dv triangles with flat normals (shared edges exact)."""
    corner, edge_u, edge_v = (np.asarray(x, dtype=np.float64) for x in (corner, edge_u, edge_v))
    s = np.linspace(0.0, 1.0, divisions_u + 1)
    r = np.linspace(0.0, 1.0, divisions_v + 1)
    S, R = np.meshgrid(s, r, indexing="ij")
    if jitter:
        rng = np.random.default_rng(seed)
        inner = (slice(1, -1), slice(1, -1))
        S[inner] += rng.uniform(-jitter, jitter, S[inner].shape) / divisions_u
        R[inner] += rng.uniform(-jitter, jitter, R[inner].shape) / divisions_v
    points = (corner + S[..., None] * edge_u + R[..., None] * edge_v).astype(np.float32)
    tris = []
    for i in range(divisions_u):
        for j in range(divisions_v):
            a, b, c, d = points[i, j], points[i + 1, j], points[i + 1, j + 1], points[i, j + 1]
            tris.append((a, b, c))
            tris.append((a, c, d))
    positions = np.array(tris, dtype=np.float32)
    n = np.cross(edge_u, edge_v)
    n /= np.linalg.norm(n)
    normals = np.broadcast_to(n.astype(np.float32), positions.shape).copy()
    return positions, normals


def demo_scene(width: int = 1280, height: int = 720, segments: int = 48, rings: int = 24) -> dict:
    """The paper's four-light sphere (its Figs. 10-12): overlapping coloured lights on a shiny sphere."""
    positions, normals = uv_sphere(1.0, segments, rings)
    material = {
        "ambient": (0.2, 0.2, 0.2),
        "diffuse": (0.55, 0.55, 0.6),
        "specular": (0.8, 0.8, 0.8),
        "emission": (0.0, 0.0, 0.0),
        "shininess": 40.0,
    }
    lights = [
        {"type": "point", "position": (3.0, 2.5, 3.0), "diffuse": (0.9, 0.35, 0.3), "specular": (1.0, 0.6, 0.5),
         "attenuation": (1.0, 0.0, 0.01)},
        {"type": "point", "position": (-3.0, 2.0, 2.5), "diffuse": (0.3, 0.8, 0.35), "specular": (0.6, 1.0, 0.6),
         "attenuation": (1.0, 0.0, 0.01)},
        {"type": "spot", "position": (0.0, -3.0, 3.0), "direction": (0.0, 1.0, -1.0), "spot_cutoff": 25.0,
         "spot_exponent": 8.0, "diffuse": (0.35, 0.4, 1.0), "specular": (0.6, 0.6, 1.0), "attenuation": (1.0, 0.0, 0.0)},
        {"type": "sun", "direction": (-0.3, -0.2, -1.0), "diffuse": (0.35, 0.35, 0.3), "specular": (0.5, 0.5, 0.45)},
    ]
    return {
        "triangles": positions,
        "normals": normals,
        "material": np.zeros(len(positions), dtype=np.int32),
        "materials": [material],
        "lights": lights,
        "camera": camera((0.0, 0.0, 3.6), (0.0, 0.0, 0.0), width, height, fov=40.0),
        "ambient": (0.05, 0.05, 0.05),
    }
