#include "shadows.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "visibility.h"

namespace adaptive {

namespace {

std::vector<std::int32_t> casting_triangles(const SceneDesc& desc) {
    std::vector<std::int32_t> out;
    out.reserve(desc.triangle_count);
    for (std::size_t t = 0; t < desc.triangle_count; ++t)
        if (desc.casts_shadow == nullptr || desc.casts_shadow[t] != 0) out.push_back(std::int32_t(t));
    return out;
}

// The segment (point, spot) or ray (sun) a shadow ray follows from p: p + t d for band_start < t < band_end.
void shadow_ray(const ShadowCasters& casters, const Light& light, const Vec3d& p, Vec3d& d, double& t_min, double& t_max) {
    if (light.type == LightType::sun) {
        d = widen(light.to_light);
        const double len = length(d);
        t_min = casters.band / len, t_max = std::numeric_limits<double>::infinity();
        return;
    }
    d = widen(light.position) - p;
    const double len = length(d);
    t_min = casters.band / len, t_max = 1.0 - casters.band / len;  // empty (no hit) within 2 bands of the light
}

// The scene's camera-relative corners (SPEC 2), 9 floats a triangle: the positions the shading uses.
std::vector<float> relative_corners(const Scene& scene) {
    std::vector<float> corners(9 * scene.triangles.size());
    for (std::size_t t = 0; t < scene.triangles.size(); ++t)
        for (int k = 0; k < 3; ++k) {
            const Vec3& c = scene.triangles[t].corner[k];
            corners[9 * t + 3 * std::size_t(k)] = c.x, corners[9 * t + 3 * std::size_t(k) + 1] = c.y, corners[9 * t + 3 * std::size_t(k) + 2] = c.z;
        }
    return corners;
}

}  // namespace

ShadowCasters::ShadowCasters(const SceneDesc& desc, const Scene& scene)
    : bvh(relative_corners(scene).data(), casting_triangles(desc)), origin(scene.origin) {
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300}, largest = 0;
    for (std::size_t i = 0; i < 3 * desc.triangle_count; ++i)
        for (int a = 0; a < 3; ++a) {
            const double v = scene.triangles[i / 3].corner[i % 3][a];
            lo[a] = std::min(lo[a], v), hi[a] = std::max(hi[a], v), largest = std::max(largest, std::fabs(v));
        }
    if (desc.triangle_count > 0)
        diagonal = std::sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) + (hi[2] - lo[2]) * (hi[2] - lo[2]));
    band = 1e-4 * diagonal;
    // A shaded point: float32 barycentrics times float32 corners, summed in float32 (a few units in the
    // last place of the largest coordinate).
    pad = 8e-6 * largest + 1e-9 * diagonal;
}

std::int32_t shadow_blocker(const ShadowCasters& casters, const Light& light, const Vec3& position, std::int32_t own) {
    const Vec3d p = widen(position);
    Vec3d d;
    double t_min, t_max;
    shadow_ray(casters, light, p, d, t_min, t_max);
    if (!(t_min < t_max)) return -1;
    return casters.bvh.any_hit(p, d, t_min, t_max, own);
}

bool plane_point(const Camera& camera, const Triangle& tri, int column, int row, Vec3d& out) {
    if (!tri.projectable) return false;
    double b[3];
    pixel_barycentrics(tri, column, row, b);
    if (!(std::isfinite(b[0]) && std::isfinite(b[1]) && std::isfinite(b[2])) || (b[0] == 0.0 && b[1] == 0.0 && b[2] == 0.0))
        return false;
    out = widen(tri.corner[0]) * b[0] + widen(tri.corner[1]) * b[1] + widen(tri.corner[2]) * b[2];
    if (camera.orthographic) return true;
    // A pixel beyond the plane's horizon gives a point behind the eye: camera space looks down -Z.
    const double (&m)[4][4] = camera.world_to_camera.m;
    return m[2][0] * out.x + m[2][1] * out.y + m[2][2] * out.z + m[2][3] < 0.0;
}

double clamp_shift(const Triangle& tri, int column, int row) {
    double b[3];
    pixel_barycentrics(tri, column, row, b);
    float s[3];
    shaded_barycentrics(tri, column, row, s);
    double longest = 0;
    for (int k = 0; k < 3; ++k) longest = std::max(longest, length(widen(tri.corner[(k + 1) % 3]) - widen(tri.corner[k])));
    const double moved = std::fabs(b[0] - s[0]) + std::fabs(b[1] - s[1]) + std::fabs(b[2] - s[2]);
    return std::isfinite(moved) ? moved * longest : std::numeric_limits<double>::infinity();
}

namespace {

// The points whose shadow ray triangle j blocks beyond both bands, by a margin: the convex set
// {q : normal[k] . q - offset[k] >= need[k] for every k} (behind j's plane, inside the three
// planes through the light, or along the sun's direction, and j's edges).
struct BlockedSet {
    Vec3d normal[4];
    double offset[4] = {}, need[4] = {};
    bool valid = false;
};

// `margin[e]`: the margin at edge e (from corner e to corner e + 1); the plane's takes `margin[3]`.
BlockedSet blocked_set(const ShadowCasters& casters, const Light& light, const Triangle& occluder, const double margin[4]) {
    BlockedSet set;
    const Vec3d a = widen(occluder.corner[0]), b = widen(occluder.corner[1]), c = widen(occluder.corner[2]);
    Vec3d n = cross(b - a, c - a);
    const double area = length(n);
    if (!(area > 0.0)) return set;
    n = n * (1.0 / area);
    const bool sun = light.type == LightType::sun;
    const Vec3d to_sun = widen(light.to_light);
    const Vec3d l = widen(light.position);
    const double need = casters.band + margin[3];
    // The light's side of j's plane: towards the sun, or where the light is (beyond its band).
    double light_side;
    if (sun) {
        light_side = dot(n, to_sun);
        if (!(std::fabs(light_side) > 1e-9)) return set;
    } else {
        light_side = dot(n, l - a);
        if (!(std::fabs(light_side) >= need)) return set;
    }
    const Vec3d behind = light_side > 0.0 ? -n : n;
    set.normal[3] = behind, set.offset[3] = dot(behind, a), set.need[3] = need;
    const Vec3d edge_from[3] = {a, b, c}, edge_to[3] = {b, c, a}, opposite[3] = {c, a, b};
    for (int e = 0; e < 3; ++e) {
        Vec3d m = sun ? cross(edge_to[e] - edge_from[e], to_sun) : cross(edge_from[e] - l, edge_to[e] - l);
        const double len = length(m);
        if (!(len > 0.0)) return set;
        m = m * (1.0 / len);
        if (dot(m, opposite[e] - edge_from[e]) < 0.0) m = -m;
        set.normal[e] = m, set.offset[e] = dot(m, edge_from[e]), set.need[e] = margin[e];
    }
    set.valid = true;
    return set;
}

// Whether the hull of the corners lies in triangle j's blocked set, with the margin everywhere:
// convexity makes the corners enough.
bool blocked_by(const ShadowCasters& casters, const Light& light, const Triangle& occluder, const Vec3d* corners, int count,
                double margin) {
    const double margins[4] = {margin, margin, margin, margin};
    const BlockedSet set = blocked_set(casters, light, occluder, margins);
    if (!set.valid) return false;
    for (int k = 0; k < count; ++k)
        for (int i = 0; i < 4; ++i)
            if (!(dot(set.normal[i], corners[k]) - set.offset[i] >= set.need[i])) return false;
    return true;
}

// Whether the blocked sets of the triangles the region may meet cover the segment q0 q1 together
// (a watertight set of occluders: an edge two of them share takes no margin, as a ray that passes
// it on one side crosses the other). Each set holds an interval of the segment's parameter.
bool blocked_by_several(const ShadowCasters& casters, const Scene& scene, const Light& light, const ConvexRegion& region,
                        const Vec3d* corners, double margin, std::int32_t own) {
    constexpr std::size_t most = 64;
    std::vector<std::int32_t> near;
    if (!casters.bvh.collect(region, margin, own, most, near) || near.empty()) return false;
    const auto same = [](const Vec3& p, const Vec3& q) { return p.x == q.x && p.y == q.y && p.z == q.z; };
    const auto shared = [&](std::int32_t j, const Vec3& p, const Vec3& q) {
        for (std::int32_t k : near) {
            if (k == j) continue;
            const Triangle& t = scene.triangles[std::size_t(k)];
            for (int e = 0; e < 3; ++e) {
                const Vec3& u = t.corner[e];
                const Vec3& v = t.corner[(e + 1) % 3];
                if ((same(u, p) && same(v, q)) || (same(u, q) && same(v, p))) return true;
            }
        }
        return false;
    };
    std::vector<std::pair<double, double>> covered;
    const Vec3d along = corners[1] - corners[0];
    for (std::int32_t j : near) {
        const Triangle& t = scene.triangles[std::size_t(j)];
        double margins[4];
        for (int e = 0; e < 3; ++e) margins[e] = shared(j, t.corner[e], t.corner[(e + 1) % 3]) ? 0.0 : margin;
        margins[3] = margin;
        const BlockedSet set = blocked_set(casters, light, t, margins);
        if (!set.valid) continue;
        double lo = 0.0, hi = 1.0;
        for (int i = 0; i < 4 && lo <= hi; ++i) {  // f0 + s (f1 - f0) >= need
            const double f0 = dot(set.normal[i], corners[0]) - set.offset[i] - set.need[i];
            const double slope = dot(set.normal[i], along);
            if (slope > 0.0) lo = std::max(lo, -f0 / slope);
            else if (slope < 0.0) hi = std::min(hi, -f0 / slope);
            else if (!(f0 >= 0.0)) hi = -1.0;
        }
        if (lo <= hi) covered.push_back({lo, hi});
    }
    std::sort(covered.begin(), covered.end());
    constexpr double joint = 1e-9;  // the rounding between two sets meeting at a shared edge
    double reached = 0.0;
    for (const auto& [lo, hi] : covered) {
        if (lo > reached + joint) return false;
        reached = std::max(reached, hi);
    }
    return reached >= 1.0 - joint;
}

}  // namespace

ShadowState shadow_state(const ShadowCasters& casters, const Scene& scene, const Light& light, const Vec3d* corners,
                         int count, double slack, std::int32_t own) {
    const double margin = casters.pad + slack;
    if (!std::isfinite(margin)) return ShadowState::unknown;
    const bool sun = light.type == LightType::sun;
    const Vec3d l = widen(light.position), to_sun = widen(light.to_light);
    // Lit everywhere: no caster meets the hull of the corners and the light, less the band at the
    // surface (each ray's start is band / distance of the way to the light, at least band / the
    // farthest corner's distance, and the hull of the moved corners holds those starts).
    ConvexRegion region;
    double farthest = 0;
    for (int k = 0; k < count; ++k) farthest = std::max(farthest, length(l - corners[k]));
    const double start = sun ? std::max(0.0, casters.band - margin) : std::max(0.0, casters.band - margin) / std::max(farthest, 1e-300);
    const double far = 1.01 * casters.diagonal + 2 * margin + casters.band;  // past every caster
    Vec3d base[4];
    for (int k = 0; k < count; ++k) base[k] = sun ? corners[k] + to_sun * start : corners[k] + (l - corners[k]) * start;
    for (int k = 0; k < count; ++k) region.add_vertex(base[k]);
    if (sun) {
        for (int k = 0; k < count; ++k) region.add_vertex(corners[k] + to_sun * far);
    } else {
        region.add_vertex(l);
    }
    const Vec3d along = sun ? to_sun : l - base[0];
    if (count == 2) {
        region.add_face(cross(base[1] - base[0], along));
        region.add_edge(base[1] - base[0]);
        region.add_edge(along);
        if (!sun) region.add_edge(l - base[1]);
    } else {
        region.add_face(cross(base[1] - base[0], base[2] - base[0]));
        if (count == 4) region.add_face(cross(base[2] - base[0], base[3] - base[0]));
        for (int k = 0; k < count; ++k) {
            const Vec3d edge = base[(k + 1) % count] - base[k];
            const Vec3d towards = sun ? to_sun : l - base[k];
            region.add_face(cross(edge, towards));
            region.add_edge(edge);
            region.add_edge(towards);
        }
    }
    if (!casters.bvh.may_meet(region, margin, own)) return ShadowState::lit;
    // Blocked everywhere: one occluder that blocks the ray of the first or the last corner blocks
    // them all.
    for (int k : {0, count - 1}) {
        Vec3d d;
        double t_min, t_max;
        shadow_ray(casters, light, corners[k], d, t_min, t_max);
        if (!(t_min < t_max)) continue;
        const std::int32_t j = casters.bvh.any_hit(corners[k], d, t_min, t_max, own);
        if (j >= 0 && blocked_by(casters, light, scene.triangles[std::size_t(j)], corners, count, margin)) return ShadowState::blocked;
        if (j < 0) return ShadowState::unknown;  // that corner's ray is unblocked
    }
    if (count == 2 && blocked_by_several(casters, scene, light, region, corners, margin, own)) return ShadowState::blocked;
    return ShadowState::unknown;
}

}  // namespace adaptive
