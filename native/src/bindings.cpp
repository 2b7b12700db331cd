// Python bindings: plain dicts and numpy arrays in (SPEC 7), a dict of arrays and stats out.
// Only conversion and type checks live here; every value check is the core's.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <array>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <initializer_list>
#include <set>
#include <string>

#include "render.h"
#include "settings.h"

namespace py = pybind11;

namespace {

using adaptive::InputError;

std::string item(const std::string& field, std::size_t i) { return field + "[" + std::to_string(i) + "]"; }

void reject_unknown_keys(const py::dict& d, std::initializer_list<const char*> known, const std::string& field) {
    const std::set<std::string> names(known.begin(), known.end());
    for (auto kv : d) {
        if (!py::isinstance<py::str>(kv.first)) throw InputError(field, "keys must be strings");
        const std::string key = kv.first.cast<std::string>();
        if (!names.count(key)) throw InputError(field + "." + key, "unknown key");
    }
}

py::dict as_dict(const py::handle& obj, const std::string& field) {
    if (!py::isinstance<py::dict>(obj)) throw InputError(field, "must be a dict");
    return py::reinterpret_borrow<py::dict>(obj);
}

// Present and not None.
bool has(const py::dict& d, const char* key) { return d.contains(key) && !d[key].is_none(); }

bool is_bool(const py::handle& obj) {
    return py::isinstance<py::bool_>(obj) || py::isinstance(obj, py::module_::import("numpy").attr("bool_"));
}

double read_real(const py::handle& obj, const std::string& field) {
    if (is_bool(obj) || py::isinstance<py::str>(obj)) throw InputError(field, "must be a number");
    try {
        return obj.cast<double>();
    } catch (const py::cast_error&) {
        throw InputError(field, "must be a number");
    }
}

long long read_integer(const py::handle& obj, const std::string& field) {
    if (is_bool(obj) || !py::hasattr(obj, "__index__")) throw InputError(field, "must be an integer");
    try {
        return py::int_(obj.attr("__index__")()).cast<long long>();
    } catch (const py::cast_error&) {
        throw InputError(field, "is out of range");
    }
}

bool read_bool(const py::handle& obj, const std::string& field) {
    if (!is_bool(obj)) throw InputError(field, "must be True or False");
    return obj.cast<bool>();
}

std::string read_string(const py::handle& obj, const std::string& field) {
    if (!py::isinstance<py::str>(obj)) throw InputError(field, "must be a string");
    return obj.cast<std::string>();
}

// A shape as numpy prints it: "(2, 3)", "(4,)"; -1 is any size, "N".
std::string shape_text(const std::vector<py::ssize_t>& shape) {
    std::string text = "(";
    for (std::size_t i = 0; i < shape.size(); ++i)
        text += (i ? ", " : "") + (shape[i] < 0 ? std::string("N") : std::to_string(shape[i]));
    return text + (shape.size() == 1 ? ",)" : ")");
}

std::vector<py::ssize_t> shape_of(const py::array& arr) {
    return std::vector<py::ssize_t>(arr.shape(), arr.shape() + arr.ndim());
}

bool has_shape(const py::array& arr, const std::vector<py::ssize_t>& shape) {
    if (arr.ndim() != py::ssize_t(shape.size())) return false;
    for (std::size_t i = 0; i < shape.size(); ++i)
        if (shape[i] >= 0 && arr.shape(py::ssize_t(i)) != shape[i]) return false;
    return true;
}

// A numpy array (or anything numpy accepts) of real numbers with the given shape; -1 is any size.
py::array real_array(const py::handle& obj, std::initializer_list<py::ssize_t> shape, const std::string& field,
                     bool integer = false) {
    py::array arr;
    try {
        arr = py::array::ensure(obj);
    } catch (const py::error_already_set&) {
        throw InputError(field, "must be a numeric array");
    }
    if (!arr) throw InputError(field, "must be a numeric array");
    const char kind = arr.dtype().kind();
    const bool ok = integer ? (kind == 'i' || kind == 'u') : (kind == 'f' || kind == 'i' || kind == 'u');
    if (!ok)
        throw InputError(field, std::string("must hold ") + (integer ? "integers" : "real numbers") + " (got dtype '" +
                                    py::str(arr.dtype()).cast<std::string>() + "')");
    if (!has_shape(arr, shape))
        throw InputError(field, "must have shape " + shape_text(shape) + ", got " + shape_text(shape_of(arr)));
    // numpy can make arrays at any byte offset (from a buffer); the core reads whole elements, so such
    // an array is read from an aligned copy.
    if (arr.itemsize() > 0 && reinterpret_cast<std::uintptr_t>(arr.data()) % std::uintptr_t(arr.itemsize()) != 0)
        arr = py::array::ensure(py::module_::import("numpy").attr("array")(arr, py::arg("copy") = true));
    return arr;
}

adaptive::Vec3 read_vec3(const py::handle& obj, const std::string& field) {
    if (py::isinstance<py::str>(obj)) throw InputError(field, "must be 3 numbers");
    const py::array arr = real_array(obj, {3}, field);
    const auto v = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(arr);
    const double* d = v.data();
    return {float(d[0]), float(d[1]), float(d[2])};
}

adaptive::Vec3d read_vec3d(const py::handle& obj, const std::string& field) {
    if (py::isinstance<py::str>(obj)) throw InputError(field, "must be 3 numbers");
    const py::array arr = real_array(obj, {3}, field);
    const auto v = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(arr);
    const double* d = v.data();
    return {d[0], d[1], d[2]};
}

adaptive::Mat4 read_mat4(const py::handle& obj, const std::string& field) {
    const py::array arr = real_array(obj, {4, 4}, field);
    const auto v = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(arr);
    adaptive::Mat4 m;
    std::memcpy(m.m, v.data(), sizeof(m.m));
    return m;
}

// An index array the core reads as int32: a C-contiguous int32 array as it is (what the add-on
// passes, so a million triangles cost no copy), any other integer array converted with its values
// checked against the int32 range.
struct IndexArray {
    using Int32Array = py::array_t<std::int32_t, py::array::c_style>;
    Int32Array as_given;
    bool in_place = false;
    std::vector<std::int32_t> converted;
    const std::int32_t* data() const { return in_place ? as_given.data() : converted.data(); }
};

// Keeps the converted arrays alive while the core reads them without the GIL.
struct SceneArrays {
    py::array_t<float, py::array::c_style | py::array::forcecast> triangles, normals, uv, corner_color;
    py::array_t<double, py::array::c_style | py::array::forcecast> triangles_double;
    IndexArray material, object;
    py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast> casts_shadow;
    std::vector<py::array> textures;
};

void read_index_array(const py::handle& obj, py::ssize_t count, const std::string& field, IndexArray& out) {
    const py::array arr = real_array(obj, {count}, field, true);
    if (py::isinstance<IndexArray::Int32Array>(arr)) {  // int32 in native byte order, C-contiguous
        out.as_given = py::reinterpret_borrow<IndexArray::Int32Array>(arr);
        out.in_place = true;
        return;
    }
    const auto v = py::array_t<long long, py::array::c_style | py::array::forcecast>::ensure(arr);
    out.converted.resize(static_cast<std::size_t>(count));
    for (py::ssize_t i = 0; i < count; ++i) {
        const long long x = v.data()[i];
        if (x < INT32_MIN || x > INT32_MAX) throw InputError(field, "index " + std::to_string(x) + " is out of range");
        out.converted[std::size_t(i)] = std::int32_t(x);
    }
}

adaptive::TextureMap read_texture_map(const py::handle& obj, const std::string& field) {
    const py::dict d = as_dict(obj, field);
    reject_unknown_keys(d, {"texture", "interpolation", "extension"}, field);
    if (!has(d, "texture")) throw InputError(field + ".texture", "is required");
    adaptive::TextureMap map;
    const long long index = read_integer(d["texture"], field + ".texture");
    if (index < 0 || index > INT32_MAX) throw InputError(field + ".texture", "index " + std::to_string(index) + " is out of range");
    map.texture = std::int32_t(index);
    if (has(d, "interpolation")) {
        const std::string v = read_string(d["interpolation"], field + ".interpolation");
        if (v == "linear") map.filter = adaptive::TextureFilter::linear;
        else if (v == "closest") map.filter = adaptive::TextureFilter::closest;
        else throw InputError(field + ".interpolation", "unknown value '" + v + "' (expected 'linear' or 'closest')");
    }
    if (has(d, "extension")) {
        const std::string v = read_string(d["extension"], field + ".extension");
        if (v == "repeat") map.extension = adaptive::TextureExtension::repeat;
        else if (v == "extend") map.extension = adaptive::TextureExtension::extend;
        else if (v == "clip") map.extension = adaptive::TextureExtension::clip;
        else throw InputError(field + ".extension", "unknown value '" + v + "' (expected 'repeat', 'extend' or 'clip')");
    }
    return map;
}

// A texture (SPEC 12): uint8 as it is (sRGB-encoded), float32 or float64 as float32 (linear);
// (h, w, 3) or (h, w, 4).
adaptive::TextureDesc read_texture(const py::handle& obj, const std::string& field, std::vector<py::array>& keep) {
    py::array arr;
    try {
        arr = py::array::ensure(obj);
    } catch (const py::error_already_set&) {
        throw InputError(field, "must be a numpy array");
    }
    if (!arr) throw InputError(field, "must be a numpy array");
    const std::string dtype = py::str(arr.dtype()).cast<std::string>();
    const bool bytes = dtype == "uint8", floats = dtype == "float32" || dtype == "float64";
    if (!bytes && !floats) throw InputError(field, "must be uint8 (sRGB) or float32/float64 (linear), got dtype '" + dtype + "'");
    if (arr.ndim() != 3 || (arr.shape(2) != 3 && arr.shape(2) != 4))
        throw InputError(field, "must have shape (h, w, 3) or (h, w, 4), got " + shape_text(shape_of(arr)));
    if (arr.shape(0) > 65536 || arr.shape(1) > 65536) throw InputError(field, "must be at most 65536 texels a side");
    adaptive::TextureDesc tex;
    tex.height = int(arr.shape(0)), tex.width = int(arr.shape(1)), tex.channels = int(arr.shape(2));
    if (bytes) {
        auto a = py::array_t<std::uint8_t, py::array::c_style | py::array::forcecast>::ensure(arr);
        tex.bytes = a.data();
        keep.push_back(a);
    } else {
        auto a = py::array_t<float, py::array::c_style | py::array::forcecast>::ensure(arr);
        tex.floats = a.data();
        keep.push_back(a);
    }
    return tex;
}

adaptive::MaterialDesc read_material(const py::handle& obj, const std::string& field) {
    const py::dict d = as_dict(obj, field);
    reject_unknown_keys(d, {"ambient", "diffuse", "specular", "emission", "shininess", "diffuse_texture", "use_corner_color"},
                        field);
    adaptive::MaterialDesc m;
    if (has(d, "ambient")) m.ambient = read_vec3(d["ambient"], field + ".ambient");
    if (has(d, "diffuse")) m.diffuse = read_vec3(d["diffuse"], field + ".diffuse");
    if (has(d, "specular")) m.specular = read_vec3(d["specular"], field + ".specular");
    if (has(d, "emission")) m.emission = read_vec3(d["emission"], field + ".emission");
    if (has(d, "shininess")) m.shininess = float(read_real(d["shininess"], field + ".shininess"));
    if (has(d, "diffuse_texture")) m.diffuse_texture = read_texture_map(d["diffuse_texture"], field + ".diffuse_texture");
    if (has(d, "use_corner_color")) m.use_corner_color = read_bool(d["use_corner_color"], field + ".use_corner_color");
    return m;
}

adaptive::LightDesc read_light(const py::handle& obj, const std::string& field) {
    const py::dict d = as_dict(obj, field);
    reject_unknown_keys(d, {"type", "position", "direction", "ambient", "diffuse", "specular", "attenuation", "spot_cutoff",
                            "spot_exponent", "shadow"},
                        field);
    adaptive::LightDesc l;
    if (!has(d, "type")) throw InputError(field + ".type", "is required ('point', 'spot' or 'sun')");
    const std::string type = read_string(d["type"], field + ".type");
    if (type == "point") l.type = adaptive::LightType::point;
    else if (type == "spot") l.type = adaptive::LightType::spot;
    else if (type == "sun") l.type = adaptive::LightType::sun;
    else throw InputError(field + ".type", "unknown light type '" + type + "' (expected 'point', 'spot' or 'sun')");
    if (l.type != adaptive::LightType::sun && !has(d, "position")) throw InputError(field + ".position", "is required for a " + type + " light");
    if (l.type != adaptive::LightType::point && !has(d, "direction")) throw InputError(field + ".direction", "is required for a " + type + " light");
    if (has(d, "position")) l.position = read_vec3d(d["position"], field + ".position");
    if (has(d, "direction")) l.direction = read_vec3(d["direction"], field + ".direction");
    if (has(d, "ambient")) l.ambient = read_vec3(d["ambient"], field + ".ambient");
    if (has(d, "diffuse")) l.diffuse = read_vec3(d["diffuse"], field + ".diffuse");
    if (has(d, "specular")) l.specular = read_vec3(d["specular"], field + ".specular");
    if (has(d, "attenuation")) {
        const adaptive::Vec3 k = read_vec3(d["attenuation"], field + ".attenuation");
        l.attenuation[0] = k.x, l.attenuation[1] = k.y, l.attenuation[2] = k.z;
    }
    if (has(d, "spot_cutoff")) l.spot_cutoff = float(read_real(d["spot_cutoff"], field + ".spot_cutoff"));
    if (has(d, "spot_exponent")) l.spot_exponent = float(read_real(d["spot_exponent"], field + ".spot_exponent"));
    if (has(d, "shadow")) l.shadow = read_bool(d["shadow"], field + ".shadow");
    return l;
}

adaptive::SceneDesc read_scene(const py::handle& obj, SceneArrays& keep) {
    const py::dict d = as_dict(obj, "scene");
    reject_unknown_keys(d, {"triangles", "normals", "material", "object", "materials", "lights", "camera", "ambient", "uv",
                            "corner_color", "textures", "casts_shadow"},
                        "scene");
    for (const char* key : {"triangles", "normals", "material", "materials", "camera"})
        if (!has(d, key)) throw InputError(std::string("scene.") + key, "is required");
    adaptive::SceneDesc s;

    const py::array tris = real_array(d["triangles"], {-1, 3, 3}, "scene.triangles");
    const py::ssize_t count = tris.shape(0);
    adaptive::validate_triangle_count(std::size_t(count));  // before any array is copied
    // float32 as given (no copy); any other dtype in float64, so that positions far from the origin
    // keep their digits until they are taken relative to the camera (SPEC 2).
    const bool single = py::str(tris.dtype()).cast<std::string>() == "float32";
    if (single) keep.triangles = decltype(keep.triangles)::ensure(tris);
    else keep.triangles_double = decltype(keep.triangles_double)::ensure(tris);
    keep.normals = decltype(keep.normals)::ensure(real_array(d["normals"], {count, 3, 3}, "scene.normals"));
    read_index_array(d["material"], count, "scene.material", keep.material);
    const bool has_object = has(d, "object");
    if (has_object) read_index_array(d["object"], count, "scene.object", keep.object);
    if (single) s.triangles = keep.triangles.data();
    else s.triangles_double = keep.triangles_double.data();
    s.normals = keep.normals.data();
    s.material = keep.material.data();
    s.object = has_object ? keep.object.data() : nullptr;
    s.triangle_count = std::size_t(count);
    if (has(d, "uv")) {
        keep.uv = decltype(keep.uv)::ensure(real_array(d["uv"], {count, 3, 2}, "scene.uv"));
        s.uv = keep.uv.data();
    }
    if (has(d, "corner_color")) {
        keep.corner_color = decltype(keep.corner_color)::ensure(real_array(d["corner_color"], {count, 3, 3}, "scene.corner_color"));
        s.corner_color = keep.corner_color.data();
    }
    if (has(d, "casts_shadow")) {  // SPEC 13: uint8 (or bool) per triangle, nothing else
        const py::array arr = real_array(d["casts_shadow"], {count}, "scene.casts_shadow", true);
        const std::string dtype = py::str(arr.dtype()).cast<std::string>();
        if (dtype != "uint8") throw InputError("scene.casts_shadow", "must have dtype uint8 (got dtype '" + dtype + "')");
        keep.casts_shadow = decltype(keep.casts_shadow)::ensure(arr);
        s.casts_shadow = keep.casts_shadow.data();
    }
    if (has(d, "textures")) {
        if (!py::isinstance<py::list>(d["textures"]) && !py::isinstance<py::tuple>(d["textures"]))
            throw InputError("scene.textures", "must be a list of arrays");
        std::size_t k = 0;
        for (const py::handle t : d["textures"]) s.textures.push_back(read_texture(t, item("scene.textures", k++), keep.textures));
    }

    if (!py::isinstance<py::list>(d["materials"]) && !py::isinstance<py::tuple>(d["materials"]))
        throw InputError("scene.materials", "must be a list of dicts");
    std::size_t i = 0;
    for (const py::handle m : d["materials"]) s.materials.push_back(read_material(m, item("scene.materials", i++)));
    if (has(d, "lights")) {
        if (!py::isinstance<py::list>(d["lights"]) && !py::isinstance<py::tuple>(d["lights"]))
            throw InputError("scene.lights", "must be a list of dicts");
        i = 0;
        for (const py::handle l : d["lights"]) s.lights.push_back(read_light(l, item("scene.lights", i++)));
    }

    const py::dict cam = as_dict(d["camera"], "scene.camera");
    reject_unknown_keys(cam, {"world_to_camera", "projection", "width", "height"}, "scene.camera");
    for (const char* key : {"world_to_camera", "projection", "width", "height"})
        if (!has(cam, key)) throw InputError(std::string("scene.camera.") + key, "is required");
    s.camera.world_to_camera = read_mat4(cam["world_to_camera"], "scene.camera.world_to_camera");
    s.camera.projection = read_mat4(cam["projection"], "scene.camera.projection");
    s.camera.width = read_integer(cam["width"], "scene.camera.width");
    s.camera.height = read_integer(cam["height"], "scene.camera.height");
    if (has(d, "ambient")) s.ambient = read_vec3(d["ambient"], "scene.ambient");
    return s;
}

// d[key] as an int, named field.key in the error. Only what an int holds is checked here; the
// setting's own range is checked by validate(Settings).
int read_int(const py::dict& d, const char* key, const std::string& field) {
    const std::string name = field + "." + key;
    const long long v = read_integer(d[key], name);
    if (v < INT32_MIN || v > INT32_MAX) throw InputError(name, "is out of range");
    return int(v);
}

adaptive::PipeParameters read_pipe_parameters(const py::handle& obj, const std::string& field) {
    const py::dict d = as_dict(obj, field);
    reject_unknown_keys(d, {"latency", "interval", "pipes"}, field);
    adaptive::PipeParameters p;  // the core checks the ranges
    if (has(d, "latency")) p.latency = read_int(d, "latency", field);
    if (has(d, "interval")) p.interval = read_int(d, "interval", field);
    if (has(d, "pipes")) p.pipes = read_int(d, "pipes", field);
    return p;
}

adaptive::Settings read_settings(const py::handle& obj) {
    adaptive::Settings s;
    if (obj.is_none()) return s;
    const py::dict d = as_dict(obj, "settings");
    reject_unknown_keys(d, {"mode", "sample_distance", "threshold", "threshold_on", "span", "max_subdivisions",
                            "local_lighting", "cull_tolerance", "threads", "highlight_guard", "certify", "budget",
                            "hardware", "instruction_set", "shadows"},
                        "settings");
    auto integer = [&](const char* key) { return read_int(d, key, "settings"); };
    if (has(d, "mode")) s.mode = adaptive::parse_mode(read_string(d["mode"], "settings.mode"));
    if (has(d, "sample_distance")) s.sample_distance = integer("sample_distance");
    if (has(d, "threshold")) s.threshold = float(read_real(d["threshold"], "settings.threshold"));
    if (has(d, "threshold_on")) s.threshold_on = adaptive::parse_threshold_on(read_string(d["threshold_on"], "settings.threshold_on"));
    if (has(d, "span")) s.span = adaptive::parse_span(read_string(d["span"], "settings.span"));
    if (has(d, "max_subdivisions")) s.max_subdivisions = integer("max_subdivisions");
    if (has(d, "local_lighting")) s.local_lighting = read_bool(d["local_lighting"], "settings.local_lighting");
    if (has(d, "cull_tolerance")) s.cull_tolerance = float(read_real(d["cull_tolerance"], "settings.cull_tolerance"));
    if (has(d, "threads")) s.threads = integer("threads");
    if (has(d, "highlight_guard")) s.highlight_guard = read_bool(d["highlight_guard"], "settings.highlight_guard");
    if (has(d, "certify")) s.certify = read_bool(d["certify"], "settings.certify");
    if (has(d, "shadows")) s.shadows = read_bool(d["shadows"], "settings.shadows");
    if (has(d, "budget")) s.budget = read_real(d["budget"], "settings.budget");
    if (has(d, "instruction_set"))
        s.instruction_set = adaptive::parse_instruction_set(read_string(d["instruction_set"], "settings.instruction_set"));
    if (has(d, "hardware")) s.pipe = read_pipe_parameters(d["hardware"], "settings.hardware"), s.hardware_model = true;
    return s;
}

// Hands a buffer to numpy without copying; numpy frees it.
template <typename T>
py::array to_numpy(adaptive::Buffer<T>&& data, std::vector<py::ssize_t> shape) {
    T* owned = data.release();
    py::capsule free_when_done(owned, [](void* p) { std::free(p); });
    return py::array_t<T>(shape, owned, free_when_done);
}

// The caller's output arrays (render's `out`), checked against the frame's size.
struct OutputArrays {
    py::dict given;
    adaptive::FrameOutputs pointers;
};

template <typename T>
T* output_array(const py::dict& out, const char* key, std::vector<py::ssize_t> shape, const char* dtype) {
    if (!out.contains(key)) return nullptr;
    const std::string field = std::string("out.") + key;
    const py::handle obj = out[key];
    if (!py::isinstance<py::array>(obj) || !py::reinterpret_borrow<py::array>(obj).dtype().is(py::dtype::of<T>()))
        throw InputError(field, std::string("must be a numpy array of ") + dtype);
    py::array arr = py::reinterpret_borrow<py::array>(obj);
    if (!has_shape(arr, shape))
        throw InputError(field, "must have the frame's shape " + shape_text(shape) + ", got " + shape_text(shape_of(arr)));
    if (!(arr.flags() & py::array::c_style)) throw InputError(field, "must be C-contiguous");
    if (!arr.writeable()) throw InputError(field, "must be writeable");
    // numpy can make arrays at any byte offset (from a buffer); the core stores whole elements.
    if (reinterpret_cast<std::uintptr_t>(arr.data()) % alignof(T) != 0)
        throw InputError(field, "must be aligned to its element size (" + std::to_string(alignof(T)) + " bytes)");
    return static_cast<T*>(arr.mutable_data());
}

OutputArrays read_outputs(const py::object& out, const adaptive::SceneDesc& desc) {
    OutputArrays o;
    if (out.is_none()) return o;
    if (!py::isinstance<py::dict>(out)) throw InputError("out", "must be a dict of arrays or None");
    o.given = out.cast<py::dict>();
    reject_unknown_keys(o.given, {"image", "sample_class", "triangle_id", "memory", "coverage"}, "out");
    if (o.given.contains("memory")) {
        const py::object memory = o.given["memory"];
        if (!py::isinstance<adaptive::MemoryPool>(memory)) throw InputError("out.memory", "must be a FrameMemory");
        o.pointers.memory = memory.cast<adaptive::MemoryPool*>();
    }
    if (o.given.contains("coverage")) {
        const py::object coverage = o.given["coverage"];
        if (!py::isinstance<adaptive::CoverageRecord>(coverage)) throw InputError("out.coverage", "must be a CoverageRecord");
        o.pointers.coverage = coverage.cast<adaptive::CoverageRecord*>();
    }
    const py::ssize_t h = desc.camera.height, w = desc.camera.width;
    o.pointers.image = output_array<float>(o.given, "image", {h, w, 3}, "float32");
    o.pointers.sample_class = output_array<std::uint8_t>(o.given, "sample_class", {h, w}, "uint8");
    o.pointers.triangle_id = output_array<std::int32_t>(o.given, "triangle_id", {h, w}, "int32");
    return o;
}

py::dict pipe_dict(const adaptive::PipeReport& r) {
    py::dict d;
    d["cycles"] = r.cycles;
    d["phong_cycles"] = r.phong_cycles;
    d["evaluations"] = r.evaluations;
    d["pipe_utilization"] = r.pipe_utilization;
    d["stall_cycles"] = r.stall_cycles;
    d["sample_buffer_peak"] = r.sample_buffer_peak;
    d["fps_at_80mhz"] = r.fps_at_clock;  // PipeParameters::clock_hz: the DirectPhong unit's 80 MHz
    d["pipes_for_phong_at_same_fps"] = r.pipes_for_phong_at_same_fps;
    d["gates"] = r.gates;
    d["latency"] = r.parameters.latency;
    d["interval"] = r.parameters.interval;
    d["pipes"] = r.parameters.pipes;
    d["timeline_row"] = r.timeline_row;
    py::list timeline;
    for (const adaptive::PipeEvent& e : r.timeline)
        timeline.append(py::make_tuple(e.issue, e.exit, e.x, e.work, int(e.kind)));
    d["timeline"] = timeline;  // (issue clock, exit clock, column, evaluations, class) per sample of the row
    return d;
}

py::dict stats_dict(const adaptive::RenderStats& st, const adaptive::Settings& settings) {
    py::dict d;
    d["width"] = st.width;
    d["height"] = st.height;
    d["triangles"] = st.triangles;
    d["lights"] = st.lights;
    d["visible_triangles"] = st.visible_triangles;
    d["covered_pixels"] = st.covered_pixels;
    d["edge_samples"] = st.edge_samples;
    d["regular_samples"] = st.regular_samples;
    d["adaptive_samples"] = st.adaptive_samples;
    d["interpolated_pixels"] = st.interpolated_pixels;
    d["sampled_fraction"] = st.sampled_fraction();
    d["light_evaluations"] = st.light_evaluations;
    d["phong_light_evaluations"] = st.phong_light_evaluations;
    d["cost_ratio"] = st.cost_ratio();
    d["diffuse_evaluations"] = st.diffuse_evaluations;
    d["specular_evaluations"] = st.specular_evaluations;
    d["light_evaluations_per_light"] = st.light_evaluations_per_light;
    d["adaptive_light_samples"] = st.adaptive_light_samples;
    d["outside_evaluations"] = st.outside_evaluations;
    d["border_evaluations"] = st.border_evaluations;
    d["surface_topology_reused"] = st.surface_topology_reused;
    d["geometry_reused"] = st.geometry_reused;
    d["background_kept"] = st.background_kept;
    d["instruction_set"] = adaptive::name_of(st.instruction_set);
    d["certify"] = settings.certify;
    d["shadows"] = settings.shadows;
    d["certify_splits"] = st.certify_splits;
    d["texture_lookups"] = st.texture_lookups;
    d["shadow_rays"] = st.shadow_rays;
    d["shadow_rays_blocked"] = st.shadow_rays_blocked;
    d["shadow_certify_splits"] = st.shadow_certify_splits;
    py::dict culled;
    culled["outside_spot_cone"] = st.culled.outside_spot_cone;
    culled["attenuation"] = st.culled.attenuation;
    culled["behind_surface"] = st.culled.behind_surface;
    culled["specular_cone"] = st.culled.specular_cone;
    culled["zero_coefficient"] = st.culled.zero_coefficient;
    d["culled"] = culled;
    d["all_components_fraction"] = st.all_components_fraction();
    d["mode"] = adaptive::name_of(settings.mode);
    d["threshold"] = double(st.threshold);
    d["threshold_on"] = adaptive::name_of(settings.threshold_on);
    d["span"] = adaptive::name_of(settings.span);
    d["sample_distance"] = settings.sample_distance;
    d["subdivision_levels"] = st.subdivision_levels;
    d["highlight_guard"] = settings.highlight_guard;
    d["guard_distance"] = st.guard_distance;
    d["guarded_triangles"] = st.guarded_triangles;
    d["local_lighting"] = settings.local_lighting;
    if (settings.budget) {
        d["budget"] = *settings.budget;
        d["budget_passes"] = st.budget_passes;
        d["budget_met"] = st.budget_met;
    } else {
        d["budget"] = py::none();
    }
    py::dict t;
    t["setup"] = st.time_ms.setup;
    t["local_lighting"] = st.time_ms.local_lighting;
    t["visibility"] = st.time_ms.visibility;
    t["lighting"] = st.time_ms.lighting;
    t["interpolation"] = st.time_ms.interpolation;
    t["budget_search"] = st.time_ms.budget_search;
    t["shadows"] = st.time_ms.shadows;
    t["total"] = st.time_ms.total;
    d["time_ms"] = t;
    if (st.hardware) d["hardware"] = pipe_dict(*st.hardware);
    else d["hardware"] = py::none();
    return d;
}

// The hardware model on hand-made samples: a list of (span, x, row, left, right, work, kind).
py::dict simulate_pipe(const py::list& samples, int latency, int interval, int pipes, long long phong_work,
                       int timeline_row) {
    std::vector<adaptive::PipeSample> in;
    std::size_t i = 0;
    for (const py::handle item : samples) {
        const std::string field = "samples[" + std::to_string(i++) + "]";
        const py::tuple t = py::reinterpret_borrow<py::object>(item).cast<py::tuple>();
        if (t.size() != 7) throw py::value_error(field + ": expected (span, x, row, left, right, work, kind)");
        adaptive::PipeSample s;
        s.span = t[0].cast<int>(), s.x = t[1].cast<int>(), s.row = t[2].cast<int>();
        s.left = t[3].cast<int>(), s.right = t[4].cast<int>(), s.work = t[5].cast<int>();
        s.kind = std::uint8_t(t[6].cast<int>());
        in.push_back(s);
    }
    adaptive::PipeParameters p;
    p.latency = latency, p.interval = interval, p.pipes = pipes;
    adaptive::Settings check;
    check.pipe = p;
    try {
        adaptive::validate(check);
        adaptive::validate_pipe_samples(in);
    } catch (const InputError& e) {
        throw py::value_error(e.what());
    }
    adaptive::PipeReport r;
    {
        py::gil_scoped_release release;
        r = adaptive::simulate_pipe(in, p, phong_work, timeline_row);
    }
    py::dict d = pipe_dict(r);
    d["issue_order"] = r.issue_order;
    return d;
}

// SPEC 4.1's bound over the surface points of one triangle (render.h's certified_range).
py::dict certified_range(const py::object& scene, const py::object& settings, long long triangle,
                         const py::object& barycentrics) {
    SceneArrays keep;
    adaptive::CertifiedRange r;
    try {
        const adaptive::Settings s = read_settings(settings);
        const adaptive::SceneDesc desc = read_scene(scene, keep);
        const auto points = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(
            real_array(barycentrics, {-1, 3}, "barycentrics"));
        const auto b = points.unchecked<2>();
        std::vector<std::array<double, 3>> in(std::size_t(b.shape(0)));
        for (py::ssize_t k = 0; k < b.shape(0); ++k) in[std::size_t(k)] = {b(k, 0), b(k, 1), b(k, 2)};
        if (triangle < INT32_MIN || triangle > INT32_MAX) throw InputError("triangle", "out of range");
        py::gil_scoped_release release;
        r = adaptive::certified_range(desc, s, std::int32_t(triangle), reinterpret_cast<const double(*)[3]>(in.data()),
                                      int(in.size()));
    } catch (const InputError& e) {
        throw py::value_error(e.what());
    }
    const py::ssize_t channels = py::ssize_t(r.low.size() / 3);
    py::dict d;
    d["low"] = py::array_t<double>({channels, py::ssize_t(3)}, r.low.data());
    d["high"] = py::array_t<double>({channels, py::ssize_t(3)}, r.high.data());
    return d;
}

py::dict frame_arrays(int width, int height, bool skip_unchanged) {
    if (width <= 0 || height <= 0) throw py::value_error("width and height must be positive");
    const std::size_t pixels = std::size_t(width) * std::size_t(height);
    const py::ssize_t h = height, w = width;
    py::dict d;
    d["image"] = to_numpy(adaptive::Buffer<float>::long_lived(pixels * 3), {h, w, 3});
    d["sample_class"] = to_numpy(adaptive::Buffer<std::uint8_t>::long_lived(pixels), {h, w});
    d["triangle_id"] = to_numpy(adaptive::Buffer<std::int32_t>::long_lived(pixels), {h, w});
    d["memory"] = py::cast(new adaptive::MemoryPool(), py::return_value_policy::take_ownership);
    if (skip_unchanged) d["coverage"] = py::cast(new adaptive::CoverageRecord(), py::return_value_policy::take_ownership);
    return d;
}

py::dict render(const py::object& scene, const py::object& settings, adaptive::GeometryCache* cache,
                const py::object& out) {
    SceneArrays keep;
    adaptive::RenderResult result;
    adaptive::Settings s;
    OutputArrays outputs;
    try {
        s = read_settings(settings);
        const adaptive::SceneDesc desc = read_scene(scene, keep);
        outputs = read_outputs(out, desc);
        py::gil_scoped_release release;
        result = adaptive::render(desc, s, cache, outputs.pointers);
    } catch (const InputError& e) {
        throw py::value_error(e.what());
    }
    const py::ssize_t h = result.height, w = result.width;
    const auto array = [&](const char* key, auto&& buffer, std::vector<py::ssize_t> shape) -> py::object {
        if (!buffer.owned()) return outputs.given[key];  // the caller's own array, written in place
        return to_numpy(std::move(buffer), std::move(shape));
    };
    py::dict frame;
    frame["image"] = array("image", std::move(result.image), {h, w, 3});
    frame["sample_class"] = array("sample_class", std::move(result.sample_class), {h, w});
    frame["triangle_id"] = array("triangle_id", std::move(result.triangle_id), {h, w});
    frame["stats"] = stats_dict(result.stats, s);
    // The record names the arrays by address: it holds them, so that no other array can take an
    // address it names.
    if (outputs.pointers.coverage != nullptr)
        outputs.given["coverage"].attr("_arrays") =
            outputs.pointers.complete()
                ? py::object(py::make_tuple(outputs.given["image"], outputs.given["sample_class"], outputs.given["triangle_id"]))
                : py::object(py::none());
    return frame;
}

}  // namespace

PYBIND11_MODULE(adaptive_shading, m) {
    m.doc() = "Adaptive Sample Shading: per-pixel Phong, adaptive 1D and 2D shading of triangle scenes.";
    py::class_<adaptive::GeometryCache>(m, "GeometryCache",
                                        "What frames with unchanged geometry share: pass one to render() for "
                                        "every frame of an animation. While the triangle arrays and the camera "
                                        "stay the same, byte for byte, a frame reuses the last one's triangle "
                                        "setup, smooth adjacency and visibility (stats 'geometry_reused'); while "
                                        "the positions alone do, surface spans reuse their topology "
                                        "('surface_topology_reused'). It holds a copy of the last frame's arrays.")
        .def(py::init<>());
    py::class_<adaptive::CoverageRecord>(m, "CoverageRecord", py::dynamic_attr(),
                                         "What render(out=...)'s arrays last held, for out['coverage']: the coverage "
                                         "(visibility) they were last written from, whole. A frame whose GeometryCache "
                                         "reuses that visibility (the same geometry and camera) writes only the covered "
                                         "pixels of 'image' and 'sample_class' and leaves 'triangle_id' as it is (stats "
                                         "'background_kept'); the bytes are the same as a full write's. Give it only if "
                                         "nothing else writes into the arrays between frames. It holds the arrays it was last written "
                                         "to (they are known by address).")
        .def(py::init<>());
    py::class_<adaptive::MemoryPool>(m, "FrameMemory",
                                     "Memory kept between frames for render(out=...)['memory']: a frame's large "
                                     "working buffers (a big mesh's triangle setup, adjacency, visibility lists) "
                                     "are taken from the blocks the frame before left, with no page faults and no "
                                     "fresh pages for the kernel to zero. Blocks a frame does not take are freed "
                                     "when the next one starts; the rest when this object goes.")
        .def(py::init<>())
        .def_property_readonly("held_bytes", &adaptive::MemoryPool::held_bytes,
                               "Bytes of the blocks it holds, in use or waiting for the next frame.");
    m.def("render", &render, py::arg("scene"), py::arg("settings") = py::none(), py::arg("cache") = py::none(),
          py::kw_only(), py::arg("out") = py::none(),
          "Renders one frame. scene and settings are plain dicts (see SPEC section 7); returns a dict with "
          "'image', 'sample_class', 'triangle_id' and 'stats'. cache: an optional GeometryCache kept between "
          "frames (the output is the same with or without it). out: an optional dict of arrays kept between "
          "frames ('image' float32 (H, W, 3), 'sample_class' uint8 and 'triangle_id' int32 (H, W), C-contiguous), "
          "written in place and returned instead of new ones, and 'memory', a FrameMemory the frame's working "
          "buffers come from. Bad input raises ValueError naming the field.");
    m.def("instruction_sets", [] {
              std::vector<std::string> names;
              for (adaptive::InstructionSet set : adaptive::supported_instruction_sets()) names.push_back(adaptive::name_of(set));
              return names;
          },
          "The settings['instruction_set'] values this CPU supports besides 'auto', narrowest first: 'baseline', "
          "then 'avx2' and 'avx512' where present. 'auto' takes the last; every one renders the same bytes.");
    m.def("certified_range", &certified_range, py::arg("scene"), py::arg("settings"), py::arg("triangle"),
          py::arg("barycentrics"),
          "The bound certification (settings['certify'], SPEC 4.1) puts on the colour over the surface points of one "
          "triangle: those in the convex hull of 1 to 8 barycentric points (an (n, 3) array, each non-negative, "
          "summing to 1). Returns {'low', 'high'}, float64 (channels, 3): one channel for the final colour, or one a "
          "light with threshold_on 'per_light' (its contribution, clamped to 1). Every colour the renderer "
          "computes there lies inside (within float32 rounding); the tighter, the fewer samples certify adds.");
    m.def("frame_arrays", &frame_arrays, py::arg("width"), py::arg("height"), py::kw_only(),
          py::arg("skip_unchanged") = false,
          "Output arrays for render(out=...), to reuse frame after frame: 'image', 'sample_class' and "
          "'triangle_id' of a width x height frame, uninitialised, on transparent huge pages where the kernel "
          "offers them (they are filled once and then written in place), and 'memory', a FrameMemory for the "
          "frames' working buffers. skip_unchanged: also 'coverage', a CoverageRecord, so that frames with "
          "unchanged coverage leave the background and triangle ids as they are (only if nothing else writes "
          "into the arrays).");
    m.def("simulate_pipe", &simulate_pipe, py::arg("samples"), py::arg("latency") = 36, py::arg("interval") = 4,
          py::arg("pipes") = 1, py::arg("phong_work") = 0, py::arg("timeline_row") = 0,
          "The hardware model (SPEC 10) on hand-made samples, each (span, x, row, left, right, work, kind); left and "
          "right index the two samples an adaptive one lies between (-1 for edge and regular samples).");
    m.def("default_settings", [] {
              const adaptive::Settings s;
              return py::dict(py::arg("mode") = adaptive::name_of(s.mode), py::arg("sample_distance") = s.sample_distance,
                              py::arg("threshold") = s.threshold, py::arg("threshold_on") = adaptive::name_of(s.threshold_on),
                              py::arg("span") = adaptive::name_of(s.span),
                              py::arg("max_subdivisions") = s.max_subdivisions ? py::cast(*s.max_subdivisions) : py::none(),
                              py::arg("local_lighting") = s.local_lighting, py::arg("cull_tolerance") = s.cull_tolerance,
                              py::arg("threads") = s.threads, py::arg("highlight_guard") = s.highlight_guard,
                              py::arg("certify") = s.certify, py::arg("shadows") = s.shadows,
                              py::arg("budget") = s.budget ? py::cast(*s.budget) : py::none());
          },
          "The settings render() uses for every key left out (SPEC 7), as a dict render() takes: None where a "
          "setting is unset (max_subdivisions: log2 of sample_distance; budget: off).");
    m.attr("SAMPLE_CLASSES") = py::dict(py::arg("background") = 0, py::arg("edge") = 1, py::arg("regular") = 2,
                                        py::arg("adaptive") = 3, py::arg("interpolated") = 4);
#ifdef ADAPTIVE_SHADING_VERSION
    m.attr("__version__") = ADAPTIVE_SHADING_VERSION;
#endif
}
