#include "local_lighting.h"

#include <algorithm>
#include <cmath>

#include "simd/double_lanes.h"
#include "util/parallel.h"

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

// Angular and relative safety margins that keep exact culls exact under float evaluation (of the
// lighting at a given point; where the point may lie is position_error's).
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

// What the culls know of a triangle: its bounding sphere, corners, unit corner normals and the
// cones of its normals and view vectors (frames_lanes in local_lighting_lanes.inc).
struct TriangleFrame {
    Vec3d centroid;
    double radius = 0.0;  // grown by position_error: it holds every shaded position, not only the triangle
    // How far float32 may move a shaded position off the triangle (shaded_position_slack): the culls
    // judge the points the shading evaluates, which may lie on the other side of a plane or cone edge.
    double position_error = 0.0;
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

// A lower bound on the angle between the reflected eye vector M(p) and the light vector L(p) over
// the whole triangle: the angle between their central directions less `spread`.
struct ReflectionGap {
    bool bounded = false;  // false: no useful bound (the angle may be 0)
    Angle between;
    Angle spread;

    // The bound exceeds `cutoff`.
    bool beyond(const Angle& cutoff) const {
        Angle limit;
        return bounded && add_angles(spread, cutoff, limit) && exceeds(between, limit);
    }
};

// The lights' fields the tests read, one array each, padded to whole blocks (padding: no light).
constexpr int light_block = 8;
struct CullLights {
    std::vector<double> x, y, z, sun, sun_x, sun_y, sun_z, spot_x, spot_y, spot_z, cone, cone_c, cone_s, k0, k1, k2;
};
// Per material and light (material m's lights from m * padded): the influence radius, the specular
// bound, which components are non-zero, the unattenuated specular cut-off.
enum MaterialField {
    field_radius, field_specular_bound, field_ambient, field_diffuse, field_specular, field_unattenuated_c,
    field_unattenuated_s, field_unattenuated_valid, material_fields
};
// One triangle's verdicts for a block of lights (1 or 0 per lane), and what the specular cut-off
// that needs a power is tested with, where needs_cutoff.
struct LaneCulls {
    double ambient[light_block], diffuse[light_block], specular[light_block];
    double off_by_cone[light_block], off_by_distance[light_block], behind[light_block], specular_off[light_block];
    double needs_cutoff[light_block], may_meet[light_block];
    double specular_bound[light_block], between_c[light_block], gap_c[light_block], gap_s[light_block];
};

#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#define LANES_FILE "simd/local_lighting_lanes.inc"
#include "simd/double_lanes_per_set.inc"

// The angle between M and L beyond which (M.L)^s * bound < tolerance, plus the margin. It shrinks
// as the bound does. False: it reaches pi.
bool specular_cutoff(double shininess, double specular_bound, double tolerance, Angle& cutoff) {
    const double ratio = tolerance / specular_bound;
    const Angle bare = ratio >= 1.0 ? Angle{} : Angle::from_cos(scalar::power_lanes(ratio, 1.0 / shininess));
    return add_angles(bare, margin_angle, cutoff);
}

// A block of light_block lights, D::width at a time.
using CullBlock = void (*)(const TriangleFrame&, const CullLights&, const double* const*, bool, int, LaneCulls&);
void cull_block_baseline(const TriangleFrame& f, const CullLights& in, const double* const* material, bool shiny, int first,
                         LaneCulls& out) {
    for (int lane = 0; lane < light_block; lane += ScalarLanes::width) scalar::cull_lanes(f, in, material, shiny, first + lane, out, lane);
}
__attribute__((target("avx2"))) void cull_block_avx2(const TriangleFrame& f, const CullLights& in, const double* const* material,
                                                      bool shiny, int first, LaneCulls& out) {
    for (int lane = 0; lane < light_block; lane += Avx2Lanes::width) avx2::cull_lanes(f, in, material, shiny, first + lane, out, lane);
}
__attribute__((target("avx512f"))) void cull_block_avx512(const TriangleFrame& f, const CullLights& in,
                                                          const double* const* material, bool shiny, int first, LaneCulls& out) {
    avx512::cull_lanes(f, in, material, shiny, first, out, 0);
}

// The frames of a block of up to frame_block triangles, D::width at a time.
constexpr int frame_block = 8;
using FramesOf = void (*)(const Triangle* const*, int, const Camera&, TriangleFrame*);
void frames_baseline(const Triangle* const* triangles, int count, const Camera& cam, TriangleFrame* out) {
    for (int j = 0; j < count; ++j) scalar::frames_lanes(triangles + j, 1, cam, out + j);
}
__attribute__((target("avx2"))) void frames_avx2(const Triangle* const* triangles, int count, const Camera& cam,
                                                  TriangleFrame* out) {
    for (int j = 0; j < count; j += Avx2Lanes::width)
        avx2::frames_lanes(triangles + j, std::min(Avx2Lanes::width, count - j), cam, out + j);
}
__attribute__((target("avx512f"))) void frames_avx512(const Triangle* const* triangles, int count, const Camera& cam,
                                                      TriangleFrame* out) {
    avx512::frames_lanes(triangles, count, cam, out);
}
#pragma GCC diagnostic pop

// Per (material, light), index m * light count + l: what the analysis reads of their product.
struct MaterialLightTables {
    std::vector<LightBound> bounds;
    std::vector<double> radius;
    std::vector<std::uint8_t> nonzero;  // the components whose coefficients are not all 0
    // The specular cut-off angle for an unattenuated light, with the margin added (valid: below pi).
    std::vector<Angle> unattenuated_cutoff;
    std::vector<std::uint8_t> unattenuated_valid;
};

MaterialLightTables material_light_tables(const Scene& scene, double tolerance) {
    const std::size_t material_count = scene.materials.size();
    const int light_count = int(scene.lights.size());
    MaterialLightTables tables;
    std::vector<LightBound>& bounds = tables.bounds;
    std::vector<double>& radius = tables.radius;
    std::vector<std::uint8_t>& nonzero = tables.nonzero;
    std::vector<Angle>& unattenuated_cutoff = tables.unattenuated_cutoff;
    std::vector<std::uint8_t>& unattenuated_valid = tables.unattenuated_valid;
    bounds.resize(material_count * light_count), radius.resize(material_count * light_count);
    nonzero.resize(material_count * light_count), unattenuated_cutoff.resize(material_count * light_count);
    unattenuated_valid.assign(material_count * light_count, 0);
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
    return tables;
}

// The lights' fields in `padded` lanes; a spot cone's half-angle with the margin added (the cone
// is off where that is not below pi).
CullLights cull_lights_of(const Scene& scene, int padded) {
    const int light_count = int(scene.lights.size());
    std::vector<Angle> cone_cutoff(static_cast<std::size_t>(light_count));
    std::vector<std::uint8_t> cone_cutoff_valid(std::size_t(light_count), 0);
    for (int l = 0; l < light_count; ++l)
        cone_cutoff_valid[std::size_t(l)] = add_angles(Angle::from_cos(double(scene.lights[std::size_t(l)].cos_cutoff)), margin_angle,
                                                cone_cutoff[std::size_t(l)]);
    CullLights lanes;
    for (std::vector<double>* field : {&lanes.x, &lanes.y, &lanes.z, &lanes.sun, &lanes.sun_x, &lanes.sun_y, &lanes.sun_z,
                                       &lanes.spot_x, &lanes.spot_y, &lanes.spot_z, &lanes.cone, &lanes.cone_c, &lanes.cone_s,
                                       &lanes.k0, &lanes.k1, &lanes.k2})
        field->assign(std::size_t(padded), 0.0);
    for (int l = 0; l < light_count; ++l) {
        const Light& light = scene.lights[std::size_t(l)];
        const std::size_t i = std::size_t(l);
        lanes.x[i] = light.position.x, lanes.y[i] = light.position.y, lanes.z[i] = light.position.z;
        lanes.sun[i] = light.type == LightType::sun ? 1.0 : 0.0;
        lanes.sun_x[i] = light.to_light.x, lanes.sun_y[i] = light.to_light.y, lanes.sun_z[i] = light.to_light.z;
        lanes.spot_x[i] = light.spot_direction.x, lanes.spot_y[i] = light.spot_direction.y, lanes.spot_z[i] = light.spot_direction.z;
        lanes.cone[i] = light.has_cone && cone_cutoff_valid[i] ? 1.0 : 0.0;
        lanes.cone_c[i] = cone_cutoff[i].c, lanes.cone_s[i] = cone_cutoff[i].s;
        lanes.k0[i] = light.k0, lanes.k1[i] = light.k1, lanes.k2[i] = light.k2;
    }
    return lanes;
}

// The materials' fields per light: field f of material m at (f * material_count + m) * padded.
std::vector<double> material_lanes_of(const MaterialLightTables& tables, std::size_t material_count, int light_count,
                                      int padded) {
    std::vector<double> material_lanes(std::size_t(material_fields) * material_count * std::size_t(padded), 0.0);
    const auto field_of = [&](int field, std::size_t m) {
        return material_lanes.data() + (std::size_t(field) * material_count + m) * std::size_t(padded);
    };
    for (std::size_t m = 0; m < material_count; ++m)
        for (int l = 0; l < light_count; ++l) {
            const std::size_t ml = m * light_count + l;
            field_of(field_radius, m)[l] = tables.radius[ml];
            field_of(field_specular_bound, m)[l] = tables.bounds[ml].specular;
            field_of(field_ambient, m)[l] = tables.nonzero[ml] & component_ambient ? 1.0 : 0.0;
            field_of(field_diffuse, m)[l] = tables.nonzero[ml] & component_diffuse ? 1.0 : 0.0;
            field_of(field_specular, m)[l] = tables.nonzero[ml] & component_specular ? 1.0 : 0.0;
            field_of(field_unattenuated_c, m)[l] = tables.unattenuated_cutoff[ml].c;
            field_of(field_unattenuated_s, m)[l] = tables.unattenuated_cutoff[ml].s;
            field_of(field_unattenuated_valid, m)[l] = tables.unattenuated_valid[ml] ? 1.0 : 0.0;
        }
    return material_lanes;
}

// Light l's verdict on triangle t (lane j of `verdict`; `nonzero` the components its material and
// the light may give) into the triangle's mask, the highlight guard and the counts.
void record_verdict(const LaneCulls& verdict, int j, std::size_t t, int l, std::uint8_t nonzero, double shininess,
                    const Settings& settings, LocalLighting& ll, CullCounts& cc) {
    if (!settings.local_lighting) {
        // The highlight guard alone: may the centre of this light's highlight lie on
        // it? (A light with a specular term is lit, so off by the cone is outside it.)
        if (nonzero & component_specular && !(verdict.off_by_cone[j] > 0.0) && verdict.may_meet[j] > 0.0)
            ll.highlight_possible[t] = 1;
        return;
    }
    if (nonzero != component_all) ++cc.zero_coefficient;
    cc.outside_spot_cone += verdict.off_by_cone[j] > 0.0;
    cc.attenuation += verdict.off_by_distance[j] > 0.0;
    cc.behind_surface += verdict.behind[j] > 0.0;
    bool specular = verdict.specular[j] > 0.0, specular_off = verdict.specular_off[j] > 0.0;
    if (verdict.needs_cutoff[j] > 0.0) {
        // The cut-off for this triangle's own attenuation bound takes a power: per light.
        ReflectionGap gap;
        // (Of the angle between M and L only its cosine is compared.)
        gap.bounded = true, gap.between = Angle{verdict.between_c[j], 0.0};
        gap.spread = Angle{verdict.gap_c[j], verdict.gap_s[j]};
        Angle cutoff;
        specular_off = specular_cutoff(shininess, verdict.specular_bound[j], settings.cull_tolerance, cutoff) && gap.beyond(cutoff);
        specular = !specular_off;
    }
    if (specular_off) ++cc.specular_cone;
    else if (settings.highlight_guard && specular && verdict.may_meet[j] > 0.0) ll.highlight_possible[t] = 1;
    const std::uint8_t mask = std::uint8_t((verdict.ambient[j] > 0.0 ? component_ambient : 0) |
                                           (verdict.diffuse[j] > 0.0 ? component_diffuse : 0) |
                                           (specular ? component_specular : 0));
    ll.masks[t * std::size_t(ll.light_count) + l] = mask;
    if (mask != nonzero) ll.all_components[t] = 0;
}

}  // namespace

LocalLighting analyse_local_lighting(const Scene& scene, const Settings& settings, const std::vector<std::int32_t>& visible,
                                     int threads, InstructionSet isa) {
    LocalLighting ll;
    ll.light_count = int(scene.lights.size());
    const std::size_t triangle_count = scene.triangles.size();
    const int light_count = ll.light_count;
    // Every mask starts all on (a triangle not shown is never lit), filled on every thread for a
    // large mesh (a million triangles' are megabytes of fresh pages); the shown triangles' entries
    // are written again below.
    ll.masks = Buffer<std::uint8_t>(triangle_count * std::size_t(light_count), scene.memory);
    ll.all_components = Buffer<std::uint8_t>(triangle_count, scene.memory);
    const int fill_threads = threads_for_light_pass(triangle_count, threads);
    parallel_for_chunks(triangle_count, fill_threads, [&](int, std::size_t begin, std::size_t end, int) {
        std::uint8_t* masks = ll.masks.data();
        std::fill(masks + begin * light_count, masks + end * light_count, std::uint8_t(component_all));
        std::fill(ll.all_components.data() + begin, ll.all_components.data() + end, std::uint8_t(1));
    });
    if (settings.highlight_guard) ll.highlight_possible.assign(triangle_count, 0);
    if ((!settings.local_lighting && !settings.highlight_guard) || light_count == 0 || visible.empty()) return ll;

    const std::size_t material_count = scene.materials.size();
    const MaterialLightTables tables = material_light_tables(scene, settings.cull_tolerance);
    const std::vector<std::uint8_t>& nonzero = tables.nonzero;
    // The lights' and the materials' fields, lane by lane (padding lanes: no light, no component).
    const int padded = (light_count + light_block - 1) / light_block * light_block;
    const CullLights lanes = cull_lights_of(scene, padded);
    const std::vector<double> material_lanes = material_lanes_of(tables, material_count, light_count, padded);
    const auto field_of = [&](int field, std::size_t m) {
        return material_lanes.data() + (std::size_t(field) * material_count + m) * std::size_t(padded);
    };
    const CullBlock cull_block = for_instruction_set<CullBlock>(isa, cull_block_baseline, cull_block_avx2, cull_block_avx512);
    const FramesOf frames_of = for_instruction_set<FramesOf>(isa, frames_baseline, frames_avx2, frames_avx512);

    const int workers = std::max(1, std::min(threads, chunk_count(visible.size())));
    std::vector<CullCounts> counts(workers);
    parallel_for_chunks(visible.size(), workers, [&](int, std::size_t begin, std::size_t end, int worker) {
        // Counted here and added to the worker's counts after the chunk: adjacent workers' counts
        // share a cache line, which increments from both cores would pass back and forth.
        CullCounts cc;
        LaneCulls verdict;
        TriangleFrame frames[frame_block];
        const Triangle* block_triangles[frame_block];
        for (std::size_t v = begin; v < end; ++v) {
            const std::size_t in_block = (v - begin) % frame_block;
            if (in_block == 0) {
                // The shown triangles are sparse in a large mesh: the next block's corners and
                // normals (their first two cache lines) are fetched while this one is worked on.
                const int count = int(std::min<std::size_t>(frame_block, end - v));
                for (std::size_t u = v + frame_block; u < std::min(end, v + 2 * frame_block); ++u)
                    prefetch_triangle(scene.triangles.begin(), visible[u], 0, 2);
                for (int j = 0; j < count; ++j) block_triangles[j] = &scene.triangles[std::size_t(visible[v + std::size_t(j)])];
                frames_of(block_triangles, count, scene.camera, frames);
            }
            const std::size_t t = std::size_t(visible[v]);
            const Triangle& tri = scene.triangles[t];
            const TriangleFrame& f = frames[in_block];
            const std::size_t m = std::size_t(tri.material);
            const double shininess = scene.materials[m].shininess;
            const double* fields[material_fields];
            for (int field = 0; field < material_fields; ++field) fields[field] = field_of(field, m);
            for (int block = 0; block < light_count; block += light_block) {
                cull_block(f, lanes, fields, shininess > 0.0, block, verdict);
                for (int j = 0; j < std::min(light_block, light_count - block); ++j)
                    record_verdict(verdict, j, t, block + j, nonzero[m * light_count + block + j], shininess, settings, ll, cc);
            }
        }
        counts[worker] += cc;
    });
    for (const CullCounts& cc : counts) ll.culled += cc;
    return ll;
}

}  // namespace adaptive
