#include "lighting.h"

// GCC 12's AVX-512 headers warn about their own deliberately undefined registers (GCC bug 105593).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <limits>

#include "simd/double_lanes.h"
#include "simd/float_lanes.h"
#include "util/power.h"
#include "visibility.h"

namespace adaptive {

namespace {

// The eye vector reflected about the unit normal: the M of the paper's (m.l) specular.
Vec3 reflected_view(const Vec3& normal, const Vec3& view) { return normal * (2.f * dot(normal, view)) - view; }

}  // namespace

SurfacePoint surface_point(const Scene& scene, const Triangle& tri, int column, int row) {
    float b[3];
    shaded_barycentrics(tri, column, row, b);
    const float b0 = b[0], b1 = b[1], b2 = b[2];
    SurfacePoint sp;
    sp.position = tri.corner[0] * b0 + tri.corner[1] * b1 + tri.corner[2] * b2;
    const Camera& cam = scene.camera;
    sp.view = cam.orthographic ? cam.view_axis : normalize_or(cam.eye - sp.position, cam.view_axis);
    const Vec3 interpolated = tri.normal[0] * b0 + tri.normal[1] * b1 + tri.normal[2] * b2;
    // Opposing corner normals can cancel: fall back to the face, then to facing the viewer (only
    // then normalised: this runs once a sample).
    const float len = length(interpolated);
    sp.normal = len > 0.f && std::isfinite(len) ? interpolated * (1.f / len) : normalize_or(tri.face_normal, sp.view);
    sp.reflected = reflected_view(sp.normal, sp.view);
    return sp;
}

namespace {

// Whether a squared distance lies outside float's normal range (then lighting forms it in double).
bool far_or_near(float squared_distance) { return !(squared_distance >= FLT_MIN && squared_distance <= FLT_MAX); }

// positional_attenuation's direction and attenuation, formed in double.

float attenuation_in_double(const SurfacePoint& point, const Light& light, Vec3& to_light) {
    const double dx = double(light.position.x) - point.position.x, dy = double(light.position.y) - point.position.y,
                 dz = double(light.position.z) - point.position.z;
    const double distance = std::sqrt(dx * dx + dy * dy + dz * dz);  // at most about 1e39: no overflow
    to_light = distance > 0.0 ? Vec3{float(dx / distance), float(dy / distance), float(dz / distance)} : point.normal;
    const double denominator = light.k0 + light.k1 * distance + light.k2 * distance * distance;
    return float(1.0 / std::max(denominator, 1e-30));
}

// A point or spot light's direction and attenuation at the point. Where |L - P|^2 leaves float's
// normal range (a light 1.8e19 away, or within 1e-19), both are formed in double instead: in float
// the distance would overflow (and 1 / (k0 + 0 * inf) be NaN) or the direction vanish.
float positional_attenuation(const SurfacePoint& point, const Light& light, Vec3& to_light) {
    const Vec3 d = light.position - point.position;
    const float squared = dot(d, d);
    if (far_or_near(squared)) return attenuation_in_double(point, light, to_light);
    const float distance = std::sqrt(squared);
    to_light = d * (1.f / distance);
    const float denominator = light.k0 + light.k1 * distance + light.k2 * distance * distance;
    return 1.f / std::max(denominator, 1e-30f);
}

// The direction to the light and att * spot at the point; false where that factor is 0.
bool light_factor(const SurfacePoint& point, const Light& light, Vec3& to_light, float& factor) {
    float attenuation = 1.f;
    if (light.type == LightType::sun) {
        to_light = light.to_light;
    } else {
        attenuation = positional_attenuation(point, light, to_light);
    }
    float spot = 1.f;
    if (light.has_cone) {
        const float cos_angle = -dot(to_light, light.spot_direction);
        if (cos_angle < light.cos_cutoff) return false;
        spot = power_of(std::max(cos_angle, 0.f), light.spot_exponent);
    }
    factor = attenuation * spot;
    return factor != 0.f;
}

// One light's terms before att * spot: ka La + kd Ld diff into `lit`, and ks Ls spec returned (zero
// where its component is off or N.L <= 0).
Vec3 light_terms(const SurfacePoint& point, const Material& material, const Light& light, std::uint8_t components,
                 const Vec3& to_light, Vec3& lit) {
    lit = Vec3{};
    if (components & component_ambient) lit += mul(material.ambient, light.ambient);
    const float n_dot_l = dot(point.normal, to_light);
    if (!(n_dot_l > 0.f)) return Vec3{};
    if (components & component_diffuse) lit += mul(material.diffuse, light.diffuse * n_dot_l);
    if (!(components & component_specular)) return Vec3{};
    const float m_dot_l = std::max(dot(point.reflected, to_light), 0.f);
    return mul(material.specular, light.specular * power_of(m_dot_l, material.shininess));
}

}  // namespace

void light_contribution_parts(const SurfacePoint& point, const Material& material, const Light& light,
                              std::uint8_t components, Vec3& ambient_diffuse, Vec3& specular) {
    ambient_diffuse = specular = Vec3{};
    Vec3 to_light, lit;
    float factor = 0.f;
    if (!light_factor(point, light, to_light, factor)) return;
    specular = light_terms(point, material, light, components, to_light, lit) * factor;
    ambient_diffuse = lit * factor;
}

Vec3 light_contribution(const SurfacePoint& point, const Material& material, const Light& light,
                        std::uint8_t components) {
    Vec3 to_light, lit;
    float factor = 0.f;
    if (!light_factor(point, light, to_light, factor)) return Vec3{};
    // lit is never -0 (it starts at +0), so adding a zero specular term keeps its bits.
    const Vec3 specular = light_terms(point, material, light, components, to_light, lit);
    return (lit + specular) * factor;
}

LightLanes::LightLanes(const std::vector<Light>& lights) : count(int(lights.size())) {
    padded = (count + width - 1) / width * width;
    for (auto* v : {&px, &py, &pz, &tx, &ty, &tz, &sx, &sy, &sz, &ar, &ag, &ab, &dr, &dg, &db, &sr, &sg, &sb, &k0, &k1,
                    &k2, &cos_cutoff, &spot_exponent})
        v->assign(std::size_t(padded), 0.f);
    is_sun.assign(std::size_t(padded), 0), has_cone.assign(std::size_t(padded), 0);
    for (int l = 0; l < count; ++l) {
        const Light& L = lights[std::size_t(l)];
        const std::size_t i = std::size_t(l);
        px[i] = L.position.x, py[i] = L.position.y, pz[i] = L.position.z;
        tx[i] = L.to_light.x, ty[i] = L.to_light.y, tz[i] = L.to_light.z;
        sx[i] = L.spot_direction.x, sy[i] = L.spot_direction.y, sz[i] = L.spot_direction.z;
        ar[i] = L.ambient.x, ag[i] = L.ambient.y, ab[i] = L.ambient.z;
        dr[i] = L.diffuse.x, dg[i] = L.diffuse.y, db[i] = L.diffuse.z;
        sr[i] = L.specular.x, sg[i] = L.specular.y, sb[i] = L.specular.z;
        k0[i] = L.k0, k1[i] = L.k1, k2[i] = L.k2, cos_cutoff[i] = L.cos_cutoff, spot_exponent[i] = L.spot_exponent;
        is_sun[i] = L.type == LightType::sun ? -1 : 0, has_cone[i] = L.has_cone ? -1 : 0;
    }
}

namespace {

// light_lanes.inc once per lane type of float_lanes.h.
#define LANES_TARGET __attribute__((target("avx2")))
namespace avx2 {
using V = Avx2FloatLanes;
#include "simd/light_lanes.inc"
}  // namespace avx2

namespace avx2_sixteen {
using V = Avx2PairFloatLanes;
using D = Avx2Lanes;
#define LANES_SAMPLES
#include "simd/light_lanes.inc"
#undef LANES_SAMPLES
}  // namespace avx2_sixteen
#undef LANES_TARGET

// AVX-512 intrinsics fill unused operands with deliberately undefined registers (GCC bug 105593).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#define LANES_TARGET __attribute__((target("avx512f")))
namespace avx512 {
using V = Avx512FloatLanes;
using D = Avx512Lanes;
#define LANES_SAMPLES
#include "simd/light_lanes.inc"
#undef LANES_SAMPLES
}  // namespace avx512
#pragma GCC diagnostic pop
#undef LANES_TARGET

}  // namespace

namespace {

// Lights first + j for each bit j of `far_or_near` (below `count`): lit again by `scalar(light)`, which
// forms their distance in double.
template <typename Scalar>
void relight(int far_or_near, int first, int count, Scalar&& scalar) {
    for (; far_or_near != 0; far_or_near &= far_or_near - 1) {
        const int light = first + __builtin_ctz(unsigned(far_or_near));
        if (light < count) scalar(std::size_t(light));
    }
}

// Calls lanes(first) for lights [0, count), sixteen a step with AVX-512 while more than eight are
// left, the rest eight at a time; `scalar(light)` for the lanes each step flags.
template <typename Avx512, typename Avx2, typename Scalar>
void by_light_lanes(InstructionSet isa, int count, Avx512&& avx512_lanes, Avx2&& avx2_lanes, Scalar&& scalar) {
    int first = 0;
    if (isa == InstructionSet::avx512)
        for (; count - first > avx2::V::width; first += avx512::V::width) relight(avx512_lanes(first), first, count, scalar);
    for (; first < count; first += avx2::V::width) relight(avx2_lanes(first), first, count, scalar);
}

}  // namespace

void light_contributions(InstructionSet isa, const SurfacePoint& point, const Material& material,
                         const std::vector<Light>& lights, const LightLanes& lanes, const std::uint8_t* components,
                         Vec3* out) {
    const auto scalar = [&](std::size_t l) {
        out[l] = components[l] ? light_contribution(point, material, lights[l], components[l]) : Vec3{};
    };
    if (isa == InstructionSet::avx512 || isa == InstructionSet::avx2) {
        by_light_lanes(
            isa, lanes.count,
            [&](int first) { return avx512::light_contributions_lanes(point, material, lanes, first, components, out); },
            [&](int first) { return avx2::light_contributions_lanes(point, material, lanes, first, components, out); },
            scalar);
        return;
    }
    for (std::size_t l = 0; l < lights.size(); ++l) scalar(l);
}

void light_contribution_parts(InstructionSet isa, const SurfacePoint& point, const Material& material,
                              const std::vector<Light>& lights, const LightLanes& lanes, const std::uint8_t* components,
                              Vec3* lit, Vec3* specular) {
    const auto scalar = [&](std::size_t l) {
        lit[l] = specular[l] = Vec3{};
        if (components[l]) light_contribution_parts(point, material, lights[l], components[l], lit[l], specular[l]);
    };
    if (isa == InstructionSet::avx512 || isa == InstructionSet::avx2) {
        by_light_lanes(
            isa, lanes.count,
            [&](int first) {
                return avx512::light_contribution_parts_lanes(point, material, lanes, first, components, lit, specular);
            },
            [&](int first) {
                return avx2::light_contribution_parts_lanes(point, material, lanes, first, components, lit, specular);
            },
            scalar);
        return;
    }
    for (std::size_t l = 0; l < lights.size(); ++l) scalar(l);
}

void light_sample_lanes(InstructionSet isa, const Scene& scene, const LightLanes& lanes, const SampleLanes& samples,
                        LaneShadows* shadows, Vec3* colour, Vec3* specular) {
    if (isa == InstructionSet::avx512) avx512::light_sample_lanes(scene, lanes, samples, shadows, colour, specular);
    else avx2_sixteen::light_sample_lanes(scene, lanes, samples, shadows, colour, specular);
}

}  // namespace adaptive
