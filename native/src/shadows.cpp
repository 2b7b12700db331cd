#include "shadows.h"

#include <algorithm>
#include <array>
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

// Each caster edge shared with other casters: sorted by their corners (the lesser first), equal
// edges are neighbours. An edge with a non-finite corner shares with nothing.
void find_neighbours(const SceneDesc& desc, std::vector<std::uint32_t>& from, std::vector<std::int32_t>& neighbours) {
    struct Edge {
        std::array<double, 6> key;
        std::int32_t triangle;
        int edge;
    };
    std::vector<Edge> edges;
    for (std::int32_t t : casting_triangles(desc)) {
        const auto corner = [&](int k) {
            const std::size_t at = 9 * std::size_t(t) + 3 * std::size_t(k % 3);
            return std::array<double, 3>{desc.corner_coordinate(at), desc.corner_coordinate(at + 1), desc.corner_coordinate(at + 2)};
        };
        for (int e = 0; e < 3; ++e) {
            std::array<double, 3> u = corner(e), v = corner(e + 1);
            if (!std::all_of(u.begin(), u.end(), [](double x) { return std::isfinite(x); }) ||
                !std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); }))
                continue;
            if (v < u) std::swap(u, v);
            edges.push_back({{u[0], u[1], u[2], v[0], v[1], v[2]}, t, e});
        }
    }
    std::sort(edges.begin(), edges.end(), [](const Edge& a, const Edge& b) {
        return a.key < b.key || (a.key == b.key && (a.triangle < b.triangle || (a.triangle == b.triangle && a.edge < b.edge)));
    });
    std::vector<std::uint32_t> count(3 * desc.triangle_count + 1, 0);
    const auto for_each_pair = [&](auto&& pair) {
        for (std::size_t i = 0; i < edges.size();) {
            std::size_t end = i + 1;
            while (end < edges.size() && edges[end].key == edges[i].key) ++end;
            for (std::size_t a = i; a < end; ++a)
                for (std::size_t b = i; b < end; ++b)
                    if (edges[a].triangle != edges[b].triangle) pair(edges[a], edges[b]);
            i = end;
        }
    };
    for_each_pair([&](const Edge& a, const Edge&) { ++count[3 * std::size_t(a.triangle) + std::size_t(a.edge) + 1]; });
    for (std::size_t i = 1; i < count.size(); ++i) count[i] += count[i - 1];
    from = count;
    neighbours.resize(from.back());
    for_each_pair([&](const Edge& a, const Edge& b) { neighbours[count[3 * std::size_t(a.triangle) + std::size_t(a.edge)]++] = b.triangle; });
}

}  // namespace

ShadowCasters::ShadowCasters(const SceneDesc& desc, const Scene& scene)
    : bvh(relative_corners(scene).data(), casting_triangles(desc)), origin(scene.origin) {
    find_neighbours(desc, neighbour_from, neighbours);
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
    double light_gap = 0;  // a point light's distance from j's plane (a set with margins needs it >= need[3])

    // The plane's need for margin m: beyond the band by m.
    static double plane_need(const ShadowCasters& casters, double m) { return casters.band + m; }
    // The needs of margin[e] at edge e and margin[3] at the plane; the rest of the set does not
    // depend on them (for margins that keep the light beyond the plane's need: light_gap).
    void take_margins(const ShadowCasters& casters, const double margin[4]) {
        for (int e = 0; e < 3; ++e) need[e] = margin[e];
        need[3] = plane_need(casters, margin[3]);
    }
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
    const double need = BlockedSet::plane_need(casters, margin[3]);
    // The light's side of j's plane: towards the sun, or where the light is (beyond its band).
    double light_side;
    if (sun) {
        light_side = dot(n, to_sun);
        if (!(std::fabs(light_side) > 1e-9)) return set;
    } else {
        light_side = dot(n, l - a);
        if (!(std::fabs(light_side) >= need) || light_side == 0.0) return set;
    }
    set.light_gap = sun ? std::numeric_limits<double>::infinity() : std::fabs(light_side);
    const Vec3d behind = light_side > 0.0 ? -n : n;
    set.normal[3] = behind, set.offset[3] = dot(behind, a);
    const Vec3d edge_from[3] = {a, b, c}, edge_to[3] = {b, c, a}, opposite[3] = {c, a, b};
    for (int e = 0; e < 3; ++e) {
        Vec3d m = sun ? cross(edge_to[e] - edge_from[e], to_sun) : cross(edge_from[e] - l, edge_to[e] - l);
        const double len = length(m);
        if (!(len > 0.0)) return set;
        m = m * (1.0 / len);
        if (dot(m, opposite[e] - edge_from[e]) < 0.0) m = -m;
        set.normal[e] = m, set.offset[e] = dot(m, edge_from[e]);
    }
    set.take_margins(casters, margin);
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

// The interval of the segment's parameter s in [0, 1] whose points q0 + s (q1 - q0) lie in the
// set; empty where lo > hi.
void blocked_interval(const BlockedSet& set, const Vec3d* corners, double& lo, double& hi) {
    const Vec3d along = corners[1] - corners[0];
    lo = 0.0, hi = 1.0;
    for (int i = 0; i < 4 && lo <= hi; ++i) {  // f0 + s (f1 - f0) >= need
        const double f0 = dot(set.normal[i], corners[0]) - set.offset[i] - set.need[i];
        const double slope = dot(set.normal[i], along);
        if (slope > 0.0) lo = std::max(lo, -f0 / slope);
        else if (slope < 0.0) hi = std::min(hi, -f0 / slope);
        else if (!(f0 >= 0.0)) hi = -1.0;
    }
}

// Which triangles (indices >= 0) are among a few: an open-addressed table of them, at most half full.
class TriangleSet {
public:
    explicit TriangleSet(const std::vector<std::int32_t>& triangles) {
        std::size_t size = 16;
        while (size < 2 * triangles.size()) size *= 2;
        slots_.assign(size, -1), mask_ = size - 1;
        for (std::int32_t t : triangles) {
            std::size_t at = slot(t);
            while (slots_[at] >= 0 && slots_[at] != t) at = (at + 1) & mask_;
            slots_[at] = t;
        }
    }
    bool contains(std::int32_t t) const {
        for (std::size_t at = slot(t); slots_[at] >= 0; at = (at + 1) & mask_)
            if (slots_[at] == t) return true;
        return false;
    }

private:
    std::size_t slot(std::int32_t t) const { return std::size_t(std::uint32_t(t) * 0x9e3779b1u >> 7) & mask_; }
    std::vector<std::int32_t> slots_;
    std::size_t mask_ = 0;
};

constexpr double joint = 1e-9;  // the rounding between two sets meeting at a shared edge

// The stretches of the segment q0 q1 that the blocked sets of the occluders `set` cover together
// (a watertight set: an edge two of them share takes no margin, as a ray that passes it on one side
// crosses the other), disjoint and in order. Each blocked set holds an interval of the segment's
// parameter. `sets`, if given: set[i]'s blocked set with any margins (they are set here).
void covered_runs(const ShadowCasters& casters, const Scene& scene, const Light& light, const Vec3d* corners, double margin,
                  std::vector<std::int32_t>& set, std::vector<std::pair<double, double>>& runs,
                  std::vector<BlockedSet>* sets = nullptr) {
    runs.clear();
    const TriangleSet members(set);
    const auto shared = [&](std::int32_t j, int e) {  // with another of the set
        const std::size_t at = 3 * std::size_t(j) + std::size_t(e);
        for (std::uint32_t i = casters.neighbour_from[at]; i < casters.neighbour_from[at + 1]; ++i)
            if (members.contains(casters.neighbours[i])) return true;
        return false;
    };
    std::vector<std::pair<double, double>> covered;
    for (std::size_t k = 0; k < set.size(); ++k) {
        const std::int32_t j = set[k];
        double margins[4];
        for (int e = 0; e < 3; ++e) margins[e] = shared(j, e) ? 0.0 : margin;
        margins[3] = margin;
        BlockedSet blocked;
        if (sets != nullptr) {
            blocked = (*sets)[k];
            if (!(blocked.valid && blocked.light_gap >= BlockedSet::plane_need(casters, margin))) continue;
            blocked.take_margins(casters, margins);
        } else {
            blocked = blocked_set(casters, light, scene.triangles[std::size_t(j)], margins);
        }
        if (!blocked.valid) continue;
        double lo, hi;
        blocked_interval(blocked, corners, lo, hi);
        if (lo <= hi) covered.push_back({lo, hi});
    }
    std::sort(covered.begin(), covered.end());
    for (const auto& [lo, hi] : covered) {
        if (runs.empty() || lo > runs.back().second + joint) runs.push_back({lo, hi});
        else runs.back().second = std::max(runs.back().second, hi);
    }
}

// Whether those sets cover the whole segment.
bool covered_by(const ShadowCasters& casters, const Scene& scene, const Light& light, const Vec3d* corners, double margin,
                std::vector<std::int32_t>& set) {
    if (set.empty()) return false;
    std::vector<std::pair<double, double>> runs;
    covered_runs(casters, scene, light, corners, margin, set, runs);
    return runs.size() == 1 && runs[0].first <= joint && runs[0].second >= 1.0 - joint;
}

// Whether a watertight set of occluders blocks every point of the segment. First the set found
// most cheaply, by walking the mesh from the triangles blocking the corners' rays (`seeds`) across
// shared edges to the triangles whose blocked sets (without the edges' margins) meet the segment;
// where that falls short (a set the walk cannot reach), the triangles the region may meet.
bool blocked_by_several(const ShadowCasters& casters, const Scene& scene, const Light& light, const ConvexRegion& region,
                        const Vec3d* corners, double margin, std::int32_t own, const std::int32_t seeds[2]) {
    constexpr std::size_t walked_most = 256, collected_most = 64;
    std::vector<std::int32_t> set, visited, queue;  // visited: kept sorted
    const auto visit = [&](std::int32_t t) {
        const auto at = std::lower_bound(visited.begin(), visited.end(), t);
        if (t == own || (at != visited.end() && *at == t)) return;
        visited.insert(at, t), queue.push_back(t);
    };
    for (int i = 0; i < 2; ++i)
        if (seeds[i] >= 0) visit(seeds[i]);
    const double margins[4] = {0.0, 0.0, 0.0, margin};
    bool walked = true;
    for (std::size_t next = 0; next < queue.size(); ++next) {
        const std::int32_t j = queue[next];
        const BlockedSet blocked = blocked_set(casters, light, scene.triangles[std::size_t(j)], margins);
        if (!blocked.valid) continue;
        double lo, hi;
        blocked_interval(blocked, corners, lo, hi);
        if (!(lo <= hi)) continue;  // nor with the edges' margins
        if (set.size() == walked_most) {
            walked = false;
            break;
        }
        set.push_back(j);
        for (int e = 0; e < 3; ++e) {
            const std::size_t at = 3 * std::size_t(j) + std::size_t(e);
            for (std::uint32_t i = casters.neighbour_from[at]; i < casters.neighbour_from[at + 1]; ++i) visit(casters.neighbours[i]);
        }
    }
    if (walked && covered_by(casters, scene, light, corners, margin, set)) return true;
    return casters.bvh.collect(region, margin, own, collected_most, set) && covered_by(casters, scene, light, corners, margin, set);
}

// The region no caster may meet where the light is unblocked at every point within `margin` of the
// hull of the corners: the hull of the corners and the light, less the band at the surface (each
// ray's start is band / distance of the way to the light, at least band / the farthest corner's
// distance, and the hull of the moved corners holds those starts).
void shadow_region(const ShadowCasters& casters, const Light& light, const Vec3d* corners, int count, double margin,
                   ConvexRegion& region) {
    const bool sun = light.type == LightType::sun;
    const Vec3d l = widen(light.position), to_sun = widen(light.to_light);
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
}

}  // namespace

ShadowState shadow_state(const ShadowCasters& casters, const Scene& scene, const Light& light, const Vec3d* corners,
                         int count, double slack, std::int32_t own) {
    const double margin = casters.pad + slack;
    if (!std::isfinite(margin)) return ShadowState::unknown;
    ConvexRegion region;
    shadow_region(casters, light, corners, count, margin, region);
    // The rays of the first and the last corner first: where they differ, neither proof can hold, and
    // where either is blocked, no proof of "lit" can (unknown needs no proof).
    std::int32_t blocker[2] = {-1, -1};
    bool traced[2] = {false, false};
    for (int i = 0; i < 2; ++i) {
        Vec3d d;
        double t_min, t_max;
        shadow_ray(casters, light, corners[i == 0 ? 0 : count - 1], d, t_min, t_max);
        if (!(t_min < t_max)) continue;
        traced[i] = true;
        blocker[i] = casters.bvh.any_hit(corners[i == 0 ? 0 : count - 1], d, t_min, t_max, own);
    }
    const bool unblocked = (traced[0] && blocker[0] < 0) || (traced[1] && blocker[1] < 0);
    const bool blocked = blocker[0] >= 0 || blocker[1] >= 0;
    if (unblocked && blocked) return ShadowState::unknown;
    if (!blocked) return casters.bvh.may_meet(region, margin, own) ? ShadowState::unknown : ShadowState::lit;
    // Blocked everywhere: one occluder that blocks the ray of the first or the last corner blocks
    // them all, or a watertight set of them does.
    for (int i = 0; i < 2; ++i)
        if (blocker[i] >= 0 && (i == 0 || blocker[1] != blocker[0]) &&
            blocked_by(casters, light, scene.triangles[std::size_t(blocker[i])], corners, count, margin))
            return ShadowState::blocked;
    if (count == 2 && blocked_by_several(casters, scene, light, region, corners, margin, own, blocker)) return ShadowState::blocked;
    return ShadowState::unknown;
}

struct BlockedSetMemo::Slots {
    struct Entry {
        std::int32_t caster = -1;
        const Light* light = nullptr;
        BlockedSet set;  // its `need` that of the margins it was found with
    };
    static constexpr std::size_t size = 4096;
    std::vector<Entry> entries = std::vector<Entry>(size);
};
BlockedSetMemo::BlockedSetMemo() : slots(new Slots) {}
BlockedSetMemo::~BlockedSetMemo() = default;

void segment_shadow(const ShadowCasters& casters, const Scene& scene, const Light& light, const Vec3d ends[2], double slack,
                    std::int32_t own, SegmentShadow& out, BlockedSetMemo* memo) {
    out.valid = false, out.may_block.clear(), out.blocked.clear();
    out.from = ends[0], out.along = ends[1] - ends[0], out.margin = casters.pad + slack;
    const double margin = out.margin;
    if (!std::isfinite(margin) || !(dot(out.along, out.along) > 0.0)) return;
    // Every caster that may shadow a point of the segment meets the segment's region (shadow_state);
    // its box does too.
    constexpr std::size_t most = 4096;
    ConvexRegion region;
    shadow_region(casters, light, ends, 2, margin, region);
    std::vector<std::int32_t> near;
    if (!casters.bvh.collect(region, margin, own, most, near, true)) return;
    // Caster j blocks the ray of a point q only if q lies in j's blocked set without margins (inside
    // the planes through the light and j's edges, and behind j's plane); each of those functions of q
    // moves by at most the distance, so a point within the margin of the segment's point at s can be
    // blocked by j only where s lies in j's blocked set grown by the margin.
    const double grown[4] = {-margin, -margin, -margin, -margin - casters.band};
    std::vector<std::int32_t> blocking;
    std::vector<BlockedSet> sets;
    // The margins set only `need` (and, grown, never decide whether the set is valid: the plane's
    // need is at most 0), so a set remembered from other margins takes these.
    const auto grown_set = [&](std::int32_t j) {
        if (memo == nullptr) return blocked_set(casters, light, scene.triangles[std::size_t(j)], grown);
        const std::size_t key = std::size_t(j) * 8 + std::size_t(&light - scene.lights.data());
        BlockedSetMemo::Slots::Entry& known = memo->slots->entries[key % BlockedSetMemo::Slots::size];
        if (known.caster != j || known.light != &light) {
            known.caster = j, known.light = &light;
            known.set = blocked_set(casters, light, scene.triangles[std::size_t(j)], grown);
        }
        BlockedSet set = known.set;
        set.take_margins(casters, grown);
        return set;
    };
    for (std::int32_t j : near) {
        const BlockedSet set = grown_set(j);
        double lo = 0.0, hi = 1.0;
        if (set.valid) blocked_interval(set, ends, lo, hi);  // else (degenerate): anywhere
        if (!(lo <= hi)) continue;
        out.may_block.push_back({lo, hi});
        // Only these can block with margins (a subset of a watertight set's margins are its own).
        if (set.valid) blocking.push_back(j), sets.push_back(set);
    }
    if (!out.may_block.empty()) covered_runs(casters, scene, light, ends, margin, blocking, out.blocked, &sets);
    out.valid = true;
}

ShadowState SegmentShadow::state(double s0, double s1) const {
    if (!valid) return ShadowState::unknown;
    if (std::none_of(may_block.begin(), may_block.end(), [&](const std::pair<double, double>& m) {
            return m.first <= s1 + joint && s0 - joint <= m.second;
        }))
        return ShadowState::lit;
    for (const auto& [lo, hi] : blocked)
        if (lo - joint <= s0 && s1 <= hi + joint) return ShadowState::blocked;
    return ShadowState::unknown;
}

}  // namespace adaptive
