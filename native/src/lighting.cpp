#include "lighting.h"

// GCC 12's AVX-512 headers warn about their own deliberately undefined registers (GCC bug 105593).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop

#include <algorithm>
#include <cmath>
#include <limits>

#include "power.h"
#include "visibility.h"

namespace adaptive {

SurfacePoint surface_point(const Scene& scene, const Triangle& tri, int column, int row) {
    double b[3];
    pixel_barycentrics(tri, column, row, b);
    // A pixel centre may sit a snapping step outside the triangle: shade a point on it
    // instead of extrapolating, so that local light analysis over the triangle stays exact.
    for (double& v : b) v = std::max(v, 0.0);
    const double sum = b[0] + b[1] + b[2];
    const double inv = sum > 0.0 ? 1.0 / sum : 0.0;
    const float b0 = float(b[0] * inv), b1 = float(b[1] * inv), b2 = float(b[2] * inv);
    SurfacePoint sp;
    sp.position = tri.corner[0] * b0 + tri.corner[1] * b1 + tri.corner[2] * b2;
    const Camera& cam = scene.camera;
    sp.view = cam.orthographic ? cam.view_axis : normalize_or(cam.eye - sp.position, cam.view_axis);
    const Vec3 interpolated = tri.normal[0] * b0 + tri.normal[1] * b1 + tri.normal[2] * b2;
    // Opposing corner normals can cancel: fall back to the face, then to facing the viewer.
    sp.normal = normalize_or(interpolated, normalize_or(tri.face_normal, sp.view));
    sp.reflected = sp.normal * (2.f * dot(sp.normal, sp.view)) - sp.view;
    return sp;
}

Vec3 light_contribution(const SurfacePoint& point, const Material& material, const Light& light,
                        std::uint8_t components) {
    Vec3 to_light;
    float attenuation = 1.f;
    if (light.type == LightType::sun) {
        to_light = light.to_light;
    } else {
        const Vec3 d = light.position - point.position;
        const float distance = length(d);
        to_light = distance > 0.f ? d * (1.f / distance) : point.normal;
        const float denominator = light.k0 + light.k1 * distance + light.k2 * distance * distance;
        attenuation = 1.f / std::max(denominator, 1e-30f);
    }
    float spot = 1.f;
    if (light.has_cone) {
        const float cos_angle = -dot(to_light, light.spot_direction);
        if (cos_angle < light.cos_cutoff) return Vec3{};
        spot = power_of(std::max(cos_angle, 0.f), light.spot_exponent);
    }
    const float factor = attenuation * spot;
    if (factor == 0.f) return Vec3{};

    Vec3 sum;
    if (components & component_ambient) sum += mul(material.ambient, light.ambient);
    const float n_dot_l = dot(point.normal, to_light);
    if (n_dot_l > 0.f) {
        if (components & component_diffuse) sum += mul(material.diffuse, light.diffuse * n_dot_l);
        if (components & component_specular) {
            const float m_dot_l = std::max(dot(point.reflected, to_light), 0.f);
            sum += mul(material.specular, light.specular * power_of(m_dot_l, material.shininess));
        }
    }
    return sum * factor;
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

// The lane types: each operation light_lanes.inc needs, as one instruction of its set. A mask is
// a lane mask: all-ones lanes for AVX2, a mask register for AVX-512.

#define LANES_TARGET __attribute__((target("avx2")))
namespace avx2 {
struct V {
    static constexpr int width = 8;
    using F = __m256;
    using I = __m256i;
    using M = __m256;
    LANES_TARGET static F set(float v) { return _mm256_set1_ps(v); }
    LANES_TARGET static F zero() { return _mm256_setzero_ps(); }
    LANES_TARGET static F load(const float* p) { return _mm256_loadu_ps(p); }
    LANES_TARGET static void store(float* p, F v) { _mm256_store_ps(p, v); }
    LANES_TARGET static M mask_of(const std::int32_t* p) {
        return _mm256_castsi256_ps(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)));
    }
    LANES_TARGET static F add(F a, F b) { return _mm256_add_ps(a, b); }
    LANES_TARGET static F sub(F a, F b) { return _mm256_sub_ps(a, b); }
    LANES_TARGET static F mul(F a, F b) { return _mm256_mul_ps(a, b); }
    LANES_TARGET static F div(F a, F b) { return _mm256_div_ps(a, b); }
    LANES_TARGET static F sqrt(F a) { return _mm256_sqrt_ps(a); }
    LANES_TARGET static F floor(F a) { return _mm256_floor_ps(a); }
    LANES_TARGET static F negate(F a) { return _mm256_xor_ps(_mm256_set1_ps(-0.f), a); }
    LANES_TARGET static M lt(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_LT_OQ); }
    LANES_TARGET static M gt(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_GT_OQ); }
    LANES_TARGET static M ge(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_GE_OQ); }
    LANES_TARGET static M eq(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_EQ_OQ); }
    LANES_TARGET static M not_greater(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_NGT_UQ); }
    LANES_TARGET static M unordered(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_UNORD_Q); }
    LANES_TARGET static M either(M a, M b) { return _mm256_or_ps(a, b); }
    LANES_TARGET static M both(M a, M b) { return _mm256_and_ps(a, b); }
    LANES_TARGET static F select(M m, F if_set, F otherwise) { return _mm256_blendv_ps(otherwise, if_set, m); }
    LANES_TARGET static F keep(F v, M m) { return _mm256_and_ps(v, m); }     // 0 where m is clear
    LANES_TARGET static F drop(F v, M m) { return _mm256_andnot_ps(m, v); }  // 0 where m is set
    LANES_TARGET static I bits(F a) { return _mm256_castps_si256(a); }
    LANES_TARGET static F from_bits(I a) { return _mm256_castsi256_ps(a); }
    LANES_TARGET static I set_i(std::int32_t v) { return _mm256_set1_epi32(v); }
    LANES_TARGET static I add_i(I a, I b) { return _mm256_add_epi32(a, b); }
    LANES_TARGET static I sub_i(I a, I b) { return _mm256_sub_epi32(a, b); }
    LANES_TARGET static I and_i(I a, I b) { return _mm256_and_si256(a, b); }
    LANES_TARGET static I or_i(I a, I b) { return _mm256_or_si256(a, b); }
    LANES_TARGET static I shift_right_23(I a) { return _mm256_srli_epi32(a, 23); }
    LANES_TARGET static I shift_left_23(I a) { return _mm256_slli_epi32(a, 23); }
    LANES_TARGET static F to_float(I a) { return _mm256_cvtepi32_ps(a); }
    LANES_TARGET static I truncate(F a) { return _mm256_cvttps_epi32(a); }
};
#include "light_lanes.inc"
}  // namespace avx2
#undef LANES_TARGET

// AVX-512 intrinsics fill unused operands with deliberately undefined registers (GCC bug 105593).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#define LANES_TARGET __attribute__((target("avx512f")))
namespace avx512 {
struct V {
    static constexpr int width = 16;
    using F = __m512;
    using I = __m512i;
    using M = __mmask16;
    LANES_TARGET static F set(float v) { return _mm512_set1_ps(v); }
    LANES_TARGET static F zero() { return _mm512_setzero_ps(); }
    LANES_TARGET static F load(const float* p) { return _mm512_loadu_ps(p); }
    LANES_TARGET static void store(float* p, F v) { _mm512_store_ps(p, v); }
    LANES_TARGET static M mask_of(const std::int32_t* p) {
        return _mm512_cmpneq_epi32_mask(_mm512_loadu_si512(p), _mm512_setzero_si512());
    }
    LANES_TARGET static F add(F a, F b) { return _mm512_add_ps(a, b); }
    LANES_TARGET static F sub(F a, F b) { return _mm512_sub_ps(a, b); }
    LANES_TARGET static F mul(F a, F b) { return _mm512_mul_ps(a, b); }
    LANES_TARGET static F div(F a, F b) { return _mm512_div_ps(a, b); }
    LANES_TARGET static F sqrt(F a) { return _mm512_sqrt_ps(a); }
    LANES_TARGET static F floor(F a) { return _mm512_roundscale_ps(a, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC); }
    LANES_TARGET static F negate(F a) {
        return _mm512_castsi512_ps(_mm512_xor_si512(_mm512_set1_epi32(std::int32_t(0x80000000u)), _mm512_castps_si512(a)));
    }
    LANES_TARGET static M lt(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_LT_OQ); }
    LANES_TARGET static M gt(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_GT_OQ); }
    LANES_TARGET static M ge(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_GE_OQ); }
    LANES_TARGET static M eq(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_EQ_OQ); }
    LANES_TARGET static M not_greater(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_NGT_UQ); }
    LANES_TARGET static M unordered(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_UNORD_Q); }
    LANES_TARGET static M either(M a, M b) { return M(a | b); }
    LANES_TARGET static M both(M a, M b) { return M(a & b); }
    LANES_TARGET static F select(M m, F if_set, F otherwise) { return _mm512_mask_blend_ps(m, otherwise, if_set); }
    LANES_TARGET static F keep(F v, M m) { return _mm512_maskz_mov_ps(m, v); }
    LANES_TARGET static F drop(F v, M m) { return _mm512_maskz_mov_ps(M(~m), v); }
    LANES_TARGET static I bits(F a) { return _mm512_castps_si512(a); }
    LANES_TARGET static F from_bits(I a) { return _mm512_castsi512_ps(a); }
    LANES_TARGET static I set_i(std::int32_t v) { return _mm512_set1_epi32(v); }
    LANES_TARGET static I add_i(I a, I b) { return _mm512_add_epi32(a, b); }
    LANES_TARGET static I sub_i(I a, I b) { return _mm512_sub_epi32(a, b); }
    LANES_TARGET static I and_i(I a, I b) { return _mm512_and_si512(a, b); }
    LANES_TARGET static I or_i(I a, I b) { return _mm512_or_si512(a, b); }
    LANES_TARGET static I shift_right_23(I a) { return _mm512_srli_epi32(a, 23); }
    LANES_TARGET static I shift_left_23(I a) { return _mm512_slli_epi32(a, 23); }
    LANES_TARGET static F to_float(I a) { return _mm512_cvtepi32_ps(a); }
    LANES_TARGET static I truncate(F a) { return _mm512_cvttps_epi32(a); }
    // Two points' lanes: 8 floats (or lane masks) in both halves, and one value a half.
    LANES_TARGET static F twice(const float* p) {
        return _mm512_castpd_ps(_mm512_broadcast_f64x4(_mm256_castps_pd(_mm256_loadu_ps(p))));
    }
    LANES_TARGET static M mask_twice(const std::int32_t* p) {
        const __m512i v = _mm512_broadcast_i64x4(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)));
        return _mm512_cmpneq_epi32_mask(v, _mm512_setzero_si512());
    }
    LANES_TARGET static F halves(float low, float high) {
        return _mm512_mask_blend_ps(M(0xFF00), _mm512_set1_ps(low), _mm512_set1_ps(high));
    }
};
#include "light_lanes.inc"

// Lights [0, 8) at two points at once: lanes 0-7 for point a, 8-15 for point b (at most 8 lights).
LANES_TARGET inline void light_contributions_pair(const SurfacePoint& pa, const Material& ma, const std::uint8_t* ca,
                                                  const SurfacePoint& pb, const Material& mb, const std::uint8_t* cb,
                                                  const LightLanes& L, Vec3* out_a, Vec3* out_b) {
    LaneInputs in;
#define X(lane, array) in.lane = V::twice(L.array.data());
    LIGHT_LANES(X)
#undef X
#define X(lane, value)                                       \
    {                                                        \
        float low, high;                                     \
        {                                                    \
            [[maybe_unused]] const SurfacePoint& p = pa;     \
            [[maybe_unused]] const Material& m = ma;         \
            low = value;                                     \
        }                                                    \
        {                                                    \
            [[maybe_unused]] const SurfacePoint& p = pb;     \
            [[maybe_unused]] const Material& m = mb;         \
            high = value;                                    \
        }                                                    \
        in.lane = V::halves(low, high);                      \
    }
    POINT_LANES(X)
#undef X
    in.sun = V::mask_twice(L.is_sun.data()), in.cone = V::mask_twice(L.has_cone.data());
    const std::uint8_t* const components[2] = {ca, cb};
    Vec3* const out[2] = {out_a, out_b};
    load_components(components, 2, 0, L.count, in);
    contributions_into(in, components, 2, 0, L.count, out);
}
}  // namespace avx512
#pragma GCC diagnostic pop
#undef LANES_TARGET

}  // namespace

void light_contributions(InstructionSet isa, const SurfacePoint& point, const Material& material,
                         const std::vector<Light>& lights, const LightLanes& lanes, const std::uint8_t* components,
                         Vec3* out) {
    if (isa == InstructionSet::avx512 || isa == InstructionSet::avx2) {
        int first = 0;
        // Sixteen lights a step with AVX-512 while more than eight are left; the rest eight at a time.
        if (isa == InstructionSet::avx512)
            for (; lanes.count - first > avx2::V::width; first += avx512::V::width)
                avx512::light_contributions_lanes(point, material, lanes, first, components, out);
        for (; first < lanes.count; first += avx2::V::width)
            avx2::light_contributions_lanes(point, material, lanes, first, components, out);
        return;
    }
    for (std::size_t l = 0; l < lights.size(); ++l)
        out[l] = components[l] ? light_contribution(point, material, lights[l], components[l]) : Vec3{};
}

void light_contributions_pair(InstructionSet isa, const SurfacePoint& point_a, const Material& material_a,
                              const std::uint8_t* components_a, const SurfacePoint& point_b, const Material& material_b,
                              const std::uint8_t* components_b, const std::vector<Light>& lights, const LightLanes& lanes,
                              Vec3* out_a, Vec3* out_b) {
    if (isa == InstructionSet::avx512 && lanes.count <= avx512::V::width / 2) {
        avx512::light_contributions_pair(point_a, material_a, components_a, point_b, material_b, components_b, lanes,
                                         out_a, out_b);
        return;
    }
    light_contributions(isa, point_a, material_a, lights, lanes, components_a, out_a);
    light_contributions(isa, point_b, material_b, lights, lanes, components_b, out_b);
}

}  // namespace adaptive
