"""Blender scene -> the plain SPEC-7 dict the core renders (uses bpy).

Everything is gathered from the evaluated depsgraph in bulk (`foreach_get` into numpy, world
transforms in numpy); nothing after this module touches bpy.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import bpy
import numpy as np

from . import material_mapping

GEOMETRY_TYPES = {"MESH", "CURVE", "SURFACE", "META", "FONT"}
NON_RENDERED_TYPES = {"LIGHT", "CAMERA", "EMPTY", "LIGHT_PROBE", "SPEAKER", "ARMATURE", "LATTICE", "LIGHTPROBE"}
DEFAULT_MATERIAL = {"ambient": (0.8, 0.8, 0.8), "diffuse": (0.8, 0.8, 0.8), "specular": (0.5, 0.5, 0.5),
                    "emission": (0.0, 0.0, 0.0), "shininess": material_mapping.shininess_from_roughness(0.5)}


class ExportError(Exception):
    """The scene cannot be rendered; the message says why, for the user."""


@dataclass
class ExportReport:
    meshes: int = 0
    instances: int = 0
    triangles: int = 0
    lights: int = 0
    skipped_hidden: list = field(default_factory=list)
    skipped_unsupported: list = field(default_factory=list)
    warnings: list = field(default_factory=list)


def render_size(scene) -> tuple[int, int]:
    rd = scene.render
    return int(rd.resolution_x * rd.resolution_percentage / 100), int(rd.resolution_y * rd.resolution_percentage / 100)


def _array(collection, attribute, count, width, dtype):
    out = np.empty(count * width, dtype=dtype)
    collection.foreach_get(attribute, out)
    return out.reshape(count, width) if width > 1 else out


def _corner_normals(mesh) -> np.ndarray:
    loops = len(mesh.loops)
    if hasattr(mesh, "corner_normals"):  # Blender 4.1 and later
        return _array(mesh.corner_normals, "vector", loops, 3, np.float32)
    mesh.calc_normals_split()  # Blender 3.x and 4.0
    return _array(mesh.loops, "normal", loops, 3, np.float32)


def mesh_arrays(mesh):
    """Object-space (triangles, corner normals, slot index) of a mesh's loop triangles, as
    (T, 3, 3), (T, 3, 3) float32 and (T,) int32."""
    mesh.calc_loop_triangles()
    count = len(mesh.loop_triangles)
    if count == 0:
        return np.zeros((0, 3, 3), np.float32), np.zeros((0, 3, 3), np.float32), np.zeros(0, np.int32)
    co = _array(mesh.vertices, "co", len(mesh.vertices), 3, np.float32)
    vertices = _array(mesh.loop_triangles, "vertices", count, 3, np.int32)
    loops = _array(mesh.loop_triangles, "loops", count, 3, np.int32)
    slots = _array(mesh.loop_triangles, "material_index", count, 1, np.int32)
    return co[vertices], _corner_normals(mesh)[loops], slots


def _principled_node(material):
    # Blender 5 always shades with nodes (and deprecates use_nodes); before it, use_nodes chooses.
    uses_nodes = bpy.app.version >= (5, 0, 0) or material.use_nodes
    tree = material.node_tree if uses_nodes else None
    if tree is None:
        return None
    principled = [n for n in tree.nodes if n.type == "BSDF_PRINCIPLED"]
    for node in tree.nodes:
        if node.type == "OUTPUT_MATERIAL" and node.is_active_output and node.inputs["Surface"].links:
            linked = node.inputs["Surface"].links[0].from_node
            if linked.type == "BSDF_PRINCIPLED":
                return linked
    return principled[0] if principled else None


def _input(node, *names, default=None):
    for name in names:
        if name in node.inputs:
            value = node.inputs[name].default_value
            return tuple(value) if hasattr(value, "__len__") else float(value)
    return default


def material_terms(material) -> dict:
    """The SPEC-7 material for a Blender material: its override panel, else its Principled BSDF."""
    if material is None:
        return dict(DEFAULT_MATERIAL)
    override = getattr(material, "adaptive_shading", None)
    if override is not None and override.use_override:
        return {"ambient": tuple(override.ambient), "diffuse": tuple(override.diffuse),
                "specular": tuple(override.specular), "emission": tuple(override.emission),
                "shininess": float(override.shininess)}
    node = _principled_node(material)
    if node is None:
        return material_mapping.principled_to_phong(
            tuple(material.diffuse_color)[:3], float(material.metallic), float(material.roughness),
            float(material.specular_intensity))
    return material_mapping.principled_to_phong(
        _input(node, "Base Color", default=(0.8, 0.8, 0.8, 1.0))[:3],
        _input(node, "Metallic", default=0.0),
        _input(node, "Roughness", default=0.5),
        _input(node, "Specular IOR Level", "Specular", default=0.5),
        _input(node, "Specular Tint", default=(1.0, 1.0, 1.0)),
        _input(node, "Emission Color", "Emission", default=(0.0, 0.0, 0.0, 1.0))[:3],
        _input(node, "Emission Strength", default=1.0 if "Emission" in node.inputs else 0.0),
    )


def _light_colour(light):
    colour = np.array(light.color[:3], dtype=np.float64) * 2.0 ** float(getattr(light, "exposure", 0.0))
    if getattr(light, "use_temperature", False) and hasattr(light, "temperature_color"):
        colour *= np.array(light.temperature_color[:3])
    return tuple(colour)


def light_terms(light, matrix_world: np.ndarray) -> dict:
    """The SPEC-7 light of a Blender light placed by its world matrix."""
    position = tuple(matrix_world[:3, 3])
    axis = matrix_world[:3, :3] @ np.array([0.0, 0.0, -1.0])  # lights shine along their -Z
    axis = tuple(axis / (np.linalg.norm(axis) or 1.0))
    colour = _light_colour(light)
    attenuation = tuple(light.adaptive_shading.attenuation) if hasattr(light, "adaptive_shading") \
        else material_mapping.DEFAULT_ATTENUATION
    if light.type == "SUN":
        intensity = material_mapping.sun_intensity(colour, light.energy)
        return {"type": "sun", "direction": axis, "diffuse": intensity, "specular": intensity}
    if light.type == "SPOT":
        intensity = material_mapping.positional_intensity(colour, light.energy)
        cutoff = material_mapping.spot_cutoff_degrees(light.spot_size)
        return {"type": "spot", "position": position, "direction": axis, "diffuse": intensity, "specular": intensity,
                "attenuation": attenuation, "spot_cutoff": cutoff,
                "spot_exponent": material_mapping.spot_exponent(light.spot_blend, cutoff)}
    if light.type == "AREA":
        intensity = material_mapping.area_intensity(colour, light.energy)
        return {"type": "spot", "position": position, "direction": axis, "diffuse": intensity, "specular": intensity,
                "attenuation": attenuation, "spot_cutoff": 90.0, "spot_exponent": 1.0}
    intensity = material_mapping.positional_intensity(colour, light.energy)
    return {"type": "point", "position": position, "diffuse": intensity, "specular": intensity,
            "attenuation": attenuation}


def world_ambient(world) -> tuple:
    if world is None:
        return (0.0, 0.0, 0.0)
    uses_nodes = bpy.app.version >= (5, 0, 0) or world.use_nodes
    tree = world.node_tree if uses_nodes else None
    if tree is not None:
        for node in tree.nodes:
            if node.type == "BACKGROUND":
                colour = node.inputs["Color"].default_value
                strength = float(node.inputs["Strength"].default_value)
                return tuple(max(float(c) * strength, 0.0) for c in colour[:3])
    return tuple(max(float(c), 0.0) for c in world.color[:3])


def _holdout_objects(view_layer) -> set:
    """Objects in collections set to holdout in the view layer."""
    held = set()

    def walk(layer_collection, inherited):
        holdout = inherited or layer_collection.holdout
        if holdout:
            held.update(o.name for o in layer_collection.collection.all_objects)
        for child in layer_collection.children:
            walk(child, holdout)

    if view_layer is not None:
        walk(view_layer.layer_collection, False)
    return held


def camera_terms(depsgraph, width: int, height: int) -> dict:
    scene = depsgraph.scene
    camera = scene.camera
    if camera is None:
        raise ExportError("The scene has no camera: add one, or pick it in Scene Properties > Camera")
    camera = camera.evaluated_get(depsgraph)
    if camera.type != "CAMERA":
        raise ExportError(f"The scene camera '{camera.name}' is a {camera.type.lower()}, not a camera")
    if camera.data.type not in {"PERSP", "ORTHO"}:
        raise ExportError(f"Camera '{camera.name}' is {camera.data.type.lower()}: only perspective and "
                          "orthographic cameras are supported")
    rd = scene.render
    projection = camera.calc_matrix_camera(depsgraph, x=width, y=height, scale_x=rd.pixel_aspect_x,
                                           scale_y=rd.pixel_aspect_y)
    return {"world_to_camera": np.array(camera.matrix_world.inverted(), dtype=np.float64),
            "projection": np.array(projection, dtype=np.float64), "width": width, "height": height}


def export_scene(depsgraph, width: int | None = None, height: int | None = None):
    """The scene dict of SPEC 7 and an ExportReport. Raises ExportError when there is no usable camera."""
    scene = depsgraph.scene
    if width is None or height is None:
        width, height = render_size(scene)
    camera = camera_terms(depsgraph, width, height)
    report = ExportReport()
    holdouts = _holdout_objects(getattr(depsgraph, "view_layer", None))

    meshes = {}  # mesh datablock -> object-space arrays, shared by its instances
    positions, normals, material_ids, object_ids = [], [], [], []
    materials, material_index = [], {}
    lights = []

    def material_slot_table(obj):
        table = []
        for slot in obj.material_slots or [None]:
            mat = slot.material if slot is not None else None
            key = mat.name_full if mat is not None else None
            if key not in material_index:
                material_index[key] = len(materials)
                materials.append(material_terms(mat))
            table.append(material_index[key])
        return np.array(table, dtype=np.int32)

    for instance in depsgraph.object_instances:
        obj = instance.object
        original = obj.original
        if not instance.show_self:
            continue
        if original.hide_render:
            report.skipped_hidden.append(original.name)
            continue
        matrix = np.array(instance.matrix_world, dtype=np.float64)
        if obj.type == "LIGHT":
            lights.append(light_terms(obj.data, matrix))
            continue
        if obj.type not in GEOMETRY_TYPES:
            if obj.type not in NON_RENDERED_TYPES:
                report.skipped_unsupported.append(f"{original.name} ({obj.type.lower()})")
            continue
        if getattr(original, "is_holdout", False) or original.name in holdouts:
            report.skipped_hidden.append(original.name)
            continue
        owns_mesh = obj.type != "MESH"
        mesh = obj.to_mesh() if owns_mesh else obj.data
        try:
            key = mesh.as_pointer() if not owns_mesh else None
            arrays = meshes.get(key) if key is not None else None
            if arrays is None:
                arrays = mesh_arrays(mesh)
                if key is not None:
                    meshes[key] = arrays
                report.meshes += 1
        finally:
            if owns_mesh:
                obj.to_mesh_clear()
        tris, corner_normals, slots = arrays
        if len(tris) == 0:
            continue
        linear, offset = matrix[:3, :3], matrix[:3, 3]
        world = tris.reshape(-1, 3).astype(np.float64) @ linear.T + offset
        # Normals go by the inverse transpose; a singular matrix (zero scale) keeps the face normals.
        try:
            normal_matrix = np.linalg.inv(linear)
        except np.linalg.LinAlgError:
            normal_matrix = np.zeros((3, 3))
        n = corner_normals.reshape(-1, 3).astype(np.float64) @ normal_matrix
        length = np.linalg.norm(n, axis=1, keepdims=True)
        n = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
        table = material_slot_table(obj)
        positions.append(world.astype(np.float32).reshape(-1, 3, 3))
        normals.append(n.astype(np.float32).reshape(-1, 3, 3))
        material_ids.append(table[np.clip(slots, 0, len(table) - 1)])
        object_ids.append(np.full(len(tris), report.instances, dtype=np.int32))
        report.instances += 1

    if not positions:
        report.warnings.append("The scene has no visible mesh objects: the frame is empty")
    if not lights:
        report.warnings.append("The scene has no lights: only emission and the world's ambient show")
    if report.skipped_unsupported:
        report.warnings.append("Skipped objects this renderer cannot shade: " + ", ".join(report.skipped_unsupported))
    tris = np.concatenate(positions) if positions else np.zeros((0, 3, 3), np.float32)
    report.triangles = len(tris)
    report.lights = len(lights)
    scene_dict = {
        "triangles": tris,
        "normals": np.concatenate(normals) if normals else np.zeros((0, 3, 3), np.float32),
        "material": np.concatenate(material_ids) if material_ids else np.zeros(0, np.int32),
        "object": np.concatenate(object_ids) if object_ids else np.zeros(0, np.int32),
        "materials": materials or [dict(DEFAULT_MATERIAL)],
        "lights": lights,
        "camera": camera,
        "ambient": world_ambient(scene.world),
    }
    return scene_dict, report
