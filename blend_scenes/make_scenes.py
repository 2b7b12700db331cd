"""Builds the .blend analogs of the paper's scenes, deterministically, with bpy.

    .venv/bin/python blend_scenes/make_scenes.py [--out DIR] [NAME ...]
    PYTHONPATH=. blender -b --python-use-system-env --python blend_scenes/make_scenes.py -- [--out DIR] [NAME ...]

Runs in Blender 3.4 to 5.x. The shipped files are saved by Debian's Blender 3.4, the oldest the project
supports, so that 3.4, 4.2, 4.5 and 5.x all open them (files saved by 5.x have a header older versions
refuse): rebuild them with
`PYTHONPATH=. blender -b --python-use-system-env --factory-startup --python blend_scenes/make_scenes.py`
(PYTHONPATH: the checkout, for `import addon`; Blender ignores it without --python-use-system-env).
The default output is this folder. Scenes:

    sphere_4lights  Figs. 10-12: a shiny sphere under four overlapping lights
    teapot          Figs. 7-8: Blender's Suzanne, subdivided and smooth (the scene before utah_teapot)
    utah_teapot     Figs. 7-8: the Utah teapot, Newell's patches tessellated (blend_scenes/newell_teapot.py)
    cube_spots      Fig. 13: a cube on a floor before a wall, four spot lights, large triangles
    room_2lights    Fig. 14: spheres and a box in a room, two lights
    room_4lights    Fig. 15: the same room, four lights
    cone_demo       Fig. 16: many small glossy spheres whose highlights the bounding cone culls
    animated_lights moving lights, a small sharp highlight and narrow spots, frames 1-48
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import bpy

HERE = Path(__file__).resolve().parent

import addon  # noqa: E402  (registers the engine so the scenes can select it)

RESOLUTION = (640, 480)


def reset(resolution=RESOLUTION):
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "ADAPTIVE_SAMPLE_SHADING"
    scene.render.resolution_x, scene.render.resolution_y = resolution
    scene.render.resolution_percentage = 100
    scene.frame_start = scene.frame_end = scene.frame_current = 1
    world = bpy.data.worlds.new("World")
    world.color = (0.03, 0.03, 0.035)
    if bpy.app.version < (5, 0, 0):
        world.use_nodes = True
    if world.node_tree is None:
        world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.03, 0.03, 0.035, 1.0)
    scene.world = world
    return scene


def material(name, base, roughness=0.4, specular=0.5, metallic=0.0):
    mat = bpy.data.materials.new(name)
    if bpy.app.version < (5, 0, 0):
        mat.use_nodes = True
    if mat.node_tree is None:
        mat.use_nodes = True
    bsdf = next(n for n in mat.node_tree.nodes if n.type == "BSDF_PRINCIPLED")
    bsdf.inputs["Base Color"].default_value = (*base, 1.0)
    bsdf.inputs["Roughness"].default_value = roughness
    bsdf.inputs["Metallic"].default_value = metallic
    level = "Specular IOR Level" if "Specular IOR Level" in bsdf.inputs else "Specular"
    bsdf.inputs[level].default_value = specular
    mat.diffuse_color = (*base, 1.0)
    return mat


def canonical(obj):
    """Rebuilds the object's mesh with its vertices and faces in an order fixed by their positions:
    Blender's primitive operators do not always lay out the same mesh in the same order."""
    mesh = obj.data
    co = [tuple(v.co) for v in mesh.vertices]
    order = sorted(range(len(co)), key=lambda i: co[i])
    rank = {old: new for new, old in enumerate(order)}
    faces = []
    for poly in mesh.polygons:
        ring = [rank[v] for v in poly.vertices]
        start = ring.index(min(ring))  # the same loop first, the winding kept
        faces.append((tuple(ring[start:] + ring[:start]), poly.use_smooth, poly.material_index))
    faces.sort()
    rebuilt = bpy.data.meshes.new(mesh.name)
    rebuilt.from_pydata([co[i] for i in order], [], [f[0] for f in faces])
    for poly, (_, smooth, material) in zip(rebuilt.polygons, faces):
        poly.use_smooth = smooth
        poly.material_index = material
    for mat in mesh.materials:
        rebuilt.materials.append(mat)
    rebuilt.update()
    obj.data = rebuilt
    bpy.data.meshes.remove(mesh)
    return obj


def link(obj):
    bpy.context.scene.collection.objects.link(obj)
    return obj


def assign(obj, mat):
    obj.data.materials.clear()
    obj.data.materials.append(mat)
    return canonical(obj)


def sphere(name, location, radius, mat, segments=48, rings=24):
    bpy.ops.mesh.primitive_uv_sphere_add(segments=segments, ring_count=rings, radius=radius, location=location)
    obj = bpy.context.active_object
    obj.name = name
    bpy.ops.object.shade_smooth()
    return assign(obj, mat)


def plane(name, location, size, mat, rotation=(0.0, 0.0, 0.0), cuts=0):
    bpy.ops.mesh.primitive_plane_add(size=size, location=location, rotation=rotation)
    obj = bpy.context.active_object
    obj.name = name
    if cuts:
        bpy.ops.object.mode_set(mode="EDIT")
        bpy.ops.mesh.subdivide(number_cuts=cuts)
        bpy.ops.object.mode_set(mode="OBJECT")
    return assign(obj, mat)


def cube(name, location, size, mat, rotation=(0.0, 0.0, 0.0)):
    bpy.ops.mesh.primitive_cube_add(size=size, location=location, rotation=rotation)
    obj = bpy.context.active_object
    obj.name = name
    return assign(obj, mat)


def light(name, kind, location, energy, colour=(1.0, 1.0, 1.0), aim=None, spot_degrees=45.0, blend=0.15,
          attenuation=(0.0, 0.0, 1.0)):
    data = bpy.data.lights.new(name, kind)
    data.energy = energy
    data.color = colour
    if kind == "SPOT":
        data.spot_size = math.radians(spot_degrees)
        data.spot_blend = blend
    if hasattr(data, "adaptive_shading"):
        data.adaptive_shading.attenuation = attenuation
    obj = link(bpy.data.objects.new(name, data))
    obj.location = location
    if aim is not None:
        point_at(obj, aim)
    return obj


def point_at(obj, target):
    from mathutils import Vector

    direction = Vector(target) - Vector(obj.location)
    obj.rotation_euler = direction.to_track_quat("-Z", "Y").to_euler()


def camera(location, target, lens=50.0):
    cam = link(bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera")))
    cam.data.lens = lens
    cam.location = location
    point_at(cam, target)
    bpy.context.scene.camera = cam
    return cam


def sphere_4lights():
    scene = reset((1280, 720))
    shiny = material("Shiny", (0.55, 0.55, 0.6), roughness=0.35, specular=0.8)
    sphere("Sphere", (0, 0, 0), 1.0, shiny)
    light("Red", "POINT", (3.0, -3.0, 2.5), 700, (1.0, 0.45, 0.4))
    light("Green", "POINT", (-3.0, -2.5, 2.0), 650, (0.45, 1.0, 0.5))
    light("Blue", "SPOT", (0.0, -3.0, -3.0), 900, (0.45, 0.5, 1.0), aim=(0, 0, 0), spot_degrees=50)
    light("Sun", "SUN", (0, 0, 5), 1.2, (1.0, 1.0, 0.9), aim=(0.3, 1.0, -0.2))
    camera((0, -4.6, 0), (0, 0, 0), lens=50)
    return scene


def teapot():
    scene = reset()
    glossy = material("Glaze", (0.75, 0.72, 0.65), roughness=0.3, specular=0.7)
    bpy.ops.mesh.primitive_monkey_add(size=2.0, location=(0, 0, 0), rotation=(0, 0, 0))
    monkey = bpy.context.active_object
    monkey.name = "Suzanne"
    monkey.modifiers.new("Subdivision", "SUBSURF").levels = 2
    bpy.ops.object.shade_smooth()
    assign(monkey, glossy)
    light("Key", "POINT", (3.0, -4.0, 3.0), 900, (1.0, 0.95, 0.9))
    light("Fill", "SUN", (0, 0, 5), 1.0, (0.6, 0.7, 0.9), aim=(-0.6, 1.0, -0.4))
    camera((0, -5.5, 0.6), (0, 0, 0.1), lens=55)
    return scene


def utah_teapot():
    """Figs. 7-8's own subject: Newell's patches (blend_scenes/newell_teapot.py), 12 x 12 quads a patch."""
    from blend_scenes.newell_teapot import tessellate

    scene = reset()
    glossy = material("Glaze", (0.75, 0.72, 0.65), roughness=0.3, specular=0.7)
    vertices, faces = tessellate(12)
    mesh = bpy.data.meshes.new("Utah Teapot")
    mesh.from_pydata([tuple(float(c) for c in v) for v in vertices], [], [[int(i) for i in f] for f in faces])
    for poly in mesh.polygons:
        poly.use_smooth = True
    mesh.update()
    teapot_object = link(bpy.data.objects.new("Utah Teapot", mesh))
    teapot_object.scale = (0.5, 0.5, 0.5)
    teapot_object.location = (-0.15, 0.0, -0.75)
    assign(teapot_object, glossy)
    light("Key", "POINT", (3.0, -4.0, 3.0), 900, (1.0, 0.95, 0.9))
    light("Fill", "SUN", (0, 0, 5), 1.0, (0.6, 0.7, 0.9), aim=(-0.6, 1.0, -0.4))
    camera((0, -5.5, 1.6), (0, 0, 0.1), lens=50)
    return scene


def cube_spots():
    scene = reset()
    floor_mat = material("Floor", (0.6, 0.6, 0.62), roughness=0.5, specular=0.4)
    wall_mat = material("Wall", (0.55, 0.6, 0.7), roughness=0.7, specular=0.2)
    red = material("Red", (0.7, 0.12, 0.08), roughness=0.35, specular=0.6)
    plane("Floor", (0, 0, 0), 10, floor_mat)
    plane("Wall", (0, 4, 2.5), 10, wall_mat, rotation=(math.radians(90), 0, 0))
    cube("Cube", (0.4, 0.8, 0.75), 1.5, red, rotation=(0, 0, math.radians(25)))
    light("Spot A", "SPOT", (-3, -2, 4), 1500, (1.0, 0.85, 0.7), aim=(-1, 1, 0), spot_degrees=40)
    light("Spot B", "SPOT", (3, -2, 4), 1500, (0.6, 0.7, 1.0), aim=(1.5, 1, 0), spot_degrees=35)
    light("Spot C", "SPOT", (0, -4, 3), 1200, (0.9, 0.9, 0.85), aim=(0.4, 0.8, 0.7), spot_degrees=25)
    light("Spot D", "SPOT", (0, 2, 6), 1500, (1.0, 0.6, 0.6), aim=(0, 3.5, 1.5), spot_degrees=50)
    camera((0, -7.5, 3.2), (0, 1, 0.9), lens=35)
    return scene


def room(lights: int):
    scene = reset()
    floor_mat = material("Floor", (0.55, 0.55, 0.55), roughness=0.5, specular=0.4)
    wall_mat = material("Wall", (0.6, 0.62, 0.7), roughness=0.7, specular=0.2)
    shiny = material("Shiny", (0.6, 0.55, 0.5), roughness=0.3, specular=0.8)
    red = material("Red", (0.7, 0.15, 0.1), roughness=0.4, specular=0.6)
    plane("Floor", (0, 0, 0), 10, floor_mat, cuts=3)
    plane("Back Wall", (0, 4, 2.5), 10, wall_mat, rotation=(math.radians(90), 0, 0), cuts=2)
    plane("Side Wall", (-4, 0, 2.5), 10, wall_mat, rotation=(0, math.radians(90), 0), cuts=2)
    sphere("Big Sphere", (-1.2, 0.8, 0.9), 0.9, shiny, 40, 20)
    sphere("Small Sphere", (1.0, -0.4, 0.5), 0.5, red, 32, 16)
    sphere("Far Sphere", (1.8, 2.2, 0.6), 0.6, shiny, 32, 16)
    cube("Box", (0.3, 2.0, 0.45), 0.9, red, rotation=(0, 0, math.radians(20)))
    all_lights = [
        ("Spot A", "SPOT", (-2.5, -1.5, 4.0), 1400, (1.0, 0.85, 0.7), (-0.8, 0.8, 0), 50),
        ("Spot B", "SPOT", (2.5, -1.0, 4.0), 1200, (0.6, 0.7, 1.0), (1.2, 1.0, 0), 40),
        ("Point C", "POINT", (0.0, -2.5, 2.5), 500, (0.8, 0.8, 0.75), None, 0),
        ("Spot D", "SPOT", (0.0, 3.0, 5.0), 1200, (1.0, 0.6, 0.6), (0.5, 2.0, 0), 45),
    ]
    for name, kind, location, energy, colour, aim, degrees in all_lights[:lights]:
        light(name, kind, location, energy, colour, aim=aim, spot_degrees=degrees or 45)
    camera((0.5, -6.5, 3.0), (0, 1, 0.7), lens=32)
    return scene


def room_2lights():
    return room(2)


def room_4lights():
    return room(4)


def cone_demo():
    scene = reset()
    glossy = material("Glossy", (0.5, 0.52, 0.55), roughness=0.2, specular=0.9)
    floor_mat = material("Floor", (0.35, 0.35, 0.38), roughness=0.6, specular=0.3)
    plane("Floor", (0, 0, -0.6), 12, floor_mat)
    for i in range(5):
        for j in range(3):
            sphere(f"Sphere {i}{j}", ((i - 2) * 1.3, j * 1.3, 0), 0.5, glossy, 32, 16)
    for k, (x, colour) in enumerate([(-4, (1.0, 0.5, 0.4)), (-1.3, (0.5, 1.0, 0.5)), (1.3, (0.5, 0.6, 1.0)),
                                     (4, (1.0, 0.9, 0.5))]):
        light(f"Light {k}", "POINT", (x, -3.0, 3.0), 600, colour)
    camera((0, -7.0, 4.0), (0, 1.2, 0), lens=38)
    return scene


def animated_lights():
    scene = reset()
    scene.frame_start, scene.frame_end = 1, 48
    floor_mat = material("Floor", (0.6, 0.6, 0.6), roughness=0.45, specular=0.5)
    sharp = material("Sharp", (0.3, 0.32, 0.35), roughness=0.06, specular=1.0)
    plane("Floor", (0, 0, 0), 10, floor_mat, cuts=4)
    sphere("Sphere", (0, 0.5, 1.0), 1.0, sharp)
    orbit = light("Orbit", "POINT", (3, 0, 2.5), 250, (1.0, 0.9, 0.8))
    sweep = light("Sweep", "SPOT", (-3, -2, 4), 900, (0.6, 0.7, 1.0), aim=(-2, 1, 0), spot_degrees=12, blend=0.05)
    narrow = light("Narrow", "SPOT", (2, -3, 5), 900, (1.0, 0.6, 0.5), aim=(1.5, 2, 0), spot_degrees=8, blend=0.1)
    for frame in range(1, 49, 4):
        t = (frame - 1) / 47.0
        angle = 2 * math.pi * t
        orbit.location = (3 * math.cos(angle), 3 * math.sin(angle) + 0.5, 2.5)
        orbit.keyframe_insert("location", frame=frame)
        point_at(sweep, (-2 + 4 * t, 1 - t, 0))
        sweep.keyframe_insert("rotation_euler", frame=frame)
        point_at(narrow, (1.5 - 3 * t, 2 - 2.5 * t, 0))
        narrow.keyframe_insert("rotation_euler", frame=frame)
    camera((0, -7.0, 4.5), (0, 0.6, 0.6), lens=35)
    return scene


SCENES = {f.__name__: f for f in (sphere_4lights, teapot, utah_teapot, cube_spots, room_2lights, room_4lights, cone_demo,
                                  animated_lights)}


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=str(HERE), help="folder for the .blend files (default: this folder)")
    parser.add_argument("names", nargs="*", choices=[[], *SCENES], default=[], help="scenes to build (default: all)")
    args = parser.parse_args(argv)
    if "ADAPTIVE_SAMPLE_SHADING" not in {getattr(e, "bl_idname", "") for e in bpy.types.RenderEngine.__subclasses__()}:
        addon.register()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name in args.names or SCENES:
        SCENES[name]()
        path = out / f"{name}.blend"
        bpy.context.preferences.filepaths.save_version = 0  # no .blend1 backup beside it
        bpy.ops.wm.save_as_mainfile(filepath=str(path), compress=True)
        print(f"wrote {path}", flush=True)
    return 0


if __name__ == "__main__":
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    sys.exit(main(argv))
