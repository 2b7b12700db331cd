"""Blender scene -> the plain SPEC-7 dict the core renders (uses bpy).

Everything is gathered from the evaluated depsgraph in bulk (`foreach_get` into numpy, world
transforms in numpy); nothing after this module touches bpy.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import bpy
import numpy as np

from ..io import material_mapping
from ..io.approximations import LATEST, Approximation, ApproximationList
from .materials import DEFAULT_MATERIAL, SHARED_TEXTURES, MaterialExport, TextureTable, world_ambient

GEOMETRY_TYPES = {"MESH", "CURVE", "SURFACE", "META", "FONT"}
NON_RENDERED_TYPES = {"LIGHT", "CAMERA", "EMPTY", "LIGHT_PROBE", "SPEAKER", "ARMATURE", "LATTICE", "LIGHTPROBE"}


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
    approximations: ApproximationList = field(default_factory=ApproximationList)  # io.approximations records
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
    per_corner: dict = field(default_factory=dict)  # UV maps and colour attributes read so far, (T, 3, k)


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


# Attribute data types a colour can be read from: (the field foreach_get reads, its width, its dtype).
ATTRIBUTE_FIELDS = {"FLOAT_COLOR": ("color", 4, np.float32), "BYTE_COLOR": ("color", 4, np.float32),
                    "FLOAT_VECTOR": ("vector", 3, np.float32), "FLOAT2": ("vector", 2, np.float32),
                    "FLOAT": ("value", 1, np.float32), "INT": ("value", 1, np.int32), "BOOLEAN": ("value", 1, bool)}


def _corner_rows(mesh, arrays: MeshArrays, domain: str):
    """Each triangle corner's row in an attribute of `domain`, (T, 3); None for domains without one."""
    count = len(arrays.corners)
    if domain == "POINT":
        return arrays.corners
    if domain == "CORNER":
        if "loops" not in arrays.per_corner:
            arrays.per_corner["loops"] = _array(mesh.loop_triangles, "loops", count, 3, np.int32)
        return arrays.per_corner["loops"]
    if domain == "FACE":
        faces = _array(mesh.loop_triangle_polygons, "value", count, 1, np.int32)
        return np.repeat(faces[:, None], 3, axis=1)
    return None


def corner_uv(mesh, arrays: MeshArrays, name: str):
    """float32 (T, 3, 2): the UV map `name` ("" the active render one) at each triangle corner; None if the
    mesh has no such map."""
    key = ("uv", name)
    if key not in arrays.per_corner:
        layers = mesh.uv_layers
        layer = layers.get(name) if name else next((l for l in layers if l.active_render), None)
        if layer is None:
            arrays.per_corner[key] = None
        else:
            uv = _array(layer.data, "uv", len(mesh.loops), 2, np.float32)
            arrays.per_corner[key] = uv[_corner_rows(mesh, arrays, "CORNER")]
    return arrays.per_corner[key]


def corner_colour(mesh, arrays: MeshArrays, attribute: tuple):
    """float32 (T, 3, 3) linear RGB of a colour attribute at each triangle corner: ("color", name) a Color
    Attribute node's ("" the default colour attribute), ("attribute", name) an Attribute node's. A
    float attribute is grey, a 2D vector has blue 0, as Blender reads them. None if there is none."""
    key = ("colour",) + tuple(attribute)
    if key not in arrays.per_corner:
        kind, name = attribute
        if kind == "color":
            colours = mesh.color_attributes
            index = colours.render_color_index
            data = colours.get(name) if name else (colours[index] if 0 <= index < len(colours) else None)
        else:
            data = mesh.attributes.get(name)
        read = ATTRIBUTE_FIELDS.get(data.data_type) if data is not None else None
        rows = _corner_rows(mesh, arrays, data.domain) if read is not None else None
        if rows is None:
            arrays.per_corner[key] = None
        else:
            values = _array(data.data, read[0], len(data.data), read[1], read[2]).reshape(len(data.data), -1)
            values = values.astype(np.float32)
            if values.shape[1] == 1:
                values = np.repeat(values, 3, axis=1)
            elif values.shape[1] == 2:
                values = np.concatenate([values, np.zeros((len(values), 1), np.float32)], axis=1)
            arrays.per_corner[key] = np.ascontiguousarray(values[:, :3][rows])
    return arrays.per_corner[key]


# Beyond this distance of an object's origin from the world's, its world positions are formed and
# handed over in double: the core shades relative to the camera (SPEC 2), so digits that float32
# world coordinates would drop there still count.
FAR_ORIGIN = 1e3


def world_triangles(arrays: MeshArrays, matrix: np.ndarray):
    """World-space (triangles, corner normals) (T, 3, 3): positions by the matrix (float32, or float64
    for an object whose origin lies beyond FAR_ORIGIN), normals by its inverse transpose, float32,
    renormalised (a zero-scale matrix leaves zero normals: the face normal)."""
    far = bool(np.abs(matrix[:3, 3]).max() > FAR_ORIGIN)
    kind = np.float64 if far else np.float32
    linear = matrix[:3, :3].astype(kind)
    offset = matrix[:3, 3].astype(kind)
    positions = arrays.co.astype(kind) @ linear.T + offset
    try:
        normal_matrix = np.linalg.inv(matrix[:3, :3]).astype(np.float32)
    except np.linalg.LinAlgError:
        normal_matrix = np.zeros((3, 3), np.float32)
    n = arrays.normals @ normal_matrix
    length = np.sqrt(np.einsum("ij,ij->i", n, n))[:, None]
    n = np.divide(n, length, out=np.zeros_like(n), where=length > 0)
    return positions[arrays.corners], n[arrays.normal_index]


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
    terms["shadow"] = bool(getattr(light, "use_shadow", True))  # SPEC 13: Cast Shadow
    terms["diffuse"] = scaled(getattr(light, "diffuse_factor", 1.0))
    terms["specular"] = scaled(getattr(light, "specular_factor", 1.0))
    return terms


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


def light_approximations(name: str, light, approximations: ApproximationList) -> None:
    """What light_terms approximates of a Blender light, named."""
    if light.type == "AREA":
        approximations.add("light", name, "area light rendered as a point at its centre with a cosine falloff "
                                          "(a spot of 90 degrees)")
    elif light.type == "SUN" and float(light.angle) > 0.0:
        approximations.add("light", name, f"sun angle ({np.degrees(light.angle):.2f} degrees) ignored: rendered as "
                                          "a distant point")
    radius = float(getattr(light, "shadow_soft_size", 0.0))
    if light.type in {"POINT", "SPOT"} and getattr(light, "use_shadow", False) and radius > 0.0:
        approximations.add("light", name, f"soft shadow (radius {radius:.3g}) rendered hard, cast from the light's "
                                          "centre")


SCENE_TEXTURE_KEYS = ("uv", "corner_color", "textures")


def export_scene(depsgraph, width: int | None = None, height: int | None = None, camera: dict | None = None,
                 geometry_from: dict | None = None, material_keys: list | None = None, textures=None,
                 purpose: str = "render"):
    """The scene dict of SPEC 7 and an ExportReport. Raises ExportError when there is no usable camera.
    `camera`: a SPEC 7 camera to use instead of the scene's (the 3D view's, say). `geometry_from`: an
    earlier scene dict whose meshes still hold: they are taken from it, and only the lights, the
    ambient and the camera are exported again. With `material_keys` (its report's), the materials
    are exported again too; if the objects' slots no longer name the same materials, or textures or
    colour attributes are involved, everything is. `textures`: the TextureCache to pack images
    through (default: the one F12 and the batch tool share). The SPEC 12 keys are present only when
    a material uses a texture or a colour attribute. The report's approximations are also kept, by
    scene, for the Scene Check panel (`purpose` says which export made them)."""
    try:
        return _export_scene(depsgraph, width, height, camera, geometry_from, material_keys,
                             SHARED_TEXTURES if textures is None else textures, purpose)
    except ExportError as error:
        LATEST.set(depsgraph.scene.name, [Approximation("scene", "", str(error))], purpose)
        raise


class _Gathered:
    """What an export collects from the depsgraph's instances, object by object, in their order."""

    def __init__(self, material_export, report):
        self.material_export = material_export
        self.report = report
        self.approximations = report.approximations
        self.meshes = {}  # mesh datablock -> object-space arrays, shared by its instances
        self.positions, self.normals, self.material_ids, self.object_ids = [], [], [], []
        self.casts_shadow = []  # per object: its shadow ray visibility (SPEC 13), one a triangle
        self.uv_parts, self.colour_parts = [], []  # per object: (T, 3, 2) / (T, 3, 3), or None where no material needs them
        self.materials, self.material_inputs, self.material_index = [], [], {}
        self.lights = []

    def material_slot_table(self, obj):
        table = []
        for slot in obj.material_slots or [None]:
            mat = slot.material if slot is not None else None
            key = mat.name_full if mat is not None else None
            if key not in self.material_index:
                self.material_index[key] = len(self.materials)
                terms, inputs = self.material_export.export(mat)
                self.materials.append(terms)
                self.material_inputs.append(inputs)
            table.append(self.material_index[key])
        return np.array(table, dtype=np.int32)

    def per_corner(self, obj_name, mesh, arrays, triangle_materials):
        """The object's UV and colour rows for the materials that read them (None where none does)."""
        uv = colour = None
        used = [(i, self.material_inputs[i]) for i in np.unique(triangle_materials)]
        for index, inputs in used:
            rows = triangle_materials == index
            if inputs.uv_map is not None:
                uv = self._uv_rows(obj_name, mesh, arrays, inputs.uv_map, rows, uv)
            if inputs.attribute is not None:
                colour = self._colour_rows(obj_name, mesh, arrays, inputs.attribute, rows, colour)
        return uv, colour

    def _uv_rows(self, obj_name, mesh, arrays, uv_map, rows, uv):
        values = corner_uv(mesh, arrays, uv_map)
        if uv is None:
            uv = np.zeros((len(rows), 3, 2), np.float32)
        if values is None:
            which = f"UV map '{uv_map}'" if uv_map else "UV map"
            self.approximations.add("object", obj_name, f"has no {which}: its texture is read at (0, 0), as "
                                                        "Blender reads it")
        else:
            uv[rows] = values[rows]
        return uv

    def _colour_rows(self, obj_name, mesh, arrays, attribute, rows, colour):
        values = corner_colour(mesh, arrays, attribute)
        if colour is None:
            colour = np.ones((len(rows), 3, 3), np.float32)
        if values is None:
            kind, name = attribute
            which = f"'{name}'" if name else "to render"
            self.approximations.add("object", obj_name, f"has no colour attribute {which} that can be read as "
                                                        "a colour: black, as Blender renders it")
            colour[rows] = 0.0
        else:
            colour[rows] = values[rows]
        return colour

    def add_instance(self, instance, holdouts, materials_only):
        """One instance: a light, a left-out object (reported), or geometry (with materials_only,
        only its materials, in the order a full export meets them)."""
        obj = instance.object
        original = obj.original
        report, approximations = self.report, self.approximations
        if not instance.show_self:
            return
        if original.hide_render:
            report.skipped_hidden.append(original.name)
            return
        matrix = np.array(instance.matrix_world, dtype=np.float64)
        if obj.type == "LIGHT":
            self.lights.append(light_terms(obj.data, matrix))
            light_approximations(original.name, obj.data, approximations)
            return
        if obj.type not in GEOMETRY_TYPES:
            if obj.type not in NON_RENDERED_TYPES:
                report.skipped_unsupported.append(f"{original.name} ({obj.type.lower()})")
                approximations.add("object", original.name, f"a {obj.type.lower()} object: this renderer cannot "
                                                            "shade it, so it is left out")
            return
        if getattr(original, "is_holdout", False) or original.name in holdouts:
            report.skipped_hidden.append(original.name)
            approximations.add("object", original.name, "holdout: left out, where Blender cuts it out of the image")
            return
        if materials_only:
            self.material_slot_table(obj)
            return
        self.add_geometry(obj, original, matrix, self.material_slot_table(obj))

    def add_geometry(self, obj, original, matrix, table):
        """A geometry object's triangles in world space, its materials' per-corner rows, its shadow flag."""
        report = self.report
        owns_mesh = obj.type != "MESH"
        mesh = obj.to_mesh() if owns_mesh else obj.data
        try:
            key = mesh.as_pointer() if not owns_mesh else None
            arrays = self.meshes.get(key) if key is not None else None
            if arrays is None:
                arrays = mesh_arrays(mesh)
                if key is not None:
                    self.meshes[key] = arrays
                report.meshes += 1
            triangle_materials = table[np.clip(arrays.slots, 0, len(table) - 1)]
            uv, colour = self.per_corner(original.name, mesh, arrays, triangle_materials) if len(arrays.corners) else \
                (None, None)
        finally:
            if owns_mesh:
                obj.to_mesh_clear()
        if len(arrays.corners) == 0:
            return
        world, world_normals = world_triangles(arrays, matrix)
        self.positions.append(world)
        self.normals.append(world_normals)
        self.material_ids.append(triangle_materials)
        self.object_ids.append(np.full(len(world), report.instances, dtype=np.int32))
        self.casts_shadow.append(np.full(len(world), bool(getattr(original, "visible_shadow", True)), dtype=np.uint8))
        self.uv_parts.append(uv)
        self.colour_parts.append(colour)
        report.instances += 1

    def take_geometry(self, geometry_from):
        """The kept export's triangle arrays in place of the (not gathered) meshes'."""
        self.positions = [geometry_from["triangles"]] if len(geometry_from["triangles"]) else []
        self.normals = [geometry_from["normals"]] if self.positions else []
        self.material_ids = [geometry_from["material"]] if self.positions else []
        self.object_ids = [geometry_from["object"]] if self.positions else []
        self.casts_shadow = [geometry_from["casts_shadow"]] if self.positions and "casts_shadow" in geometry_from \
            else []

    def triangle_arrays(self):
        """The scene's triangle keys: the objects' arrays joined (one object's as they are)."""
        positions, normals = self.positions, self.normals
        return {
            "triangles": (positions[0] if len(positions) == 1 else np.concatenate(positions)) if positions else
            np.zeros((0, 3, 3), np.float32),
            "normals": (normals[0] if len(normals) == 1 else np.concatenate(normals)) if normals else
            np.zeros((0, 3, 3), np.float32),
            "material": np.concatenate(self.material_ids) if self.material_ids else np.zeros(0, np.int32),
            "object": np.concatenate(self.object_ids) if self.object_ids else np.zeros(0, np.int32),
        }


def _export_scene(depsgraph, width, height, camera, geometry_from, material_keys, textures, purpose):
    materials_changed = geometry_from is not None and material_keys is not None
    scene = depsgraph.scene
    if width is None or height is None:
        width, height = render_size(scene)
    if camera is None:
        camera = camera_terms(depsgraph, width, height)
    report = ExportReport()
    approximations = report.approximations
    holdouts = _holdout_objects(getattr(depsgraph, "view_layer", None))
    material_export = MaterialExport(TextureTable(textures, approximations))
    gathered = _Gathered(material_export, report)
    for instance in depsgraph.object_instances:
        gathered.add_instance(instance, holdouts, materials_only=geometry_from is not None)

    material_inputs, material_index = gathered.material_inputs, gathered.material_index
    textured = any(i.uv_map is not None or i.attribute is not None for i in material_inputs)
    if geometry_from is not None:
        had_textures = any(k in geometry_from for k in SCENE_TEXTURE_KEYS)
        if materials_changed and (list(material_index) != list(material_keys) or textured or had_textures):
            # Slots were reassigned, or the materials read per-corner data: export the meshes again.
            return _export_scene(depsgraph, width, height, camera, None, None, textures, purpose)
        gathered.take_geometry(geometry_from)
        if not materials_changed:  # the lights moved: the materials, textures and per-corner data stand
            gathered.materials = list(geometry_from["materials"])
            textured = False
    if not gathered.positions:
        report.warnings.append("The scene has no visible mesh objects: the frame is empty")
    if not gathered.lights:
        approximations.add("scene", "", "no lights: only emission and the world's ambient show")
    scene_dict = gathered.triangle_arrays()
    report.triangles = len(scene_dict["triangles"])
    report.lights = len(gathered.lights)
    scene_dict.update({
        "materials": gathered.materials or [dict(DEFAULT_MATERIAL)],
        "lights": gathered.lights,
        "camera": camera,
        "ambient": world_ambient(scene.world, approximations),
    })
    # Only where some object casts none: without the key every triangle does.
    if gathered.casts_shadow and not all(part.all() for part in gathered.casts_shadow):
        scene_dict["casts_shadow"] = np.concatenate(gathered.casts_shadow)
    if geometry_from is not None and not materials_changed:
        scene_dict.update({k: geometry_from[k] for k in SCENE_TEXTURE_KEYS if k in geometry_from})
    elif textured:
        scene_dict.update(_texture_keys(material_inputs, material_export.table.arrays, gathered.uv_parts,
                                        gathered.colour_parts, [len(p) for p in gathered.positions]))
    report.material_keys = list(material_index) if geometry_from is None or materials_changed else []
    LATEST.set(scene.name, approximations, purpose)
    return scene_dict, report


def _texture_keys(material_inputs, texture_arrays, uv_parts, colour_parts, counts) -> dict:
    """SPEC 12's scene keys: uv where a material has a texture, corner_color where one reads a colour
    attribute; objects without them get zeros and ones."""
    keys = {}
    if any(i.uv_map is not None for i in material_inputs):
        keys["uv"] = _joined(uv_parts, counts, (3, 2), 0.0)
        keys["textures"] = list(texture_arrays)
    if any(i.attribute is not None for i in material_inputs):
        keys["corner_color"] = _joined(colour_parts, counts, (3, 3), 1.0)
    return keys


def _joined(parts, counts, shape, fill) -> np.ndarray:
    if not parts:
        return np.zeros((0,) + shape, np.float32)
    return np.concatenate([p if p is not None else np.full((n,) + shape, fill, np.float32)
                           for p, n in zip(parts, counts)])
