#include "scene.h"

#include "simd/double_lanes.h"
#include "util/parallel.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <sstream>
#include <type_traits>

namespace adaptive {

namespace {

std::string indexed(const std::string& list, std::size_t i, const std::string& key) {
    std::ostringstream s;
    s << list << '[' << i << "]." << key;
    return s.str();
}

bool finite(const Vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

// Camera-relative positions are float32 (SPEC 2).
const char* const out_of_float_range = "must lie within float32's range (about 3.4e38) of the camera";

void check_colour(const Vec3& c, const std::string& field) {
    if (!finite(c)) throw InputError(field, "must be finite (got NaN or inf)");
    if (c.x < 0.f || c.y < 0.f || c.z < 0.f) throw InputError(field, "must be non-negative");
}

void check_vector(const Vec3& v, const std::string& field) {
    if (!finite(v)) throw InputError(field, "must be finite (got NaN or inf)");
}
void check_vector(const Vec3d& v, const std::string& field) {
    if (!(std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z))) throw InputError(field, "must be finite (got NaN or inf)");
}

void check_matrix(const Mat4& m, const std::string& field) {
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            if (!std::isfinite(m.m[i][j])) throw InputError(field, "must be finite (got NaN or inf)");
}

// Whether any of data[0, n) is NaN or inf (all exponent bits set): a branch-free pass the
// compiler vectorises, so a million triangles are checked in about a millisecond.
template <typename Real>
bool any_not_finite(const Real* data, std::size_t n) {
    using Bits = std::conditional_t<sizeof(Real) == 4, std::uint32_t, std::uint64_t>;
    constexpr Bits exponent = sizeof(Real) == 4 ? Bits(0x7f800000u) : Bits(0x7ff0000000000000ull);
    Bits exponent_all_ones = 0;
    for (std::size_t i = 0; i < n; ++i) {
        Bits bits;
        std::memcpy(&bits, data + i, sizeof bits);
        exponent_all_ones |= Bits((bits & exponent) == exponent);
    }
    return exponent_all_ones != 0;
}

// `values` numbers a corner, 3 corners a triangle.
template <typename Real>
void check_array_finite(const Real* data, std::size_t triangles, const std::string& field, int values = 3) {
    const std::size_t per_triangle = 3 * std::size_t(values);
    if (!any_not_finite(data, triangles * per_triangle)) return;
    for (std::size_t i = 0; i < triangles * per_triangle; ++i)
        if (!std::isfinite(data[i])) {
            std::ostringstream s;
            s << "must be finite (NaN or inf at triangle " << i / per_triangle << ", corner " << (i % per_triangle) / values << ")";
            throw InputError(field, s.str());
        }
}

void check_textures(const SceneDesc& desc) {
    for (std::size_t i = 0; i < desc.textures.size(); ++i) {
        const TextureDesc& tex = desc.textures[i];
        const std::string field = "scene.textures[" + std::to_string(i) + "]";
        if (tex.width < 1 || tex.height < 1) throw InputError(field, "must have at least one texel");
        if (tex.channels != 3 && tex.channels != 4) throw InputError(field, "must have 3 or 4 channels");
        if ((tex.bytes == nullptr) == (tex.floats == nullptr)) throw InputError(field, "must be uint8 or float");
        const std::size_t n = std::size_t(tex.width) * std::size_t(tex.height) * std::size_t(tex.channels);
        if (tex.floats != nullptr && any_not_finite(tex.floats, n))
            for (std::size_t k = 0; k < n; ++k)
                if (!std::isfinite(tex.floats[k])) {
                    const std::size_t texel = k / std::size_t(tex.channels);
                    std::ostringstream s;
                    s << "must be finite (NaN or inf at row " << texel / std::size_t(tex.width) << ", column "
                      << texel % std::size_t(tex.width) << ")";
                    throw InputError(field, s.str());
                }
    }
}

// SPEC 12's keys: each material's texture and corner colours exist, and uv is given exactly when a
// material reads a texture through it.
void check_material_maps(const SceneDesc& desc) {
    bool textured = false;
    for (std::size_t i = 0; i < desc.materials.size(); ++i) {
        const MaterialDesc& m = desc.materials[i];
        const std::int32_t index = m.diffuse_texture.texture;
        if (index >= 0) {
            textured = true;
            if (std::size_t(index) >= desc.textures.size()) {
                std::ostringstream s;
                s << "index " << index << " is outside [0, " << desc.textures.size() << ")";
                throw InputError(indexed("scene.materials", i, "diffuse_texture.texture"), s.str());
            }
        }
        if (m.use_corner_color && desc.corner_color == nullptr && desc.triangle_count > 0)
            throw InputError(indexed("scene.materials", i, "use_corner_color"), "needs scene.corner_color");
    }
    if (textured && desc.uv == nullptr && desc.triangle_count > 0)
        throw InputError("scene.uv", "is required when a material has a diffuse_texture");
    if (!textured && desc.uv != nullptr) throw InputError("scene.uv", "is given, but no material has a diffuse_texture");
}

bool is_orthographic(const Mat4& projection) {
    return projection.m[3][0] == 0.0 && projection.m[3][1] == 0.0 && projection.m[3][2] == 0.0 &&
           projection.m[3][3] == 1.0;
}

// OpenGL style: clip w is a positive multiple of the distance in front of the camera (-z).
bool is_perspective(const Mat4& projection) {
    return projection.m[3][0] == 0.0 && projection.m[3][1] == 0.0 && projection.m[3][2] < 0.0 &&
           projection.m[3][3] == 0.0;
}

Mat4 camera_to_world_of(const CameraDesc& cam) {
    Mat4 camera_to_world;
    invert(cam.world_to_camera, camera_to_world);  // validated invertible
    return camera_to_world;
}

void check_camera(const CameraDesc& cam) {
    if (cam.width < 1) throw InputError("scene.camera.width", "must be at least 1");
    if (cam.height < 1) throw InputError("scene.camera.height", "must be at least 1");
    if (cam.width > 65536) throw InputError("scene.camera.width", "must be at most 65536");
    if (cam.height > 65536) throw InputError("scene.camera.height", "must be at most 65536");
    if (cam.width * cam.height > max_image_pixels) {
        std::ostringstream s;
        s << cam.width << " x " << cam.height << " pixels is more than the " << max_image_pixels
          << " pixels a frame may have";
        throw InputError("scene.camera.width", s.str());
    }
    check_matrix(cam.world_to_camera, "scene.camera.world_to_camera");
    check_matrix(cam.projection, "scene.camera.projection");
    Mat4 unused;
    if (!invert(cam.world_to_camera, unused))
        throw InputError("scene.camera.world_to_camera", "must be invertible");
    if (!is_perspective(cam.projection) && !is_orthographic(cam.projection))
        throw InputError("scene.camera.projection",
                         "must be perspective (last row [0, 0, -c, 0] with c > 0) or orthographic (last row [0, 0, 0, 1])");
    if (!invert(cam.projection, unused)) throw InputError("scene.camera.projection", "must be invertible");
    const Mat4& w2c = cam.world_to_camera;
    if (w2c.m[3][0] != 0.0 || w2c.m[3][1] != 0.0 || w2c.m[3][2] != 0.0 || w2c.m[3][3] != 1.0)
        throw InputError("scene.camera.world_to_camera", "must be affine (last row [0, 0, 0, 1])");
    const Vec3d eye = camera_position(cam);
    if (!(std::isfinite(eye.x) && std::isfinite(eye.y) && std::isfinite(eye.z)))
        throw InputError("scene.camera.world_to_camera", "must place the camera at a finite position");
}

void check_material(const MaterialDesc& m, std::size_t i) {
    check_colour(m.ambient, indexed("scene.materials", i, "ambient"));
    check_colour(m.diffuse, indexed("scene.materials", i, "diffuse"));
    check_colour(m.specular, indexed("scene.materials", i, "specular"));
    check_colour(m.emission, indexed("scene.materials", i, "emission"));
    if (!std::isfinite(m.shininess) || m.shininess < 0.f)
        throw InputError(indexed("scene.materials", i, "shininess"), "must be finite and non-negative");
}

void check_light(const LightDesc& l, std::size_t i) {
    check_vector(l.position, indexed("scene.lights", i, "position"));
    check_vector(l.direction, indexed("scene.lights", i, "direction"));
    check_colour(l.ambient, indexed("scene.lights", i, "ambient"));
    check_colour(l.diffuse, indexed("scene.lights", i, "diffuse"));
    check_colour(l.specular, indexed("scene.lights", i, "specular"));
    const float* k = l.attenuation;
    const std::string att = indexed("scene.lights", i, "attenuation");
    for (int j = 0; j < 3; ++j)
        if (!std::isfinite(k[j]) || k[j] < 0.f) throw InputError(att, "k0, k1 and k2 must be finite and non-negative");
    if (l.type != LightType::sun && !(k[0] > 0.f || k[1] > 0.f || k[2] > 0.f))
        throw InputError(att, "k0, k1 and k2 must not all be zero");
    const std::string cutoff = indexed("scene.lights", i, "spot_cutoff");
    if (!std::isfinite(l.spot_cutoff) || !((l.spot_cutoff >= 0.f && l.spot_cutoff <= 90.f) || l.spot_cutoff == 180.f))
        throw InputError(cutoff, "must lie in [0, 90] degrees, or be 180 for no cone");
    if (!std::isfinite(l.spot_exponent) || l.spot_exponent < 0.f)
        throw InputError(indexed("scene.lights", i, "spot_exponent"), "must be finite and non-negative");
    const bool needs_direction = l.type == LightType::sun || (l.type == LightType::spot && l.spot_cutoff < 180.f);
    if (needs_direction && !(length_in_double(l.direction) > 0.0))
        throw InputError(indexed("scene.lights", i, "direction"), "must not be the zero vector");
}

}  // namespace

Vec3d camera_position(const CameraDesc& camera) {
    const Mat4 m = camera_to_world_of(camera);
    const auto plus_zero = [](double v) { return v == 0.0 ? 0.0 : v; };
    return {plus_zero(m.m[0][3]), plus_zero(m.m[1][3]), plus_zero(m.m[2][3])};
}

void validate_triangle_count(std::size_t count) {
    if (count > max_triangles) {
        std::ostringstream s;
        s << count << " triangles are more than the " << max_triangles << " the core's indices hold";
        throw InputError("scene.triangles", s.str());
    }
}

void validate(const SceneDesc& desc) {
    validate_description(desc);
    validate_triangle_arrays(desc);
    validate_material_arrays(desc);
}

void validate_material_arrays(const SceneDesc& desc) {
    if (desc.uv != nullptr) check_array_finite(desc.uv, desc.triangle_count, "scene.uv", 2);
    if (desc.corner_color != nullptr) check_array_finite(desc.corner_color, desc.triangle_count, "scene.corner_color");
}

void validate_description(const SceneDesc& desc) {
    validate_triangle_count(desc.triangle_count);
    check_camera(desc.camera);
    check_colour(desc.ambient, "scene.ambient");
    for (std::size_t i = 0; i < desc.materials.size(); ++i) check_material(desc.materials[i], i);
    for (std::size_t i = 0; i < desc.lights.size(); ++i) check_light(desc.lights[i], i);

    check_textures(desc);
    check_material_maps(desc);
    if (desc.triangle_count > 0 && desc.materials.empty())
        throw InputError("scene.materials", "must hold at least one material when there are triangles");
    if (desc.triangle_count > 0 && (!desc.has_triangles() || desc.normals == nullptr || desc.material == nullptr))
        throw InputError("scene.triangles", "triangle arrays are missing");
}

void validate_triangle_arrays(const SceneDesc& desc) {
    if (desc.triangles_double != nullptr) check_array_finite(desc.triangles_double, desc.triangle_count, "scene.triangles");
    else check_array_finite(desc.triangles, desc.triangle_count, "scene.triangles");
    check_array_finite(desc.normals, desc.triangle_count, "scene.normals");
    const std::int64_t material_count = std::int64_t(desc.materials.size());
    std::uint32_t outside = 0;  // branch-free first, as above; then the first bad one is named
    for (std::size_t t = 0; t < desc.triangle_count; ++t)
        outside |= std::uint32_t(std::uint64_t(std::int64_t(desc.material[t])) >= std::uint64_t(material_count));
    for (std::size_t t = 0; outside != 0 && t < desc.triangle_count; ++t)
        if (desc.material[t] < 0 || desc.material[t] >= material_count) {
            std::ostringstream s;
            s << "index " << desc.material[t] << " at triangle " << t << " is outside [0, " << material_count << ")";
            throw InputError("scene.material", s.str());
        }
}

namespace {

// The camera seen from camera-relative positions: world_to_camera after a move by `origin`, with
// its translation R origin + t formed in double (0 up to rounding; as given when origin is 0).
Camera setup_camera(const CameraDesc& desc, const Vec3d& origin) {
    Camera cam;
    cam.width = int(desc.width);
    cam.height = int(desc.height);
    cam.world_to_camera = desc.world_to_camera;
    if (origin.x != 0.0 || origin.y != 0.0 || origin.z != 0.0) {
        Mat4& m = cam.world_to_camera;
        for (int i = 0; i < 3; ++i) m.m[i][3] = m.m[i][0] * origin.x + m.m[i][1] * origin.y + m.m[i][2] * origin.z + m.m[i][3];
    }
    cam.world_to_clip = desc.projection * cam.world_to_camera;
    cam.orthographic = is_orthographic(desc.projection);
    Mat4 camera_to_world;
    invert(cam.world_to_camera, camera_to_world);  // invertible: the same rotation part
    cam.eye = {float(camera_to_world.m[0][3]), float(camera_to_world.m[1][3]), float(camera_to_world.m[2][3])};
    const Vec3 z_axis{float(camera_to_world.m[0][2]), float(camera_to_world.m[1][2]), float(camera_to_world.m[2][2])};
    cam.view_axis = normalize_or(z_axis, Vec3{0.f, 0.f, 1.f});
    return cam;
}

// A light's camera-relative position, from the difference in double; refused by name where it
// leaves float's range.
Vec3 relative_position(const Vec3d& world, const Vec3d& origin, std::size_t light) {
    const Vec3 relative{float(world.x - origin.x), float(world.y - origin.y), float(world.z - origin.z)};
    if (!finite(relative)) throw InputError(indexed("scene.lights", light, "position"), out_of_float_range);
    return relative;
}

// `count` world coordinates (x, y, z in turn) less the origin, in double, rounded to float.
template <typename Real>
void to_relative(const Real* world, int count, const double origin[3], float* out) {
    for (int v = 0; v < count; ++v) out[v] = float(double(world[v]) - origin[v % 3]);
}

// Throws naming the first corner whose camera-relative position overflows float.
void name_corner_out_of_range(const SceneDesc& desc, const Vec3d& origin) {
    const double o[3] = {origin.x, origin.y, origin.z};
    for (std::size_t i = 0; i < 9 * desc.triangle_count; ++i)
        if (!std::isfinite(float(desc.corner_coordinate(i) - o[i % 3]))) {
            std::ostringstream s;
            s << out_of_float_range << " (triangle " << i / 9 << ", corner " << (i % 9) / 3 << ")";
            throw InputError("scene.triangles", s.str());
        }
}

// Barycentric planes from the 2D homogeneous coordinates (x, y, w) of the corners: the
// perspective-correct barycentrics of NDC point (X, Y) are proportional to M^-1 [X, Y, 1], so
// SPEC 2 renormalises the interpolated normal, so a common scale of a triangle's corner normals
// changes nothing but the float range of their squared lengths, which can overflow or underflow.
// So the three are scaled by one power of two (exact) to a largest component in (0.5, 1]: unit
// normals stay as given, and normals scaled by a power of two come back to the same bits.
void rescale_corner_normals(Vec3 (&normal)[3]) {
    float largest = 0.f;
    for (const Vec3& v : normal) largest = std::max({largest, std::fabs(v.x), std::fabs(v.y), std::fabs(v.z)});
    if (!(largest > 0.f) || !std::isfinite(largest)) return;
    int exponent = 0;
    if (std::frexp(largest, &exponent) == 0.5f) --exponent;  // largest = 2^exponent
    if (exponent == 0) return;
    for (Vec3& v : normal) v = {std::ldexp(v.x, -exponent), std::ldexp(v.y, -exponent), std::ldexp(v.z, -exponent)};
}

// u_k = cof[k] . [X, Y, 1] / det with X = sx * px - 1, Y = sy * py + 1. With the face normal, for a
// block of triangles at a time, once per lane type (double_lanes.h).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#define LANES_FILE "simd/triangle_setup_lanes.inc"
#include "simd/double_lanes_per_set.inc"

// Triangles [first, first + count) of the corners, count <= setup_block, into out.
using SetupTriangles = void (*)(const float*, std::size_t, int, const Camera&, Triangle*);
constexpr int setup_block = 8;
void setup_triangles_baseline(const float* corners, std::size_t first, int count, const Camera& cam, Triangle* out) {
    for (int j = 0; j < count; ++j) scalar::setup_triangles_lanes(corners, first + std::size_t(j), 1, cam, out + j);
}
__attribute__((target("avx2"))) void setup_triangles_avx2(const float* corners, std::size_t first, int count,
                                                          const Camera& cam, Triangle* out) {
    for (int j = 0; j < count; j += Avx2Lanes::width)
        avx2::setup_triangles_lanes(corners, first + std::size_t(j), std::min(Avx2Lanes::width, count - j), cam, out + j);
}
__attribute__((target("avx512f"))) void setup_triangles_avx512(const float* corners, std::size_t first, int count,
                                                              const Camera& cam, Triangle* out) {
    avx512::setup_triangles_lanes(corners, first, count, cam, out);
}
#pragma GCC diagnostic pop

}  // namespace

Scene setup_scene(const SceneDesc& desc, int threads, InstructionSet isa, const SharedArray<Triangle>& kept,
                  std::int32_t largest_material, MemoryPool* memory) {
    validate_description(desc);
    // Kept triangles were set up from these very arrays, already checked; their material indices
    // are checked again against this frame's materials (the whole check names the first bad one).
    if (!kept.set() || largest_material >= std::int32_t(desc.materials.size())) validate_triangle_arrays(desc);
    validate_material_arrays(desc);  // they may change while the geometry stays
    Scene scene;
    scene.memory = memory;
    scene.origin = camera_position(desc.camera);
    scene.camera = setup_camera(desc.camera, scene.origin);
    scene.global_ambient = desc.ambient;
    scene.uv = desc.uv;
    scene.corner_color = desc.corner_color;
    scene.textures = Textures(desc.textures);

    scene.materials.reserve(desc.materials.size());
    for (const MaterialDesc& m : desc.materials) {
        Material mat;
        mat.ambient = m.ambient;
        mat.diffuse = m.diffuse;
        mat.specular = m.specular;
        mat.emission = m.emission;
        mat.shininess = m.shininess;
        mat.global_ambient_term = mul(m.ambient, desc.ambient);
        mat.base = m.emission + mat.global_ambient_term;
        mat.texture = m.diffuse_texture;
        mat.corner_color = m.use_corner_color;
        scene.materials_per_pixel = scene.materials_per_pixel || mat.per_pixel();
        scene.materials.push_back(mat);
    }

    scene.lights.reserve(desc.lights.size());
    for (std::size_t i = 0; i < desc.lights.size(); ++i) {
        const LightDesc& l = desc.lights[i];
        Light light;
        light.type = l.type;
        light.position = relative_position(l.position, scene.origin, i);
        light.to_light = unit_direction_or(-l.direction, Vec3{0.f, 0.f, 1.f});
        light.spot_direction = unit_direction_or(l.direction, Vec3{0.f, 0.f, -1.f});
        light.ambient = l.ambient;
        light.diffuse = l.diffuse;
        light.specular = l.specular;
        light.k0 = l.attenuation[0];
        light.k1 = l.attenuation[1];
        light.k2 = l.attenuation[2];
        light.has_cone = l.type == LightType::spot && l.spot_cutoff < 180.f;
        light.cos_cutoff = light.has_cone ? float(std::cos(double(l.spot_cutoff) * M_PI / 180.0)) : -1.f;
        light.spot_exponent = l.spot_exponent;
        light.shadow = l.shadow;
        scene.lights.push_back(light);
    }

    if (kept.set()) {
        scene.triangles = kept;
        return scene;
    }
    const double origin[3] = {scene.origin.x, scene.origin.y, scene.origin.z};
    std::atomic<bool> out_of_range{false};
    // Each thread creates its chunks' triangles where they are filled: the pages of a large array
    // are first touched once, in parallel, instead of being zeroed in one thread beforehand.
    scene.triangles = SharedArray<Triangle>::constructed(desc.triangle_count, [&](Triangle* triangles) {
      const SetupTriangles setup_triangles =
          for_instruction_set<SetupTriangles>(isa, setup_triangles_baseline, setup_triangles_avx2, setup_triangles_avx512);
      parallel_for_chunks(desc.triangle_count, threads, [&](int, std::size_t begin, std::size_t end, int) {
        for (std::size_t block = begin; block < end; block += setup_block) {
          const int count = int(std::min<std::size_t>(setup_block, end - block));
          // The corners camera-relative: the difference in double, then rounded to float.
          float relative[9 * setup_block];
          if (desc.triangles_double != nullptr) to_relative(desc.triangles_double + 9 * block, 9 * count, origin, relative);
          else to_relative(desc.triangles + 9 * block, 9 * count, origin, relative);
          std::uint32_t overflowed = 0;
          for (int v = 0; v < 9 * count; ++v) overflowed |= std::uint32_t(!std::isfinite(relative[v]));
          if (overflowed != 0) out_of_range.store(true, std::memory_order_relaxed);
          for (std::size_t t = block; t < block + std::size_t(count); ++t) {
              Triangle& tri = *new (triangles + t) Triangle;
              const float* p = relative + 9 * (t - block);
              for (int k = 0; k < 3; ++k) tri.corner[k] = {p[3 * k], p[3 * k + 1], p[3 * k + 2]};
              tri.material = desc.material[t];
              tri.object = desc.object ? desc.object[t] : 0;
          }
          // The face normal (from the double cross product: a float one of a long thin triangle
          // loses its sign) and the planes; then the corner normals, the face's where none is given.
          setup_triangles(relative, 0, count, scene.camera, triangles + block);
          for (std::size_t t = block; t < block + std::size_t(count); ++t) {
              Triangle& tri = triangles[t];
              const float* n = desc.normals + 9 * t;
              for (int k = 0; k < 3; ++k) {
                  const Vec3 given{n[3 * k], n[3 * k + 1], n[3 * k + 2]};
                  tri.normal[k] = (given.x == 0.f && given.y == 0.f && given.z == 0.f) ? tri.face_normal : given;
              }
              rescale_corner_normals(tri.normal);
          }
        }
      });
    }, memory);
    if (out_of_range.load()) name_corner_out_of_range(desc, scene.origin);
    return scene;
}

}  // namespace adaptive
