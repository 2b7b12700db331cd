"""Builds and saves a small scene for the texture and approximation tests, in any Blender:

    .venv/bin/python tests/batch/textured_scene.py OUT.blend [--approximated-only] [--unlit]
    blender -b --factory-startup --python tests/batch/textured_scene.py -- OUT.blend [--approximated-only] [--unlit]

An orthographic camera looks down -Y at the plane "Picture" (x, z in [-1, 1], UVs 0..1 across it; the frame shows x in [-3, 3])
that carries a packed 8 x 4 byte sRGB image (PIXELS below, Closest interpolation) on Base Color; the
quad "Painted" left of it (x in [-3, -1]) has a corner colour attribute on Base Color; "Marble" (x in [1, 3]) has a Noise
Texture on Base Color; an area light "Softbox" and a point light "Lamp" light them. With --approximated-only,
only the parts today's core takes without SPEC 12 (Marble and the lights). With --unlit, no lights
and a white world: every pixel is then its albedo (ambient 1 x ka 1 x T), the picture's texels and
the corner colours exactly.
"""

import sys

import numpy as np

WIDTH, HEIGHT = 8, 4
RNG = np.random.default_rng(31)
# The image's bytes, row 0 at the TOP (as the core wants them); Blender stores row 0 at the bottom.
PIXELS = RNG.integers(0, 256, size=(HEIGHT, WIDTH, 3), dtype=np.uint8)
PAINTED_SRGB = np.array([[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 255]], np.uint8)  # per corner


FRAME_WIDTH, FRAME_HEIGHT, PIXELS_PER_UNIT = 96, 32, 16  # x in [-3, 3], z in [-1, 1]


def pixel_centres():
    """World (x, z) of each pixel centre, (H, W) each, row 0 at the top."""
    cols, rows = np.meshgrid(np.arange(FRAME_WIDTH), np.arange(FRAME_HEIGHT))
    return -3.0 + (cols + 0.5) / PIXELS_PER_UNIT, 1.0 - (rows + 0.5) / PIXELS_PER_UNIT


def expected_picture():
    """The picture quad's pixels in the --unlit scene: the image through its UVs (u = (x + 1) / 2,
    v = (z + 1) / 2), Closest, decoded from sRGB. Returns (mask, linear RGB of the masked pixels)."""
    x, z = pixel_centres()
    inside = (np.abs(x) < 1) & (np.abs(z) < 1)
    u, v = (x + 1) / 2, (z + 1) / 2
    column = np.floor(u * WIDTH).astype(int)
    row_from_top = np.floor((1 - v) * HEIGHT).astype(int)
    encoded = PIXELS / 255.0  # the sRGB EOTF, written out here rather than taken from the add-on
    texels = np.where(encoded <= 0.04045, encoded / 12.92, ((encoded + 0.055) / 1.055) ** 2.4)
    return inside, texels[row_from_top[inside], column[inside]]


def node_material(name):
    import bpy

    mat = bpy.data.materials.new(name)
    if bpy.app.version < (5, 0, 0):
        mat.use_nodes = True
    return mat, mat.node_tree, mat.node_tree.nodes["Principled BSDF"]


def quad(scene, name, x_offset, material):
    import bpy
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata([(-1 + x_offset, 0, -1), (1 + x_offset, 0, -1), (1 + x_offset, 0, 1), (-1 + x_offset, 0, 1)],
                     [], [(0, 1, 2, 3)])
    mesh.update()
    mesh.materials.append(material)
    obj = bpy.data.objects.new(name, mesh)
    scene.collection.objects.link(obj)
    return obj


def build(approximated_only: bool = False, unlit: bool = False):
    import bpy
    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    try:
        scene.render.engine = "ADAPTIVE_SAMPLE_SHADING"
    except TypeError:
        pass  # the add-on is not registered here: the batch tool renders with it all the same
    scene.render.resolution_x, scene.render.resolution_y = FRAME_WIDTH, FRAME_HEIGHT
    scene.render.resolution_percentage = 100
    scene.frame_start, scene.frame_end = 1, 2
    world = bpy.data.worlds.new("World")
    grey = 1.0 if unlit else 0.2
    world.color = (grey, grey, grey)
    if bpy.app.version < (5, 0, 0):
        world.use_nodes = False
    else:
        world.node_tree.nodes["Background"].inputs["Color"].default_value = (grey, grey, grey, 1.0)
    scene.world = world

    marble, tree, principled = node_material("Marble")
    noise = tree.nodes.new("ShaderNodeTexNoise")
    tree.links.new(noise.outputs["Color"], principled.inputs["Base Color"])
    quad(scene, "Marble", 0.0 if approximated_only else 2.0, marble)

    if not approximated_only:
        picture, tree, principled = node_material("Picture")
        image = bpy.data.images.new("Picture", WIDTH, HEIGHT)
        rgba = np.concatenate([np.flipud(PIXELS) / 255.0, np.ones((HEIGHT, WIDTH, 1))], axis=-1)
        image.pixels.foreach_set(rgba.astype(np.float32).ravel())
        image.pack()
        node = tree.nodes.new("ShaderNodeTexImage")
        node.image, node.interpolation = image, "Closest"
        tree.links.new(node.outputs["Color"], principled.inputs["Base Color"])
        principled.inputs["Roughness"].default_value = 1.0
        obj = quad(scene, "Picture", 0.0, picture)
        uv = obj.data.uv_layers.new(name="UVMap")
        uv.data.foreach_set("uv", np.array([0, 0, 1, 0, 1, 1, 0, 1], np.float32))

        painted, tree, principled = node_material("Painted")
        colour = tree.nodes.new("ShaderNodeVertexColor")
        tree.links.new(colour.outputs["Color"], principled.inputs["Base Color"])
        obj = quad(scene, "Painted", -2.0, painted)
        attribute = obj.data.color_attributes.new("Paint", "BYTE_COLOR", "CORNER")
        srgb = np.concatenate([PAINTED_SRGB / 255.0, np.ones((4, 1))], axis=-1)
        attribute.data.foreach_set("color_srgb", srgb.astype(np.float32).ravel())

    if unlit:
        add_camera(scene)
        return
    softbox = bpy.data.objects.new("Softbox", bpy.data.lights.new("Softbox", "AREA"))
    softbox.data.energy = 200.0
    softbox.location, softbox.rotation_euler = (0.0, -4.0, 0.0), (1.5708, 0.0, 0.0)
    scene.collection.objects.link(softbox)
    lamp = bpy.data.objects.new("Lamp", bpy.data.lights.new("Lamp", "POINT"))
    lamp.data.energy = 300.0
    lamp.location = (0.0, -4.0, 1.0)
    scene.collection.objects.link(lamp)
    add_camera(scene)


def add_camera(scene):
    import bpy
    camera = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    camera.data.type, camera.data.ortho_scale = "ORTHO", 6.0
    camera.location, camera.rotation_euler = (0.0, -6.0, 0.0), (1.5708, 0.0, 0.0)
    scene.collection.objects.link(camera)
    scene.camera = camera


if __name__ == "__main__":
    import bpy

    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else sys.argv[1:]
    build("--approximated-only" in argv, "--unlit" in argv)
    bpy.ops.wm.save_as_mainfile(filepath=argv[0])
