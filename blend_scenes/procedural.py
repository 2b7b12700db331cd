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


def transform(triangles, normals, matrix):
    """Applies a 4x4 affine matrix to positions and its inverse transpose to normals."""
    m = np.asarray(matrix, dtype=np.float64)
    p = triangles.astype(np.float64) @ m[:3, :3].T + m[:3, 3]
    n = normals.astype(np.float64) @ np.linalg.inv(m[:3, :3])
    length = np.linalg.norm(n, axis=-1, keepdims=True)
    n = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
    return p.astype(np.float32), n.astype(np.float32)


def scale_translate(scale=(1.0, 1.0, 1.0), offset=(0.0, 0.0, 0.0)) -> np.ndarray:
    m = np.diag([*scale, 1.0])
    m[:3, 3] = offset
    return m


def _grid_mesh(points, normals):
    """Triangles of a (rows + 1) x (cols + 1) grid of points and normals, two per cell."""
    a, b = points[:-1, :-1], points[1:, :-1]
    c, d = points[1:, 1:], points[:-1, 1:]
    na, nb, nc, nd = normals[:-1, :-1], normals[1:, :-1], normals[1:, 1:], normals[:-1, 1:]
    tris = np.concatenate([np.stack([a, b, d], -2).reshape(-1, 3, 3), np.stack([d, b, c], -2).reshape(-1, 3, 3)])
    norms = np.concatenate([np.stack([na, nb, nd], -2).reshape(-1, 3, 3), np.stack([nd, nb, nc], -2).reshape(-1, 3, 3)])
    return tris.astype(np.float32), norms.astype(np.float32)


def rolling_heightfield(cells: int, extent: float = 4.0):
    """A smooth rolling height field over [-extent, extent]^2 in x and z, `cells` quads a side, two
    triangles each: (triangles, normals) as float32 (T, 3, 3). The bench's terrain_1M and the tests'
    many-small-triangles scene."""
    n = cells + 1
    x, z = np.meshgrid(np.linspace(-extent, extent, n), np.linspace(-extent, extent, n), indexing="ij")
    y = 0.25 * np.sin(1.7 * x) * np.cos(1.3 * z) + 0.1 * np.sin(4.1 * x + 2.3 * z)
    dydx = 0.25 * 1.7 * np.cos(1.7 * x) * np.cos(1.3 * z) + 0.1 * 4.1 * np.cos(4.1 * x + 2.3 * z)
    dydz = -0.25 * 1.3 * np.sin(1.7 * x) * np.sin(1.3 * z) + 0.1 * 2.3 * np.cos(4.1 * x + 2.3 * z)
    normals = np.stack([-dydx, np.ones_like(x), -dydz], -1)
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    return _grid_mesh(np.stack([x, y, z], -1), normals)


def torus(major: float = 1.0, minor: float = 0.3, segments: int = 48, sides: int = 16, arc: float = 2 * math.pi):
    """A smooth torus (or an arc of one) around the Y axis."""
    u = np.linspace(0.0, arc, segments + 1)
    v = np.linspace(0.0, 2 * math.pi, sides + 1)
    U, V = np.meshgrid(u, v, indexing="ij")
    normal = np.stack([np.cos(V) * np.cos(U), np.sin(V), -np.cos(V) * np.sin(U)], -1)
    centre = np.stack([np.cos(U), np.zeros_like(U), -np.sin(U)], -1) * major
    if arc >= 2 * math.pi - 1e-9:
        normal[-1], centre[-1] = normal[0], centre[0]
    normal[:, -1] = normal[:, 0]
    points = centre + minor * normal
    points[:, -1] = points[:, 0]
    return _grid_mesh(points, normal)


def tube(length: float = 1.0, radius_start: float = 0.3, radius_end: float = 0.1, segments: int = 24, rings: int = 8):
    """A smooth tapered tube along +Y, open at both ends."""
    y = np.linspace(0.0, length, rings + 1)
    phi = np.linspace(0.0, 2 * math.pi, segments + 1)
    Y, P = np.meshgrid(y, phi, indexing="ij")
    r = radius_start + (radius_end - radius_start) * Y / length
    slope = (radius_start - radius_end) / length
    normal = np.stack([np.cos(P), np.full_like(P, slope), -np.sin(P)], -1)
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    points = np.stack([r * np.cos(P), Y, -r * np.sin(P)], -1)
    points[:, -1], normal[:, -1] = points[:, 0], normal[:, 0]
    return _grid_mesh(points, normal)


def box(size=(1.0, 1.0, 1.0), center=(0.0, 0.0, 0.0)):
    """A flat-shaded box: 12 triangles whose zero corner normals mean their face normals."""
    sx, sy, sz = (s / 2 for s in size)
    c = np.asarray(center, dtype=np.float64)
    corners = np.array([[x, y, z] for x in (-sx, sx) for y in (-sy, sy) for z in (-sz, sz)]) + c
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = [(corners[a], corners[b], corners[cc]) for a, b, cc, d in faces] + \
           [(corners[a], corners[cc], corners[d]) for a, b, cc, d in faces]
    positions = np.array(tris, dtype=np.float32)
    return positions, np.zeros_like(positions)


def assemble(parts, materials, lights, camera, ambient=(0.05, 0.05, 0.05)) -> dict:
    """A SPEC-7 scene from parts [(triangles, normals, material_index[, object_index])]; a part
    without an object index is object 0."""
    tris = np.concatenate([part[0] for part in parts]).astype(np.float32)
    normals = np.concatenate([part[1] for part in parts]).astype(np.float32)
    material = np.concatenate([np.full(len(part[0]), part[2], np.int32) for part in parts])
    obj = np.concatenate([np.full(len(part[0]), part[3] if len(part) > 3 else 0, np.int32) for part in parts])
    return {"triangles": tris, "normals": normals, "material": material, "object": obj, "materials": materials,
            "lights": lights, "camera": camera, "ambient": ambient}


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


def ring_lit_sphere(lights: int, width: int, height: int) -> dict:
    """The benchmark's sphere (bench/scenes.py's sphere_N), under `lights` ring lights; the held-out
    scene of the goals, never tuned on."""
    tris, normals = uv_sphere(1.0, 96, 48)
    return {"triangles": tris, "normals": normals, "material": np.zeros(len(tris), np.int32),
            "materials": [{"ambient": (0.2, 0.2, 0.2), "diffuse": (0.55, 0.55, 0.6), "specular": (0.7, 0.7, 0.7),
                           "shininess": 40.0}],
            "lights": ring_lights(lights), "ambient": (0.05, 0.05, 0.05),
            "camera": camera((0, 0, 3.2), (0, 0, 0), width, height, fov=40)}
