#include "certification.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

#include "simd/double_lanes.h"
#include "lighting.h"
#include "shading.h"
#include "visibility.h"

namespace adaptive {

namespace {

constexpr double pi = 3.14159265358979323846;
// The bound is exact geometry; the shading is float32. These widen it by what float32 can add:
// - a direction's angle: normalising, and the clamping of pixel centres a snapping step outside
//   their triangle;
// - a cosine: the rounding of a dot product of float unit vectors (it may even pass 1 slightly);
// - a position: the float blend of the corners, relative to the largest coordinate involved;
// - an attenuation or a sum: float rounding, relative.
constexpr double angle_slack = 1e-5;
constexpr double cosine_slack = 2e-6;
constexpr double position_slack = 4e-6;
constexpr double relative_slack = 4e-6;

// All unit vectors within `radius` of `axis` (radius as cosine and sine, so that widening a cone
// and comparing two take angle-sum identities, not arc cosines); `all`: every direction.
struct Cone {
    Vec3d axis{0, 0, 1};
    Angle radius{-1.0, 0.0};
    bool all = true;
};

// Widening a cone by `pad` radians: by the angle whose sine is pad_sin >= sin(pad). sin's Taylor
// sum to pad^5 lies above sin by more than rounding from 0.01 on; below, pad itself does (within
// pad^3 / 6 of the angle). No sin or cos, and the same operations in the vector passes.
Angle pad_angle(double pad) {
    const double pad_sin = pad < 0.01 ? pad : pad - pad * pad * pad / 6.0 + pad * pad * pad * pad * pad / 120.0;
    return {std::sqrt(std::max(0.0, 1.0 - pad_sin * pad_sin)), pad_sin};
}

// The smallest cone around the mean direction holding every vectors[k], widened by `pad`. Below 90
// degrees such a cone is convex, so it also holds every positive combination of them: every
// direction the points of the hull produce. Wider, or with a zero vector, it says nothing.
// Where given, and the cone says something: `least_cosine`, the least cosine between the axis and
// the vectors (before `pad`), and `units`, the vectors normalised.
Cone cone_of(const Vec3d* vectors, int n, double pad = angle_slack, double* least_cosine = nullptr,
             Vec3d* units = nullptr) {
    Cone cone;
    Vec3d sum;
    double inverse[SurfacePoints::capacity];  // plain doubles: nothing to clear on every call
    for (int k = 0; k < n; ++k) {
        const double len = length(vectors[k]);
        if (!(len > 0.0) || !std::isfinite(len)) return cone;
        inverse[k] = 1.0 / len;
        sum = sum + vectors[k] * inverse[k];
    }
    const double len = length(sum);
    if (!(len > 1e-12) || !(pad < 0.5)) return cone;
    const Vec3d axis = sum * (1.0 / len);
    // The widest vector is the one of least cosine.
    double least = 1.0;
    for (int k = 0; k < n; ++k) least = std::min(least, dot(axis, vectors[k] * inverse[k]));
    if (!(least > 1e-6)) return cone;  // 90 degrees or wider (cos(pi/2 - 1e-6) > 1e-6)
    if (least_cosine) *least_cosine = least;
    for (int k = 0; k < n && units; ++k) units[k] = vectors[k] * inverse[k];
    cone.axis = axis;
    cone.all = !add_angles(Angle::from_cos(least), pad_angle(pad), cone.radius);
    return cone;
}

// The angle by which a direction from the hull's points to `target` can be off in float32, where
// `error` bounds the float error of the difference vector and `nearest` its length.
double direction_pad(double error, double nearest) {
    return nearest > 0.0 ? angle_slack + error / nearest : pi;
}

// x^e for x in [0, 1], e >= 0: non-decreasing in x, with 0^0 = 1 as in the lighting.

}  // namespace

void PatchHull::add(const double point[3]) {
    if (count == capacity) {
        valid = false;
        return;
    }
    for (int k = 0; k < 3; ++k) b[count][k] = point[k];
    ++count;
}

void PatchHull::add_pixel(const Triangle& tri, int column, int row) {
    const double px = column + 0.5, py = row + 0.5;
    double u[3];
    for (int k = 0; k < 3; ++k) u[k] = tri.bary[k][0] * px + tri.bary[k][1] * py + tri.bary[k][2];
    const double sum = u[0] + u[1] + u[2];
    // A non-positive sum is a point at or behind the eye on the triangle's plane: no hull.
    if (!(sum > 0.0) || !std::isfinite(sum)) {
        valid = false;
        return;
    }
    const double point[3] = {u[0] / sum, u[1] / sum, u[2] / sum};
    add(point);
}

void PatchHull::add_pixel_and_shaded(const Triangle& tri, int column, int row) {
    const double px = column + 0.5, py = row + 0.5;
    bool inside = true;
    for (int k = 0; k < 3; ++k) inside = inside && tri.bary[k][0] * px + tri.bary[k][1] * py + tri.bary[k][2] >= 0.0;
    add_pixel(tri, column, row);
    if (!inside) add_shaded(tri, column, row);
}

void PatchHull::add_shaded(const Triangle& tri, int column, int row) {
    double b_[3];
    pixel_barycentrics(tri, column, row, b_);
    for (double& v : b_) v = std::max(v, 0.0);
    const double sum = b_[0] + b_[1] + b_[2];
    if (!(sum > 0.0) || !std::isfinite(sum)) {
        valid = false;
        return;
    }
    for (double& v : b_) v /= sum;
    add(b_);
}

void ChannelInterval::unite(const ChannelInterval& o) {
    for (int k = 0; k < 3; ++k) lo[k] = std::min(lo[k], o.lo[k]), hi[k] = std::max(hi[k], o.hi[k]);
    for (int k = 0; k < 3; ++k)
        specular_lo[k] = std::min(specular_lo[k], o.specular_lo[k]), specular_hi[k] = std::max(specular_hi[k], o.specular_hi[k]);
}


double worst_deviation(const ChannelInterval& range, const Vec3& low, const Vec3& high) {
    double worst = 0.0;
    for (int k = 0; k < 3; ++k)
        worst = std::max({worst, range.hi[k] - double(low[k]), double(high[k]) - range.lo[k]});
    return worst;
}

double worst_deviation(const ChannelInterval& range, const Vec3& low, const Vec3& high, const Vec3& specular_low,
                       const Vec3& specular_high) {
    double worst = 0.0;
    for (int k = 0; k < 3; ++k) {
        const double lit = std::max(range.hi[k] - double(low[k]), double(high[k]) - range.lo[k]);
        const double specular = std::max(range.specular_hi[k] - double(specular_low[k]), double(specular_high[k]) - range.specular_lo[k]);
        worst = std::max(worst, lit + specular);
    }
    return worst;
}

double least_deviation(const Vec3& low, const Vec3& high) {
    double widest = 0.0;
    for (int k = 0; k < 3; ++k) widest = std::max(widest, double(high[k]) - double(low[k]));
    return widest / 2;
}

double allowed_error(const FrameContext& ctx, Certifier& certifier, int c, const std::int32_t* triangles, int count) {
    if (!ctx.per_light) return ctx.threshold;
    double least = ctx.threshold;
    for (int k = 0; k < count; ++k)
        if (k == 0 || triangles[k] != triangles[k - 1]) least = std::min(least, certifier.light_share(c, triangles[k]));
    return least;
}

double Certifier::light_share(int c, std::int32_t t) {
    const int lights = ctx_.lit_channels();
    const std::size_t slot = std::size_t(t) % share_slots;
    double* shares = shares_.data() + slot * std::size_t(lights);
    if (share_triangle_[slot] != t) {
        double total = 0.0;
        for (int l = 0; l < lights; ++l) {
            const ChannelInterval& range = triangle_range(l, t);
            double width = 0.0;
            for (int k = 0; k < 3; ++k) width = std::max(width, range.hi[k] - range.lo[k]);
            shares[l] = std::isfinite(width) ? width : 0.0, total += shares[l];
        }
        // Just under t in all, so that the sum's rounding cannot pass it.
        const double threshold = double(ctx_.threshold) * (1.0 - 1e-12);
        for (int l = 0; l < lights; ++l)
            shares[l] = threshold * (0.5 / lights + (total > 0.0 && std::isfinite(total) ? 0.5 * shares[l] / total : 0.5 / lights));
        share_triangle_[slot] = t;
    }
    return shares[c];
}

namespace {

ConeLanes lanes_of(const Cone& cone) {
    return {cone.axis.x, cone.axis.y, cone.axis.z, cone.radius.c, cone.radius.s, cone.all};
}

// The passes over lights, once per lane type (double_lanes.h).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#define LANES_FILE "simd/certification_lanes.inc"
#include "simd/double_lanes_per_set.inc"

void powers_baseline(const double* x, const double* y, int count, double* out) { scalar::powers_lanes(x, y, count, out); }
__attribute__((target("avx2"))) void powers_avx2(const double* x, const double* y, int count, double* out) {
    avx2::powers_lanes(x, y, count, out);
}
__attribute__((target("avx512f"))) void powers_avx512(const double* x, const double* y, int count, double* out) {
    avx512::powers_lanes(x, y, count, out);
}

// The lanes [from, to) of the block of LightRanges::block lights at `first`, D::width at a time from
// the group holding `from` (the others are padding, or other lights than the one asked for).
void light_ranges_baseline(const CertifierLights& in, const HullGeometry& g, int first, int from, int to, LightRanges& out) {
    for (int lane = from; lane < to; lane += ScalarLanes::width) scalar::light_ranges_lanes(in, g, first + lane, out, lane);
}
__attribute__((target("avx2"))) void light_ranges_avx2(const CertifierLights& in, const HullGeometry& g, int first,
                                                        int from, int to, LightRanges& out) {
    for (int lane = from - from % Avx2Lanes::width; lane < to; lane += Avx2Lanes::width)
        avx2::light_ranges_lanes(in, g, first + lane, out, lane);
}
__attribute__((target("avx512f"))) void light_ranges_avx512(const CertifierLights& in, const HullGeometry& g,
                                                            int first, int, int, LightRanges& out) {
    avx512::light_ranges_lanes(in, g, first, out, 0);
}
#pragma GCC diagnostic pop

}  // namespace

Certifier::Certifier(const FrameContext& ctx) : ctx_(ctx), slots_(slot_count) {
    const std::size_t n = ctx.scene.lights.size();
    // Whole blocks: the padding is a sun straight up, which nothing reads.
    const std::size_t padded = (n + LightRanges::block - 1) / LightRanges::block * LightRanges::block;
    for (auto* v : {&lights_.x, &lights_.y, &lights_.z, &lights_.sun_x, &lights_.sun_y, &lights_.spot_x,
                    &lights_.spot_y, &lights_.k1, &lights_.k2, &lights_.position_error})
        v->assign(padded, 0.0);
    for (auto* v : {&lights_.sun_z, &lights_.spot_z, &lights_.k0}) v->assign(padded, 1.0);
    lights_.sun.assign(padded, 1.0);
    lights_.block_has_cone.assign(padded / LightRanges::block, 0);
    for (std::size_t l = 0; l < n; ++l) {
        const Light& light = ctx.scene.lights[l];
        const Vec3d origin = widen(light.position), to_light = widen(light.to_light), spot = widen(light.spot_direction);
        lights_.sun[l] = light.type == LightType::sun ? 1.0 : 0.0;
        if (light.has_cone) lights_.block_has_cone[l / LightRanges::block] = 1;
        lights_.x[l] = origin.x, lights_.y[l] = origin.y, lights_.z[l] = origin.z;
        lights_.sun_x[l] = to_light.x, lights_.sun_y[l] = to_light.y, lights_.sun_z[l] = to_light.z;
        lights_.spot_x[l] = spot.x, lights_.spot_y[l] = spot.y, lights_.spot_z[l] = spot.z;
        lights_.k0[l] = light.k0, lights_.k1[l] = light.k1, lights_.k2[l] = light.k2;
        lights_.position_error[l] = position_slack * max_abs_coordinate(origin);
    }
    if (ctx.per_light) {
        share_triangle_.assign(share_slots, -1);
        shares_.assign(share_slots * std::size_t(ctx.lit_channels()), 0.0);
    }
    light_ranges_ = for_instruction_set<LightRangesFn>(ctx.isa, light_ranges_baseline, light_ranges_avx2, light_ranges_avx512);
    powers_ = for_instruction_set<PowersFn>(ctx.isa, powers_baseline, powers_avx2, powers_avx512);
}

namespace {
std::int64_t slot_key(int c, std::int32_t t, int part, int channels) { return (std::int64_t(t) * channels + c) * 5 + part; }

// The barycentric corners of a part: the triangle's, or a corner quarter's (its corner and the
// midpoints of the two edges there), or the middle quarter's (the three midpoints).
PatchHull part_hull(int part) {
    PatchHull hull;
    const int quarter = part - 1;
    for (int k = 0; k < 3; ++k) {
        double point[3] = {0, 0, 0};
        if (part == 0 || quarter == k) {
            point[k] = 1.0;
        } else {
            const int a = quarter < 3 ? quarter : k, b = quarter < 3 ? k : (k + 1) % 3;
            point[a] += 0.5, point[b] += 0.5;
        }
        hull.add(point);
    }
    return hull;
}

// The quarter holding barycentrics b: k where b[k] >= 1/2, else 3 (the middle one).
int quarter_of(const double b[3]) {
    for (int k = 0; k < 3; ++k)
        if (b[k] >= 0.5) return k;
    return 3;
}
}  // namespace

bool Certifier::remembers_triangle(int c, std::int32_t t) const {
    const std::int64_t key = slot_key(c, t, 0, ctx_.lit_channels());
    return slots_[std::size_t(key) % slot_count].key == key;
}

const ChannelInterval& Certifier::remembered(int c, std::int32_t t, int part) {
    const std::int64_t key = slot_key(c, t, part, ctx_.lit_channels());
    Slot& slot = slots_[std::size_t(key) % slot_count];
    if (slot.key != key) {
        slot.key = key;
        const ShadowState* states = shadow_states_;  // remembered ranges are the unshadowed ones
        shadow_states_ = nullptr;
        slot.range = bound(c, t, part_hull(part));
        shadow_states_ = states;
    }
    return slot.range;
}

const ChannelInterval& Certifier::triangle_range(int c, std::int32_t t) { return remembered(c, t, 0); }

void Certifier::unite_quarters(int c, std::int32_t t, const double from[3], const double to[3], ChannelInterval& range) {
    if (!(std::min({from[0], from[1], from[2], to[0], to[1], to[2]}) >= 0.0)) return range.unite(triangle_range(c, t));
    const int a = quarter_of(from), b = quarter_of(to);
    range.unite(remembered(c, t, 1 + a));
    if (b != a) range.unite(remembered(c, t, 1 + b));
    if (b != a && a != 3 && b != 3) range.unite(remembered(c, t, 1 + 3));
}

bool Certifier::add_hull(const Triangle& tri, const PatchHull& hull, SurfacePoints& points) {
    if (points.count + hull.count > SurfacePoints::capacity) return false;
    points.valid = points.valid && hull.valid;
    for (int k = 0; k < hull.count; ++k, ++points.count) {
        const double* b = hull.b[k];
        points.position[points.count] = widen(tri.corner[0]) * b[0] + widen(tri.corner[1]) * b[1] + widen(tri.corner[2]) * b[2];
        points.normal[points.count] = widen(tri.normal[0]) * b[0] + widen(tri.normal[1]) * b[1] + widen(tri.normal[2]) * b[2];
    }
    for (const Vec3& corner : tri.corner) points.scale = std::max(points.scale, max_abs_coordinate(widen(corner)));
    return true;
}

ChannelInterval Certifier::bound(int c, std::int32_t t, const PatchHull& hull) {
    SurfacePoints& points = points_;
    points.count = 0, points.valid = true, points.scale = 0.0;
    add_hull(ctx_.scene.triangles[std::size_t(t)], hull, points);
    return bound_triangles(c, &t, 1, points);
}

bool Certifier::pieces_bound(int c, const std::int32_t* triangles, const PatchHull* pieces, int count, ChannelInterval& range) {
    const Scene& scene = ctx_.scene;
    const std::int32_t material = scene.triangles[std::size_t(triangles[0])].material;
    SurfacePoints& points = points_;
    points.count = 0, points.valid = true, points.scale = 0.0;
    for (int i = 0; i < count; ++i) {
        const Triangle& tri = scene.triangles[std::size_t(triangles[i])];
        if (tri.material != material || !add_hull(tri, pieces[i], points)) return false;
    }
    range = bound_triangles(c, triangles, count, points);
    return true;
}

bool Certifier::group_bound(int c, const std::int32_t* triangles, int count, ChannelInterval& range) {
    const Scene& scene = ctx_.scene;
    const std::int32_t material = scene.triangles[std::size_t(triangles[0])].material;
    SurfacePoints& points = points_;
    points.count = 0, points.valid = true, points.scale = 0.0;
    // Neighbours share corners: each point once, found by a small hash table of its float bits.
    constexpr int table_size = 64;  // more than twice the points' capacity
    struct Corner {
        const Vec3* position;
        const Vec3* normal;
    };
    Corner seen[SurfacePoints::capacity];
    std::int8_t table[table_size];
    std::fill(table, table + table_size, std::int8_t(-1));
    const auto same = [](const Vec3& a, const Vec3& b) { return a.x == b.x && a.y == b.y && a.z == b.z; };
    for (int i = 0; i < count; ++i) {
        const Triangle& tri = scene.triangles[std::size_t(triangles[i])];
        if (tri.material != material) return false;
        for (int k = 0; k < 3; ++k) {
            const Vec3& p = tri.corner[k];
            std::uint32_t bits[3];
            std::memcpy(bits, &p, sizeof bits);  // -0 and +0 may take two slots: only a duplicate point
            int slot = int(((bits[0] * 0x9e3779b1u) ^ (bits[1] * 0x85ebca77u) ^ (bits[2] * 0xc2b2ae3du)) >> 26);
            bool known = false;
            for (; table[slot] >= 0; slot = (slot + 1) % table_size) {
                const Corner& c = seen[table[slot]];
                if (same(*c.position, p) && same(*c.normal, tri.normal[k])) {
                    known = true;
                    break;
                }
            }
            if (known) continue;
            if (points.count == SurfacePoints::capacity) return false;
            table[slot] = std::int8_t(points.count);
            seen[points.count] = {&p, &tri.normal[k]};
            const Vec3d position = widen(p);
            points.scale = std::max(points.scale, max_abs_coordinate(position));
            points.position[points.count] = position, points.normal[points.count] = widen(tri.normal[k]), ++points.count;
        }
    }
    range = bound_triangles(c, triangles, count, points);
    return true;
}

ChannelInterval Certifier::bound_triangles(int c, const std::int32_t* triangles, int count, const SurfacePoints& points) {
    if (count == 1) {
        const auto mask = [&](int l) { return ctx_.local.mask(std::size_t(triangles[0]), l); };
        return bound_points(c, ctx_.material_of(triangles[0]), points, mask, mask);
    }
    const auto any_mask = [&](int l) {
        std::uint8_t m = 0;
        for (int i = 0; i < count; ++i) m |= ctx_.local.mask(std::size_t(triangles[i]), l);
        return m;
    };
    const auto all_mask = [&](int l) {
        std::uint8_t m = 0xFF;
        for (int i = 0; i < count; ++i) m &= ctx_.local.mask(std::size_t(triangles[i]), l);
        return m;
    };
    return bound_points(c, ctx_.material_of(triangles[0]), points, any_mask, all_mask);
}

namespace {

// The quadruples of a hull of few points (HullGeometry::quadrupled): the normals' pairwise cosines
// and their cosines with the unit views, where the normals lie within 60 degrees of each other.
void add_quadruples(HullGeometry& g, const Vec3d* units, double view_least, double view_pad) {
    const int n = g.n;
    double normals_least = 1.0;
    for (int j = 0; j < n; ++j)
        for (int k = 0; k < n; ++k) {
            const double cosine = g.nx[j] * g.nx[k] + g.ny[j] * g.ny[k] + g.nz[j] * g.nz[k];
            g.normal_inverse[j][k] = 1.0 / cosine;
            normals_least = std::min(normals_least, cosine);
        }
    if (normals_least > 0.5) {
        g.quadruples = true;
        g.normal_spread = 1.0 / (normals_least - 1e-12) - 1.0;
        g.view_least = view_least - 1e-12, g.view_pad = view_pad;
        for (int a = 0; a < n; ++a) {
            const Vec3d& unit = units[a];
            g.vx[a] = unit.x, g.vy[a] = unit.y, g.vz[a] = unit.z;
            for (int j = 0; j < n; ++j) g.normal_view[j][a] = g.nx[j] * unit.x + g.ny[j] * unit.y + g.nz[j] * unit.z;
        }
    }
}

// A bound's sums over lights of its low and high ends; with parts (SPEC 12), also the specular
// terms alone and the rest.
struct LightSums {
    double sum_lo[3] = {0, 0, 0}, sum_hi[3] = {0, 0, 0};
    double specular_lo[3] = {0, 0, 0}, specular_hi[3] = {0, 0, 0}, lit_lo[3] = {0, 0, 0}, lit_hi[3] = {0, 0, 0};

    // One light's terms: `mask` its components lit somewhere, `everywhere` those lit throughout.
    void add(const Light& light, const Material& mat, std::uint8_t mask, std::uint8_t everywhere, double att_lo,
             double att_hi, double diff_lo, double diff_hi, double spec_lo, double spec_hi, bool parts) {
        // The low end counts only the components lit everywhere (all are non-negative).
        const auto term = [&](std::uint8_t lit, std::uint8_t component, double product) {
            return (lit & component) ? product : 0.0;
        };
        for (int k = 0; k < 3; ++k) {
            const double ambient = double(mat.ambient[k]) * light.ambient[k];
            const double diffuse = double(mat.diffuse[k]) * light.diffuse[k];
            const double specular = double(mat.specular[k]) * light.specular[k];
            sum_lo[k] += att_lo * (term(everywhere, component_ambient, ambient) +
                                   term(everywhere, component_diffuse, diffuse) * diff_lo +
                                   term(everywhere, component_specular, specular) * spec_lo);
            sum_hi[k] += att_hi * (term(mask, component_ambient, ambient) + term(mask, component_diffuse, diffuse) * diff_hi +
                                   term(mask, component_specular, specular) * spec_hi);
            if (parts) {
                lit_lo[k] += att_lo * (term(everywhere, component_ambient, ambient) + term(everywhere, component_diffuse, diffuse) * diff_lo);
                lit_hi[k] += att_hi * (term(mask, component_ambient, ambient) + term(mask, component_diffuse, diffuse) * diff_hi);
                specular_lo[k] += att_lo * term(everywhere, component_specular, specular) * spec_lo;
                specular_hi[k] += att_hi * term(mask, component_specular, specular) * spec_hi;
            }
        }
    }

    // The channel's interval: the sums padded for float rounding, and without parts clamped as
    // the shader clamps.
    ChannelInterval interval(const FrameContext& ctx, const Material& mat, bool parts) {
        ChannelInterval range;
        if (parts) {
            // Unclamped: the albedo scales A before the colour is clamped. Neither holds ka * global
            // ambient, a constant the compose adds (SampleShader::lit_part).
            for (int k = 0; k < 3; ++k) {
                range.lo[k] = lit_lo[k] * (1.0 - relative_slack), range.hi[k] = lit_hi[k] * (1.0 + relative_slack);
                range.specular_lo[k] = specular_lo[k] * (1.0 - relative_slack);
                range.specular_hi[k] = specular_hi[k] * (1.0 + relative_slack);
            }
            return range;
        }
        for (int k = 0; k < 3; ++k) {
            sum_lo[k] *= 1.0 - relative_slack, sum_hi[k] *= 1.0 + relative_slack;
            if (ctx.per_light) {
                // Contributions are non-negative, so more than 1 in a channel shows as 1 (SampleShader
                // keeps them clamped so).
                range.lo[k] = std::min(sum_lo[k], 1.0), range.hi[k] = std::min(sum_hi[k], 1.0);
            } else {
                const double base = mat.base[k];
                range.lo[k] = std::clamp(base + sum_lo[k], 0.0, 1.0), range.hi[k] = std::clamp(base + sum_hi[k], 0.0, 1.0);
            }
        }
        return range;
    }
};

}  // namespace

// The points' hull for the light passes: its positions, centroid and spread, and the cones of its
// normals (N), views (V) and their reflections (M); pairs and quadruples for few points.
void Certifier::describe_hull(const SurfacePoints& points, HullGeometry& g) {
    const Camera& cam = ctx_.scene.camera;
    const int n = points.count;
    g.n = n;
    Vec3d* view = view_.data();
    Vec3d centroid;
    for (int k = 0; k < n; ++k) {
        const Vec3d& position = points.position[k];
        g.px[k] = position.x, g.py[k] = position.y, g.pz[k] = position.z;
        view[k] = cam.orthographic ? widen(cam.view_axis) : widen(cam.eye) - position;
        centroid = centroid + position * (1.0 / n);
    }
    g.placed = points.valid && n > 0;
    g.cx = centroid.x, g.cy = centroid.y, g.cz = centroid.z;
    g.spread = 0.0;
    for (int k = 0; k < n; ++k) g.spread = std::max(g.spread, length(points.position[k] - centroid));
    g.position_error = position_slack * points.scale;
    Cone N, V;
    if (g.placed) {
        // Unit normals and views, for the pairs and quadruples (few points only).
        Vec3d* units = n <= HullGeometry::paired ? units_.data() : nullptr;
        double least = 0.0;
        N = cone_of(points.normal.data(), n, angle_slack, &least, units);
        if (!N.all && units) {
            g.pairs = true;
            g.normal_least = least - 1e-12;  // less what double rounding may have taken
            for (int k = 0; k < n; ++k) g.nx[k] = units[k].x, g.ny[k] = units[k].y, g.nz[k] = units[k].z;
        }
        const Vec3d eye = widen(cam.eye);
        const double eye_error = g.position_error + position_slack * max_abs_coordinate(eye);
        const double eye_nearest = std::max(0.0, length(eye - centroid) - g.spread);
        double view_least = 0.0;
        const double view_pad = cam.orthographic ? angle_slack : direction_pad(eye_error, eye_nearest);
        V = cone_of(view, n, view_pad, &view_least, units);
        if (g.pairs && !V.all && n <= HullGeometry::quadrupled) add_quadruples(g, units, view_least, view_pad);
    }
    // M reflects V about N: turning N by a turns M by at most 2a, turning V turns M as much.
    Cone M;
    if (!N.all && !V.all && N.radius.c > 0.0) {  // 2 r_N < pi
        M.axis = N.axis * (2.0 * dot(N.axis, V.axis)) - V.axis;
        M.all = !add_angles(N.radius.twice(), V.radius, M.radius);
    }
    g.N = lanes_of(N), g.M = lanes_of(M);
}

// The powers the block's lit lights take, computed together: the spot factor where the cosine
// reaches the cut-off (else 0; 1 without a cone), (M.L)^shininess where N.L > 0 may hold (its low
// end only where N.L > 0 throughout; else 0). at[j]: where light j's four powers are in `power`,
// or -1 for 0, -2 for 1.
void Certifier::block_powers(const Material& mat, int block, int from, int to, const std::uint8_t* any, int (*at)[4],
                             double* power) {
    const LightRanges& r = ranges_;
    double base[4 * LightRanges::block], exponent[4 * LightRanges::block];
    int count = 0;
    const auto take = [&](bool needed, double x, double y, int otherwise) {
        if (!needed) return otherwise;
        base[count] = x, exponent[count] = y;
        return count++;
    };
    for (int j = from; j < to; ++j) {
        const std::uint8_t mask = any[j];
        const Light& light = ctx_.scene.lights[std::size_t(block + j)];
        const bool cone = mask != 0 && light.has_cone, specular = (mask & component_specular) && r.nl_hi[j] > 0.0;
        at[j][0] = cone ? take(r.spot_lo[j] >= light.cos_cutoff, r.spot_lo[j], light.spot_exponent, -1) : -2;
        at[j][1] = cone ? take(r.spot_hi[j] >= light.cos_cutoff, r.spot_hi[j], light.spot_exponent, -1) : -2;
        at[j][2] = specular ? take(r.nl_lo[j] > 0.0, r.ml_lo[j], mat.shininess, -1) : -1;
        at[j][3] = specular ? take(true, r.ml_hi[j], mat.shininess, -1) : -1;
    }
    powers_(base, exponent, count, power);
}

template <typename AnyMask, typename AllMask>
ChannelInterval Certifier::bound_points(int c, const Material& mat, const SurfacePoints& points, AnyMask&& any_mask,
                                        AllMask&& all_mask) {
    const FrameContext& ctx = ctx_;
    HullGeometry g;
    describe_hull(points, g);
    LightSums sums;
    // With parts (SPEC 12): the specular terms alone, and the rest.
    const bool parts = ctx.parts == 2;
    const int first = ctx.per_light ? c : 0;
    const int last = ctx.per_light ? c + 1 : ctx.local.light_count;
    LightRanges& r = ranges_;
    // Whole blocks from the one holding `first` (the light arrays are padded to whole blocks).
    for (int block = first / LightRanges::block * LightRanges::block; block < last; block += LightRanges::block) {
        const int from = std::max(0, first - block), to = std::min(LightRanges::block, last - block);
        std::uint8_t any[LightRanges::block], all[LightRanges::block], lit = 0;
        for (int j = from; j < to; ++j) {
            any[j] = any_mask(block + j), all[j] = all_mask(block + j);
            // SPEC 13: a light blocked throughout adds nothing; one that may be blocked somewhere, 0 at the low end.
            if (shadow_states_ != nullptr && shadow_states_[block + j] != ShadowState::lit) {
                all[j] = 0;
                if (shadow_states_[block + j] == ShadowState::blocked) any[j] = 0;
            }
            lit |= any[j];
        }
        if (lit == 0) continue;  // local lighting culled the whole block here
        g.specular = (lit & component_specular) != 0;
        light_ranges_(lights_, g, block, from, to, r);
        double power[4 * LightRanges::block];
        int at[LightRanges::block][4];  // where each power is, or: -1 for 0, -2 for 1
        block_powers(mat, block, from, to, any, at, power);
        const auto power_at = [&](int index) { return index >= 0 ? power[index] : index == -2 ? 1.0 : 0.0; };
        for (int j = from; j < to; ++j) {
            const int l = block + j;
            const std::uint8_t mask = any[j], everywhere = all[j];
            if (mask == 0) continue;
            const Light& light = ctx.scene.lights[std::size_t(l)];
            const double spot_lo = power_at(at[j][0]), spot_hi = power_at(at[j][1]);
            const double diff_lo = std::max(r.nl_lo[j], 0.0), diff_hi = std::max(r.nl_hi[j], 0.0);
            const double spec_lo = power_at(at[j][2]), spec_hi = power_at(at[j][3]);
            const double att_lo = r.att_lo[j] * spot_lo, att_hi = r.att_hi[j] * spot_hi;
            sums.add(light, mat, mask, everywhere, att_lo, att_hi, diff_lo, diff_hi, spec_lo, spec_hi, parts);
        }
    }
    return sums.interval(ctx, mat, parts);
}

ShadowProof::ShadowProof(const FrameContext& ctx)
    : ctx_(ctx), state_(std::size_t(ctx.local.light_count)), seen_(std::size_t(ctx.local.light_count)),
      known_(std::size_t(ctx.local.light_count)), proved_(std::size_t(ctx.local.light_count)) {}

void ShadowProof::start(int c, int row, int first, int last) {
    first_ = ctx_.per_light ? c : 0, last_ = ctx_.per_light ? c + 1 : ctx_.local.light_count;
    row_ = row, from_ = first, to_ = last;
    std::fill(state_.begin(), state_.end(), ShadowState::lit);
    std::fill(seen_.begin(), seen_.end(), std::uint8_t(0));
    std::fill(known_.begin(), known_.end(), std::uint8_t(0));
    unknown_ = false;
    if (row < 0) return;
    for (int l = first_; l < last_; ++l) {
        const Proved& p = proved_[std::size_t(l)];
        if (p.row == row && p.first <= first && last <= p.last) state_[std::size_t(l)] = p.state, known_[std::size_t(l)] = 1;
    }
}

bool ShadowProof::needs(std::int32_t t, int l) const {
    return ctx_.scene.lights[std::size_t(l)].shadow && !known_[std::size_t(l)] && ctx_.local.mask(std::size_t(t), l) != 0 &&
           state_[std::size_t(l)] != ShadowState::unknown;
}

void ShadowProof::record(int l, ShadowState s) {
    if (!seen_[std::size_t(l)]) state_[std::size_t(l)] = s, seen_[std::size_t(l)] = 1;
    else if (state_[std::size_t(l)] != s) state_[std::size_t(l)] = ShadowState::unknown;
    unknown_ = unknown_ || state_[std::size_t(l)] == ShadowState::unknown;
}

void ShadowProof::add_piece(std::int32_t t, const Vec3d* corners, int count, double slack, const Vec3d* rows,
                            int row_count) {
    const Scene& scene = ctx_.scene;
    if (!scene.any_shadow()) return;
    const auto start = std::chrono::steady_clock::now();
    for (int l = first_; l < last_; ++l) {
        if (!needs(t, l)) continue;
        const Light& light = scene.lights[std::size_t(l)];
        ShadowState s = whole_triangle(t, l);
        if (s == ShadowState::unknown && count > 0) s = shadow_state(*scene.shadow_casters, scene, light, corners, count, slack, t);
        if (s == ShadowState::unknown && row_count > 0) {  // the rows' union: the same state in each
            s = shadow_state(*scene.shadow_casters, scene, light, rows, 2, slack, t);
            for (int r = 1; r < row_count && s != ShadowState::unknown; ++r)
                if (shadow_state(*scene.shadow_casters, scene, light, rows + 2 * r, 2, slack, t) != s) s = ShadowState::unknown;
        }
        record(l, s);
    }
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

void ShadowProof::add_row_piece(const std::int32_t* ids, int row, int first, int last) {
    const Scene& scene = ctx_.scene;
    if (!scene.any_shadow()) return;
    const std::int32_t t = ids[first];
    const Triangle& tri = scene.triangles[std::size_t(t)];
    Vec3d ends[2];
    const bool placed = plane_point(scene.camera, tri, first, row, ends[0]) && plane_point(scene.camera, tri, last, row, ends[1]);
    const double slack = 2 * std::max(clamp_shift(tri, first, row), clamp_shift(tri, last, row));
    const auto start = std::chrono::steady_clock::now();
    // The triangle's run on the row.
    if (runs_.empty()) runs_.resize(256);
    Run& run = runs_[(std::size_t(row) * 31 + std::size_t(t)) % runs_.size()];
    if (run.row != row || run.triangle != t || first < run.first || last > run.last) {
        int begin = first, end = last;
        while (begin > 0 && ids[begin - 1] == t) --begin;
        while (end + 1 < ctx_.vis.width && ids[end + 1] == t) ++end;
        run = Run{row, t, begin, end};
    }
    const int run_first = run.first, run_last = run.last;
    for (int l = first_; l < last_; ++l) {
        if (!needs(t, l)) continue;
        const Light& light = scene.lights[std::size_t(l)];
        ShadowState s = whole_triangle(t, l);
        // The run's shadow holds the piece's points (one line of the triangle's plane, in the order
        // of the pixels); usable where found with the piece's slack.
        if (s == ShadowState::unknown && placed && (run_first < first || last < run_last)) {
            const Window& w = window(t, l, row, run_first, run_last);
            if (w.slack >= slack) {
                const double s0 = w.shadow.parameter(ends[0]), s1 = w.shadow.parameter(ends[1]);
                s = w.shadow.state(std::min(s0, s1), std::max(s0, s1));
            }
        }
        if (s == ShadowState::unknown && placed) s = shadow_state(*scene.shadow_casters, scene, light, ends, 2, slack, t);
        record(l, s);
    }
    seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

const ShadowProof::Window& ShadowProof::window(std::int32_t t, int light, int row, int first, int last) {
    if (windows_.empty()) windows_.resize(512);
    const std::size_t key = ((std::size_t(row) * 8191 + std::size_t(first)) * 31 + std::size_t(t)) * 8 + std::size_t(light);
    Window& w = windows_[key % windows_.size()];
    if (w.row == row && w.triangle == t && w.light == light && w.first == first && w.last == last) return w;
    const Scene& scene = ctx_.scene;
    const Triangle& tri = scene.triangles[std::size_t(t)];
    w.row = row, w.triangle = t, w.light = light, w.first = first, w.last = last, w.slack = 0, w.shadow.valid = false;
    Vec3d ends[2];
    if (!(plane_point(scene.camera, tri, first, row, ends[0]) && plane_point(scene.camera, tri, last, row, ends[1]))) return w;
    // The ends' clamp shifts bound the pixels' between them, up to rounding in the shaded
    // barycentrics (float32, a few units in their last place), which the floor covers.
    double longest = 0;
    for (int k = 0; k < 3; ++k) longest = std::max(longest, length(widen(tri.corner[(k + 1) % 3]) - widen(tri.corner[k])));
    w.slack = 2 * std::max(clamp_shift(tri, first, row), clamp_shift(tri, last, row)) + 4e-6 * longest;
    segment_shadow(*scene.shadow_casters, scene, scene.lights[std::size_t(light)], ends, w.slack, t, w.shadow, &blocked_sets_);
    return w;
}

ShadowState ShadowProof::whole_triangle(std::int32_t t, int light) {
    const std::size_t lights = std::size_t(ctx_.local.light_count);
    if (whole_triangle_.empty()) whole_triangle_.assign(ctx_.scene.triangles.size() * lights, 0);
    std::uint8_t& known = whole_triangle_[std::size_t(t) * lights + std::size_t(light)];
    if (known == 0) {
        const Triangle& tri = ctx_.scene.triangles[std::size_t(t)];
        const Vec3d corners[3] = {widen(tri.corner[0]), widen(tri.corner[1]), widen(tri.corner[2])};
        // The shading clamps its points into the triangle: no slack beyond the casters' float pad.
        known = std::uint8_t(1 + int(shadow_state(*ctx_.scene.shadow_casters, ctx_.scene,
                                                  ctx_.scene.lights[std::size_t(light)], corners, 3, 0.0, t)));
    }
    return ShadowState(known - 1);
}

const ShadowState* ShadowProof::states() {
    bool all_lit = true;
    for (int l = first_; l < last_; ++l) {
        const ShadowState s = state_[std::size_t(l)];
        all_lit = all_lit && s == ShadowState::lit;
        // A light no piece needed (no shadow, culled) proves nothing to remember.
        if (row_ >= 0 && !known_[std::size_t(l)] && seen_[std::size_t(l)] && s != ShadowState::unknown)
            proved_[std::size_t(l)] = Proved{row_, from_, to_, s};
    }
    return all_lit ? nullptr : state_.data();
}

}  // namespace adaptive
