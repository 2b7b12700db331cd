"""Small test scenes as SPEC-7 dicts, built on blend_scenes.procedural."""

from __future__ import annotations

import numpy as np

from blend_scenes import procedural
from blend_scenes.procedural import assemble  # noqa: F401  (the tests build scenes with it)


SHINY = {"ambient": (0.2, 0.2, 0.2), "diffuse": (0.6, 0.55, 0.5), "specular": (0.7, 0.7, 0.7), "shininess": 30.0}
DULL = {"ambient": (0.3, 0.3, 0.3), "diffuse": (0.5, 0.6, 0.7), "specular": (0.2, 0.2, 0.2), "shininess": 5.0}


def sphere_scene(width=160, height=120, segments=32, rings=16):
    scene = procedural.demo_scene(width, height, segments, rings)
    return scene


def spot_quads_scene(width=160, height=120):
    floor = procedural.quad_grid((-3, -1, 1), (6, 0, 0), (0, 0, -5), 4, 4)
    wall = procedural.quad_grid((-3, -1, -4), (6, 0, 0), (0, 3, 0), 3, 2)
    lights = [
        {"type": "spot", "position": (-1.0, 2.0, -1.0), "direction": (0.3, -1.0, -0.2), "spot_cutoff": 30.0,
         "spot_exponent": 10.0, "diffuse": (1.0, 0.8, 0.6), "specular": (1.0, 1.0, 1.0),
         "attenuation": (1.0, 0.1, 0.02)},
        {"type": "spot", "position": (1.5, 1.5, 0.0), "direction": (-0.2, -1.0, -0.6), "spot_cutoff": 20.0,
         "spot_exponent": 2.0, "diffuse": (0.4, 0.6, 1.0), "specular": (0.5, 0.5, 1.0),
         "attenuation": (1.0, 0.0, 0.05), "ambient": (0.05, 0.05, 0.1)},
    ]
    cam = procedural.camera((0, 1.5, 4), (0, -0.5, -1), width, height, fov=50)
    return assemble([(*floor, 0), (*wall, 1)], [SHINY, DULL], lights, cam)


def random_triangles_scene(seed=1, count=30, width=128, height=96, zero_normals=True):
    rng = np.random.default_rng(seed)
    centres = rng.uniform([-2, -1.5, -6], [2, 1.5, -2], (count, 1, 3))
    tris = centres + rng.normal(0, 0.8, (count, 3, 3))
    normals = rng.normal(0, 1, (count, 3, 3)) + np.array([0, 0, 1.5])
    normals /= np.linalg.norm(normals, axis=-1, keepdims=True)
    if zero_normals:
        normals[::7, 1] = 0.0  # a zero corner normal means the face normal
    materials = [SHINY, DULL, {"diffuse": (0.9, 0.2, 0.2), "specular": (1, 1, 1), "shininess": 80.0,
                               "emission": (0.05, 0.0, 0.0)}]
    lights = [
        {"type": "point", "position": (2, 2, 1), "diffuse": (0.8, 0.8, 0.8), "attenuation": (1, 0.05, 0.01)},
        {"type": "sun", "direction": (0.5, -0.3, -1), "diffuse": (0.3, 0.3, 0.4), "specular": (0.5, 0.5, 0.5)},
        {"type": "spot", "position": (-2, 1, 0), "direction": (0.4, -0.2, -1), "spot_cutoff": 35.0,
         "spot_exponent": 4.0, "diffuse": (0.5, 0.9, 0.5), "ambient": (0.1, 0.1, 0.1)},
    ]
    cam = procedural.camera((0, 0, 1), (0, 0, -4), width, height, fov=60)
    material = rng.integers(0, len(materials), count)
    scene = assemble([(tris, normals, 0)], materials, lights, cam)
    scene["material"] = material.astype(np.int32)
    return scene


def orthographic_scene(width=128, height=96):
    sphere = procedural.uv_sphere(1.0, 24, 12, center=(0, 0.2, 0))
    floor = procedural.quad_grid((-3, -1, 2), (6, 0, 0), (0, 0, -5), 2, 2)
    cam = procedural.camera((3, 3, 5), (0, 0, 0), width, height, ortho_half_height=2.0)
    lights = [{"type": "point", "position": (2, 3, 2), "diffuse": (0.9, 0.9, 0.8), "attenuation": (1, 0, 0.01)},
              {"type": "sun", "direction": (-1, -1, -0.5), "diffuse": (0.2, 0.3, 0.5), "specular": (0.3, 0.3, 0.3)}]
    return assemble([(*sphere, 0), (*floor, 1)], [SHINY, DULL], lights, cam)


def near_plane_scene(width=128, height=96):
    # A floor triangle reaching from behind the camera far ahead, and one with a corner between
    # the eye and the near plane.
    floor = np.array([[[-4, -1, 3], [4, -1, 3], [0, -1, -20]]], np.float32)
    close = np.array([[[-0.5, 0.3, -0.2], [1.5, 0.6, -3], [-1.5, 1.2, -4]]], np.float32)
    up = np.broadcast_to(np.array([0, 1, 0], np.float32), floor.shape).copy()
    close_normals = np.broadcast_to(np.array([0, 0, 1], np.float32), close.shape).copy()
    cam = procedural.camera((0, 0, 0), (0, 0, -1), width, height, fov=70, near=0.5)
    lights = [{"type": "point", "position": (0, 1, -3), "diffuse": (1, 1, 1), "attenuation": (1, 0.1, 0.05)}]
    return assemble([(floor, up, 0), (close, close_normals, 1)], [SHINY, DULL], lights, cam)


REFERENCE_SCENES = {
    "smooth_sphere": sphere_scene,
    "spot_quads": spot_quads_scene,
    "random_triangles": random_triangles_scene,
    "orthographic": orthographic_scene,
    "near_plane": near_plane_scene,
}


def heightfield_scene(width=320, height=180, cells=120):
    """A rolling smooth height field of about two pixels a triangle, under four coloured lights."""
    tris, norms = procedural.rolling_heightfield(cells)
    lights = [
        {"type": "point", "position": (4.0, 0.0, 2.5), "diffuse": (0.65, 0.2, 0.2), "specular": (0.65, 0.2, 0.2),
         "attenuation": (1.0, 0.0, 0.01)},
        {"type": "point", "position": (0.0, 0.0, 4.5), "diffuse": (0.35, 0.09, 0.61), "specular": (0.35, 0.09, 0.61),
         "attenuation": (1.0, 0.0, 0.01)},
        {"type": "sun", "direction": (4.0, 0.0, -2.5), "diffuse": (0.05, 0.5, 0.5), "specular": (0.05, 0.5, 0.5)},
        {"type": "spot", "position": (0.0, 0.0, 0.5), "direction": (0.0, 0.0, -0.5), "spot_cutoff": 25.0,
         "spot_exponent": 6.0, "diffuse": (0.35, 0.61, 0.09), "specular": (0.35, 0.61, 0.09),
         "attenuation": (1.0, 0.0, 0.01)},
    ]
    material = {"ambient": (0.2, 0.2, 0.2), "diffuse": (0.5, 0.6, 0.45), "specular": (0.8, 0.8, 0.8), "shininess": 20.0}
    return {"triangles": tris, "normals": norms, "material": np.zeros(len(tris), np.int32), "materials": [material],
            "lights": lights, "ambient": (0.05, 0.05, 0.05),
            "camera": procedural.camera((0, 3.0, 5.5), (0, -0.3, 0), width, height, fov=55)}


def terminator_scene(width=160, height=120, orthographic=False):
    """A coarse smooth sphere (its triangles' normals some 20 degrees apart) under a point light close
    to its surface, a grazing sun and a spot, with a tight highlight: where N.L crosses 0, where the
    direction to the light turns fast across a triangle and where (M.L)^s peaks inside one."""
    sphere = procedural.uv_sphere(1.0, 14, 7)
    cam = procedural.camera((0.4, 0.3, 3.2), (0, 0, 0), width, height, fov=45,
                            ortho_half_height=1.3 if orthographic else None)
    shiny = {"ambient": (0.1, 0.1, 0.1), "diffuse": (0.6, 0.5, 0.4), "specular": (0.9, 0.9, 0.9), "shininess": 120.0}
    lights = [{"type": "point", "position": (1.05, 0.6, 0.9), "diffuse": (0.8, 0.7, 0.5), "specular": (0.9, 0.9, 0.8),
               "attenuation": (1.0, 0.2, 0.3)},
              {"type": "sun", "direction": (-1.0, 0.1, 0.15), "diffuse": (0.2, 0.4, 0.7), "specular": (0.5, 0.5, 0.6)},
              {"type": "spot", "position": (-0.8, 1.6, 2.0), "direction": (0.8, -1.6, -2.0), "spot_cutoff": 12.0,
               "spot_exponent": 4.0, "diffuse": (0.5, 0.8, 0.3), "specular": (0.6, 0.8, 0.5),
               "attenuation": (1.0, 0.0, 0.05)}]
    return assemble([(*sphere, 0)], [shiny], lights, cam)


def shadow_scene(light="point", width=160, height=120, occluder="sphere", lights=None, casts=True, touching=False,
                 segments=24, rings=12, floor_divisions=4):
    """SPEC 13: an occluder (a smooth sphere or a box) over a ground plane, lit from above with
    shadows on. `light`: "point", "spot" or "sun" (ignored when `lights` is given); `casts`: the
    occluder's casts_shadow; `touching`: the occluder rests on the plane (a contact shadow)."""
    floor = procedural.quad_grid((-3, 0, 2), (6, 0, 0), (0, 0, -6), floor_divisions, floor_divisions)
    lift = 0.5 if touching else 1.0
    if occluder == "sphere":
        body = procedural.uv_sphere(0.5, segments, rings, (0.0, lift, -1.0))
    else:
        body = procedural.box((0.8, 0.8, 0.8), (0.0, lift - 0.1 if touching else lift, -1.0))
    if lights is None:
        kinds = {
            "point": {"type": "point", "position": (0.6, 3.0, -0.6), "diffuse": (0.9, 0.85, 0.8),
                      "specular": (0.6, 0.6, 0.6), "attenuation": (1.0, 0.0, 0.02), "shadow": True},
            "spot": {"type": "spot", "position": (0.4, 3.2, -0.8), "direction": (-0.1, -1.0, -0.05),
                     "spot_cutoff": 35.0, "spot_exponent": 4.0, "diffuse": (1.0, 0.9, 0.7),
                     "specular": (0.5, 0.5, 0.5), "shadow": True},
            "sun": {"type": "sun", "direction": (-0.3, -1.0, -0.2), "diffuse": (0.8, 0.8, 0.75),
                    "specular": (0.4, 0.4, 0.4), "shadow": True},
        }
        lights = [kinds[light]]
    cam = procedural.camera((0, 2.6, 3.2), (0, 0.2, -1.2), width, height, fov=45)
    scene = assemble([(*floor, 0, 0), (*body, 1, 1)], [DULL, SHINY], lights, cam)
    if not casts:
        scene["casts_shadow"] = np.concatenate([np.ones(len(floor[0]), np.uint8), np.zeros(len(body[0]), np.uint8)])
    return scene



def placed(scene: dict, scale: float = 1.0, offset=(0.0, 0.0, 0.0)) -> dict:
    """The same scene scaled by `scale` about the origin and moved by `offset`, geometry, lights and
    camera together (the camera stays rigid: its projection takes the scale), in float64 arrays so
    that the move itself rounds nothing away that float32 would keep. The lights' attenuation is
    left as it is, so a scaled scene is lit as its distances say."""
    o = np.asarray(offset, np.float64)
    moved = dict(scene, triangles=np.asarray(scene["triangles"], np.float64) * scale + o)
    moved["lights"] = [dict(light, position=tuple(np.asarray(light["position"], np.float64) * scale + o))
                       if "position" in light else dict(light) for light in scene["lights"]]
    view = np.array(scene["camera"]["world_to_camera"], np.float64)
    view[:3, 3] = scale * view[:3, 3] - view[:3, :3] @ o
    projection = np.array(scene["camera"]["projection"], np.float64) @ np.diag([1 / scale, 1 / scale, 1 / scale, 1.0])
    moved["camera"] = dict(scene["camera"], world_to_camera=view, projection=projection)
    return moved


def translated(scene: dict, offset) -> dict:
    """The same scene moved by `offset`, geometry, lights and camera together (placed)."""
    return placed(scene, 1.0, offset)


def pulled_back(scene: dict, distance: float) -> dict:
    """The camera moved `distance` back along its view axis, its field of view narrowed so that the
    plane through the origin's depth keeps its framing (a telephoto view): the scene's camera-relative
    coordinates grow to about `distance`, and with them float32's steps."""
    view = np.array(scene["camera"]["world_to_camera"], np.float64)
    depth = max(abs(view[2, 3]), 1e-9)  # how far ahead of the camera the origin lies
    view[2, 3] -= distance
    projection = np.array(scene["camera"]["projection"], np.float64)
    if projection[3, 3] == 0.0:  # perspective
        projection[0, 0] *= (depth + distance) / depth
        projection[1, 1] *= (depth + distance) / depth
    else:  # orthographic: the framing stays; the depth range moves back with the camera
        projection[2, 3] += projection[2, 2] * distance
    return dict(scene, camera=dict(scene["camera"], world_to_camera=view, projection=projection))
