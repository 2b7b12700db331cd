"""Blender materials and images -> SPEC 7 and 12 materials and textures (uses bpy).

The node trees mapped as Blender renders them: an Image Texture on the Principled BSDF's Base Color
(directly, or through a Mix / MixRGB with a constant: a Multiply is a tint, a Mix or Add is affine in
the texture and baked into its texels, exactly), a Color Attribute or Attribute there, or the product
of both. Other blends with a constant keep the texture's mean colour, named. Anything else feeding a socket the mapping reads becomes its mean or the socket's
value, and an approximation naming the material and the node. Images are packed once and kept
while they are unchanged.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

import bpy
import numpy as np

from ..io import material_mapping, textures
from ..io.approximations import ApproximationList

DEFAULT_MATERIAL = {"ambient": (0.8, 0.8, 0.8), "diffuse": (0.8, 0.8, 0.8), "specular": (0.5, 0.5, 0.5),
                    "emission": (0.0, 0.0, 0.0), "shininess": material_mapping.shininess_from_roughness(0.5)}
INTERPOLATION = {"Linear": "linear", "Closest": "closest"}
EXTENSION = {"REPEAT": "repeat", "EXTEND": "extend", "CLIP": "clip"}
# Principled features this renderer does not model: (socket names across versions, neutral value, name).
UNMODELLED = ((("Alpha",), 1.0, "transparency"), (("Transmission Weight", "Transmission"), 0.0, "transmission"),
              (("Coat Weight", "Clearcoat"), 0.0, "coat"), (("Sheen Weight", "Sheen"), 0.0, "sheen"),
              (("Subsurface Weight", "Subsurface"), 0.0, "subsurface scattering"))


@dataclass
class PackedImage:
    texture: np.ndarray   # SPEC 12 texture: uint8 sRGB or float32 linear, row 0 at the top
    mean: tuple           # its mean linear RGB
    notes: list           # what its conversion approximated


def _image_key(image) -> tuple:
    packed = image.packed_file
    return (image.source, image.filepath_raw, tuple(image.size), image.colorspace_settings.name, image.is_float,
            image.channels, packed.size if packed is not None else None, image.is_dirty,
            (image.generated_type, tuple(image.generated_color), image.generated_width, image.generated_height)
            if image.source == "GENERATED" else None)


class TextureCache:
    """Packed images by name, reused while the image is unchanged. A saved or packed image is known by
    its file, size and colour space; an edited (dirty) one is packed again at every export unless the
    caller is told of its edits (`trust_dirty`: the viewport, through depsgraph updates, `invalidate`)."""

    def __init__(self, trust_dirty: bool = False):
        self.trust_dirty = trust_dirty
        self._lock = threading.Lock()
        self._entries = {}  # name_full -> (key, PackedImage)
        self._baked = {}    # (name_full, affine) -> (the PackedImage it was baked from, texture)
        self.packs = 0      # images read from Blender so far (the tests count them)

    def invalidate(self, names) -> None:
        with self._lock:
            for name in names:
                self._entries.pop(name, None)

    def baked(self, image, affine: tuple) -> np.ndarray | None:
        """The image's texture through a Mix with a constant (textures.baked; affine = (scale, offset,
        clamp)), reused while the image is unchanged; None when it has no pixels."""
        packed = self.packed(image)
        if packed is None:
            return None
        key = (image.name_full, affine)
        with self._lock:
            entry = self._baked.get(key)
        if entry is not None and entry[0] is packed:
            return entry[1]
        texture = textures.baked(packed.texture, *affine)
        with self._lock:
            self._baked[key] = (packed, texture)
        return texture

    def packed(self, image) -> PackedImage | None:
        """None when Blender has no pixels for it (a missing file, say)."""
        key = _image_key(image)
        with self._lock:
            entry = self._entries.get(image.name_full)
        if entry is not None and entry[0] == key and (self.trust_dirty or not image.is_dirty):
            return entry[1]
        width, height = image.size
        channels = image.channels
        if width == 0 or height == 0 or channels == 0 or not image.has_data:
            return None
        pixels = np.empty(width * height * channels, dtype=np.float32)
        image.pixels.foreach_get(pixels)
        texture, notes = textures.image_texture(pixels, width, height, channels, image.is_float,
                                                image.colorspace_settings.name)
        packed = PackedImage(texture, textures.linear_mean(texture), notes)
        with self._lock:
            self._entries[image.name_full] = (_image_key(image), packed)
            self.packs += 1
        return packed


SHARED_TEXTURES = TextureCache()  # F12, Render Animation and the batch tool


class TextureTable:
    """One export's `textures` list: each image once, in the order the materials meet it."""

    def __init__(self, cache: TextureCache, approximations: ApproximationList):
        self.cache, self.approximations = cache, approximations
        self.arrays, self._index = [], {}

    def packed(self, image) -> PackedImage | None:
        packed = self.cache.packed(image)
        if packed is None:
            self.approximations.add("image", image.name, "has no pixels (is its file missing?): the material's "
                                                          "colour is used instead")
            return None
        for note in packed.notes:
            self.approximations.add("image", image.name, note)
        if image.source == "TILED":
            self.approximations.add("image", image.name, "UDIM tiles: only the first tile is read")
        elif image.source in ("SEQUENCE", "MOVIE"):
            self.approximations.add("image", image.name, f"{image.source.lower()}: the frame loaded now is read")
        return packed

    def index(self, image, affine: tuple | None = None) -> int | None:
        """The texture's index; with `affine` (scale, offset, clamp), the image baked through a Mix."""
        key = (image.name_full, affine)
        if key not in self._index:
            texture = self.cache.baked(image, affine) if affine is not None else None
            packed = self.packed(image)
            if packed is None:
                return None
            self._index[key] = len(self.arrays)
            self.arrays.append(texture if affine is not None else packed.texture)
        return self._index[key]


@dataclass
class MaterialInputs:
    """What a material needs of each mesh that uses it, beside its SPEC 7 terms."""

    uv_map: str | None = None      # the UV map its texture reads ("" the active render map); None: no texture
    attribute: tuple | None = None  # ("color", name) a Color Attribute ("" the default one), ("attribute", name)


# ---- node trees


def _linked(socket):
    """(node, output socket) linked into an input, through reroutes; None when unlinked."""
    seen = 0
    while socket.is_linked and seen < 64:
        link = socket.links[0]
        if getattr(link, "is_muted", False) or not link.is_valid:
            return None
        node = link.from_node
        if node.type != "REROUTE":
            return node, link.from_socket
        socket, seen = node.inputs[0], seen + 1
    return None


def _value(socket):
    value = socket.default_value
    return tuple(value) if hasattr(value, "__len__") else float(value)


def _mix_sockets(node):
    """(factor, A, B) colour sockets of a Mix (3.4 and later) or a legacy MixRGB node; None otherwise."""
    if node.type == "MIX_RGB":
        return node.inputs[0], node.inputs[1], node.inputs[2]
    if node.type == "MIX" and node.data_type == "RGBA":
        by_id = {s.identifier: s for s in node.inputs}
        return by_id["Factor_Float"], by_id["A_Color"], by_id["B_Color"]
    return None


class _Unsupported(Exception):
    def __init__(self, node, why: str = ""):
        super().__init__(why)
        self.node, self.why = node, why


@dataclass
class _Albedo:
    """A base colour the core renders exactly: tint x texture (or 1) x colour attribute (or 1)."""

    tint: tuple = (1.0, 1.0, 1.0)
    image_node: object = None
    attribute: tuple | None = None
    notes: list = field(default_factory=list)  # (node, message): approximations inside a mapped tree
    affine: tuple | None = None  # (scale, offset, clamp): the texture is scale * image + offset (a Mix)

    def mean_through(self, image_mean):
        """The texture's mean, from its image's."""
        if self.affine is None:
            return image_mean
        scale, offset, _ = self.affine
        return tuple(s * m + o for s, m, o in zip(scale, image_mean, offset))

    @property
    def constant(self) -> bool:
        return self.image_node is None and self.attribute is None

    def times(self, other: "_Albedo", node) -> "_Albedo":
        if (self.image_node is not None and other.image_node is not None) or \
                (self.attribute is not None and other.attribute is not None):
            raise _Unsupported(node, "multiplies two textures or two attributes")
        return _Albedo(tuple(a * b for a, b in zip(self.tint, other.tint)), self.image_node or other.image_node,
                       self.attribute or other.attribute, self.notes + other.notes, self.affine or other.affine)


def _source_albedo(node, output):
    """The albedo a source node gives (an image, a colour attribute, a constant), or None for others."""
    if node.type == "TEX_IMAGE" and output.name == "Color" and node.image is not None:
        return _Albedo(image_node=node)
    if node.type == "VERTEX_COLOR" and output.name == "Color":
        return _Albedo(attribute=("color", node.layer_name))
    if node.type == "ATTRIBUTE" and node.attribute_type == "GEOMETRY" and output.name in ("Color", "Vector"):
        return _Albedo(attribute=("attribute", node.attribute_name))
    if node.type == "RGB":
        return _Albedo(tint=tuple(output.default_value)[:3])
    return None


def _multiplied(node, f: float, a, b):
    """A Multiply blend that stays one texture times a tint, or None where it is not of that form."""
    if f == 1.0:
        return a.times(b, node)
    if b.constant:  # a * lerp(1, b, f)
        return a.times(_Albedo(tint=tuple(1.0 + (c - 1.0) * f for c in b.tint)), node)
    if a.constant:
        raise _Unsupported(node, "multiplies by a partial factor")
    return None


class NodeMapper:
    """Reads one material's node tree; `mean_of(image)` gives an image's mean linear colour (or None)."""

    def __init__(self, mean_of):
        self.mean_of = mean_of

    def input_albedo(self, socket, depth: int) -> _Albedo:
        source = _linked(socket)
        if source is None:
            return _Albedo(tint=tuple(_value(socket))[:3])
        return self.albedo(*source, depth + 1)

    def albedo(self, node, output, depth: int = 0) -> _Albedo:
        if depth > 32 or node.mute:
            raise _Unsupported(node, "is muted" if node.mute else "nests too deep")
        source = _source_albedo(node, output)
        return source if source is not None else self._mix_albedo(node, depth)

    def _mix_albedo(self, node, depth: int) -> _Albedo:
        """A Mix (or MixRGB) node of two albedos, at a constant factor."""
        sockets = _mix_sockets(node)
        if sockets is None:
            raise _Unsupported(node)
        factor_socket, a_socket, b_socket = sockets
        if _linked(factor_socket) is not None:
            raise _Unsupported(node, "has a linked factor")
        f = min(max(float(factor_socket.default_value), 0.0), 1.0)
        a, b = self.input_albedo(a_socket, depth), self.input_albedo(b_socket, depth)
        blend = node.blend_type
        if a.constant and b.constant:
            mixed = textures.mix(blend, f, a.tint, b.tint)
            if mixed is None:
                raise _Unsupported(node, f"blends by {blend.lower()}")
            return _Albedo(tint=mixed)
        if f == 0.0:
            return a
        if blend == "MIX" and f == 1.0:
            return b
        if blend == "MULTIPLY":
            product = _multiplied(node, f, a, b)
            if product is not None:
                return product
        return self._texture_with_constant(node, blend, f, a, b)

    def _texture_with_constant(self, node, blend: str, f: float, a: _Albedo, b: _Albedo) -> _Albedo:
        """A blend of one image texture with a constant colour: exact where it is affine in the
        texture, else the texture tinted to the blend's mean colour (a note says so)."""
        textured, constant = (a, b) if b.constant else (b, a) if a.constant else (None, None)
        if textured is None or textured.attribute is not None or textured.image_node is None:
            raise _Unsupported(node, f"blends two textured inputs by {blend.lower()}")
        affine = textures.affine_blend(blend, f, constant.tint, texture_first=textured is a)
        if affine is not None and textured.attribute is None:
            return self._baked_mix(node, textured, affine)
        mean = self.mean_of(textured.image_node.image)
        if mean is None:
            raise _Unsupported(node)
        texture_mean = tuple(m * t for m, t in zip(mean, textured.tint))
        tint = textures.tint_keeping_mean(blend, f, constant.tint, texture_mean, texture_first=textured is a)
        result = textured.times(_Albedo(tint=tint), node)
        result.notes.append((node, f"{blend.lower()} of the texture with a constant colour at factor {f:.2f} is "
                                   "rendered as the texture tinted to the same mean colour"))
        return result

    @staticmethod
    def _baked_mix(node, textured: _Albedo, affine: tuple) -> _Albedo:
        """A Mix or Add of tint * (s T + o) with a constant, as one texture s' T + o' (tint 1), exactly."""
        scale, offset = affine
        s, o = textured.affine[:2] if textured.affine is not None else ((1.0,) * 3, (0.0,) * 3)
        clamp = bool(getattr(node, "use_clamp", False) or getattr(node, "clamp_result", False))
        clamp = clamp or (textured.affine is not None and textured.affine[2])
        t = textured.tint
        return _Albedo(image_node=textured.image_node, notes=list(textured.notes),
                       affine=(tuple(k * ti * si for k, ti, si in zip(scale, t, s)),
                               tuple(k * ti * oi + c for k, ti, oi, c in zip(scale, t, o, offset)), clamp))

    def mean(self, node, output, depth: int = 0):
        """The linear colour a node's output averages to, where it is known; None otherwise."""
        if depth > 32 or node.mute:
            return None
        if node.type == "TEX_IMAGE" and node.image is not None and output.name == "Color":
            return self.mean_of(node.image)
        if node.type in ("RGB", "VALUE"):
            value = _value(output)
            return tuple(value)[:3] if isinstance(value, tuple) else (value,) * 3
        if node.type.startswith("TEX_") and output.name in ("Color", "Fac"):
            colours = {s.name: tuple(s.default_value) for s in node.inputs
                       if s.type == "RGBA" and _linked(s) is None}
            return textures.procedural_mean(node.type, colours)
        sockets = _mix_sockets(node)
        if sockets is not None and _linked(sockets[0]) is None:
            means = []
            for socket in sockets[1:]:
                source = _linked(socket)
                means.append(tuple(_value(socket))[:3] if source is None else self.mean(*source, depth + 1))
            if None not in means:
                return textures.mix(node.blend_type, float(sockets[0].default_value), means[0], means[1])
        return None


def principled_node(material):
    """(the Principled BSDF the material shades with or None, the node on its output's Surface if that is
    something else)."""
    # Blender 5 always shades with nodes (and deprecates use_nodes); before it, use_nodes chooses.
    uses_nodes = bpy.app.version >= (5, 0, 0) or material.use_nodes
    tree = material.node_tree if uses_nodes else None
    if tree is None:
        return None, None
    surface = None
    for node in tree.nodes:
        if node.type == "OUTPUT_MATERIAL" and node.is_active_output:
            linked = _linked(node.inputs["Surface"])
            if linked is not None and linked[0].type == "BSDF_PRINCIPLED":
                return linked[0], None
            surface = linked[0] if linked is not None else None
    principled = [n for n in tree.nodes if n.type == "BSDF_PRINCIPLED"]
    return (principled[0] if principled else None), surface


# The Principled BSDF inputs MaterialExport._principled reads (each by its names from Blender 3.4 to
# 5.x); the material panel shows these and lists the rest as ignored.
PRINCIPLED_INPUTS_READ = (("Base Color",), ("Metallic",), ("Roughness",), ("Specular IOR Level", "Specular"),
                          ("Specular Tint",), ("Emission Color", "Emission"), ("Emission Strength",))


def _socket(node, *names):
    for name in names:
        if name in node.inputs:
            return node.inputs[name]
    return None


def _node_label(node) -> str:
    return node.label or node.name


class MaterialExport:
    """Exports one scene's materials: SPEC 7 terms (with SPEC 12's texture keys), what each needs of
    the meshes, and the approximations made."""

    def __init__(self, table: TextureTable):
        self.table = table
        self.approximations = table.approximations

    def _mean_of(self, image):
        packed = self.table.packed(image)
        return packed.mean if packed is not None else None

    def export(self, material) -> tuple[dict, MaterialInputs]:
        if material is None:
            return dict(DEFAULT_MATERIAL), MaterialInputs()
        override = getattr(material, "adaptive_shading", None)
        if override is not None and override.use_override:
            return {"ambient": tuple(override.ambient), "diffuse": tuple(override.diffuse),
                    "specular": tuple(override.specular), "emission": tuple(override.emission),
                    "shininess": float(override.shininess)}, MaterialInputs()
        node, surface = principled_node(material)
        if surface is not None:
            self.approximations.add("material", material.name, f"the surface shader is a {surface.bl_label}, not a "
                                    "Principled BSDF: shaded as " + ("the tree's Principled BSDF" if node is not None
                                                                    else "the material's viewport colour"),
                                    _node_label(surface))
        if node is None:
            return material_mapping.principled_to_phong(
                tuple(material.diffuse_color)[:3], float(material.metallic), float(material.roughness),
                float(material.specular_intensity)), MaterialInputs()
        return self._principled(material, node)

    def _read(self, material, node, names, default):
        """A socket's value for the mapping: its own, or for a link its source's mean, else its value, with
        an approximation naming the source."""
        socket = _socket(node, *names)
        if socket is None:
            return default
        value = _value(socket)
        source = _linked(socket)
        if source is None:
            return value
        colour = isinstance(value, tuple)
        mapper = NodeMapper(self._mean_of)
        mean = mapper.mean(*source)
        if mean is not None:
            value = tuple(mean) if colour else textures.luminance(mean)
            shown = ", ".join(f"{v:.3f}" for v in value) if colour else f"{value:.3f}"
            instead = f"its mean value ({shown})"
        else:
            instead = "the socket's own value"
        self.approximations.add("material", material.name, f"{socket.name} is fed by a {source[0].bl_label} node: "
                                f"rendered with {instead}", _node_label(source[0]))
        return value

    def _principled(self, material, node) -> tuple[dict, MaterialInputs]:
        name = material.name
        inputs = MaterialInputs()
        base_socket = node.inputs["Base Color"]
        base = tuple(_value(base_socket))[:3]
        albedo = None
        source = _linked(base_socket)
        if source is not None:
            try:
                albedo = NodeMapper(self._mean_of).albedo(*source)
            except _Unsupported as unsupported:
                mean = NodeMapper(self._mean_of).mean(*source)
                instead = ("its mean colour (" + ", ".join(f"{v:.3f}" for v in mean) + ")") if mean is not None \
                    else "the socket's own colour"
                why = f" ({unsupported.node.bl_label} {unsupported.why})" if unsupported.why else \
                    f" (a {unsupported.node.bl_label} node)"
                self.approximations.add("material", name, f"Base Color is fed by a tree this renderer cannot "
                                        f"texture{why}: rendered with {instead}", _node_label(unsupported.node))
                base = tuple(mean)[:3] if mean is not None else base
        terms_extra = {}
        specular_base = None
        if albedo is not None:
            for note_node, message in albedo.notes:
                self.approximations.add("material", name, message, _node_label(note_node))
            base = albedo.tint
            if albedo.image_node is not None:
                sampling = self._image_sampling(material, albedo.image_node, albedo.affine)
                if sampling is None:  # no pixels: the socket's own colour, as with no texture
                    base = tuple(_value(base_socket))[:3]
                else:
                    terms_extra["diffuse_texture"], inputs.uv_map = sampling
                    mean = albedo.mean_through(self._mean_of(albedo.image_node.image))
                    specular_base = tuple(m * t for m, t in zip(mean, base))
            if albedo.attribute is not None:
                terms_extra["use_corner_color"] = True
                inputs.attribute = albedo.attribute
        metallic = self._read(material, node, ("Metallic",), 0.0)
        roughness = self._read(material, node, ("Roughness",), 0.5)
        specular = self._read(material, node, ("Specular IOR Level", "Specular"), 0.5)
        tint = self._read(material, node, ("Specular Tint",), (1.0, 1.0, 1.0))
        emission = self._read(material, node, ("Emission Color", "Emission"), (0.0, 0.0, 0.0, 1.0))
        strength = self._read(material, node, ("Emission Strength",), 1.0 if "Emission" in node.inputs else 0.0)
        terms = material_mapping.principled_to_phong(base, metallic, roughness, specular, tint, emission[:3], strength)
        if terms_extra and metallic > 0.0:
            # The core textures ambient and diffuse; a metal's specular colour is its base colour.
            terms["specular"] = material_mapping.principled_to_phong(
                specular_base or base, metallic, roughness, specular, tint)["specular"]
            self.approximations.add("material", name, "a metallic surface's specular colour is not textured: "
                                    "it takes the " + ("texture's mean colour" if specular_base else
                                                       "colour without the colour attribute"))
        normal = _socket(node, "Normal")
        normal_source = _linked(normal) if normal is not None else None
        if normal_source is not None:
            kind = {"NORMAL_MAP": "normal map", "BUMP": "bump map"}.get(normal_source[0].type, "Normal input")
            self.approximations.add("material", name, f"{kind} ignored: shaded with the mesh's normals",
                                    _node_label(normal_source[0]))
        for names, neutral, feature in UNMODELLED:
            socket = _socket(node, *names)
            if socket is None:
                continue
            if _linked(socket) is not None or abs(float(socket.default_value) - neutral) > 1e-6:
                self.approximations.add("material", name, f"{feature} ({socket.name}) is not rendered: the surface "
                                        "is shaded as opaque Phong", _node_label(node))
        return {**terms, **terms_extra}, inputs

    def _image_sampling(self, material, image_node, affine=None):
        """({"texture", "interpolation", "extension"}, uv map name) for an Image Texture node (through a Mix
        baked as `affine`); None when its image has no pixels."""
        index = self.table.index(image_node.image, affine)
        if index is None:
            return None
        name, label = material.name, _node_label(image_node)
        interpolation = INTERPOLATION.get(image_node.interpolation)
        if interpolation is None:
            interpolation = "linear"
            self.approximations.add("material", name, f"{image_node.interpolation} interpolation is rendered as "
                                    "Linear", label)
        extension = EXTENSION.get(image_node.extension)
        if affine is not None and extension == "clip" and any(abs(o) > 0.0 for o in affine[1]):
            self.approximations.add("material", name, "outside a Clip image the Mix's constant colour is not "
                                    "rendered: black, as the image", label)
        if extension is None:
            extension = "repeat"
            self.approximations.add("material", name, f"{image_node.extension.capitalize()} extension is rendered "
                                    "as Repeat", label)
        if image_node.projection != "FLAT":
            self.approximations.add("material", name, f"{image_node.projection.capitalize()} projection is "
                                    "rendered as Flat (the UV map)", label)
        uv_map = ""
        vector = _linked(image_node.inputs["Vector"])
        if vector is not None:
            source, output = vector
            if source.type == "UVMAP":
                uv_map = source.uv_map
            elif not (source.type == "TEX_COORD" and output.name == "UV"):
                self.approximations.add("material", name, f"texture coordinates from a {source.bl_label} node are "
                                        "ignored: the active render UV map is used", _node_label(source))
        return {"texture": index, "interpolation": interpolation, "extension": extension}, uv_map


def world_ambient(world, approximations: ApproximationList) -> tuple:
    if world is None:
        return (0.0, 0.0, 0.0)
    uses_nodes = bpy.app.version >= (5, 0, 0) or world.use_nodes
    tree = world.node_tree if uses_nodes else None
    if tree is not None:
        for node in tree.nodes:
            if node.type == "BACKGROUND":
                colour = node.inputs["Color"].default_value
                source = _linked(node.inputs["Color"])
                if source is not None:
                    mean = NodeMapper(lambda image: None).mean(*source)
                    colour = tuple(mean) if mean is not None else colour
                    approximations.add("world", world.name, f"the background colour is fed by a {source[0].bl_label} "
                                       "node: the ambient is " + ("its mean" if mean is not None else
                                                                  "the socket's own colour"), _node_label(source[0]))
                strength = float(node.inputs["Strength"].default_value)
                return tuple(max(float(c) * strength, 0.0) for c in colour[:3])
    return tuple(max(float(c), 0.0) for c in world.color[:3])
