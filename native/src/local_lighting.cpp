#include "local_lighting.h"

#include <algorithm>
#include <cmath>

#include "parallel.h"

namespace adaptive {

namespace {

// Geometry in double (Vec3d): the culls are conservative by small margins, and float rounding
// in the tests themselves must not eat those margins.
bool unit(Vec3d v, Vec3d& out) {
    const double n = length(v);
    if (!(n > 0.0) || !std::isfinite(n)) return false;
    out = v * (1.0 / n);
    return true;
}

// Angular and relative safety margins that keep exact culls exact under float evaluation.
constexpr double angle_margin = 1e-3;
constexpr double plane_margin = 1e-4;

const Angle margin_angle = Angle::radians(angle_margin);

// The circular cone around the normalised mean of unit directions that holds them all. Below
// a right angle such a cone is convex, so it also holds every positive combination of them.
struct Cone {
    Vec3d axis;
    Angle half;
    bool valid = false;
};
Cone bounding_cone(const Vec3d* dirs, int n) {
    Cone c;
    Vec3d sum;
    for (int i = 0; i < n; ++i) sum = sum + dirs[i];
    if (!unit(sum, c.axis)) return c;
    // The widest direction is the one of least cosine.
    double least = 1.0;
    for (int i = 0; i < n; ++i) least = std::min(least, dot(dirs[i], c.axis));
    c.half = Angle::from_cos(least);
    // Narrower than a right angle less the margin: cos(pi/2 - margin) = sin(margin).
    c.valid = c.half.c > margin_angle.s;
    return c;
}

// Per (light, material): the largest per-channel sum of the light's colour products, a bound on
// the light's whole unattenuated contribution, and its specular part alone.
struct LightBound {
    double whole = 0.0;
    double specular = 0.0;
};

double max_channel(const Vec3& v) { return std::max({double(v.x), double(v.y), double(v.z)}); }

// Distance beyond which att * whole < tolerance: the positive root of
// k2 R^2 + k1 R + k0 = whole / tolerance (paper 2.2.3). Negative: culled at any distance;
// infinite: never.
double influence_radius(const Light& light, double whole, double tolerance) {
    if (!(tolerance > 0.0)) return INFINITY;
    const double target = whole / tolerance;
    const double k0 = light.k0, k1 = light.k1, k2 = light.k2;
    if (k0 > target) return -1.0;
    if (k2 > 0.0) return (-k1 + std::sqrt(k1 * k1 + 4.0 * k2 * (target - k0))) / (2.0 * k2);
    if (k1 > 0.0) return (target - k0) / k1;
    return INFINITY;
}

struct TriangleFrame {
    Vec3d centroid;
    double radius = 0.0;
    Vec3d corner[3];
    Vec3d normal[3];  // unit corner normals
    bool normals_valid = false;
    Cone normals, views;
    // The eye vector mirrored about the mean normal, and how far the true mirrored vector M(p) may
    // stray from it over the triangle; reflection_valid false: no useful bound.
    Vec3d mirrored_view;
    Angle mirrored_spread;
    bool reflection_valid = false;
};

TriangleFrame frame_of(const Triangle& tri, const Camera& cam) {
    TriangleFrame f;
    for (int k = 0; k < 3; ++k) f.corner[k] = widen(tri.corner[k]);
    f.centroid = (f.corner[0] + f.corner[1] + f.corner[2]) * (1.0 / 3.0);
    for (int k = 0; k < 3; ++k) f.radius = std::max(f.radius, length(f.corner[k] - f.centroid));
    f.radius *= 1.0 + 1e-6;
    f.normals_valid = true;
    for (int k = 0; k < 3; ++k) f.normals_valid &= unit(widen(tri.normal[k]), f.normal[k]);
    if (f.normals_valid) f.normals = bounding_cone(f.normal, 3);
    if (cam.orthographic) {
        f.views.valid = unit(widen(cam.view_axis), f.views.axis);
    } else {
        // eye - P(p) is a positive combination of eye - P_k, so the view vectors stay in their cone.
        Vec3d v[3];
        bool ok = true;
        for (int k = 0; k < 3; ++k) ok &= unit(widen(cam.eye) - f.corner[k], v[k]);
        if (ok) f.views = bounding_cone(v, 3);
    }
    if (f.normals_valid && f.normals.valid && f.views.valid) {
        // M = R_N(V): reflecting about a normal within a of the mean moves M by at most 2a.
        const Vec3d n = f.normals.axis, v = f.views.axis;
        // A spread reaching pi bounds nothing.
        f.reflection_valid = unit(n * (2.0 * dot(n, v)) - v, f.mirrored_view) &&
                             add_angles(f.views.half, f.normals.half.twice(), f.mirrored_spread);
    }
    return f;
}

// Light behind the plane of every corner normal, placed at every corner: then N.L <= 0 at every
// point of the triangle, since N(p).(light - P(p)) is a positive combination of those nine terms.
bool behind_every_corner_plane(const TriangleFrame& f, const Light& light) {
    if (!f.normals_valid) return false;
    for (int k = 0; k < 3; ++k) {
        if (light.type == LightType::sun) {
            if (!(dot(f.normal[k], widen(light.to_light)) < -plane_margin)) return false;
            continue;
        }
        for (int j = 0; j < 3; ++j) {
            // N.L < -margin |L|, squared to spare the square root: N.L < 0 and (N.L)^2 > margin^2 L.L.
            const Vec3d to_light = widen(light.position) - f.corner[j];
            const double along = dot(f.normal[k], to_light);
            if (!(along < 0.0 && along * along > plane_margin * plane_margin * dot(to_light, to_light))) return false;
        }
    }
    return true;
}

// A point or spot light seen from the triangle's bounding sphere, worked out once for all the
// tests of one triangle and light.
struct LightSight {
    double distance = 0.0;  // from the sphere's centre
    bool clear = false;     // the light lies outside the sphere: then direction and spread hold
    Vec3d direction;        // unit, from the centre towards the light
    Angle spread;           // the sphere's angular radius seen from the light
};

LightSight sight_of(const TriangleFrame& f, const Light& light) {
    LightSight s;
    const Vec3d c = widen(light.position) - f.centroid;
    s.distance = length(c);
    s.clear = s.distance > f.radius;
    if (s.clear) {
        unit(c, s.direction);
        s.spread = Angle::from_sin(f.radius / s.distance);
    }
    return s;
}

// The triangle's bounding sphere lies wholly outside the spot cone: the angle from the spot's axis
// less the sphere's spread exceeds `cutoff` (the cone's half-angle plus the margin; false: none).
bool outside_spot_cone(const LightSight& sight, const Light& light, const Angle& cutoff, bool cutoff_valid) {
    if (!light.has_cone || !sight.clear || !cutoff_valid) return false;
    Angle limit;
    return add_angles(cutoff, sight.spread, limit) && exceeds(Angle::between(-sight.direction, widen(light.spot_direction)), limit);
}

// A lower bound on the angle between the reflected eye vector M(p) and the light vector L(p) over
// the whole triangle: the angle between their central directions less `spread`.
struct ReflectionGap {
    bool bounded = false;  // false: no useful bound (the angle may be 0)
    Angle between;
    Angle spread;

    // The bound is at most 0: M and L may meet.
    bool may_meet() const { return !bounded || !exceeds(between, spread); }
    // The bound exceeds `cutoff`.
    bool beyond(const Angle& cutoff) const {
        Angle limit;
        return bounded && add_angles(spread, cutoff, limit) && exceeds(between, limit);
    }
};

ReflectionGap reflection_gap(const TriangleFrame& f, const Light& light, const LightSight& sight) {
    ReflectionGap g;
    if (!f.reflection_valid) return g;
    if (light.type == LightType::sun) {
        g.bounded = true, g.between = Angle::between(f.mirrored_view, widen(light.to_light)), g.spread = f.mirrored_spread;
        return g;
    }
    if (!sight.clear) return g;
    g.bounded = add_angles(f.mirrored_spread, sight.spread, g.spread);
    g.between = Angle::between(f.mirrored_view, sight.direction);
    return g;
}

// The angle between M and L beyond which (M.L)^s * bound < tolerance, plus the margin. It shrinks
// as the bound does. False: it reaches pi.
bool specular_cutoff(double shininess, double specular_bound, double tolerance, Angle& cutoff) {
    const double ratio = tolerance / specular_bound;
    const Angle bare = ratio >= 1.0 ? Angle{} : Angle::from_cos(std::pow(ratio, 1.0 / shininess));
    return add_angles(bare, margin_angle, cutoff);
}

// Every M(p) and L(p) stay more than the specular cut-off angle apart, so that
// (M.L)^s * bound < tolerance everywhere on the triangle. `unattenuated`: the cut-off (with the
// margin) for the light's unattenuated bound, which holds for any attenuation of at most 1.
bool outside_specular_cone(const ReflectionGap& gap, double shininess, double specular_bound, double attenuation_bound,
                           const Angle& unattenuated, bool unattenuated_valid, double tolerance) {
    if (shininess <= 0.0 || !gap.bounded) return false;  // (M.L)^0 = 1 everywhere
    if (attenuation_bound <= 1.0 && unattenuated_valid && gap.beyond(unattenuated)) return true;
    Angle cutoff;
    return specular_cutoff(shininess, specular_bound, tolerance, cutoff) && gap.beyond(cutoff);
}

}  // namespace

LocalLighting analyse_local_lighting(const Scene& scene, const Settings& settings, const std::vector<std::int32_t>& visible,
                                     int threads) {
    LocalLighting ll;
    ll.light_count = int(scene.lights.size());
    const std::size_t triangle_count = scene.triangles.size();
    const int light_count = ll.light_count;
    ll.masks.assign(triangle_count * light_count, component_all);
    ll.all_components.assign(triangle_count, 1);
    if (settings.highlight_guard) ll.highlight_possible.assign(triangle_count, 0);
    if ((!settings.local_lighting && !settings.highlight_guard) || light_count == 0 || visible.empty()) return ll;
    const bool cull = settings.local_lighting;

    const double tolerance = settings.cull_tolerance;
    const std::size_t material_count = scene.materials.size();
    std::vector<LightBound> bounds(material_count * light_count);
    std::vector<double> radius(material_count * light_count);
    std::vector<std::uint8_t> nonzero(material_count * light_count);
    // Cut-off angles with the margin added (valid: below pi): the specular one for an unattenuated
    // light, and a spot cone's half-angle.
    std::vector<Angle> unattenuated_cutoff(material_count * light_count);
    std::vector<std::uint8_t> unattenuated_valid(material_count * light_count, 0);
    std::vector<Angle> cone_cutoff(static_cast<std::size_t>(light_count));
    std::vector<std::uint8_t> cone_cutoff_valid(std::size_t(light_count), 0);
    for (int l = 0; l < light_count; ++l)
        cone_cutoff_valid[std::size_t(l)] = add_angles(Angle::from_cos(double(scene.lights[std::size_t(l)].cos_cutoff)), margin_angle,
                                                cone_cutoff[std::size_t(l)]);
    for (std::size_t m = 0; m < material_count; ++m)
        for (int l = 0; l < light_count; ++l) {
            const Material& mat = scene.materials[m];
            const Light& light = scene.lights[l];
            const Vec3 a = mul(mat.ambient, light.ambient), d = mul(mat.diffuse, light.diffuse),
                       s = mul(mat.specular, light.specular);
            LightBound& b = bounds[m * light_count + l];
            b.whole = max_channel(a + d + s);
            b.specular = max_channel(s);
            radius[m * light_count + l] =
                light.type == LightType::sun ? INFINITY : influence_radius(light, b.whole, tolerance);
            if (mat.shininess > 0.f && b.specular > 0.0)
                unattenuated_valid[m * light_count + l] =
                    specular_cutoff(mat.shininess, b.specular, tolerance, unattenuated_cutoff[m * light_count + l]);
            nonzero[m * light_count + l] = std::uint8_t((max_channel(a) > 0 ? component_ambient : 0) |
                                                        (max_channel(d) > 0 ? component_diffuse : 0) |
                                                        (max_channel(s) > 0 ? component_specular : 0));
        }

    const int workers = std::max(1, std::min(threads, chunk_count(visible.size())));
    std::vector<CullCounts> counts(workers);
    parallel_for_chunks(visible.size(), workers, [&](int, std::size_t begin, std::size_t end, int worker) {
        // Counted here and added to the worker's counts after the chunk: adjacent workers' counts
        // share a cache line, which increments from both cores would pass back and forth.
        CullCounts cc;
        for (std::size_t v = begin; v < end; ++v) {
            const std::size_t t = std::size_t(visible[v]);
            const Triangle& tri = scene.triangles[t];
            const TriangleFrame f = frame_of(tri, scene.camera);
            const std::size_t m = std::size_t(tri.material);
            for (int l = 0; l < light_count; ++l) {
                const Light& light = scene.lights[l];
                const std::size_t ml = m * light_count + l;
                const LightSight sight = light.type == LightType::sun ? LightSight{} : sight_of(f, light);
                const bool outside_cone =
                    outside_spot_cone(sight, light, cone_cutoff[std::size_t(l)], cone_cutoff_valid[std::size_t(l)]);
                if (!cull) {
                    // The highlight guard alone: may the centre of this light's highlight lie on it?
                    if (nonzero[ml] & component_specular && !outside_cone && reflection_gap(f, light, sight).may_meet())
                        ll.highlight_possible[t] = 1;
                    continue;
                }
                std::uint8_t mask = nonzero[ml];
                if (mask != component_all) ++cc.zero_coefficient;
                if (mask != 0 && outside_cone) {
                    mask = 0;
                    ++cc.outside_spot_cone;
                }
                double nearest = 0.0;
                if (light.type != LightType::sun) nearest = std::max(0.0, sight.distance - f.radius);
                if (mask != 0 && light.type != LightType::sun && nearest > radius[ml]) {
                    mask = 0;
                    ++cc.attenuation;
                }
                if ((mask & (component_diffuse | component_specular)) && behind_every_corner_plane(f, light)) {
                    mask &= std::uint8_t(~(component_diffuse | component_specular));
                    ++cc.behind_surface;
                }
                if (mask & component_specular) {
                    double attenuation_bound = 1.0;
                    if (light.type != LightType::sun)
                        attenuation_bound = 1.0 / std::max(light.k0 + light.k1 * nearest + light.k2 * nearest * nearest, 1e-30);
                    const double specular_bound = bounds[ml].specular * attenuation_bound;
                    const ReflectionGap gap = reflection_gap(f, light, sight);
                    if (outside_specular_cone(gap, scene.materials[m].shininess, specular_bound, attenuation_bound,
                                              unattenuated_cutoff[ml], unattenuated_valid[ml], tolerance)) {
                        mask &= std::uint8_t(~component_specular);
                        ++cc.specular_cone;
                    } else if (settings.highlight_guard && gap.may_meet()) {
                        ll.highlight_possible[t] = 1;
                    }
                }
                ll.masks[t * light_count + l] = mask;
                if (mask != nonzero[ml]) ll.all_components[t] = 0;
            }
        }
        counts[worker] += cc;
    });
    for (const CullCounts& cc : counts) ll.culled += cc;
    return ll;
}

}  // namespace adaptive
