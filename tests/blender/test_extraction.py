"""Scene export from real Blender (bpy) to the arrays of SPEC 7."""

import math

import bpy
import numpy as np
import pytest

from addon.io import material_mapping
from addon.io.approximations import LATEST
from addon.blender.extraction import ExportError, export_scene

from .conftest import add_camera, add_light, add_mesh, export

QUAD = [(-1, 0, -1), (1, 0, -1), (1, 0, 1), (-1, 0, 1)]


def canonical(triangles):
    """Triangles as an array with each triangle's corners, and the triangles, in sorted order."""
    tris = np.asarray(triangles, dtype=np.float64)
    tris = np.array([sorted(tri.tolist(), key=lambda c: tuple(np.round(c, 3))) for tri in tris])
    order = sorted(range(len(tris)), key=lambda i: tuple(np.round(tris[i].ravel(), 3)))
    return tris[order]


def assert_same_triangles(actual, expected, atol=1e-5):
    a, b = canonical(actual), canonical(expected)
    assert a.shape == b.shape and np.allclose(a, b, atol=atol)


def test_known_geometry_positions_normals_materials_and_objects(scene):
    red = bpy.data.materials.new("Red")
    if bpy.app.version < (5, 0, 0):
        red.use_nodes = True
    red.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (1.0, 0.0, 0.0, 1.0)
    blue = bpy.data.materials.new("Blue")
    blue.diffuse_color = (0.0, 0.0, 1.0, 1.0)  # no Principled BSDF: the viewport colour
    if blue.node_tree is not None:
        blue.node_tree.nodes.clear()
    add_mesh(scene, "Quad", QUAD, [(0, 1, 2, 3)], location=(0.5, 0, 0.25), materials=[red])
    add_mesh(scene, "Tri", [(0, 0, 0), (1, 0, 0), (0, 0, 1)], [(0, 1, 2)], location=(0, 1, 0), materials=[blue])
    scene_dict, report = export()
    tris, normals = scene_dict["triangles"], scene_dict["normals"]
    assert tris.dtype == np.float32 and tris.shape == (3, 3, 3) and normals.shape == (3, 3, 3)
    assert report.instances == 2 and report.triangles == 3

    quad_rows = scene_dict["object"] == scene_dict["object"][0]
    expected_quad = [[(x + 0.5, y, z + 0.25) for x, y, z in (QUAD[a], QUAD[b], QUAD[c])] for a, b, c in ((0, 1, 2), (0, 2, 3))]
    assert_same_triangles(tris[quad_rows], expected_quad)
    assert_same_triangles(tris[~quad_rows], [[(0, 1, 0), (1, 1, 0), (0, 1, 1)]])
    # Counter-clockwise seen from -Y: the flat normals face the camera.
    assert np.allclose(normals[quad_rows], (0, -1, 0), atol=1e-6)
    assert len(set(scene_dict["object"].tolist())) == 2

    materials = scene_dict["materials"]
    quad_material = materials[scene_dict["material"][quad_rows][0]]
    tri_material = materials[scene_dict["material"][~quad_rows][0]]
    assert quad_material["diffuse"] == pytest.approx((1.0, 0.0, 0.0))
    for key, value in material_mapping.principled_to_phong((1, 0, 0)).items():
        assert quad_material[key] == pytest.approx(value)
    assert tri_material["diffuse"] == pytest.approx((0.0, 0.0, 1.0))


def test_smooth_flat_and_custom_normals(scene):
    bpy.ops.mesh.primitive_uv_sphere_add(segments=16, ring_count=8, radius=1.0, location=(0, 0, 0))
    sphere = bpy.context.active_object
    bpy.ops.object.shade_smooth()
    scene_dict, _ = export()
    mesh = sphere.data
    mesh.calc_loop_triangles()
    vertex_normals = np.array([v.normal[:] for v in mesh.vertices])
    corners = np.array([t.vertices[:] for t in mesh.loop_triangles])
    assert np.allclose(scene_dict["normals"], vertex_normals[corners], atol=1e-5)  # smooth: the vertex normals

    bpy.ops.object.shade_flat()
    scene_dict, _ = export()
    tris, normals = scene_dict["triangles"], scene_dict["normals"]
    face = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    face /= np.linalg.norm(face, axis=-1, keepdims=True)
    assert np.allclose(normals, face[:, None, :], atol=1e-5)

    # Custom split normals: every corner points straight up.
    mesh.normals_split_custom_set([(0.0, 0.0, 1.0)] * len(mesh.loops))
    scene_dict, _ = export()
    assert np.allclose(scene_dict["normals"], (0, 0, 1), atol=1e-4)  # Blender stores them compressed


def test_world_transforms_move_positions_and_normals(scene):
    obj = add_mesh(scene, "Quad", QUAD, [(0, 1, 2, 3)])
    parent = bpy.data.objects.new("Parent", None)
    scene.collection.objects.link(parent)
    parent.location = (0, 2, 0)
    parent.rotation_euler = (0, 0, math.radians(30))
    obj.parent = parent
    obj.location = (1, 0, 0)
    obj.rotation_euler = (math.radians(20), 0, 0)
    obj.scale = (2.0, 1.0, 0.5)
    bpy.context.view_layer.update()
    scene_dict, _ = export()
    m = np.array(obj.matrix_world)
    expected = [[(m @ np.array([*QUAD[i], 1.0]))[:3] for i in tri] for tri in ((0, 1, 2), (0, 2, 3))]
    assert_same_triangles(scene_dict["triangles"], expected)
    n = np.linalg.inv(m[:3, :3]).T @ np.array([0.0, -1.0, 0.0])
    assert np.allclose(scene_dict["normals"], n / np.linalg.norm(n), atol=1e-5)


def test_modifiers_are_applied(scene):
    bpy.ops.mesh.primitive_cube_add(size=2.0)
    cube = bpy.context.active_object
    cube.modifiers.new("Subdivision", "SUBSURF").levels = 1
    scene_dict, _ = export()
    assert len(scene_dict["triangles"]) == 6 * 4 * 2
    mirror = add_mesh(scene, "Half", [(0.5, 0, 0), (1.5, 0, 0), (1.5, 0, 1)], [(0, 1, 2)])
    mirror.modifiers.new("Mirror", "MIRROR")
    scene_dict, _ = export()
    assert len(scene_dict["triangles"]) == 48 + 2
    xs = scene_dict["triangles"][scene_dict["object"] == scene_dict["object"].max()][..., 0]
    assert xs.min() == pytest.approx(-1.5) and xs.max() == pytest.approx(1.5)


def test_collection_and_geometry_node_instances(scene):
    source = bpy.data.collections.new("Source")
    scene.collection.children.link(source)
    tri = add_mesh(scene, "Tri", [(0, 0, 0), (1, 0, 0), (0, 0, 1)], [(0, 1, 2)])
    scene.collection.objects.unlink(tri)
    source.objects.link(tri)
    bpy.context.view_layer.layer_collection.children["Source"].exclude = True
    for offset in ((3, 0, 0), (-3, 0, 0)):
        empty = bpy.data.objects.new("Instance", None)
        empty.instance_type = "COLLECTION"
        empty.instance_collection = source
        empty.location = offset
        scene.collection.objects.link(empty)
    scene_dict, report = export()
    assert len(scene_dict["triangles"]) == 2 and report.instances == 2
    assert sorted(scene_dict["triangles"][:, 0, 0].tolist()) == [-3.0, 3.0]

    # Geometry nodes: the triangle instanced on the points of a 3 x 3 grid.
    points = add_mesh(scene, "Points", [(0, 0, 0)], [])
    group = bpy.data.node_groups.new("Scatter", "GeometryNodeTree")
    group.interface.new_socket("Geometry", in_out="INPUT", socket_type="NodeSocketGeometry")
    group.interface.new_socket("Geometry", in_out="OUTPUT", socket_type="NodeSocketGeometry")
    grid = group.nodes.new("GeometryNodeMeshGrid")
    instance = group.nodes.new("GeometryNodeInstanceOnPoints")
    info = group.nodes.new("GeometryNodeObjectInfo")
    info.inputs["Object"].default_value = tri
    output = group.nodes.new("NodeGroupOutput")
    group.links.new(grid.outputs["Mesh"], instance.inputs["Points"])
    group.links.new(info.outputs["Geometry"], instance.inputs["Instance"])
    group.links.new(instance.outputs["Instances"], output.inputs[0])
    points.modifiers.new("Scatter", "NODES").node_group = group
    scene_dict, report = export()
    assert len(scene_dict["triangles"]) == 2 + 9


def test_hidden_and_holdout_objects_are_left_out(scene):
    add_mesh(scene, "Shown", QUAD, [(0, 1, 2, 3)])
    hidden = add_mesh(scene, "Hidden", QUAD, [(0, 1, 2, 3)], location=(3, 0, 0))
    hidden.hide_render = True
    holdout = add_mesh(scene, "Holdout", QUAD, [(0, 1, 2, 3)], location=(-3, 0, 0))
    holdout.is_holdout = True
    scene_dict, report = export()
    assert len(scene_dict["triangles"]) == 2
    assert set(report.skipped_hidden) == {"Hidden", "Holdout"}


def test_every_light_type_is_mapped(scene):
    add_mesh(scene, "Quad", QUAD, [(0, 1, 2, 3)])
    point = add_light(scene, "POINT", location=(1, -2, 3), energy=500.0, color=(1.0, 0.5, 0.25))
    point.data.adaptive_shading.attenuation = (1.0, 0.5, 0.25)
    add_light(scene, "SPOT", location=(0, -3, 0), rotation=(math.radians(90), 0, 0), energy=200.0,
              spot_size=math.radians(50), spot_blend=0.3)
    add_light(scene, "SUN", rotation=(math.radians(45), 0, 0), energy=3.0)
    add_light(scene, "AREA", location=(0, 0, 4), energy=100.0)
    scene_dict, report = export()
    by_kind = {}
    for l in scene_dict["lights"]:
        by_kind.setdefault(l["type"], []).append(l)
    assert len(scene_dict["lights"]) == 4 and report.lights == 4
    p = by_kind["point"][0]
    assert p["position"] == pytest.approx((1, -2, 3))
    assert p["diffuse"] == pytest.approx(tuple(c * 500 / (4 * math.pi ** 2) for c in (1.0, 0.5, 0.25)), rel=1e-5)
    assert p["attenuation"] == pytest.approx((1.0, 0.5, 0.25))
    spots = sorted(by_kind["spot"], key=lambda l: l["spot_cutoff"])
    spot, area = spots[0], spots[1]
    assert spot["spot_cutoff"] == pytest.approx(25.0)
    assert spot["spot_exponent"] == pytest.approx(math.log(0.7) / math.log(math.cos(math.radians(25))))
    assert spot["direction"] == pytest.approx((0, 1, 0), abs=1e-6)  # -Z turned 90 degrees about X
    assert spot["attenuation"] == pytest.approx(material_mapping.DEFAULT_ATTENUATION)
    assert area["spot_cutoff"] == 90.0 and area["spot_exponent"] == 1.0
    assert area["position"] == pytest.approx((0, 0, 4)) and area["direction"] == pytest.approx((0, 0, -1))
    sun = by_kind["sun"][0]
    assert sun["diffuse"] == pytest.approx((3 / math.pi,) * 3)
    assert sun["direction"] == pytest.approx((0, math.sin(math.radians(45)), -math.cos(math.radians(45))), abs=1e-6)


def test_world_colour_is_the_global_ambient(scene):
    add_mesh(scene, "Quad", QUAD, [(0, 1, 2, 3)])
    world = bpy.data.worlds.new("World")
    if bpy.app.version < (5, 0, 0):
        world.use_nodes = True
    background = world.node_tree.nodes["Background"]
    background.inputs["Color"].default_value = (0.2, 0.4, 0.6, 1.0)
    background.inputs["Strength"].default_value = 0.5
    scene.world = world
    scene_dict, _ = export()
    assert scene_dict["ambient"] == pytest.approx((0.1, 0.2, 0.3))


@pytest.mark.parametrize("ortho", [False, True])
def test_cameras_with_shift_sensor_fit_and_percentage(scene, ortho):
    bpy.data.objects.remove(scene.camera)
    cam = add_camera(scene, (0, -6, 0), (math.radians(90), 0, 0), ortho_scale=4.0 if ortho else None)
    scene.render.resolution_percentage = 50
    scene_dict, _ = export()
    c = scene_dict["camera"]
    assert (c["width"], c["height"]) == (32, 24)
    dg = bpy.context.evaluated_depsgraph_get()
    expected = np.array(cam.evaluated_get(dg).calc_matrix_camera(dg, x=32, y=24))
    assert np.allclose(c["projection"], expected)
    assert np.allclose(c["world_to_camera"], np.array(cam.matrix_world.inverted()))
    assert np.array_equal(c["projection"][3], [0, 0, 0, 1]) == ortho

    # A small quad at the origin lands in the middle of the frame; a shift moves it.
    import adaptive_shading

    add_mesh(scene, "Dot", [(-0.2, 0, -0.2), (0.2, 0, -0.2), (0.2, 0, 0.2), (-0.2, 0, 0.2)], [(0, 1, 2, 3)])
    centre = lambda sd: np.argwhere(adaptive_shading.render(sd, {"mode": "phong"})["triangle_id"] >= 0).mean(axis=0)
    assert centre(export()[0]) == pytest.approx((11.5, 15.5), abs=0.6)
    cam.data.shift_x = 0.25
    assert centre(export()[0])[1] < 15.5 - 5
    cam.data.sensor_fit = "VERTICAL"
    assert export()[0]["camera"]["projection"] == pytest.approx(
        np.array(cam.evaluated_get(bpy.context.evaluated_depsgraph_get()).calc_matrix_camera(
            bpy.context.evaluated_depsgraph_get(), x=32, y=24)))


def test_missing_camera_and_unsupported_objects_get_clear_messages(scene):
    add_mesh(scene, "Quad", QUAD, [(0, 1, 2, 3)])
    volume = bpy.data.objects.new("Smoke", bpy.data.volumes.new("Smoke"))
    scene.collection.objects.link(volume)
    _, report = export()
    assert report.skipped_unsupported == ["Smoke (volume)"]
    assert [(a.subject, a.name) for a in report.approximations] == [("object", "Smoke"), ("scene", "")]
    assert "volume" in report.approximations[0].text() and "no lights" in report.approximations[1].text()
    scene.camera = None
    with pytest.raises(ExportError, match="no camera"):
        export()
    records, _ = LATEST.get(scene.name)  # the Scene Check panel says so too
    assert len(records) == 1 and "no camera" in records[0].text()


def test_empty_scene_exports_with_a_warning(scene):
    scene_dict, report = export()
    assert len(scene_dict["triangles"]) == 0
    assert any("no visible mesh" in w for w in report.warnings)
    assert any("no lights" in a.text() for a in report.approximations)


def test_a_light_only_change_reuses_the_meshes_and_matches_a_full_export(scene):
    from addon.blender.viewport import GEOMETRY, what_changed

    add_mesh(scene, "Quad", [(-1, 0, -1), (1, 0, -1), (1, 0, 1), (-1, 0, 1)], [(0, 1, 2, 3)])
    lamp = add_light(scene, "POINT", location=(0, -3, 0), energy=100.0)
    seen = []

    def record(_scene, depsgraph):
        seen.append(what_changed(depsgraph.updates))

    bpy.app.handlers.depsgraph_update_post.append(record)
    try:
        bpy.context.view_layer.update()
        before, _ = export()
        seen.clear()
        lamp.location.x = 0.7
        bpy.context.view_layer.update()
        light_only = list(seen)
        seen.clear()
        scene.objects["Quad"].location.z = 0.2
        bpy.context.view_layer.update()
        mesh_moved = list(seen)
    finally:
        bpy.app.handlers.depsgraph_update_post.remove(record)
    assert light_only == [None] and GEOMETRY in mesh_moved
    reused, report = export_scene(bpy.context.evaluated_depsgraph_get(), 64, 48, geometry_from=before)
    assert report.meshes == 0  # no mesh was read again
    scene.objects["Quad"].location.z = 0.0
    bpy.context.view_layer.update()
    full, _ = export()
    for key in ("triangles", "normals", "material", "object"):
        assert np.array_equal(reused[key], full[key])
    assert reused["lights"] == full["lights"] and reused["lights"][0]["position"][0] == pytest.approx(0.7)


def test_a_material_only_change_reuses_the_meshes_and_matches_a_full_export(scene):
    """Blender 4.x and 5.x flag the objects using an edited material with a geometry update; the
    mesh data's own flag tells it from a modifier or mesh edit."""
    from addon.blender.extraction import export_scene
    from addon.blender.viewport import GEOMETRY, MATERIALS, what_changed

    red, blue = bpy.data.materials.new("Red"), bpy.data.materials.new("Blue")
    quad = add_mesh(scene, "Quad", [(-1, 0, -1), (1, 0, -1), (1, 0, 1), (-1, 0, 1)], [(0, 1, 2, 3)], materials=[red])
    add_light(scene, "POINT", location=(0, -3, 0), energy=100.0)
    seen = []

    def record(_scene, depsgraph):
        seen.append(what_changed(depsgraph.updates))

    def recolour(material, colour):
        bsdf = next((n for n in material.node_tree.nodes if n.type == "BSDF_PRINCIPLED"), None) \
            if material.node_tree else None
        if bsdf is not None:
            bsdf.inputs["Base Color"].default_value = colour
        else:
            material.diffuse_color = colour

    def change(edit):
        seen.clear()
        edit()
        bpy.context.view_layer.update()
        return list(seen)

    bpy.app.handlers.depsgraph_update_post.append(record)
    try:
        bpy.context.view_layer.update()
        before, before_report = export()
        recoloured = change(lambda: recolour(red, (0.9, 0.1, 0.1, 1.0)))
        reused, report = export_scene(bpy.context.evaluated_depsgraph_get(), geometry_from=before,
                                      material_keys=before_report.material_keys)
        full, _ = export()
        modifier = change(lambda: quad.modifiers.new("Subdivide", "SUBSURF"))
        quad.modifiers.clear()
        bpy.context.view_layer.update()
        edited = change(lambda: (quad.data.vertices[0].co.__setitem__(2, -1.5), quad.data.update()))
        quad.data.materials[0] = blue  # the slot now names another material
        bpy.context.view_layer.update()
        reassigned, reassigned_report = export_scene(bpy.context.evaluated_depsgraph_get(), geometry_from=full,
                                                     material_keys=before_report.material_keys)
    finally:
        bpy.app.handlers.depsgraph_update_post.remove(record)
    assert recoloured and set(recoloured) == {MATERIALS}, recoloured
    assert GEOMETRY in modifier and GEOMETRY in edited
    assert report.meshes == 0  # no mesh was read again
    for key in ("triangles", "normals", "material", "object"):
        assert np.array_equal(reused[key], full[key])
    assert reused["materials"] == full["materials"] != before["materials"]
    assert reassigned_report.meshes == 1 and reassigned_report.material_keys == [blue.name_full]


def test_a_scene_far_from_the_origin_renders_as_at_the_origin(scene):
    """An object beyond FAR_ORIGIN hands its world positions over in double, and the core shades
    relative to the camera (SPEC 2): the same scene moved 1e6 along x (exact in Blender's float32
    matrices) renders the same image at the same certified cost."""
    import adaptive_shading
    from addon.blender.extraction import FAR_ORIGIN

    bpy.ops.mesh.primitive_uv_sphere_add(segments=32, ring_count=16, radius=1.0, location=(0, 0, 0))
    bpy.ops.object.shade_smooth()
    add_light(scene, "POINT", location=(2.0, -3.0, 2.0), energy=300.0)
    settings = {"mode": "adaptive_1d", "span": "surface", "certify": True}
    near, _ = export()
    assert near["triangles"].dtype == np.float32
    at_origin = adaptive_shading.render(near, settings)
    for obj in scene.objects:
        obj.location = (obj.location[0] + 1e6, obj.location[1], obj.location[2])
    bpy.context.view_layer.update()
    far, _ = export()
    assert far["triangles"].dtype == np.float64 and np.abs(far["triangles"]).max() > FAR_ORIGIN
    moved = adaptive_shading.render(far, settings)
    assert (at_origin["triangle_id"] >= 0).sum() > 500
    assert np.abs(moved["image"] - at_origin["image"]).max() <= 1e-5
    assert moved["stats"]["light_evaluations"] == at_origin["stats"]["light_evaluations"]
