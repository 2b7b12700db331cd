#include "lighting.h"

#include <immintrin.h>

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

// Four double-lane masks as four float-lane masks.
__attribute__((target("avx2"))) __m128 narrow_mask(__m256d mask) {
    return _mm_castsi128_ps(_mm256_castsi256_si128(
        _mm256_permutevar8x32_epi32(_mm256_castpd_si256(mask), _mm256_setr_epi32(0, 2, 4, 6, 0, 0, 0, 0))));
}

// power_of on four lanes: the same double operations in the same order (no FMA).
__attribute__((target("avx2"), always_inline)) inline __m128 power_of_4(__m128 x, __m128 y) {
    using namespace power_detail;
    const __m256d xd = _mm256_cvtps_pd(x);
    const __m256i bits = _mm256_castpd_si256(xd);
    // The biased exponent (bits >> 52) of each lane, as int32, then as double.
    const __m256i biased = _mm256_srli_epi64(bits, 52);
    const __m128i biased32 = _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(biased, _mm256_setr_epi32(0, 2, 4, 6, 0, 0, 0, 0)));
    __m256d e = _mm256_cvtepi32_pd(_mm_sub_epi32(biased32, _mm_set1_epi32(1023)));
    __m256d m = _mm256_castsi256_pd(_mm256_or_si256(_mm256_and_si256(bits, _mm256_set1_epi64x(0x000FFFFFFFFFFFFFll)),
                                                    _mm256_set1_epi64x(0x3FF0000000000000ll)));
    const __m256d big = _mm256_cmp_pd(m, _mm256_set1_pd(sqrt2), _CMP_GT_OQ);
    m = _mm256_blendv_pd(m, _mm256_mul_pd(m, _mm256_set1_pd(0.5)), big);
    e = _mm256_blendv_pd(e, _mm256_add_pd(e, _mm256_set1_pd(1.0)), big);
    const __m256d one = _mm256_set1_pd(1.0);
    const __m256d t = _mm256_div_pd(_mm256_sub_pd(m, one), _mm256_add_pd(m, one));
    const __m256d t2 = _mm256_mul_pd(t, t);
    __m256d series = _mm256_set1_pd(log_series[0]);
    for (int k = 1; k < 7; ++k) series = _mm256_add_pd(_mm256_mul_pd(series, t2), _mm256_set1_pd(log_series[k]));
    const __m256d ln_part = _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(_mm256_set1_pd(2.0), t), series),
                                          _mm256_set1_pd(inverse_ln2));
    __m256d z = _mm256_mul_pd(_mm256_cvtps_pd(y), _mm256_add_pd(e, ln_part));
    const __m256d too_small = _mm256_cmp_pd(z, _mm256_set1_pd(lowest_exponent), _CMP_LT_OQ);
    const __m256d too_big = _mm256_cmp_pd(z, _mm256_set1_pd(highest_exponent), _CMP_GT_OQ);
    // Keep z in range where it is not used, so the integer steps below stay defined.
    z = _mm256_blendv_pd(z, _mm256_setzero_pd(), _mm256_or_pd(too_small, too_big));
    const __m128i truncated = _mm256_cvttpd_epi32(z);
    __m256d n = _mm256_cvtepi32_pd(truncated);
    const __m256d over = _mm256_cmp_pd(n, z, _CMP_GT_OQ);
    n = _mm256_blendv_pd(n, _mm256_sub_pd(n, one), over);
    const __m256d g = _mm256_mul_pd(_mm256_sub_pd(z, n), _mm256_set1_pd(ln2));
    __m256d p = _mm256_set1_pd(exp_series[0]);
    for (int k = 1; k < 13; ++k) p = _mm256_add_pd(_mm256_mul_pd(p, g), _mm256_set1_pd(exp_series[k]));
    const __m128i n32 = _mm256_cvttpd_epi32(n);
    const __m256d scale = _mm256_castsi256_pd(
        _mm256_slli_epi64(_mm256_cvtepi32_epi64(_mm_add_epi32(n32, _mm_set1_epi32(1023))), 52));
    __m128 result = _mm256_cvtpd_ps(_mm256_mul_pd(p, scale));
    result = _mm_blendv_ps(result, _mm_setzero_ps(), _mm_cmplt_ps(result, _mm_set1_ps(FLT_MIN)));
    result = _mm_blendv_ps(result, _mm_setzero_ps(), narrow_mask(too_small));
    result = _mm_blendv_ps(result, _mm_set1_ps(std::numeric_limits<float>::infinity()), narrow_mask(too_big));
    // y == 0: 1; x <= 0 (or NaN): 0, as power_of.
    result = _mm_blendv_ps(result, _mm_setzero_ps(), _mm_cmp_ps(x, _mm_setzero_ps(), _CMP_NGT_UQ));
    return _mm_blendv_ps(result, _mm_set1_ps(1.f), _mm_cmpeq_ps(y, _mm_setzero_ps()));
}

// power_of on the lanes of `needed` (the others are left 0: their results are never used).
__attribute__((target("avx2"))) __m256 power_of_8(__m256 x, __m256 y, __m256 needed) {
    const int lanes = _mm256_movemask_ps(needed);
    const __m128 lo = lanes & 0x0F ? power_of_4(_mm256_castps256_ps128(x), _mm256_castps256_ps128(y)) : _mm_setzero_ps();
    const __m128 hi = lanes & 0xF0 ? power_of_4(_mm256_extractf128_ps(x, 1), _mm256_extractf128_ps(y, 1))
                                   : _mm_setzero_ps();
    return _mm256_insertf128_ps(_mm256_castps128_ps256(lo), hi, 1);
}

// light_contribution for lights [first, first + 8), lane by lane the same operations.
__attribute__((target("avx2"))) void light_contributions_8(const SurfacePoint& p, const Material& mat,
                                                           const LightLanes& L, int first,
                                                           const std::uint8_t* components, Vec3* out) {
#define load(v) _mm256_loadu_ps((v).data() + first)
#define mask_of(v) _mm256_castsi256_ps(_mm256_loadu_si256(reinterpret_cast<const __m256i*>((v).data() + first)))
    const __m256 zero = _mm256_setzero_ps();
    const __m256 one = _mm256_set1_ps(1.f);
    const __m256 sun = mask_of(L.is_sun), cone = mask_of(L.has_cone);
    // Components per lane: ambient, diffuse and specular bits as lane masks.
    alignas(32) std::int32_t amb[8], dif[8], spe[8];
    for (int k = 0; k < 8; ++k) {
        const std::uint8_t c = first + k < L.count ? components[first + k] : 0;
        amb[k] = (c & component_ambient) ? -1 : 0, dif[k] = (c & component_diffuse) ? -1 : 0;
        spe[k] = (c & component_specular) ? -1 : 0;
    }
    const __m256 use_ambient = _mm256_castsi256_ps(_mm256_load_si256(reinterpret_cast<const __m256i*>(amb)));
    const __m256 use_diffuse = _mm256_castsi256_ps(_mm256_load_si256(reinterpret_cast<const __m256i*>(dif)));
    const __m256 use_specular = _mm256_castsi256_ps(_mm256_load_si256(reinterpret_cast<const __m256i*>(spe)));

    const __m256 dx = _mm256_sub_ps(load(L.px), _mm256_set1_ps(p.position.x));
    const __m256 dy = _mm256_sub_ps(load(L.py), _mm256_set1_ps(p.position.y));
    const __m256 dz = _mm256_sub_ps(load(L.pz), _mm256_set1_ps(p.position.z));
    const __m256 distance = _mm256_sqrt_ps(
        _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy)), _mm256_mul_ps(dz, dz)));
    const __m256 positive = _mm256_cmp_ps(distance, zero, _CMP_GT_OQ);
    const __m256 inverse = _mm256_div_ps(one, distance);
    __m256 lx = _mm256_blendv_ps(_mm256_set1_ps(p.normal.x), _mm256_mul_ps(dx, inverse), positive);
    __m256 ly = _mm256_blendv_ps(_mm256_set1_ps(p.normal.y), _mm256_mul_ps(dy, inverse), positive);
    __m256 lz = _mm256_blendv_ps(_mm256_set1_ps(p.normal.z), _mm256_mul_ps(dz, inverse), positive);
    lx = _mm256_blendv_ps(lx, load(L.tx), sun), ly = _mm256_blendv_ps(ly, load(L.ty), sun);
    lz = _mm256_blendv_ps(lz, load(L.tz), sun);
    const __m256 denominator = _mm256_add_ps(_mm256_add_ps(load(L.k0), _mm256_mul_ps(load(L.k1), distance)),
                                             _mm256_mul_ps(_mm256_mul_ps(load(L.k2), distance), distance));
    const __m256 tiny = _mm256_set1_ps(1e-30f);  // std::max(denominator, tiny), NaN kept as it does
    const __m256 clamped = _mm256_blendv_ps(denominator, tiny, _mm256_cmp_ps(denominator, tiny, _CMP_LT_OQ));
    const __m256 attenuation = _mm256_blendv_ps(_mm256_div_ps(one, clamped), one, sun);

    const __m256 cos_angle = _mm256_xor_ps(_mm256_set1_ps(-0.f), _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(lx, load(L.sx)),
                                                                             _mm256_mul_ps(ly, load(L.sy))),
                                                               _mm256_mul_ps(lz, load(L.sz))));
    const __m256 outside = _mm256_and_ps(cone, _mm256_cmp_ps(cos_angle, load(L.cos_cutoff), _CMP_LT_OQ));
    const __m256 facing = _mm256_blendv_ps(cos_angle, zero, _mm256_cmp_ps(cos_angle, zero, _CMP_LT_OQ));
    const __m256 spot = _mm256_blendv_ps(one, power_of_8(facing, load(L.spot_exponent), _mm256_andnot_ps(outside, cone)),
                                         cone);
    const __m256 factor = _mm256_mul_ps(attenuation, spot);
    const __m256 nothing = _mm256_or_ps(outside, _mm256_cmp_ps(factor, zero, _CMP_EQ_OQ));

    const __m256 n_dot_l = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(_mm256_set1_ps(p.normal.x), lx),
                                                       _mm256_mul_ps(_mm256_set1_ps(p.normal.y), ly)),
                                         _mm256_mul_ps(_mm256_set1_ps(p.normal.z), lz));
    const __m256 lit = _mm256_cmp_ps(n_dot_l, zero, _CMP_GT_OQ);
    const __m256 m_dot_raw = _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(_mm256_set1_ps(p.reflected.x), lx),
                                                         _mm256_mul_ps(_mm256_set1_ps(p.reflected.y), ly)),
                                           _mm256_mul_ps(_mm256_set1_ps(p.reflected.z), lz));
    const __m256 m_dot_l = _mm256_blendv_ps(m_dot_raw, zero, _mm256_cmp_ps(m_dot_raw, zero, _CMP_LT_OQ));
    const __m256 diffuse_on = _mm256_and_ps(lit, use_diffuse), specular_on = _mm256_and_ps(lit, use_specular);
    const __m256 highlight = power_of_8(m_dot_l, _mm256_set1_ps(mat.shininess), _mm256_andnot_ps(nothing, specular_on));

    // One colour channel: the sum in the scalar order (ambient, diffuse, specular), times the factor.
#define channel(ka, kd, ks, la, ld, ls)                                                                             \
    _mm256_andnot_ps(nothing,                                                                                     \
        _mm256_mul_ps(                                                                                            \
            _mm256_add_ps(                                                                                        \
                _mm256_add_ps(_mm256_add_ps(zero, _mm256_and_ps(_mm256_mul_ps(_mm256_set1_ps(ka), load(la)), use_ambient)), \
                              _mm256_and_ps(_mm256_mul_ps(_mm256_set1_ps(kd), _mm256_mul_ps(load(ld), n_dot_l)), diffuse_on)), \
                _mm256_and_ps(_mm256_mul_ps(_mm256_set1_ps(ks), _mm256_mul_ps(load(ls), highlight)), specular_on)), \
            factor))
    alignas(32) float r[8], g[8], b[8];
    _mm256_store_ps(r, channel(mat.ambient.x, mat.diffuse.x, mat.specular.x, L.ar, L.dr, L.sr));
    _mm256_store_ps(g, channel(mat.ambient.y, mat.diffuse.y, mat.specular.y, L.ag, L.dg, L.sg));
    _mm256_store_ps(b, channel(mat.ambient.z, mat.diffuse.z, mat.specular.z, L.ab, L.db, L.sb));
#undef channel
#undef load
#undef mask_of
    for (int k = 0; k < 8 && first + k < L.count; ++k) out[first + k] = components[first + k] ? Vec3{r[k], g[k], b[k]} : Vec3{};
}

}  // namespace

void light_contributions(InstructionSet isa, const SurfacePoint& point, const Material& material,
                         const std::vector<Light>& lights, const LightLanes& lanes, const std::uint8_t* components,
                         Vec3* out) {
    if (isa == InstructionSet::avx2) {
        for (int first = 0; first < lanes.count; first += LightLanes::width)
            light_contributions_8(point, material, lanes, first, components, out);
        return;
    }
    for (std::size_t l = 0; l < lights.size(); ++l)
        out[l] = components[l] ? light_contribution(point, material, lights[l], components[l]) : Vec3{};
}

}  // namespace adaptive
