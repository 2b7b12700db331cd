"""Textures, UV maps and colour attributes exported from real Blender (SPEC 12), and the approximations
named on the way."""

import math

import bpy
import numpy as np
import pytest

from addon.blender import materials as material_export
from addon.blender.extraction import export_scene
from addon.io.textures import srgb_to_linear

from .conftest import add_light, add_mesh, export

QUAD = [(-1, 0, -1), (1, 0, -1), (1, 0, 1), (-1, 0, 1)]
QUAD_UV = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]  # per vertex, so per loop of the one face


def node_material(name):
    mat = bpy.data.materials.new(name)
    if bpy.app.version < (5, 0, 0):
        mat.use_nodes = True
    return mat, mat.node_tree, mat.node_tree.nodes["Principled BSDF"]


def image_with_pixels(name, rgba, float_buffer=False, colour_space=None, pack=True):
    """An image holding `rgba` (h, w, 4), row 0 at the BOTTOM as Blender stores it."""
    h, w = rgba.shape[:2]
    image = bpy.data.images.new(name, w, h, alpha=True, float_buffer=float_buffer)
    if colour_space:
        image.colorspace_settings.name = colour_space
    image.pixels.foreach_set(np.ascontiguousarray(rgba, dtype=np.float32).ravel())
    if pack:
        image.pack()
    return image


def textured_quad(scene, image, name="Textured", uv=QUAD_UV, link_base=True):
    mat, tree, principled = node_material(name)
    node = tree.nodes.new("ShaderNodeTexImage")
    node.image = image
    if link_base:
        tree.links.new(node.outputs["Color"], principled.inputs["Base Color"])
    obj = add_mesh(scene, "Quad", QUAD, [(0, 1, 2, 3)], materials=[mat])
    layer = obj.data.uv_layers.new(name="UVMap")
    layer.data.foreach_set("uv", np.array(uv, np.float32).ravel())
    add_light(scene, "POINT")
    return obj, mat, node


def random_rgba(h, w, seed=1):
    rng = np.random.default_rng(seed)
    rgba = rng.random((h, w, 4)).astype(np.float32)
    rgba[..., 3] = 1.0
    return rgba


def texts(report):
    return [a.text() for a in report.approximations]


def test_an_untextured_scene_has_no_texture_keys(scene):
    mat, _, _ = node_material("Plain")
    add_mesh(scene, "Quad", QUAD, [(0, 1, 2, 3)], materials=[mat])
    add_light(scene, "POINT")
    scene_dict, report = export()
    assert not {"uv", "corner_color", "textures"} & set(scene_dict)
    assert all("diffuse_texture" not in m and "use_corner_color" not in m for m in scene_dict["materials"])
    assert report.approximations == []


def test_a_packed_byte_srgb_image_is_uint8_with_row_0_at_the_top(scene):
    rgba = np.round(random_rgba(3, 5) * 255) / 255  # byte values, as a byte image stores them
    image = image_with_pixels("Noise", rgba)
    _, _, node = textured_quad(scene, image)
    node.interpolation, node.extension = "Closest", "CLIP"
    scene_dict, report = export()
    (texture,) = scene_dict["textures"]
    assert texture.dtype == np.uint8 and texture.shape == (3, 5, 3)
    expected = np.rint(np.flipud(rgba)[..., :3] * 255).astype(np.uint8)  # not linearised, top row first
    assert np.array_equal(texture, expected)
    material = scene_dict["materials"][scene_dict["material"][0]]
    assert material["diffuse_texture"] == {"texture": 0, "interpolation": "closest", "extension": "clip"}
    assert material["diffuse"] == pytest.approx((1.0, 1.0, 1.0))  # the texture is the base colour
    # Each triangle corner's UV, (T, 3, 2), in the corners' order of the triangles.
    uv, tris = scene_dict["uv"], scene_dict["triangles"]
    assert uv.dtype == np.float32 and uv.shape == (2, 3, 2)
    by_position = {(-1, -1): (0, 0), (1, -1): (1, 0), (1, 1): (1, 1), (-1, 1): (0, 1)}
    for t in range(2):
        for c in range(3):
            assert tuple(uv[t, c]) == by_position[(round(tris[t, c, 0]), round(tris[t, c, 2]))]
    assert report.approximations == []


@pytest.mark.parametrize("colour_space", ["Non-Color", "Linear Rec.709" if bpy.app.version >= (4, 0, 0) else "Linear"])
def test_byte_data_and_linear_images_are_float32_as_stored(scene, colour_space):
    rgba = np.round(random_rgba(4, 2, seed=3) * 255) / 255
    image = image_with_pixels("Data", rgba, colour_space=colour_space)
    textured_quad(scene, image)
    scene_dict, _ = export()
    (texture,) = scene_dict["textures"]
    assert texture.dtype == np.float32 and texture.shape == (4, 2, 3)
    assert np.allclose(texture, np.flipud(rgba)[..., :3], atol=1e-6)


def test_a_float_image_is_float32_linear(scene):
    rgba = random_rgba(2, 3, seed=4) * 3.0  # over 1: an HDR texture
    rgba[..., 3] = 1.0
    image = image_with_pixels("HDR", rgba, float_buffer=True, pack=False)
    textured_quad(scene, image)
    scene_dict, _ = export()
    (texture,) = scene_dict["textures"]
    assert texture.dtype == np.float32
    assert np.allclose(texture, np.flipud(rgba)[..., :3], atol=1e-6)


def test_an_unknown_colour_space_is_decoded_as_srgb_and_named(scene):
    image = image_with_pixels("Filmic", random_rgba(2, 2), colour_space="Filmic sRGB")
    textured_quad(scene, image)
    scene_dict, report = export()
    assert scene_dict["textures"][0].dtype == np.uint8
    assert any(t.startswith("Image 'Filmic'") and "Filmic sRGB" in t and "sRGB" in t for t in texts(report))


def test_an_image_is_packed_once_while_unchanged(scene):
    image = image_with_pixels("Once", random_rgba(8, 8))
    textured_quad(scene, image)
    cache = material_export.TextureCache()
    exported = lambda: export_scene(bpy.context.evaluated_depsgraph_get(), textures=cache)[0]
    first, second = exported(), exported()
    assert cache.packs == 1 and second["textures"][0] is first["textures"][0]
    image.colorspace_settings.name = "Non-Color"  # a change of what the pixels mean packs it again
    third = exported()
    assert cache.packs == 2 and third["textures"][0].dtype == np.float32


def test_node_interpolation_extension_and_coordinates_are_mapped_or_named(scene):
    image = image_with_pixels("Tiles", random_rgba(2, 2))
    _, _, node = textured_quad(scene, image, name="Tiles")
    node.interpolation, node.extension = "Cubic", "EXTEND"
    coords = node.id_data.nodes.new("ShaderNodeTexCoord")
    node.id_data.links.new(coords.outputs["Generated"], node.inputs["Vector"])
    scene_dict, report = export()
    material = scene_dict["materials"][0]
    assert material["diffuse_texture"]["interpolation"] == "linear"
    assert material["diffuse_texture"]["extension"] == "extend"
    found = texts(report)
    assert any(t.startswith("Material 'Tiles', node 'Image Texture'") and "Cubic" in t for t in found)
    assert any(t.startswith("Material 'Tiles', node 'Texture Coordinate'") for t in found)
    if "MIRROR" in [e.identifier for e in node.bl_rna.properties["extension"].enum_items]:  # 4.1 and later
        node.extension = "MIRROR"
        scene_dict, report = export()
        assert scene_dict["materials"][0]["diffuse_texture"]["extension"] == "repeat"
        assert any("Mirror extension" in t for t in texts(report))


def test_a_uv_map_node_picks_the_map(scene):
    image = image_with_pixels("Second", random_rgba(2, 2))
    obj, mat, node = textured_quad(scene, image)
    second = obj.data.uv_layers.new(name="Second")
    second.data.foreach_set("uv", np.full(8, 0.25, np.float32))
    uv_node = mat.node_tree.nodes.new("ShaderNodeUVMap")
    uv_node.uv_map = "Second"
    mat.node_tree.links.new(uv_node.outputs["UV"], node.inputs["Vector"])
    scene_dict, report = export()
    assert np.array_equal(scene_dict["uv"], np.full((2, 3, 2), 0.25, np.float32))
    uv_node.uv_map = "Missing"
    scene_dict, report = export()
    assert np.array_equal(scene_dict["uv"], np.zeros((2, 3, 2), np.float32))
    assert any(t.startswith("Object 'Quad'") and "'Missing'" in t for t in texts(report))


def test_a_multiply_by_a_constant_is_a_tint_a_mix_is_baked_and_a_screen_is_named(scene):
    image = image_with_pixels("Tinted", np.full((2, 2, 4), 1.0, np.float32))
    _, mat, node = textured_quad(scene, image, name="Tinted", link_base=False)
    tree, principled = mat.node_tree, mat.node_tree.nodes["Principled BSDF"]
    mix = tree.nodes.new("ShaderNodeMixRGB")
    mix.blend_type = "MULTIPLY"
    mix.inputs[0].default_value = 1.0
    mix.inputs[2].default_value = (0.5, 0.25, 1.0, 1.0)
    tree.links.new(node.outputs["Color"], mix.inputs[1])
    tree.links.new(mix.outputs[0], principled.inputs["Base Color"])
    scene_dict, report = export()
    material = scene_dict["materials"][0]
    assert "diffuse_texture" in material and material["diffuse"] == pytest.approx((0.5, 0.25, 1.0))
    assert report.approximations == []
    # Mix and Add with a constant are affine in the texture: baked into its texels, exactly (linear and
    # closest filtering commute with them), as one float32 texture and a white tint.
    checker = np.array([[[0.0, 0.2, 1.0, 1.0], [1.0, 0.5, 0.0, 1.0]], [[0.25, 0.25, 0.25, 1.0], [0.5, 1.0, 0.1, 1.0]]])
    node.image = image_with_pixels("Checker", checker.astype(np.float32), float_buffer=True)
    node.image.colorspace_settings.name = "Non-Color"  # the pixels as they are, linear
    mix.blend_type, mix.inputs[0].default_value = "MIX", 0.25
    mix.inputs[2].default_value = (0.8, 0.4, 0.0, 1.0)
    scene_dict, report = export()
    assert report.approximations == [], texts(report)
    material = scene_dict["materials"][0]
    assert material["diffuse"] == pytest.approx((1.0, 1.0, 1.0))
    texture = scene_dict["textures"][material["diffuse_texture"]["texture"]]
    expected = 0.75 * np.flipud(checker)[..., :3] + 0.25 * np.array([0.8, 0.4, 0.0])
    assert texture.dtype == np.float32 and np.allclose(texture, expected, atol=1e-6)
    mix.blend_type = "ADD"
    mix.use_clamp = True
    scene_dict, report = export()
    texture = scene_dict["textures"][scene_dict["materials"][0]["diffuse_texture"]["texture"]]
    assert np.allclose(texture, np.clip(np.flipud(checker)[..., :3] + 0.25 * np.array([0.8, 0.4, 0.0]), 0, 1),
                       atol=1e-6)
    mix.blend_type = "SCREEN"  # not affine in the texture: the tint that keeps its mean, named
    scene_dict, report = export()
    assert any(t.startswith("Material 'Tinted', node 'Mix") and "same mean" in t for t in texts(report)), texts(report)


def test_colour_attributes_per_corner_and_per_point(scene):
    mat, tree, principled = node_material("Painted")
    attribute_node = tree.nodes.new("ShaderNodeVertexColor")
    tree.links.new(attribute_node.outputs["Color"], principled.inputs["Base Color"])
    obj = add_mesh(scene, "Quad", QUAD, [(0, 1, 2, 3)], materials=[mat])
    corner = obj.data.color_attributes.new("Corner", "BYTE_COLOR", "CORNER")
    srgb_bytes = np.array([[255, 0, 0, 255], [0, 128, 0, 255], [0, 0, 64, 255], [255, 255, 255, 255]]) / 255
    corner.data.foreach_set("color_srgb", srgb_bytes.astype(np.float32).ravel())
    point = obj.data.color_attributes.new("Point", "FLOAT_COLOR", "POINT")
    point_values = np.array([[0.1, 0.2, 0.3, 1], [0.4, 0.5, 0.6, 1], [0.7, 0.8, 0.9, 1], [2.0, 0.0, 0.5, 1]])
    point.data.foreach_set("color", point_values.astype(np.float32).ravel())
    obj.data.color_attributes.render_color_index = list(obj.data.color_attributes).index(corner)
    add_light(scene, "POINT")
    scene_dict, report = export()
    assert report.approximations == []
    assert "uv" not in scene_dict and "textures" not in scene_dict
    material = scene_dict["materials"][0]
    assert material["use_corner_color"] is True and "diffuse_texture" not in material
    colour, tris = scene_dict["corner_color"], scene_dict["triangles"]
    assert colour.dtype == np.float32 and colour.shape == (2, 3, 3)
    vertex = {(round(x), round(z)): i for i, (x, _, z) in enumerate(QUAD)}
    linear_bytes = srgb_to_linear(srgb_bytes[:, :3])  # Blender stores byte colours sRGB-encoded
    for t in range(2):
        for c in range(3):
            i = vertex[(round(tris[t, c, 0]), round(tris[t, c, 2]))]
            assert colour[t, c] == pytest.approx(linear_bytes[i], abs=2e-3)
    attribute_node.layer_name = "Point"
    scene_dict, _ = export()
    for t in range(2):
        for c in range(3):
            i = vertex[(round(tris[t, c, 0]), round(tris[t, c, 2]))]
            assert scene_dict["corner_color"][t, c] == pytest.approx(point_values[i, :3])


def test_an_attribute_node_times_an_image_is_one_albedo(scene):
    image = image_with_pixels("Wood", random_rgba(2, 2))
    obj, mat, node = textured_quad(scene, image, name="Both", link_base=False)
    tree, principled = mat.node_tree, mat.node_tree.nodes["Principled BSDF"]
    attribute = tree.nodes.new("ShaderNodeAttribute")
    attribute.attribute_name = "tint"
    values = obj.data.attributes.new("tint", "FLOAT", "POINT")
    values.data.foreach_set("value", np.array([0.0, 0.25, 0.5, 1.0], np.float32))
    mix = tree.nodes.new("ShaderNodeMix")
    mix.data_type, mix.blend_type = "RGBA", "MULTIPLY"
    sockets = {s.identifier: s for s in mix.inputs}
    sockets["Factor_Float"].default_value = 1.0
    tree.links.new(node.outputs["Color"], sockets["A_Color"])
    tree.links.new(attribute.outputs["Color"], sockets["B_Color"])
    tree.links.new([o for o in mix.outputs if o.identifier == "Result_Color"][0], principled.inputs["Base Color"])
    scene_dict, report = export()
    assert report.approximations == []
    material = scene_dict["materials"][0]
    assert "diffuse_texture" in material and material["use_corner_color"] is True
    grey = scene_dict["corner_color"]
    assert np.allclose(grey, grey[..., :1]) and sorted(set(np.round(grey[..., 0].ravel(), 3))) == [0.0, 0.25, 0.5, 1.0]


def test_a_noise_texture_on_base_color_names_the_material_and_node(scene):
    mat, tree, principled = node_material("Marble")
    noise = tree.nodes.new("ShaderNodeTexNoise")
    tree.links.new(noise.outputs["Color"], principled.inputs["Base Color"])
    normal_map = tree.nodes.new("ShaderNodeNormalMap")
    tree.links.new(normal_map.outputs["Normal"], principled.inputs["Normal"])
    add_mesh(scene, "Quad", QUAD, [(0, 1, 2, 3)], materials=[mat])
    add_light(scene, "POINT")
    scene_dict, report = export()
    assert "textures" not in scene_dict
    assert scene_dict["materials"][0]["diffuse"] == pytest.approx((0.5, 0.5, 0.5))  # the noise's mean
    found = texts(report)
    assert any(t.startswith("Material 'Marble', node 'Noise Texture'") and "mean colour" in t for t in found)
    assert any(t.startswith("Material 'Marble', node 'Normal Map'") and "normal map ignored" in t for t in found)


def test_an_image_on_roughness_gives_its_mean_and_a_report(scene):
    image = image_with_pixels("Rough", np.full((2, 2, 4), 1.0, np.float32), colour_space="Non-Color")
    _, mat, node = textured_quad(scene, image, name="Rough", link_base=False)
    mat.node_tree.links.new(node.outputs["Color"], mat.node_tree.nodes["Principled BSDF"].inputs["Roughness"])
    scene_dict, report = export()
    from addon.io.material_mapping import shininess_from_roughness

    assert scene_dict["materials"][0]["shininess"] == pytest.approx(shininess_from_roughness(1.0))
    assert "textures" not in scene_dict  # read for its mean only
    assert any(t.startswith("Material 'Rough', node 'Image Texture'") and "Roughness" in t for t in texts(report))


def test_lights_that_are_approximated_are_named(scene):
    add_mesh(scene, "Quad", QUAD, [(0, 1, 2, 3)])
    add_light(scene, "AREA", location=(0, -2, 2))
    sun = add_light(scene, "SUN", rotation=(math.radians(45), 0, 0), energy=2.0)
    sun.data.angle = math.radians(10)
    sun.name = "Sunny"
    _, report = export()
    found = texts(report)
    assert any(t.startswith("Light 'area'") and "area light" in t for t in found)
    assert any(t.startswith("Light 'Sunny'") and "sun angle (10.00 degrees)" in t for t in found)


def test_the_viewport_packs_an_image_again_only_when_an_update_names_it(scene):
    from addon.blender.viewport import MATERIALS, updated_images, what_changed

    image = image_with_pixels("Painted", np.round(random_rgba(2, 4) * 255) / 255)
    textured_quad(scene, image)
    cache = material_export.TextureCache(trust_dirty=True)  # as the viewport's
    depsgraph = bpy.context.evaluated_depsgraph_get()
    exported = lambda: export_scene(depsgraph, textures=cache)[0]["textures"][0]
    seen = []

    def on_update(_scene, graph):  # the updates exist only while the handler runs
        seen.append((updated_images(graph.updates), what_changed(graph.updates)))

    bpy.app.handlers.depsgraph_update_post.append(on_update)
    try:
        first = exported()
        depsgraph.update()
        assert exported() is first and cache.packs == 1
        painted = np.zeros((2, 4, 4), np.float32)
        painted[..., 3] = 1.0
        image.pixels.foreach_set(painted.ravel())  # a first stroke makes a saved image dirty: a new key
        stroked = exported()
        assert cache.packs == 2 and not stroked.any()
        painted[..., 0] = 1.0
        image.pixels.foreach_set(painted.ravel())  # a second stroke changes no key
        assert exported() is stroked  # and no update named it yet: the viewport keeps what it packed
        image.update_tag()  # as painting tags it
        depsgraph.update()
    finally:
        bpy.app.handlers.depsgraph_update_post.remove(on_update)
    names, change = seen[-1]
    assert names == ["Painted"] and change == MATERIALS
    cache.invalidate(names)
    again = exported()
    assert cache.packs == 3 and (again[..., 0] == 255).all() and not again[..., 1:].any()
