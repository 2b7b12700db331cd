"""Every bad input of SPEC 7 raises ValueError naming the field; none crashes the interpreter."""

import copy

import numpy as np
import pytest

import adaptive_shading
from .scenes import sphere_scene, spot_quads_scene

NAN, INF = float("nan"), float("inf")


def good_scene():
    return spot_quads_scene(width=32, height=24)


def set_path(scene, path, value):
    target = scene
    for key in path[:-1]:
        target = target[key]
    if value is DELETE:
        del target[path[-1]]
    else:
        target[path[-1]] = value


DELETE = object()
T = len(good_scene()["triangles"])


def array_with(name, index, value, dtype=np.float32):
    def make(scene):
        a = np.array(scene[name], dtype=dtype)
        a[index] = value
        return a
    return make


SCENE_CASES = [
    # (path, value or callable(scene) -> value, the field the message must name)
    (("triangles",), DELETE, "scene.triangles"),
    (("normals",), DELETE, "scene.normals"),
    (("material",), DELETE, "scene.material"),
    (("materials",), DELETE, "scene.materials"),
    (("camera",), DELETE, "scene.camera"),
    (("colour",), (1, 1, 1), "scene.colour"),
    (("triangles",), np.zeros((T, 3), np.float32), "scene.triangles"),
    (("triangles",), np.zeros((T, 3, 4), np.float32), "scene.triangles"),
    (("triangles",), np.full((T, 3, 3), "a"), "scene.triangles"),
    (("triangles",), np.zeros((T, 3, 3), np.complex64), "scene.triangles"),
    (("triangles",), "triangles", "scene.triangles"),
    (("triangles",), array_with("triangles", (2, 1, 0), NAN), "scene.triangles"),
    (("triangles",), array_with("triangles", (0, 0, 2), INF), "scene.triangles"),
    (("normals",), np.zeros((T + 1, 3, 3), np.float32), "scene.normals"),
    (("normals",), array_with("normals", (1, 2, 1), -INF), "scene.normals"),
    (("material",), np.zeros(T, np.float32), "scene.material"),
    (("material",), np.zeros((T, 1), np.int32), "scene.material"),
    (("material",), array_with("material", 3, 7, np.int32), "scene.material"),
    (("material",), array_with("material", 0, -1, np.int32), "scene.material"),
    (("material",), np.full(T, 2 ** 40, np.int64), "scene.material"),
    (("object",), np.zeros(T - 1, np.int32), "scene.object"),
    (("object",), np.zeros(T, np.float64), "scene.object"),
    (("materials",), {"diffuse": (1, 1, 1)}, "scene.materials"),
    (("materials",), [], "scene.materials"),
    (("materials", 0), "shiny", "scene.materials[0]"),
    (("materials", 1, "gloss"), 1.0, "scene.materials[1].gloss"),
    (("materials", 0, "diffuse"), (1, 1), "scene.materials[0].diffuse"),
    (("materials", 0, "diffuse"), (1, NAN, 1), "scene.materials[0].diffuse"),
    (("materials", 0, "specular"), (1, -0.5, 1), "scene.materials[0].specular"),
    (("materials", 1, "emission"), "red", "scene.materials[1].emission"),
    (("materials", 0, "ambient"), (INF, 0, 0), "scene.materials[0].ambient"),
    (("materials", 0, "shininess"), -1.0, "scene.materials[0].shininess"),
    (("materials", 0, "shininess"), NAN, "scene.materials[0].shininess"),
    (("materials", 0, "shininess"), "high", "scene.materials[0].shininess"),
    (("lights",), {"type": "point"}, "scene.lights"),
    (("lights", 0), 5, "scene.lights[0]"),
    (("lights", 0, "type"), DELETE, "scene.lights[0].type"),
    (("lights", 0, "type"), "area", "scene.lights[0].type"),
    (("lights", 1, "type"), 3, "scene.lights[1].type"),
    (("lights", 0, "power"), 10.0, "scene.lights[0].power"),
    (("lights", 0, "position"), DELETE, "scene.lights[0].position"),
    (("lights", 0, "direction"), DELETE, "scene.lights[0].direction"),
    (("lights", 0, "position"), (0, NAN, 0), "scene.lights[0].position"),
    (("lights", 0, "direction"), (0, 0, 0), "scene.lights[0].direction"),
    (("lights", 1, "diffuse"), (-1, 0, 0), "scene.lights[1].diffuse"),
    (("lights", 1, "specular"), (0, 0, 0, 0), "scene.lights[1].specular"),
    (("lights", 1, "ambient"), (0, INF, 0), "scene.lights[1].ambient"),
    (("lights", 0, "attenuation"), (1, -0.1, 0), "scene.lights[0].attenuation"),
    (("lights", 0, "attenuation"), (0, 0, 0), "scene.lights[0].attenuation"),
    (("lights", 0, "attenuation"), (1, 0), "scene.lights[0].attenuation"),
    (("lights", 0, "spot_cutoff"), 120.0, "scene.lights[0].spot_cutoff"),
    (("lights", 0, "spot_cutoff"), -5.0, "scene.lights[0].spot_cutoff"),
    (("lights", 0, "spot_cutoff"), NAN, "scene.lights[0].spot_cutoff"),
    (("lights", 1, "spot_exponent"), -2.0, "scene.lights[1].spot_exponent"),
    (("lights", 1, "spot_exponent"), INF, "scene.lights[1].spot_exponent"),
    (("camera",), [1, 2], "scene.camera"),
    (("camera", "width"), DELETE, "scene.camera.width"),
    (("camera", "height"), 0, "scene.camera.height"),
    (("camera", "width"), -4, "scene.camera.width"),
    (("camera", "width"), 32.5, "scene.camera.width"),
    (("camera", "width"), True, "scene.camera.width"),
    (("camera", "height"), "24", "scene.camera.height"),
    (("camera", "width"), 70000, "scene.camera.width"),
    (("camera", "width"), 2 ** 70, "scene.camera.width"),
    (("camera", "fov"), 40.0, "scene.camera.fov"),
    (("camera", "world_to_camera"), np.eye(3), "scene.camera.world_to_camera"),
    (("camera", "world_to_camera"), np.zeros((4, 4)), "scene.camera.world_to_camera"),
    (("camera", "world_to_camera"), np.full((4, 4), NAN), "scene.camera.world_to_camera"),
    (("camera", "world_to_camera"), np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1.0]]),
     "scene.camera.world_to_camera"),
    (("camera", "projection"), np.eye(4)[:3], "scene.camera.projection"),
    (("camera", "projection"), np.diag([1, 1, INF, 1.0]), "scene.camera.projection"),
    (("ambient",), (0.1, 0.1), "scene.ambient"),
    (("ambient",), (0.1, -0.1, 0.1), "scene.ambient"),
    (("ambient",), (0.1, NAN, 0.1), "scene.ambient"),
]


@pytest.mark.parametrize("path,value,field", SCENE_CASES, ids=lambda v: str(v) if isinstance(v, (tuple, str)) else "")
def test_bad_scene_field_is_named(path, value, field):
    scene = good_scene()
    scene = copy.deepcopy(scene)
    set_path(scene, path, value(scene) if callable(value) else value)
    with pytest.raises(ValueError) as err:
        adaptive_shading.render(scene)
    assert field in str(err.value), str(err.value)


@pytest.mark.parametrize("width,height", [(16384, 16385), (16385, 16384), (65536, 4097)])
def test_too_large_a_frame_is_refused_before_allocation(width, height):
    scene = good_scene()
    scene["camera"] = dict(scene["camera"], width=width, height=height)
    with pytest.raises(ValueError, match=r"scene\.camera\.width: .* more than the 268435456 pixels"):
        adaptive_shading.render(scene)


@pytest.mark.parametrize("width,height", [(16384, 16384), (65536, 4096), (4096, 65536)])
def test_a_frame_of_exactly_the_largest_size_passes_the_size_check(width, height):
    """2^28 pixels is allowed: the check passes and the next field's error shows (nothing is allocated,
    since a later field is bad)."""
    scene = good_scene()
    scene["camera"] = dict(scene["camera"], width=width, height=height)
    scene["ambient"] = (-1.0, 0.0, 0.0)
    with pytest.raises(ValueError, match=r"^scene\.ambient: must be non-negative"):
        adaptive_shading.render(scene)


def test_more_triangles_than_the_indices_hold_are_refused_by_name_before_any_copy():
    scene = good_scene()
    count = 2 ** 29  # a broadcast view: 19 GB if anything copied it
    scene["triangles"] = np.broadcast_to(scene["triangles"][:1], (count, 3, 3))
    scene["normals"] = np.broadcast_to(scene["normals"][:1], (count, 3, 3))
    scene["material"] = np.broadcast_to(scene["material"][:1], (count,))
    with pytest.raises(ValueError, match=r"scene\.triangles: 536870912 triangles are more than the 536870911"):
        adaptive_shading.render(scene)


ORTHOGRAPHIC_ROW, PERSPECTIVE_ROW = [0, 0, 0, 1], [0, 0, -1, 0]


@pytest.mark.parametrize("case", ["zero", "singular_perspective", "singular_orthographic", "w_from_x", "w_behind",
                                  "w_mixed"])
def test_a_projection_that_is_singular_or_neither_perspective_nor_orthographic_is_refused(case):
    scene = good_scene()
    projection = np.array(scene["camera"]["projection"], float)
    if case == "zero":
        projection[:] = 0
    elif case == "singular_perspective":
        projection[3] = PERSPECTIVE_ROW
        projection[1] = 0
    elif case == "singular_orthographic":
        projection[3] = ORTHOGRAPHIC_ROW
        projection[2] = 0
    elif case == "w_from_x":
        projection[3] = [1, 0, 0, 0]
    elif case == "w_behind":
        projection[3] = [0, 0, 1, 0]
    else:
        projection[3] = [0, 0, -1, 1]
    scene["camera"] = dict(scene["camera"], projection=projection)
    with pytest.raises(ValueError, match=r"^scene\.camera\.projection: must be"):
        adaptive_shading.render(scene)


@pytest.mark.parametrize("matrix", ["zero", "rank_two"])
def test_a_singular_world_to_camera_is_refused(matrix):
    scene = good_scene()
    w2c = np.eye(4) if matrix == "rank_two" else np.zeros((4, 4))
    if matrix == "rank_two":
        w2c[2, 2] = 0.0
    else:
        w2c[3, 3] = 1.0
    scene["camera"] = dict(scene["camera"], world_to_camera=w2c)
    with pytest.raises(ValueError, match=r"^scene\.camera\.world_to_camera: must be invertible"):
        adaptive_shading.render(scene)


SETTINGS_CASES = [
    ({"sample_size": 16}, "settings.sample_size"),
    ({"mode": "gouraud"}, "settings.mode"),
    ({"mode": 1}, "settings.mode"),
    ({"sample_distance": 0}, "settings.sample_distance"),
    ({"sample_distance": -8}, "settings.sample_distance"),
    ({"sample_distance": 8.5}, "settings.sample_distance"),
    ({"sample_distance": "16"}, "settings.sample_distance"),
    ({"sample_distance": True}, "settings.sample_distance"),
    ({"sample_distance": 4096}, "settings.sample_distance"),
    ({"threshold": -0.1}, "settings.threshold"),
    ({"threshold": NAN}, "settings.threshold"),
    ({"threshold": INF}, "settings.threshold"),
    ({"threshold": "8.5%"}, "settings.threshold"),
    ({"threshold_on": "each_light"}, "settings.threshold_on"),
    ({"span": "object"}, "settings.span"),
    ({"max_subdivisions": -1}, "settings.max_subdivisions"),
    ({"max_subdivisions": 31}, "settings.max_subdivisions"),
    ({"max_subdivisions": 2.0}, "settings.max_subdivisions"),
    ({"local_lighting": "yes"}, "settings.local_lighting"),
    ({"local_lighting": 1}, "settings.local_lighting"),
    ({"cull_tolerance": -0.001}, "settings.cull_tolerance"),
    ({"cull_tolerance": 1.0}, "settings.cull_tolerance"),
    ({"cull_tolerance": NAN}, "settings.cull_tolerance"),
    ({"threads": -1}, "settings.threads"),
    ({"threads": 2.0}, "settings.threads"),
    ({"highlight_guard": "on"}, "settings.highlight_guard"),
    ({"budget": 0.5}, "settings.budget"),
    ({"budget": NAN}, "settings.budget"),
    ({"budget": "fast"}, "settings.budget"),
]


@pytest.mark.parametrize("settings,field", SETTINGS_CASES, ids=[f for _, f in SETTINGS_CASES])
def test_bad_setting_is_named(settings, field):
    with pytest.raises(ValueError) as err:
        adaptive_shading.render(good_scene(), settings)
    assert field in str(err.value), str(err.value)


def test_settings_must_be_a_dict():
    with pytest.raises(ValueError, match="settings"):
        adaptive_shading.render(good_scene(), [("mode", "phong")])
    with pytest.raises(ValueError, match="scene"):
        adaptive_shading.render([1, 2, 3])


def test_defaults_and_numpy_scalars_are_accepted():
    scene = good_scene()
    scene["camera"] = dict(scene["camera"], width=np.int64(32), height=np.int32(24))
    scene["triangles"] = scene["triangles"].astype(np.float64)  # converted, not refused
    settings = {"sample_distance": np.int64(8), "threshold": np.float32(0.05), "local_lighting": np.bool_(True),
                "max_subdivisions": None, "budget": None}
    result = adaptive_shading.render(scene, settings)
    assert result["stats"]["sample_distance"] == 8
    assert adaptive_shading.render(scene)["stats"]["mode"] == "adaptive_1d"


@pytest.mark.parametrize("convert", [
    lambda a: a.astype(np.int64), lambda a: a.astype(np.uint16), lambda a: a.astype(">i4"),
    lambda a: np.repeat(a, 2)[::2],  # int32, but strided: not C-contiguous
], ids=["int64", "uint16", "big_endian_int32", "strided_int32"])
def test_index_arrays_of_any_integer_dtype_or_layout_render_as_int32(convert):
    """A C-contiguous int32 index array is read in place, any other converted: the same frame."""
    scene = good_scene()
    scene["material"] = np.arange(T, dtype=np.int32) % len(scene["materials"])
    scene["object"] = (np.arange(T, dtype=np.int32) // 2).astype(np.int32)
    settings = {"span": "surface"}
    expected = adaptive_shading.render(scene, settings)
    for key in ("material", "object"):
        other = dict(scene, **{key: convert(scene[key])})
        assert other[key].dtype != np.int32 or not other[key].flags["C_CONTIGUOUS"] or other[key].dtype.byteorder == ">"
        result = adaptive_shading.render(other, settings)
        for name in ("image", "sample_class", "triangle_id"):
            assert np.array_equal(result[name], expected[name]), (key, name)
        assert result["stats"]["edge_samples"] == expected["stats"]["edge_samples"]


def test_scene_arrays_at_an_odd_byte_are_read_from_aligned_copies():
    """numpy makes arrays at any byte offset from a buffer: the triangles, normals and material
    indices given so render the bytes of the same arrays aligned (the core reads whole elements)."""
    scene = sphere_scene(64, 48)

    def at_odd_byte(values, dtype):
        values = np.ascontiguousarray(values, dtype)
        storage = bytearray(values.nbytes + 1)
        shifted = np.frombuffer(storage, dtype, values.size, 1).reshape(values.shape)
        shifted[...] = values
        assert not shifted.flags.aligned
        return shifted

    odd = dict(scene, triangles=at_odd_byte(scene["triangles"], np.float32),
               normals=at_odd_byte(scene["normals"], np.float32), material=at_odd_byte(scene["material"], np.int32))
    for settings in ({"mode": "phong"}, {"mode": "adaptive_1d", "span": "surface"}, {"mode": "adaptive_2d"}):
        expected, got = adaptive_shading.render(scene, settings), adaptive_shading.render(odd, settings)
        for key in ("image", "sample_class", "triangle_id"):
            assert np.array_equal(expected[key], got[key]), (settings, key)
