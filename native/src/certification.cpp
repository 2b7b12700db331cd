#include "certification.h"

#include <algorithm>
#include <cmath>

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

// All unit vectors within an angle r of `axis`, kept as cos r and sin r so that widening a cone
// and comparing two take no arc cosine or cosine (angle-sum identities instead); `all`: every
// direction.
struct Cone {
    Vec3d axis{0, 0, 1};
    double cos_r = -1.0, sin_r = 0.0;
    bool all = true;

    static Cone exact(const Vec3d& axis) { return {axis, 1.0, 0.0, false}; }
};

// cos and sin of the sum of two angles given by theirs; false when the sum reaches pi.
bool add_angles(double ca, double sa, double cb, double sb, double& c, double& s) {
    c = ca * cb - sa * sb, s = sa * cb + ca * sb;
    return s > 0.0 || (s == 0.0 && c > 0.0);
}

// The smallest cone around the mean direction holding every vectors[k] (of lengths lengths[k]),
// widened by `pad`. Below 90 degrees such a cone is convex, so it also holds every positive
// combination of them: every direction the points of the hull produce. Wider, or with a zero
// vector, it says nothing.
Cone cone_of(const Vec3d* vectors, const double* lengths, int n, double pad = angle_slack) {
    Cone cone;
    Vec3d sum;
    Vec3d unit[PatchHull::capacity];
    for (int k = 0; k < n; ++k) {
        const double len = lengths[k];
        if (!(len > 0.0) || !std::isfinite(len)) return cone;
        unit[k] = vectors[k] * (1.0 / len);
        sum = sum + unit[k];
    }
    const double len = length(sum);
    if (!(len > 1e-12) || !(pad < 0.5)) return cone;
    const Vec3d axis = sum * (1.0 / len);
    // The widest vector is the one of least cosine.
    double least = 1.0;
    for (int k = 0; k < n; ++k) least = std::min(least, dot(axis, unit[k]));
    if (!(least > 1e-6)) return cone;  // 90 degrees or wider (cos(pi/2 - 1e-6) > 1e-6)
    const double c = std::min(least, 1.0), s = std::sqrt(std::max(0.0, 1.0 - c * c));
    // A pad below 1e-3 widens by asin(pad) >= pad: the same to 2e-10, without sin and cos.
    const double pad_sin = pad < 1e-3 ? pad : std::sin(pad);
    const double pad_cos = pad < 1e-3 ? std::sqrt(1.0 - pad * pad) : std::cos(pad);
    cone.axis = axis;
    cone.all = !add_angles(c, s, pad_cos, pad_sin, cone.cos_r, cone.sin_r);
    return cone;
}

Cone cone_of(const Vec3d* vectors, int n, double pad = angle_slack) {
    double lengths[PatchHull::capacity];
    for (int k = 0; k < n; ++k) lengths[k] = length(vectors[k]);
    return cone_of(vectors, lengths, n, pad);
}

// The range of the float dot product of a direction of cone a and a direction of cone b: the cosines
// of max(0, theta - ra - rb) and min(pi, theta + ra + rb), theta the angle between the axes.
struct CosRange {
    double lo, hi;
};
CosRange cos_between(const Cone& a, const Cone& b) {
    const CosRange any{-1.0 - cosine_slack, 1.0 + cosine_slack};
    double cr, sr;  // the radii's sum
    if (a.all || b.all || !add_angles(a.cos_r, a.sin_r, b.cos_r, b.sin_r, cr, sr)) return any;
    const double c = std::clamp(dot(a.axis, b.axis), -1.0, 1.0), s = std::sqrt(std::max(0.0, 1.0 - c * c));
    // theta - r lies in (-pi, pi): it is at most 0 where its sine is.
    const double hi = s * cr - c * sr <= 0.0 ? 1.0 : c * cr + s * sr;
    // theta + r lies in [0, 2 pi): past pi where its sine is negative.
    const double lo = s * cr + c * sr < 0.0 ? -1.0 : c * cr - s * sr;
    return {lo - cosine_slack, hi + cosine_slack};
}

// The angle by which a direction from the hull's points to `target` can be off in float32, where
// `error` bounds the float error of the difference vector and `nearest` its length.
double direction_pad(double error, double nearest) {
    return nearest > 0.0 ? angle_slack + error / nearest : pi;
}

// x^e for x in [0, 1], e >= 0: non-decreasing in x, with 0^0 = 1 as in the lighting.
double power(double x, double e) { return x > 0.0 ? std::pow(x, e) : e == 0.0 ? 1.0 : 0.0; }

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
}


double worst_deviation(const ChannelInterval& range, const Vec3& low, const Vec3& high) {
    double worst = 0.0;
    for (int k = 0; k < 3; ++k)
        worst = std::max({worst, range.hi[k] - double(low[k]), double(high[k]) - range.lo[k]});
    return worst;
}

const ChannelInterval& TriangleRanges::range(const FrameContext& ctx, int c, std::int32_t t) {
    const std::int64_t key = std::int64_t(t) * ctx.channels + c;
    Slot& slot = slots_[std::size_t(key) % slot_count];
    if (slot.key != key) {
        PatchHull hull;
        const double corners[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
        for (const double* corner : corners) hull.add(corner);
        slot.key = key;
        slot.range = bound_channel(ctx, c, t, hull);
    }
    return slot.range;
}

float allowed_error(const FrameContext& ctx) {
    return ctx.per_light ? ctx.threshold / float(ctx.channels) : ctx.threshold;
}

ChannelInterval bound_channel(const FrameContext& ctx, int c, std::int32_t t, const PatchHull& hull) {
    const Triangle& tri = ctx.scene.triangles[std::size_t(t)];
    const Material& mat = ctx.material_of(t);
    const Camera& cam = ctx.scene.camera;
    const int n = hull.count;

    Vec3d position[PatchHull::capacity], normal[PatchHull::capacity], view[PatchHull::capacity];
    for (int k = 0; k < n; ++k) {
        const double* b = hull.b[k];
        position[k] = widen(tri.corner[0]) * b[0] + widen(tri.corner[1]) * b[1] + widen(tri.corner[2]) * b[2];
        normal[k] = widen(tri.normal[0]) * b[0] + widen(tri.normal[1]) * b[1] + widen(tri.normal[2]) * b[2];
        view[k] = cam.orthographic ? widen(cam.view_axis) : widen(cam.eye) - position[k];
    }
    const bool placed = hull.valid && n > 0;
    Vec3d centroid;
    for (int k = 0; k < n; ++k) centroid = centroid + position[k] * (1.0 / n);
    double spread = 0.0;
    for (int k = 0; k < n; ++k) spread = std::max(spread, length(position[k] - centroid));
    // The nearest any of the hull's points comes to p (the hull lies in the ball around its centroid).
    auto nearest = [&](const Vec3d& p) { return std::max(0.0, length(p - centroid) - spread); };
    const double scale = std::max({max_abs_coordinate(widen(tri.corner[0])), max_abs_coordinate(widen(tri.corner[1])),
                                   max_abs_coordinate(widen(tri.corner[2]))});
    const double position_error = position_slack * scale;
    Cone N, V;
    if (placed) {
        N = cone_of(normal, n);
        const double eye_error = position_error + position_slack * max_abs_coordinate(widen(cam.eye));
        V = cone_of(view, n, cam.orthographic ? angle_slack : direction_pad(eye_error, nearest(widen(cam.eye))));
    }
    // M reflects V about N: turning N by a turns M by at most 2a, turning V turns M as much.
    Cone M;
    if (!N.all && !V.all && N.cos_r > 0.0) {  // 2 r_N < pi
        M.axis = N.axis * (2.0 * dot(N.axis, V.axis)) - V.axis;
        const double c2 = 2.0 * N.cos_r * N.cos_r - 1.0, s2 = 2.0 * N.sin_r * N.cos_r;
        M.all = !add_angles(c2, s2, V.cos_r, V.sin_r, M.cos_r, M.sin_r);
    }
    double sum_lo[3] = {0, 0, 0}, sum_hi[3] = {0, 0, 0};
    const int first = ctx.per_light ? c : 0;
    const int last = ctx.per_light ? c + 1 : ctx.local.light_count;
    for (int l = first; l < last; ++l) {
        const std::uint8_t mask = ctx.local.mask(std::size_t(t), l);
        if (mask == 0) continue;
        const Light& light = ctx.scene.lights[std::size_t(l)];
        Cone L;
        double att_lo = 1.0, att_hi = 1.0;
        if (light.type == LightType::sun) {
            L = Cone::exact(widen(light.to_light));
        } else {
            const Vec3d origin = widen(light.position);
            Vec3d to_light[PatchHull::capacity];
            double distance[PatchHull::capacity];
            double d_max = 0.0;
            for (int k = 0; k < n; ++k) {
                to_light[k] = origin - position[k];
                distance[k] = length(to_light[k]);
                d_max = std::max(d_max, distance[k]);
            }
            const double error = position_error + position_slack * max_abs_coordinate(origin);
            const double d_min = placed ? std::max(0.0, nearest(origin) - error) : 0.0;
            d_max = placed ? d_max + error : 1e300;
            if (placed) L = cone_of(to_light, distance, n, direction_pad(error, d_min));
            auto attenuation = [&](double d) {
                const double denominator = double(light.k0) + double(light.k1) * d + double(light.k2) * d * d;
                return 1.0 / std::max(denominator, 1e-30);
            };
            // The denominator grows with distance (its coefficients are non-negative).
            att_lo = attenuation(d_max) * (1.0 - relative_slack), att_hi = attenuation(d_min) * (1.0 + relative_slack);
        }
        double spot_lo = 1.0, spot_hi = 1.0;
        if (light.has_cone) {
            Cone away = L;  // -L, the direction from the light to the point
            away.axis = L.axis * -1.0;
            const CosRange s = cos_between(away, Cone::exact(widen(light.spot_direction)));
            const double cutoff = light.cos_cutoff, e = light.spot_exponent;
            spot_hi = s.hi >= cutoff ? power(s.hi, e) : 0.0;
            spot_lo = s.lo >= cutoff ? power(s.lo, e) : 0.0;
        }
        const CosRange nl = cos_between(N, L);
        const double diff_lo = std::max(nl.lo, 0.0), diff_hi = std::max(nl.hi, 0.0);
        // The specular term is gated by N.L > 0.
        double spec_lo = 0.0, spec_hi = 0.0;
        if ((mask & component_specular) && nl.hi > 0.0) {
            const CosRange ml = cos_between(M, L);
            spec_hi = power(ml.hi, mat.shininess);
            spec_lo = nl.lo > 0.0 ? power(ml.lo, mat.shininess) : 0.0;
        }
        for (int k = 0; k < 3; ++k) {
            const double ambient = (mask & component_ambient) ? double(mat.ambient[k]) * light.ambient[k] : 0.0;
            const double diffuse = (mask & component_diffuse) ? double(mat.diffuse[k]) * light.diffuse[k] : 0.0;
            const double specular = (mask & component_specular) ? double(mat.specular[k]) * light.specular[k] : 0.0;
            sum_lo[k] += att_lo * spot_lo * (ambient + diffuse * diff_lo + specular * spec_lo);
            sum_hi[k] += att_hi * spot_hi * (ambient + diffuse * diff_hi + specular * spec_hi);
        }
    }
    ChannelInterval range;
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

}  // namespace adaptive
