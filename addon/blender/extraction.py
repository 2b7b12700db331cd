"""Blender scene -> the plain SPEC-7 dict the core renders (uses bpy).

Everything is gathered from the evaluated depsgraph in bulk (`foreach_get` into numpy, world
transforms in numpy); nothing after this module touches bpy.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import bpy
import numpy as np

from ..io import material_mapping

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
    material_keys: list = field(default_factory=list)  # which material each index of "materials" is


def render_size(scene) -> tuple[int, int]:
    rd = scene.render
    return int(rd.resolution_x * rd.resolution_percentage / 100), int(rd.resolution_y * rd.resolution_percentage / 100)


def _array(collection, attribute, count, width, dtype):
    out = np.empty(count * width, dtype=dtype)
    collection.foreach_get(attribute, out)
    return out.reshape(count, width) if width > 1 else out


@dataclass
class MeshArrays:
    """A mesh's loop triangles in object space, indexed: transform the small arrays, then gather."""

    co: np.ndarray             # (V, 3) float32 vertex positions
    corners: np.ndarray        # (T, 3) int32 vertex index of each triangle corner
    normals: np.ndarray        # (N, 3) float32 normals, per vertex, face or corner
    normal_index: np.ndarray   # (T, 3) int32 row of `normals` for each corner
    slots: np.ndarray          # (T,) int32 material slot


def _normals(mesh, count, corners):
    """The mesh's normals at their own domain (cheapest first), and each corner's row in them."""
    domain = getattr(mesh, "normals_domain", "CORNER")  # Blender 4.1 and later
    if domain == "POINT":
        return _array(mesh.vertex_normals, "vector", len(mesh.vertices), 3, np.float32), corners
    if domain == "FACE":
        faces = _array(mesh.loop_triangle_polygons, "value", count, 1, np.int32)
        normals = _array(mesh.polygon_normals, "vector", len(mesh.polygons), 3, np.float32)
        return normals, np.repeat(faces[:, None], 3, axis=1)
    loops = _array(mesh.loop_triangles, "loops", count, 3, np.int32)
    if hasattr(mesh, "corner_normals"):
        return _array(mesh.corner_normals, "vector", len(mesh.loops), 3, np.float32), loops
    mesh.calc_normals_split()  # Blender 3.x and 4.0
    return _array(mesh.loops, "normal", len(mesh.loops), 3, np.float32), loops


def mesh_arrays(mesh) -> MeshArrays:
    mesh.calc_loop_triangles()
    count = len(mesh.loop_triangles)
    if count == 0:
        empty = np.zeros((0, 3), np.int32)
        return MeshArrays(np.zeros((0, 3), np.float32), empty, np.zeros((0, 3), np.float32), empty, np.zeros(0, np.int32))
    co = _array(mesh.vertices, "co", len(mesh.vertices), 3, np.float32)
    corners = _array(mesh.loop_triangles, "vertices", count, 3, np.int32)
    # One slot or none: every triangle is slot 0, no need to read them.
    slots = _array(mesh.loop_triangles, "material_index", count, 1, np.int32) if len(mesh.materials) > 1 \
        else np.zeros(count, np.int32)
    normals, normal_index = _normals(mesh, count, corners)
    return MeshArrays(co, corners, normals, normal_index, slots)


def world_triangles(arrays: MeshArrays, matrix: np.ndarray):
    """World-space (triangles, corner normals) as float32 (T, 3, 3): positions by the matrix, normals by
    its inverse transpose, renormalised (a zero-scale matrix leaves zero normals: the face normal)."""
    linear = matrix[:3, :3].astype(np.float32)
    offset = matrix[:3, 3].astype(np.float32)
    positions = arrays.co @ linear.T + offset
    try:
        normal_matrix = np.linalg.inv(matrix[:3, :3]).astype(np.float32)
    except np.linalg.LinAlgError:
        normal_matrix = np.zeros((3, 3), np.float32)
    n = arrays.normals @ normal_matrix
    length = np.sqrt(np.einsum("ij,ij->i", n, n))[:, None]
    n = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
    return positions[arrays.corners], n[arrays.normal_index]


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
    """The SPEC-7 light of a Blender light placed by its world matrix. Its Diffuse and Specular factors
    scale Ld and Ls: they are exactly OpenGL's separate diffuse and specular light colours."""
    position = tuple(matrix_world[:3, 3])
    axis = matrix_world[:3, :3] @ np.array([0.0, 0.0, -1.0])  # lights shine along their -Z
    axis = tuple(axis / (np.linalg.norm(axis) or 1.0))
    colour = _light_colour(light)
    attenuation = tuple(light.adaptive_shading.attenuation) if hasattr(light, "adaptive_shading") \
        else material_mapping.DEFAULT_ATTENUATION
    if light.type == "SUN":
        intensity = material_mapping.sun_intensity(colour, light.energy)
        terms = {"type": "sun", "direction": axis}
    elif light.type == "SPOT":
        intensity = material_mapping.positional_intensity(colour, light.energy)
        cutoff = material_mapping.spot_cutoff_degrees(light.spot_size)
        terms = {"type": "spot", "position": position, "direction": axis, "attenuation": attenuation,
                 "spot_cutoff": cutoff, "spot_exponent": material_mapping.spot_exponent(light.spot_blend, cutoff)}
    elif light.type == "AREA":
        intensity = material_mapping.area_intensity(colour, light.energy)
        terms = {"type": "spot", "position": position, "direction": axis, "attenuation": attenuation,
                 "spot_cutoff": 90.0, "spot_exponent": 1.0}
    else:
        intensity = material_mapping.positional_intensity(colour, light.energy)
        terms = {"type": "point", "position": position, "attenuation": attenuation}
    scaled = lambda factor: tuple(float(c) * float(factor) for c in intensity)
    terms["diffuse"] = scaled(getattr(light, "diffuse_factor", 1.0))
    terms["specular"] = scaled(getattr(light, "specular_factor", 1.0))
    return terms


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


def export_scene(depsgraph, width: int | None = None, height: int | None = None, camera: dict | None = None,
                 geometry_from: dict | None = None, material_keys: list | None = None):
    """The scene dict of SPEC 7 and an ExportReport. Raises ExportError when there is no usable camera.
    `camera`: a SPEC 7 camera to use instead of the scene's (the 3D view's, say). `geometry_from`: an
    earlier scene dict whose meshes still hold: they are taken from it, and only the lights, the
    ambient and the camera are exported again. With `material_keys` (its report's), the materials
    are exported again too; if the objects' slots no longer name the same materials, everything is."""
    materials_changed = geometry_from is not None and material_keys is not None
    scene = depsgraph.scene
    if width is None or height is None:
        width, height = render_size(scene)
    if camera is None:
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
        if geometry_from is not None and not materials_changed:
            continue
        if obj.type not in GEOMETRY_TYPES:
            if obj.type not in NON_RENDERED_TYPES:
                report.skipped_unsupported.append(f"{original.name} ({obj.type.lower()})")
            continue
        if getattr(original, "is_holdout", False) or original.name in holdouts:
            report.skipped_hidden.append(original.name)
            continue
        if geometry_from is not None:  # the materials only, in the order a full export meets them
            material_slot_table(obj)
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
        if len(arrays.corners) == 0:
            continue
        world, world_normals = world_triangles(arrays, matrix)
        table = material_slot_table(obj)
        positions.append(world)
        normals.append(world_normals)
        material_ids.append(table[np.clip(arrays.slots, 0, len(table) - 1)])
        object_ids.append(np.full(len(world), report.instances, dtype=np.int32))
        report.instances += 1

    if geometry_from is not None:
        if materials_changed and list(material_index) != list(material_keys):
            return export_scene(depsgraph, width, height, camera)  # slots were reassigned
        positions = [geometry_from["triangles"]] if len(geometry_from["triangles"]) else []
        normals = [geometry_from["normals"]] if positions else []
        material_ids = [geometry_from["material"]] if positions else []
        object_ids = [geometry_from["object"]] if positions else []
        if not materials_changed:
            materials = list(geometry_from["materials"])
    if not positions:
        report.warnings.append("The scene has no visible mesh objects: the frame is empty")
    if not lights:
        report.warnings.append("The scene has no lights: only emission and the world's ambient show")
    if report.skipped_unsupported:
        report.warnings.append("Skipped objects this renderer cannot shade: " + ", ".join(report.skipped_unsupported))
    tris = (positions[0] if len(positions) == 1 else np.concatenate(positions)) if positions else \
        np.zeros((0, 3, 3), np.float32)
    report.triangles = len(tris)
    report.lights = len(lights)
    scene_dict = {
        "triangles": tris,
        "normals": (normals[0] if len(normals) == 1 else np.concatenate(normals)) if normals else
        np.zeros((0, 3, 3), np.float32),
        "material": np.concatenate(material_ids) if material_ids else np.zeros(0, np.int32),
        "object": np.concatenate(object_ids) if object_ids else np.zeros(0, np.int32),
        "materials": materials or [dict(DEFAULT_MATERIAL)],
        "lights": lights,
        "camera": camera,
        "ambient": world_ambient(scene.world),
    }
    report.material_keys = list(material_index) if geometry_from is None or materials_changed else []
    return scene_dict, report
