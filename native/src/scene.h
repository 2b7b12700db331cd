// Scene setup (SPEC 1.1, 7): the plain-data description a caller hands in, its validation,
// and the compact per-frame arrays every later stage reads.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <memory>
#include <new>
#include <stdexcept>
#include <type_traits>
#include <string>
#include <vector>

#include "texturing.h"
#include "util/buffer.h"
#include "util/cpu_features.h"
#include "util/error.h"
#include "util/vector_math.h"

namespace adaptive {

// ---- What the caller describes (borrowed views and small values; nothing is copied yet).

struct MaterialDesc {
    // OpenGL 1.2 defaults.
    Vec3 ambient{0.2f, 0.2f, 0.2f};
    Vec3 diffuse{0.8f, 0.8f, 0.8f};
    Vec3 specular{0.f, 0.f, 0.f};
    Vec3 emission{0.f, 0.f, 0.f};
    float shininess = 0.f;
    TextureMap diffuse_texture;     // SPEC 12: none unless given
    bool use_corner_color = false;  // SPEC 12
};

enum class LightType { point, spot, sun };

struct LightDesc {
    LightType type = LightType::point;
    Vec3d position;  // world space, as given (in double: SPEC 2's camera-relative shading)
    Vec3 direction{0.f, 0.f, -1.f};
    Vec3 ambient{0.f, 0.f, 0.f};
    Vec3 diffuse{1.f, 1.f, 1.f};
    Vec3 specular{1.f, 1.f, 1.f};
    float attenuation[3] = {1.f, 0.f, 0.f};
    float spot_cutoff = 180.f;  // degrees; 180 means no cone
    float spot_exponent = 0.f;
    bool shadow = false;  // SPEC 13: whether shadow-casting triangles occlude this light
};

struct CameraDesc {
    Mat4 world_to_camera = Mat4::identity();
    Mat4 projection = Mat4::identity();
    std::int64_t width = 0;
    std::int64_t height = 0;
};

struct SceneDesc {
    // T x 3 corners x xyz, world space: float32 or float64 as given, exactly one of the two (the
    // core reads them in double, relative to the camera, before rounding to float32: SPEC 2).
    const float* triangles = nullptr;
    const double* triangles_double = nullptr;
    const float* normals = nullptr;         // T x 3 corners x xyz; a zero corner means the face normal
    const std::int32_t* material = nullptr; // T
    const std::int32_t* object = nullptr;   // T, or null: every triangle on object 0
    std::size_t triangle_count = 0;
    const float* uv = nullptr;            // T x 3 corners x (u, v), or null (SPEC 12)
    const float* corner_color = nullptr;  // T x 3 corners x linear RGB, or null (SPEC 12)
    const std::uint8_t* casts_shadow = nullptr;  // T: nonzero where the triangle occludes (SPEC 13), or null: all
    std::vector<TextureDesc> textures;
    std::vector<MaterialDesc> materials;
    std::vector<LightDesc> lights;
    CameraDesc camera;
    Vec3 ambient{0.2f, 0.2f, 0.2f};  // OpenGL's default global ambient

    bool has_triangles() const { return triangles != nullptr || triangles_double != nullptr; }
    // Coordinate i of the world-space corners (9 a triangle), in double.
    double corner_coordinate(std::size_t i) const { return triangles_double ? triangles_double[i] : double(triangles[i]); }
};

// The camera's position in world space: the origin of the camera-relative coordinates everything
// after scene setup works in (SPEC 2), with -0 taken as +0.
Vec3d camera_position(const CameraDesc& camera);

// Throws InputError naming the first field that is out of range, NaN/inf or inconsistent.
void validate(const SceneDesc& desc);
// The same checks in two parts: everything but the per-triangle arrays, and those arrays.
void validate_description(const SceneDesc& desc);
void validate_triangle_arrays(const SceneDesc& desc);
// SPEC 12's per-corner arrays (uv, corner colours): finite.
void validate_material_arrays(const SceneDesc& desc);

// Images larger than this many pixels are refused before anything is allocated.
constexpr std::int64_t max_image_pixels = std::int64_t(1) << 28;  // 16384 x 16384
// Triangle indices are packed with 2 bits of edge or corner number into an int32 (surface
// adjacency), so more triangles than this are refused.
constexpr std::size_t max_triangles = (std::size_t(1) << 29) - 1;
// The triangle count alone, so that a caller can refuse it before converting the arrays.
void validate_triangle_count(std::size_t count);

// ---- What the pipeline reads (validated, derived once per frame).

struct Material {
    Vec3 ambient, diffuse, specular, emission;
    float shininess = 0.f;
    Vec3 base;  // emission + ambient * global ambient: the light-independent part of SPEC 3
    Vec3 global_ambient_term;  // ambient * global ambient: the part of `base` the albedo scales (SPEC 12)
    TextureMap texture;
    bool corner_color = false;
    // Whether the albedo T(p) varies: then ka and kd are scaled per pixel (SPEC 12).
    bool per_pixel() const { return texture.texture >= 0 || corner_color; }
};

struct Light {
    LightType type = LightType::point;
    Vec3 position;
    Vec3 to_light;        // sun: unit vector towards the light, -normalize(direction)
    Vec3 spot_direction;  // unit
    Vec3 ambient, diffuse, specular;
    float k0 = 1.f, k1 = 0.f, k2 = 0.f;
    bool has_cone = false;  // spot with a cut-off below 180 degrees
    float cos_cutoff = -1.f;
    float spot_exponent = 0.f;
    bool shadow = false;  // SPEC 13
};

// Camera, light and corner positions after scene setup are camera-relative (SPEC 2): world space
// moved by -Scene::origin, formed in double before rounding to float, so that float32's steps are
// those of the distance from the camera, not from the world's origin.
struct Camera {
    Mat4 world_to_clip;  // from camera-relative positions
    Mat4 world_to_camera;
    Vec3 eye;            // perspective: camera position (0 up to the inverse's rounding)
    Vec3 view_axis;      // the camera's +Z axis in world space (towards the viewer)
    bool orthographic = false;
    int width = 0, height = 0;
};

// Per triangle: the corner data, plus the screen-space planes that give the triangle's
// perspective-correct barycentrics at any pixel.
struct Triangle {
    Vec3 corner[3];
    Vec3 normal[3];
    Vec3 face_normal;
    std::int32_t material = 0;
    std::int32_t object = 0;
    bool projectable = false;  // false when the triangle's plane passes through the eye (edge-on)
    bool clockwise_on_screen = false;  // sign of its 2D homogeneous determinant
    // Everything above (what the smooth adjacency and surface spans' joins read) in 96 bytes.
    // u_k(px, py) = bary[k][0] * px + bary[k][1] * py + bary[k][2]; barycentric k = u_k / sum(u).
    double bary[3][3] = {};
    // The depth at a pixel (camera-space distance along -Z) is (n0 px + n1 py + n2) /
    // (d0 px + d1 py + d2): the barycentric blend of the corner depths, planes folded in. The
    // denominator's d_j = bary[0][j] + bary[1][j] + bary[2][j] is summed where it is used
    // (depth_denominator), which keeps a triangle at 192 bytes.
    double depth_numerator[3] = {};

    void depth_denominator(double out[3]) const {
        for (int j = 0; j < 3; ++j) out[j] = bary[0][j] + bary[1][j] + bary[2][j];
    }
};
static_assert(sizeof(Triangle) == 192, "three cache lines a triangle");

// Asks for `lines` of a triangle's three cache lines from `first_line` on, ahead of their use (the
// array starts on a cache line): the corners and normals lie in bytes 0-71 (lines 0 and 1), the
// depth and barycentric planes in bytes 96-191 (lines 1 and 2).
inline void prefetch_triangle(const Triangle* triangles, std::int32_t t, int first_line = 0, int lines = 3) {
    const char* at = reinterpret_cast<const char*>(triangles + t);
    for (int line = first_line; line < first_line + lines; ++line) __builtin_prefetch(at + 64 * line);
}

// An immutable array that a frame and the GeometryCache share: frames of static geometry
// read the triangles set up by an earlier frame without copying them.
template <typename T>
class SharedArray {
public:
    SharedArray() = default;
    explicit SharedArray(std::vector<T>&& values) {
        auto owner = std::make_shared<const std::vector<T>>(std::move(values));
        data_ = owner->data(), size_ = owner->size();
        owner_ = std::move(owner);
    }
    // `count` elements that `construct(storage)` creates in place, every one of them (with placement
    // new, on as many threads as it likes): no pass that value-initialises them first.
    // From `pool`, when given, as a Buffer's.
    template <typename Construct>
    static SharedArray constructed(std::size_t count, Construct&& construct, MemoryPool* pool = nullptr) {
        static_assert(std::is_trivially_destructible_v<T>, "the storage is freed without destructors");
        // On whole cache lines: a 192-byte triangle then takes three, its join fields two.
        constexpr std::size_t line = 64;
        const std::size_t bytes = std::max<std::size_t>(1, (count * sizeof(T) + line - 1) / line) * line;
        SharedArray array;
        if (pool != nullptr && bytes >= MemoryPool::smallest_block) {
            array.owner_ = pool->take(bytes);
        } else {
            // As a Buffer's: from 32 MiB, on huge pages (buffer.h).
            void* storage = bytes >= buffer_detail::always_mapped ? buffer_detail::allocate_bytes(bytes, false)
                                                                  : std::aligned_alloc(line, bytes);
            if (storage == nullptr) throw std::bad_alloc();
            array.owner_ = std::shared_ptr<const void>(storage, std::free);
        }
        void* storage = const_cast<void*>(array.owner_.get());
        construct(static_cast<T*>(storage));
        array.data_ = static_cast<const T*>(storage), array.size_ = count;
        return array;
    }
    const T& operator[](std::size_t i) const { return data_[i]; }
    std::size_t size() const { return size_; }
    bool empty() const { return size_ == 0; }
    const T* begin() const { return data_; }
    const T* end() const { return data_ + size_; }
    // Whether an array was set at all (an empty one counts: a scene without triangles).
    bool set() const { return owner_ != nullptr; }

private:
    std::shared_ptr<const void> owner_;
    const T* data_ = nullptr;
    std::size_t size_ = 0;
};

using SmoothNeighbours = std::array<std::int32_t, 3>;

class ShadowCasters;

struct Scene {
    // Where the camera-relative coordinates' origin lies in world space (camera_position).
    Vec3d origin;
    // The caller's blocks kept from frame to frame (render's `out`), which large per-frame buffers
    // come from; none: malloc.
    MemoryPool* memory = nullptr;
    SharedArray<Triangle> triangles;
    std::vector<Material> materials;
    std::vector<Light> lights;
    Camera camera;
    Vec3 global_ambient;
    // SPEC 12: the corners' texture coordinates and colours (borrowed, or null), the textures, and
    // whether any material's albedo varies per pixel; then the lighting is sampled as two parts
    // per channel (FrameContext::parts).
    const float* uv = nullptr;
    const float* corner_color = nullptr;
    Textures textures;
    bool materials_per_pixel = false;
    // Per triangle, the triangles across its edges that a surface span continues into, or
    // open_edge (no triangle across) or crease_edge (one that a span may not continue into).
    // Filled only when surface spans are asked for.
    static constexpr std::int32_t open_edge = -1, crease_edge = -2;
    SharedArray<SmoothNeighbours> smooth_neighbours;
    // SPEC 13: the shadow-casting triangles' acceleration structure, set when some light has `shadow`
    // on (shadows.h).
    std::shared_ptr<const ShadowCasters> shadow_casters;
    bool any_shadow() const { return shadow_casters != nullptr; }

    // Whether a surface span may run on from triangle a into triangle b (a != b): across a
    // smooth shared edge, or, where neighbouring pixels meet at a corner only, across a shared
    // corner with the same normal that no crease ends at.
    bool joins(std::int32_t a, std::int32_t b) const { return join_by_edge(a, b) || share_smooth_corner(a, b); }
    // The first way alone, a lookup; the second reads both triangles. (Both false without an adjacency.)
    bool join_by_edge(std::int32_t a, std::int32_t b) const {
        if (smooth_neighbours.empty()) return false;
        const auto& n = smooth_neighbours[std::size_t(a)];
        return n[0] == b || n[1] == b || n[2] == b;
    }
    bool share_smooth_corner(std::int32_t a, std::int32_t b) const;
};

// Which triangle edges share their corner positions: the part of the smooth adjacency that
// depends on the positions alone, so that frames whose geometry has not moved reuse it.
struct SurfaceTopology {
    static constexpr std::int32_t unshared = -1, shared_by_many = -2;
    // Per edge 3 * triangle + e: the code (triangle << 2 | edge) of the one other edge with the same
    // two corner positions, shared_by_many (more than one, or a degenerate edge), or unshared.
    Buffer<std::int32_t> partner;
};

// Expected linear time (corners grouped by hash, edges bucketed by vertex), on `threads` threads.
// Corners are welded by their world-space positions as given (desc's arrays), so that the topology
// does not depend on the camera; equal positions stay equal camera-relative.
SurfaceTopology build_surface_topology(const SceneDesc& desc, MemoryPool* memory, int threads);

// Validates `desc` and builds the per-frame arrays. `triangles`, when set, are the triangles an
// earlier frame set up from the same arrays and camera (GeometryCache): they are taken as they are,
// and only what may differ (the material count their indices need) is checked again.
// The per-triangle setup runs in `isa`'s lanes (the same bits on every set).
Scene setup_scene(const SceneDesc& desc, int threads, InstructionSet isa, const SharedArray<Triangle>& triangles = {},
                  std::int32_t largest_material = -1, MemoryPool* memory = nullptr);

// The smooth adjacency of surface spans: two triangles join across an edge when they share both its
// corner positions (and no third triangle does), lie on the same object, have the same
// material, carry equal corner normals at both shared corners, and the edge is no silhouette.
SharedArray<SmoothNeighbours> build_smooth_adjacency(const Scene& scene, const SurfaceTopology& topology,
                                                     int threads);

}  // namespace adaptive
