#include "scene.h"

#include "parallel.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

namespace ass {

bool invert(const Mat4& a, Mat4& inverse) {
    // Gauss-Jordan elimination with partial pivoting, in double.
    double w[4][8];
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
            w[i][j] = a.m[i][j];
            w[i][j + 4] = (i == j) ? 1.0 : 0.0;
        }
    for (int col = 0; col < 4; ++col) {
        int pivot = col;
        for (int r = col + 1; r < 4; ++r)
            if (std::fabs(w[r][col]) > std::fabs(w[pivot][col])) pivot = r;
        if (!(std::fabs(w[pivot][col]) > 1e-300)) return false;
        if (pivot != col)
            for (int j = 0; j < 8; ++j) std::swap(w[col][j], w[pivot][j]);
        const double inv = 1.0 / w[col][col];
        for (int j = 0; j < 8; ++j) w[col][j] *= inv;
        for (int r = 0; r < 4; ++r) {
            if (r == col) continue;
            const double f = w[r][col];
            if (f == 0.0) continue;
            for (int j = 0; j < 8; ++j) w[r][j] -= f * w[col][j];
        }
    }
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) inverse.m[i][j] = w[i][j + 4];
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            if (!std::isfinite(inverse.m[i][j])) return false;
    return true;
}

namespace {

std::string indexed(const std::string& list, std::size_t i, const std::string& key) {
    std::ostringstream s;
    s << list << '[' << i << "]." << key;
    return s.str();
}

bool finite(const Vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

void check_colour(const Vec3& c, const std::string& field) {
    if (!finite(c)) throw InputError(field, "must be finite (got NaN or inf)");
    if (c.x < 0.f || c.y < 0.f || c.z < 0.f) throw InputError(field, "must be non-negative");
}

void check_vector(const Vec3& v, const std::string& field) {
    if (!finite(v)) throw InputError(field, "must be finite (got NaN or inf)");
}

void check_matrix(const Mat4& m, const std::string& field) {
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            if (!std::isfinite(m.m[i][j])) throw InputError(field, "must be finite (got NaN or inf)");
}

void check_array_finite(const float* data, std::size_t triangles, const std::string& field) {
    for (std::size_t i = 0; i < triangles * 9; ++i)
        if (!std::isfinite(data[i])) {
            std::ostringstream s;
            s << "must be finite (NaN or inf at triangle " << i / 9 << ", corner " << (i % 9) / 3 << ")";
            throw InputError(field, s.str());
        }
}

bool is_orthographic(const Mat4& projection) {
    return projection.m[3][0] == 0.0 && projection.m[3][1] == 0.0 && projection.m[3][2] == 0.0 &&
           projection.m[3][3] == 1.0;
}

Vec3 to_vec3(const Vec3d& v) { return {float(v.x), float(v.y), float(v.z)}; }

}  // namespace

void validate(const SceneDesc& desc) {
    const CameraDesc& cam = desc.camera;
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
    const Mat4& w2c = cam.world_to_camera;
    if (w2c.m[3][0] != 0.0 || w2c.m[3][1] != 0.0 || w2c.m[3][2] != 0.0 || w2c.m[3][3] != 1.0)
        throw InputError("scene.camera.world_to_camera", "must be affine (last row [0, 0, 0, 1])");

    check_colour(desc.ambient, "scene.ambient");

    for (std::size_t i = 0; i < desc.materials.size(); ++i) {
        const MaterialDesc& m = desc.materials[i];
        check_colour(m.ambient, indexed("scene.materials", i, "ambient"));
        check_colour(m.diffuse, indexed("scene.materials", i, "diffuse"));
        check_colour(m.specular, indexed("scene.materials", i, "specular"));
        check_colour(m.emission, indexed("scene.materials", i, "emission"));
        if (!std::isfinite(m.shininess) || m.shininess < 0.f)
            throw InputError(indexed("scene.materials", i, "shininess"), "must be finite and non-negative");
    }

    for (std::size_t i = 0; i < desc.lights.size(); ++i) {
        const LightDesc& l = desc.lights[i];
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
        if (needs_direction && !(length(l.direction) > 0.f))
            throw InputError(indexed("scene.lights", i, "direction"), "must not be the zero vector");
    }

    if (desc.triangle_count > 0 && desc.materials.empty())
        throw InputError("scene.materials", "must hold at least one material when there are triangles");
    if (desc.triangle_count > 0 && (desc.triangles == nullptr || desc.normals == nullptr || desc.material == nullptr))
        throw InputError("scene.triangles", "triangle arrays are missing");
    check_array_finite(desc.triangles, desc.triangle_count, "scene.triangles");
    check_array_finite(desc.normals, desc.triangle_count, "scene.normals");
    const std::int64_t material_count = std::int64_t(desc.materials.size());
    for (std::size_t t = 0; t < desc.triangle_count; ++t)
        if (desc.material[t] < 0 || desc.material[t] >= material_count) {
            std::ostringstream s;
            s << "index " << desc.material[t] << " at triangle " << t << " is outside [0, " << material_count << ")";
            throw InputError("scene.material", s.str());
        }
}

namespace {

Camera setup_camera(const CameraDesc& desc) {
    Camera cam;
    cam.width = int(desc.width);
    cam.height = int(desc.height);
    cam.world_to_camera = desc.world_to_camera;
    cam.world_to_clip = desc.projection * desc.world_to_camera;
    cam.orthographic = is_orthographic(desc.projection);
    Mat4 camera_to_world;
    invert(desc.world_to_camera, camera_to_world);  // validated invertible
    cam.eye = {float(camera_to_world.m[0][3]), float(camera_to_world.m[1][3]), float(camera_to_world.m[2][3])};
    const Vec3 z_axis{float(camera_to_world.m[0][2]), float(camera_to_world.m[1][2]), float(camera_to_world.m[2][2])};
    cam.view_axis = normalize_or(z_axis, Vec3{0.f, 0.f, 1.f});
    return cam;
}

// Barycentric planes from the 2D homogeneous coordinates (x, y, w) of the corners: the
// perspective-correct barycentrics of NDC point (X, Y) are proportional to M^-1 [X, Y, 1].
void setup_barycentric_planes(Triangle& tri, const Camera& cam) {
    double clip[3][4];
    for (int k = 0; k < 3; ++k)
        cam.world_to_clip.transform_point({tri.corner[k].x, tri.corner[k].y, tri.corner[k].z}, clip[k]);
    double depth[3];
    for (int k = 0; k < 3; ++k) {
        double camera_space[4];
        cam.world_to_camera.transform_point({tri.corner[k].x, tri.corner[k].y, tri.corner[k].z}, camera_space);
        depth[k] = -camera_space[2];
    }
    const double a = clip[0][0], b = clip[1][0], c = clip[2][0];
    const double d = clip[0][1], e = clip[1][1], f = clip[2][1];
    const double g = clip[0][3], h = clip[1][3], i = clip[2][3];
    const double cof[3][3] = {
        {e * i - f * h, -(b * i - c * h), b * f - c * e},
        {-(d * i - f * g), a * i - c * g, -(a * f - c * d)},
        {d * h - e * g, -(a * h - b * g), a * e - b * d},
    };
    const double det = a * cof[0][0] + b * cof[1][0] + c * cof[2][0];
    tri.projectable = std::isfinite(det) && det != 0.0;
    tri.clockwise_on_screen = det < 0.0;
    if (!tri.projectable) return;
    const double sx = 2.0 / cam.width, sy = -2.0 / cam.height;
    for (int k = 0; k < 3; ++k) {
        // u_k = cof[k] . [X, Y, 1] / det with X = sx * px - 1, Y = sy * py + 1.
        const double r0 = cof[k][0] / det, r1 = cof[k][1] / det, r2 = cof[k][2] / det;
        tri.bary[k][0] = r0 * sx;
        tri.bary[k][1] = r1 * sy;
        tri.bary[k][2] = r2 - r0 + r1;
    }
    for (int j = 0; j < 3; ++j) {
        tri.depth_numerator[j] = tri.bary[0][j] * depth[0] + tri.bary[1][j] * depth[1] + tri.bary[2][j] * depth[2];
        tri.depth_denominator[j] = tri.bary[0][j] + tri.bary[1][j] + tri.bary[2][j];
    }
}

}  // namespace

Scene setup_scene(const SceneDesc& desc, bool surface_adjacency, int threads) {
    validate(desc);
    Scene scene;
    scene.camera = setup_camera(desc.camera);
    scene.global_ambient = desc.ambient;

    scene.materials.reserve(desc.materials.size());
    for (const MaterialDesc& m : desc.materials) {
        Material mat;
        mat.ambient = m.ambient;
        mat.diffuse = m.diffuse;
        mat.specular = m.specular;
        mat.emission = m.emission;
        mat.shininess = m.shininess;
        mat.base = m.emission + mul(m.ambient, desc.ambient);
        scene.materials.push_back(mat);
    }

    scene.lights.reserve(desc.lights.size());
    for (const LightDesc& l : desc.lights) {
        Light light;
        light.type = l.type;
        light.position = l.position;
        light.to_light = normalize_or(-l.direction, Vec3{0.f, 0.f, 1.f});
        light.spot_direction = normalize_or(l.direction, Vec3{0.f, 0.f, -1.f});
        light.ambient = l.ambient;
        light.diffuse = l.diffuse;
        light.specular = l.specular;
        light.k0 = l.attenuation[0];
        light.k1 = l.attenuation[1];
        light.k2 = l.attenuation[2];
        light.has_cone = l.type == LightType::spot && l.spot_cutoff < 180.f;
        light.cos_cutoff = light.has_cone ? float(std::cos(double(l.spot_cutoff) * M_PI / 180.0)) : -1.f;
        light.spot_exponent = l.spot_exponent;
        scene.lights.push_back(light);
    }

    scene.triangles.resize(desc.triangle_count);
    constexpr std::size_t chunk = 16384;
    const int chunks = int((desc.triangle_count + chunk - 1) / chunk);
    parallel_for(chunks, threads, [&](int c, int) {
      const std::size_t end = std::min(desc.triangle_count, (std::size_t(c) + 1) * chunk);
      for (std::size_t t = std::size_t(c) * chunk; t < end; ++t) {
        Triangle& tri = scene.triangles[t];
        const float* p = desc.triangles + 9 * t;
        const float* n = desc.normals + 9 * t;
        for (int k = 0; k < 3; ++k) tri.corner[k] = {p[3 * k], p[3 * k + 1], p[3 * k + 2]};
        // Double precision: a float cross product of a long thin triangle loses its sign.
        const Vec3d e1{double(p[3]) - p[0], double(p[4]) - p[1], double(p[5]) - p[2]};
        const Vec3d e2{double(p[6]) - p[0], double(p[7]) - p[1], double(p[8]) - p[2]};
        const Vec3d fn{e1.y * e2.z - e1.z * e2.y, e1.z * e2.x - e1.x * e2.z, e1.x * e2.y - e1.y * e2.x};
        const double fl = std::sqrt(fn.x * fn.x + fn.y * fn.y + fn.z * fn.z);
        tri.face_normal = fl > 0.0 ? to_vec3({fn.x / fl, fn.y / fl, fn.z / fl}) : Vec3{};
        for (int k = 0; k < 3; ++k) {
            const Vec3 given{n[3 * k], n[3 * k + 1], n[3 * k + 2]};
            tri.normal[k] = (given.x == 0.f && given.y == 0.f && given.z == 0.f) ? tri.face_normal : given;
        }
        tri.material = desc.material[t];
        tri.object = desc.object ? desc.object[t] : 0;
        setup_barycentric_planes(tri, scene.camera);
      }
    });
    if (surface_adjacency) build_smooth_adjacency(scene);
    return scene;
}

namespace {

std::uint32_t bits_of(float v) {
    if (v == 0.f) v = 0.f;  // -0 and +0 are the same position
    std::uint32_t b;
    std::memcpy(&b, &v, sizeof b);
    return b;
}

std::uint64_t mix(std::uint64_t h) {  // splitmix64's finaliser
    h ^= h >> 30;
    h *= 0xbf58476d1ce4e5b9ull;
    h ^= h >> 27;
    h *= 0x94d049bb133111ebull;
    return h ^ (h >> 31);
}

bool same_position(const Vec3& a, const Vec3& b) {
    return bits_of(a.x) == bits_of(b.x) && bits_of(a.y) == bits_of(b.y) && bits_of(a.z) == bits_of(b.z);
}

// Brings equal 64-bit hashes together (and sorts by them): two counting passes on the top 22 bits,
// then the short runs that share those bits sorted by the whole hash. Linear time for uniform hashes,
// with a fraction of a full radix sort's memory traffic.
template <typename T, typename Hash>
void group_by_hash(std::vector<T>& items, Hash hash) {
    constexpr int digit_bits = 11, buckets = 1 << digit_bits;
    std::vector<T> scratch(items.size());
    std::vector<std::size_t> count(buckets);
    for (int shift = 64 - 2 * digit_bits; shift < 64; shift += digit_bits) {
        std::fill(count.begin(), count.end(), 0);
        for (const T& item : items) ++count[(hash(item) >> shift) & (buckets - 1)];
        std::size_t sum = 0;
        for (std::size_t& c : count) {
            const std::size_t n = c;
            c = sum;
            sum += n;
        }
        for (const T& item : items) scratch[count[(hash(item) >> shift) & (buckets - 1)]++] = item;
        items.swap(scratch);
    }
    constexpr int prefix_shift = 64 - 2 * digit_bits;
    for (std::size_t i = 0; i < items.size();) {
        std::size_t j = i + 1;
        while (j < items.size() && (hash(items[j]) >> prefix_shift) == (hash(items[i]) >> prefix_shift)) ++j;
        if (j - i > 1)
            std::sort(items.begin() + std::ptrdiff_t(i), items.begin() + std::ptrdiff_t(j),
                      [&](const T& a, const T& b) { return hash(a) < hash(b); });
        i = j;
    }
}

struct CornerEntry {
    std::uint64_t hash;
    std::uint32_t bits[3];  // the position, -0 folded into +0
    std::uint32_t corner;   // 3 * triangle + k
};

struct EdgeEntry {
    std::uint64_t hash;  // of the key
    std::uint64_t key;   // smaller vertex id << 32 | larger one
    std::int32_t code;   // triangle << 2 | edge, edge e running from corner e to corner e + 1
};

// Welds the corners into vertices: equal positions get one id.
std::vector<std::uint32_t> weld_corners(const Scene& scene) {
    const std::size_t corners = 3 * scene.triangles.size();
    std::vector<CornerEntry> entries(corners);
    for (std::size_t c = 0; c < corners; ++c) {
        const Vec3& p = scene.triangles[c / 3].corner[c % 3];
        CornerEntry& e = entries[c];
        e.bits[0] = bits_of(p.x), e.bits[1] = bits_of(p.y), e.bits[2] = bits_of(p.z);
        e.hash = mix((std::uint64_t(e.bits[0]) << 32 | e.bits[1]) ^ mix(e.bits[2] + 0x9e3779b97f4a7c15ull));
        e.corner = std::uint32_t(c);
    }
    group_by_hash(entries, [](const CornerEntry& e) { return e.hash; });
    std::vector<std::uint32_t> vertex(corners);
    std::uint32_t next = 0;
    for (std::size_t i = 0; i < corners;) {
        std::size_t j = i + 1;
        while (j < corners && entries[j].hash == entries[i].hash) ++j;
        // A hash shared by different positions (rare) gets one id per distinct position.
        for (std::size_t a = i; a < j; ++a) {
            std::size_t first = a;
            for (std::size_t b = i; b < a; ++b)
                if (std::memcmp(entries[b].bits, entries[a].bits, sizeof entries[a].bits) == 0) {
                    first = b;
                    break;
                }
            vertex[entries[a].corner] = first == a ? next++ : vertex[entries[first].corner];
        }
        i = j;
    }
    return vertex;
}

bool same_normal(const Vec3& a, const Vec3& b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

// Joins the triangles of edge codes a and b (which share both corners) when the edge is smooth.
void join_if_smooth(Scene& scene, std::int32_t first, std::int32_t second) {
    const std::int32_t ta = first >> 2, tb = second >> 2;
    const int ea = first & 3, eb = second & 3;
    if (ta == tb) return;
    const Triangle& A = scene.triangles[std::size_t(ta)];
    const Triangle& B = scene.triangles[std::size_t(tb)];
    if (A.object != B.object || A.material != B.material || !A.projectable || !B.projectable) return;
    // Corners of the shared edge in each triangle, matched by position.
    const int a0 = ea, a1 = (ea + 1) % 3;
    int b0 = eb, b1 = (eb + 1) % 3;
    const bool opposite_winding = same_position(A.corner[a0], B.corner[b1]);
    if (opposite_winding) std::swap(b0, b1);
    if (!same_normal(A.normal[a0], B.normal[b0]) || !same_normal(A.normal[a1], B.normal[b1])) return;
    // Consistently wound neighbours keep their screen orientation unless the edge is a
    // silhouette (one faces the eye, the other away); for inconsistent winding the reverse.
    const bool same_orientation = A.clockwise_on_screen == B.clockwise_on_screen;
    if (same_orientation != opposite_winding) return;
    scene.smooth_neighbours[std::size_t(ta)][ea] = tb;
    scene.smooth_neighbours[std::size_t(tb)][eb] = ta;
}

}  // namespace

bool Scene::share_smooth_corner(std::int32_t a, std::int32_t b) const {
    const Triangle& A = triangles[std::size_t(a)];
    const Triangle& B = triangles[std::size_t(b)];
    if (A.object != B.object || A.material != B.material || !A.projectable || !B.projectable) return false;
    // Only triangles that touch at exactly one corner join here: two shared corners are a shared
    // edge, which joins only when smooth at both ends (smooth_neighbours), never through its one
    // smooth end.
    int shared = 0, corner_a = 0, corner_b = 0;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j)
            if (same_position(A.corner[i], B.corner[j])) ++shared, corner_a = i, corner_b = j;
    if (shared != 1) return false;
    // And no crease ends at the corner: neither triangle's edges through it (edge e runs from
    // corner e to e + 1) is a crease, so a row passing next to the corner crosses none.
    const auto& na = smooth_neighbours[std::size_t(a)];
    const auto& nb = smooth_neighbours[std::size_t(b)];
    for (std::int32_t edge : {na[corner_a], na[(corner_a + 2) % 3], nb[corner_b], nb[(corner_b + 2) % 3]})
        if (edge == crease_edge) return false;
    const Vec3& p = A.corner[corner_a];
    const Vec3& n = A.normal[corner_a];
    if (!same_normal(n, B.normal[corner_b])) return false;
    // No silhouette through the corner: with their faces turned to the side of the shared
    // normal, both face the eye or both face away.
    const Vec3 view = camera.orthographic ? camera.view_axis : camera.eye - p;
    const Vec3 fa = dot(A.face_normal, n) < 0.f ? -A.face_normal : A.face_normal;
    const Vec3 fb = dot(B.face_normal, n) < 0.f ? -B.face_normal : B.face_normal;
    return (dot(fa, view) > 0.f) == (dot(fb, view) > 0.f);
}

void build_smooth_adjacency(Scene& scene) {
    const std::size_t n = scene.triangles.size();
    scene.smooth_neighbours.assign(n, {Scene::open_edge, Scene::open_edge, Scene::open_edge});
    if (n == 0) return;
    const std::vector<std::uint32_t> vertex = weld_corners(scene);
    std::vector<EdgeEntry> edges(3 * n);
    for (std::size_t t = 0; t < n; ++t)
        for (int e = 0; e < 3; ++e) {
            const std::uint64_t a = vertex[3 * t + e], b = vertex[3 * t + (e + 1) % 3];
            const std::uint64_t key = std::min(a, b) << 32 | std::max(a, b);
            edges[3 * t + e] = {mix(key), key, std::int32_t(t << 2 | std::size_t(e))};
        }
    group_by_hash(edges, [](const EdgeEntry& e) { return e.hash; });
    // An edge two triangles share, and no third: exactly two entries with its key.
    std::vector<std::int32_t> partner(3 * n, -1);
    for (std::size_t i = 0; i < edges.size();) {
        std::size_t j = i + 1;
        while (j < edges.size() && edges[j].hash == edges[i].hash) ++j;
        for (std::size_t a = i; a < j; ++a) {
            std::size_t same = 0, other = a;
            for (std::size_t b = i; b < j; ++b)
                if (b != a && edges[b].key == edges[a].key) ++same, other = b;
            const bool degenerate = (edges[a].key >> 32) == (edges[a].key & 0xffffffffu);
            const std::int32_t code = edges[a].code;
            // Shared, but not (yet) known smooth: a crease until join_if_smooth says otherwise.
            if (same > 0) scene.smooth_neighbours[std::size_t(code >> 2)][code & 3] = Scene::crease_edge;
            if (same == 1 && !degenerate) partner[3 * std::size_t(code >> 2) + (code & 3)] = edges[other].code;
        }
        i = j;
    }
    // In triangle order, so that neighbours (usually close in memory) are read together.
    for (std::size_t t = 0; t < n; ++t)
        for (int e = 0; e < 3; ++e) {
            const std::int32_t other = partner[3 * t + e];
            if (other >= 0 && std::size_t(other >> 2) > t) join_if_smooth(scene, std::int32_t(t << 2 | std::size_t(e)), other);
        }
}

}  // namespace ass
