"""The Utah teapot: Newell's 32 bicubic Bezier patches, tessellated (numpy only, no bpy).

The patch data is read from Blender's "Extra Objects" add-on (`add_mesh_teapot.py`), which Debian's
`blender` package ships and `python3 build.py setup` installs; it is parsed, never executed. Set
NEWELL_TEAPOT_SOURCE to use another copy of that file.
"""

from __future__ import annotations

import ast
import os
from pathlib import Path

import numpy as np

SOURCES = [
    Path("/usr/share/blender/scripts/addons/add_mesh_extra_objects/add_mesh_teapot.py"),
    Path("/usr/share/blender/scripts/addons_contrib/add_mesh_extra_objects/add_mesh_teapot.py"),
]


class TeapotDataMissing(RuntimeError):
    pass


def source_path() -> Path:
    candidates = ([Path(os.environ["NEWELL_TEAPOT_SOURCE"])] if os.environ.get("NEWELL_TEAPOT_SOURCE") else []) + SOURCES
    for path in candidates:
        if path.is_file():
            return path
    raise TeapotDataMissing("Newell's teapot patches come from Blender's Extra Objects add-on "
                            f"(add_mesh_teapot.py), found in none of {', '.join(map(str, candidates))}: "
                            "install Debian's blender (python3 build.py setup) or set NEWELL_TEAPOT_SOURCE")


def newell_patches() -> np.ndarray:
    """(32, 4, 4, 3) control points, as the add-on's indexed patch text lists them."""
    tree = ast.parse(source_path().read_text())
    text = next(node.value.value for node in tree.body if isinstance(node, ast.Assign)
                and any(isinstance(t, ast.Name) and t.id == "teapot" for t in node.targets)
                and isinstance(node.value, ast.Constant) and isinstance(node.value.value, str))
    lines = [line for line in text.strip().splitlines() if line.strip()]
    count = int(lines[0])
    indices = np.array([[int(v) for v in line.split(",")] for line in lines[1:1 + count]]) - 1
    vertex_count = int(lines[1 + count])
    vertices = np.array([[float(v) for v in line.split(",")] for line in lines[2 + count:2 + count + vertex_count]])
    if indices.shape != (count, 16) or vertices.shape != (vertex_count, 3) or indices.max() >= vertex_count:
        raise TeapotDataMissing(f"{source_path()}: the teapot patch data is not in the expected form")
    return vertices[indices].reshape(count, 4, 4, 3)


def _bernstein(t: np.ndarray) -> np.ndarray:
    s = 1.0 - t
    return np.stack([s ** 3, 3 * t * s ** 2, 3 * t ** 2 * s, t ** 3], axis=-1)


def tessellate(resolution: int = 12):
    """Vertices (V, 3) and quads (F, 4) of the teapot, `resolution` x `resolution` quads a patch, with
    the vertices patches share welded (so a smooth-shaded mesh has no seams) and quads that collapse
    at the lid's and bottom's poles dropped to triangles."""
    patches = newell_patches()
    basis = _bernstein(np.linspace(0.0, 1.0, resolution + 1))  # (n + 1, 4)
    points = np.einsum("ui,vj,pijc->puvc", basis, basis, patches)  # (patches, n + 1, n + 1, 3)
    keys = {}
    vertices = []
    index = np.empty(points.shape[:3], np.int64)
    for p in range(points.shape[0]):
        for u in range(resolution + 1):
            for v in range(resolution + 1):
                x = points[p, u, v]
                key = tuple(np.round(x, 5) + 0.0)  # + 0.0: -0 and 0 weld
                if key not in keys:
                    keys[key] = len(vertices)
                    vertices.append(x)
                index[p, u, v] = keys[key]
    faces = []
    for p in range(points.shape[0]):
        for u in range(resolution):
            for v in range(resolution):
                # Counter-clockwise seen from outside, so that face normals point out.
                quad = [index[p, u, v], index[p, u, v + 1], index[p, u + 1, v + 1], index[p, u + 1, v]]
                distinct = list(dict.fromkeys(quad))
                if len(distinct) >= 3:
                    faces.append(distinct)
    return np.array(vertices), faces
