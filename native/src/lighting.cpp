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

// power_of on eight lanes: the same float operations in the same order (no FMA).
__attribute__((target("avx2"))) __m256 power_of_8(__m256 x, __m256 y) {
    using namespace power_detail;
    const __m256 one = _mm256_set1_ps(1.f);
    const __m256 tiny = _mm256_cmp_ps(x, _mm256_set1_ps(FLT_MIN), _CMP_LT_OQ);
    const __m256 xs = _mm256_blendv_ps(x, _mm256_mul_ps(x, _mm256_set1_ps(subnormal_scale)), tiny);
    const __m256i bits = _mm256_castps_si256(xs);
    __m256 e = _mm256_cvtepi32_ps(_mm256_sub_epi32(_mm256_srli_epi32(bits, 23), _mm256_set1_epi32(127)));
    e = _mm256_blendv_ps(e, _mm256_sub_ps(e, _mm256_set1_ps(23.f)), tiny);
    __m256 m = _mm256_castsi256_ps(
        _mm256_or_si256(_mm256_and_si256(bits, _mm256_set1_epi32(0x007FFFFF)), _mm256_set1_epi32(0x3F800000)));
    const __m256 big = _mm256_cmp_ps(m, _mm256_set1_ps(sqrt2), _CMP_GT_OQ);
    m = _mm256_blendv_ps(m, _mm256_mul_ps(m, _mm256_set1_ps(0.5f)), big);
    e = _mm256_blendv_ps(e, _mm256_add_ps(e, one), big);
    const __m256 t = _mm256_div_ps(_mm256_sub_ps(m, one), _mm256_add_ps(m, one));
    const __m256 t2 = _mm256_mul_ps(t, t);
    __m256 series = _mm256_set1_ps(log_series[0]);
    for (int k = 1; k < 6; ++k) series = _mm256_add_ps(_mm256_mul_ps(series, t2), _mm256_set1_ps(log_series[k]));
    const __m256 ln_part =
        _mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(_mm256_set1_ps(2.f), t), series), _mm256_set1_ps(inverse_ln2));
    __m256 z = _mm256_mul_ps(y, _mm256_add_ps(e, ln_part));
    const __m256 too_small = _mm256_cmp_ps(z, _mm256_set1_ps(lowest_exponent), _CMP_LT_OQ);
    const __m256 too_big = _mm256_cmp_ps(z, _mm256_set1_ps(highest_exponent), _CMP_GE_OQ);
    // Keep z in range where it is not used (and where x <= 0), so the integer steps stay defined.
    z = _mm256_blendv_ps(z, _mm256_setzero_ps(), _mm256_or_ps(_mm256_or_ps(too_small, too_big),
                                                               _mm256_cmp_ps(z, z, _CMP_UNORD_Q)));
    const __m256 n = _mm256_floor_ps(_mm256_add_ps(z, _mm256_set1_ps(0.5f)));
    const __m256 g = _mm256_mul_ps(_mm256_sub_ps(z, n), _mm256_set1_ps(ln2));
    __m256 p = _mm256_set1_ps(exp_series[0]);
    for (int k = 1; k < 9; ++k) p = _mm256_add_ps(_mm256_mul_ps(p, g), _mm256_set1_ps(exp_series[k]));
    const __m256 scale =
        _mm256_castsi256_ps(_mm256_slli_epi32(_mm256_add_epi32(_mm256_cvttps_epi32(n), _mm256_set1_epi32(127)), 23));
    __m256 result = _mm256_mul_ps(p, scale);
    result = _mm256_blendv_ps(result, _mm256_setzero_ps(), _mm256_cmp_ps(result, _mm256_set1_ps(FLT_MIN), _CMP_LT_OQ));
    result = _mm256_blendv_ps(result, _mm256_setzero_ps(), too_small);
    result = _mm256_blendv_ps(result, _mm256_set1_ps(std::numeric_limits<float>::infinity()), too_big);
    // y == 0: 1; x <= 0 (or NaN): 0, as power_of.
    result = _mm256_blendv_ps(result, _mm256_setzero_ps(), _mm256_cmp_ps(x, _mm256_setzero_ps(), _CMP_NGT_UQ));
    return _mm256_blendv_ps(result, one, _mm256_cmp_ps(y, _mm256_setzero_ps(), _CMP_EQ_OQ));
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
    const __m256 spot = _mm256_blendv_ps(one, power_of_8(facing, load(L.spot_exponent)), cone);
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
    const __m256 highlight = power_of_8(m_dot_l, _mm256_set1_ps(mat.shininess));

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
