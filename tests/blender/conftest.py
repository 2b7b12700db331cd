"""Real headless Blender (the bpy module) with the add-on registered from the checkout.

Blender writes its configuration under HOME, so the session gets a temporary HOME before bpy
is imported."""

import os
import sys
import tempfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
os.environ["HOME"] = tempfile.mkdtemp(prefix="ass-blender-home-")

import bpy  # noqa: E402

import addon  # noqa: E402


@pytest.fixture(scope="session", autouse=True)
def registered_addon():
    addon.register()
    yield
    addon.unregister()


@pytest.fixture
def scene():
    """An empty scene with the engine selected, 64x48 at 100 %, and a camera looking down -Y at the origin."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    sc = bpy.context.scene
    sc.render.engine = "ADAPTIVE_SAMPLE_SHADING"
    sc.render.resolution_x, sc.render.resolution_y, sc.render.resolution_percentage = 64, 48, 100
    add_camera(sc, (0.0, -6.0, 0.0), (1.5708, 0.0, 0.0))
    return sc


def add_camera(sc, location, rotation, ortho_scale=None):
    data = bpy.data.cameras.new("Camera")
    if ortho_scale:
        data.type = "ORTHO"
        data.ortho_scale = ortho_scale
    cam = bpy.data.objects.new("Camera", data)
    cam.location, cam.rotation_euler = location, rotation
    sc.collection.objects.link(cam)
    sc.camera = cam
    return cam


def add_mesh(sc, name, vertices, faces, location=(0, 0, 0), smooth=False, materials=()):
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(vertices, [], faces)
    mesh.update()
    for poly in mesh.polygons:
        poly.use_smooth = smooth
    for mat in materials:
        mesh.materials.append(mat)
    obj = bpy.data.objects.new(name, mesh)
    obj.location = location
    sc.collection.objects.link(obj)
    return obj


def add_light(sc, kind, location=(0, -3, 3), rotation=(0, 0, 0), energy=100.0, **attrs):
    data = bpy.data.lights.new(kind.lower(), kind)
    data.energy = energy
    for key, value in attrs.items():
        setattr(data, key, value)
    obj = bpy.data.objects.new(kind.lower(), data)
    obj.location, obj.rotation_euler = location, rotation
    sc.collection.objects.link(obj)
    return obj


def export(sc=None):
    from addon.blender.extraction import export_scene

    return export_scene(bpy.context.evaluated_depsgraph_get())
