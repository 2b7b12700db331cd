#include "texturing.h"

#include <algorithm>
#include <cmath>

// GCC 12's AVX-512 headers warn about their own deliberately undefined registers (GCC bug 105593).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop

#include "scene.h"
#include "simd/double_lanes.h"
#include "visibility.h"

namespace adaptive {

namespace {

// The sRGB EOTF (IEC 61966-2-1), in double, rounded once.
float decode_srgb(int code) {
    const double c = code / 255.0;
    return float(c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4));
}

// std::floor without a libm call on baseline x86-64 (no SSE4.1 rounding): the same value. From 2^52
// on, every double is an integer.
double floor_of(double x) {
    if (!(std::fabs(x) < 4503599627370496.0)) return x;
    const double t = double(std::int64_t(x));
    return t > x ? t - 1.0 : t;
}

// Index k of n under the extension; -1 where clip leaves no texel.
int extended(int k, int n, TextureExtension extension) {
    if (k >= 0 && k < n) return k;
    switch (extension) {
    case TextureExtension::repeat: return k == -1 ? n - 1 : k == n ? 0 : ((k % n) + n) % n;  // wrapped: one off
    case TextureExtension::extend: return k < 0 ? 0 : n - 1;
    case TextureExtension::clip: break;
    }
    return -1;
}

}  // namespace

Textures::Textures(std::vector<TextureDesc> textures) : list(std::move(textures)) {
    for (int code = 0; code < 256; ++code) srgb_to_linear[code] = decode_srgb(code);
    rgba.resize(list.size());
    for (std::size_t k = 0; k < list.size(); ++k) {
        const TextureDesc& tex = list[k];
        const std::size_t texels = std::size_t(tex.width) * std::size_t(tex.height), channels = std::size_t(tex.channels);
        if (channels < 3 || std::int64_t(texels) > rgba_texels) continue;
        std::vector<float>& out = rgba[k];
        out.assign(4 * texels, 0.f);
        for (std::size_t i = 0; i < texels; ++i)
            for (std::size_t c = 0; c < 3; ++c)
                out[4 * i + c] = tex.bytes != nullptr ? srgb_to_linear[tex.bytes[i * channels + c]] : tex.floats[i * channels + c];
    }
}

namespace {

// A texture's texels as one filter loop reads them: bytes through the sRGB table, or floats.
template <bool Bytes>
struct TexelSource {
    const std::uint8_t* bytes;
    const float* floats;
    const float* decode;
    std::size_t width, channels;
    Vec3 at(int row, int column) const {
        const std::size_t i = (std::size_t(row) * width + std::size_t(column)) * channels;
        if constexpr (Bytes) return {decode[bytes[i]], decode[bytes[i + 1]], decode[bytes[i + 2]]};
        return {floats[i], floats[i + 1], floats[i + 2]};
    }
};

// std::floor of a value within int's range, the first texel index the filter reads.
int floor_int(double x) {
    const int t = int(x);
    return double(t) > x ? t - 1 : t;
}

// The texel colours at (u[i], v[i]) for i in [0, n), into out: one loop per filter and extension, so
// that no choice is made per pixel. Returns the texels read.
template <TextureFilter Filter, TextureExtension Extension, bool Bytes>
std::int64_t sample_each(const TexelSource<Bytes>& source, int width, int height, const float* us, const float* vs,
                         int n, Vec3* out) {
    std::int64_t lookups = 0;
    for (int i = 0; i < n; ++i) {
        double u = us[i], v = vs[i];
        if constexpr (Extension == TextureExtension::clip) {
            if (!(u >= 0.0 && u <= 1.0 && v >= 0.0 && v <= 1.0)) {
                out[i] = Vec3{};
                continue;
            }
        }
        if constexpr (Extension == TextureExtension::repeat) u -= floor_of(u), v -= floor_of(v);
        // Texel (row i, column j) has its centre at u = (j + 0.5) / w, v = 1 - (i + 0.5) / h. Beyond a
        // texel past the edge, extend reads the same texels (and keeps the indices within int).
        double x = u * width, y = (1.0 - v) * height;
        if constexpr (Extension == TextureExtension::extend)
            x = std::clamp(x, -1.0, width + 1.0), y = std::clamp(y, -1.0, height + 1.0);
        if (!(x == x && y == y)) x = y = 0.0;  // a NaN uv (degenerate corners) reads the first texel
        if constexpr (Filter == TextureFilter::closest) {
            // The cell that holds (u, v); its far edge (u or v exactly 1 under clip) is the last texel's.
            const int j = extended(std::min(floor_int(x), width - 1), width, Extension);
            const int r = extended(std::min(floor_int(y), height - 1), height, Extension);
            if (r < 0 || j < 0) {
                out[i] = Vec3{};
                continue;
            }
            ++lookups;
            out[i] = source.at(r, j);
        } else {
            const double xs = x - 0.5, ys = y - 0.5;
            const int j0 = floor_int(xs), i0 = floor_int(ys);
            const float fx = float(xs - j0), fy = float(ys - i0);
            const int columns[2] = {extended(j0, width, Extension), extended(j0 + 1, width, Extension)};
            const int rows[2] = {extended(i0, height, Extension), extended(i0 + 1, height, Extension)};
            Vec3 corner[2][2];
            for (int a = 0; a < 2; ++a)
                for (int b = 0; b < 2; ++b)
                    if (Extension != TextureExtension::clip || (rows[a] >= 0 && columns[b] >= 0))
                        corner[a][b] = source.at(rows[a], columns[b]), ++lookups;
            const Vec3 top = corner[0][0] + (corner[0][1] - corner[0][0]) * fx;
            const Vec3 bottom = corner[1][0] + (corner[1][1] - corner[1][0]) * fx;
            out[i] = top + (bottom - top) * fy;
        }
    }
    return lookups;
}

template <TextureFilter Filter, TextureExtension Extension>
std::int64_t sample_with(const Textures& textures, const TextureDesc& tex, const float* u, const float* v, int n,
                         Vec3* out) {
    if (tex.bytes != nullptr)
        return sample_each<Filter, Extension, true>(
            {tex.bytes, nullptr, textures.srgb_to_linear, std::size_t(tex.width), std::size_t(tex.channels)}, tex.width,
            tex.height, u, v, n, out);
    return sample_each<Filter, Extension, false>(
        {nullptr, tex.floats, nullptr, std::size_t(tex.width), std::size_t(tex.channels)}, tex.width, tex.height, u, v,
        n, out);
}

template <TextureFilter Filter>
std::int64_t sample_filtered(const Textures& textures, const TextureMap& map, const float* u, const float* v, int n,
                             Vec3* out) {
    const TextureDesc& tex = textures.list[std::size_t(map.texture)];
    switch (map.extension) {
    case TextureExtension::repeat: return sample_with<Filter, TextureExtension::repeat>(textures, tex, u, v, n, out);
    case TextureExtension::extend: return sample_with<Filter, TextureExtension::extend>(textures, tex, u, v, n, out);
    case TextureExtension::clip: break;
    }
    return sample_with<Filter, TextureExtension::clip>(textures, tex, u, v, n, out);
}

}  // namespace

void Textures::sample(const TextureMap& map, const float* u, const float* v, int n, Vec3* out,
                      std::int64_t& lookups) const {
    lookups += map.filter == TextureFilter::closest ? sample_filtered<TextureFilter::closest>(*this, map, u, v, n, out)
                                                    : sample_filtered<TextureFilter::linear>(*this, map, u, v, n, out);
}

namespace {

constexpr int albedo_chunk = 64;  // pixels whose uv are formed before their texels are read

// The albedo in AVX2 lanes, pixels across lanes: eight (barycentrics four) pixels of one stretch side
// by side, each lane running the scalar code's IEEE operations on its pixel in the same order (the
// same bits on every instruction set). For no texture or a repeated one whose texels an int32 offset
// reaches; the rest take the scalar code.
#define ALBEDO_LANES __attribute__((target("avx2")))

// Whether albedo_lanes takes the material's albedo.
bool albedo_in_lanes(const Scene& scene, const Material& material) {
    if (material.texture.texture < 0) return true;
    const TextureDesc& tex = scene.textures.list[std::size_t(material.texture.texture)];
    const std::int64_t size = std::int64_t(tex.width) * tex.height * tex.channels;
    return material.texture.extension == TextureExtension::repeat && tex.channels >= 3 && size < (std::int64_t(1) << 31) &&
           (tex.bytes == nullptr || size >= 4);
}

// The albedo's barycentrics, once per lane type (double_lanes.h): four pixels an instruction with AVX2,
// eight with AVX-512.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#define LANES_FILE "simd/albedo_barycentric_lanes.inc"
#include "simd/double_lanes_per_set.inc"
__attribute__((target("avx2"))) void barycentrics_avx2(const Triangle& tri, int x0, int row, int n, double* const b[3]) {
    avx2::albedo_barycentrics_lanes(tri, x0, row, n, b);
}
__attribute__((target("avx512f"))) void barycentrics_avx512(const Triangle& tri, int x0, int row, int n,
                                                             double* const b[3]) {
    avx512::albedo_barycentrics_lanes(tri, x0, row, n, b);
}
#pragma GCC diagnostic pop

// A repeated texture as the lanes read it.
struct TexelLanes {
    const std::uint8_t* bytes;
    const float* floats;
    const float* decode;
    int width, height, channels;
    int last_word;  // bytes: the offset of the last four bytes, where the last texel's word is read
};

// The texels at (rows, columns), decoded, into rgb.
ALBEDO_LANES inline void texel_lanes(const TexelLanes& tex, __m256i rows, __m256i columns, __m256 rgb[3]) {
    const __m256i index = _mm256_add_epi32(_mm256_mullo_epi32(rows, _mm256_set1_epi32(tex.width)), columns);
    const __m256i at = _mm256_mullo_epi32(index, _mm256_set1_epi32(tex.channels));
    if (tex.bytes != nullptr) {
        // One 32-bit read a texel; the last texel's ends at the texture's last byte, shifted into place.
        const __m256i word_at = _mm256_min_epi32(at, _mm256_set1_epi32(tex.last_word));
        const __m256i shift = _mm256_slli_epi32(_mm256_sub_epi32(at, word_at), 3);
        const __m256i word =
            _mm256_srlv_epi32(_mm256_i32gather_epi32(reinterpret_cast<const int*>(tex.bytes), word_at, 1), shift);
        const __m256i byte = _mm256_set1_epi32(255);
        for (int c = 0; c < 3; ++c)
            rgb[c] = _mm256_i32gather_ps(tex.decode, _mm256_and_si256(_mm256_srli_epi32(word, 8 * c), byte), 4);
    } else {
        for (int c = 0; c < 3; ++c) rgb[c] = _mm256_i32gather_ps(tex.floats + c, at, 4);
    }
}

ALBEDO_LANES inline __m256d half_of(__m256 v, int h) {
    return _mm256_cvtps_pd(h == 0 ? _mm256_castps256_ps128(v) : _mm256_extractf128_ps(v, 1));
}

// sample_each<Filter, repeat>'s texels and weights at the eight (u, v): closest's texel at (rows[0],
// columns[0]), linear's at (rows[a], columns[b]) for a, b in {0, 1}, weighted by fx and fy.
ALBEDO_LANES void texel_coordinates(const TexelLanes& tex, TextureFilter filter, __m256 u, __m256 v, __m256i rows[2],
                                    __m256i columns[2], __m256& fx, __m256& fy) {
    const __m256d one = _mm256_set1_pd(1.0), half = _mm256_set1_pd(0.5);
    const __m256d width = _mm256_set1_pd(tex.width), height = _mm256_set1_pd(tex.height);
    __m128i first_column[2], first_row[2];
    __m128 weight_x[2], weight_y[2];
    for (int h = 0; h < 2; ++h) {
        __m256d ud = half_of(u, h), vd = half_of(v, h);
        // u - floor_of(u): floor_of's +0 for -0 only changes the sign of a zero x, which x - 0.5 drops.
        ud = _mm256_sub_pd(ud, _mm256_round_pd(ud, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC));
        vd = _mm256_sub_pd(vd, _mm256_round_pd(vd, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC));
        __m256d x = _mm256_mul_pd(ud, width), y = _mm256_mul_pd(_mm256_sub_pd(one, vd), height);
        const __m256d numbers = _mm256_and_pd(_mm256_cmp_pd(x, x, _CMP_ORD_Q), _mm256_cmp_pd(y, y, _CMP_ORD_Q));
        x = _mm256_and_pd(x, numbers), y = _mm256_and_pd(y, numbers);  // a NaN uv reads the first texel
        if (filter == TextureFilter::linear) x = _mm256_sub_pd(x, half), y = _mm256_sub_pd(y, half);
        const __m256d floor_x = _mm256_round_pd(x, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC);
        const __m256d floor_y = _mm256_round_pd(y, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC);
        first_column[h] = _mm256_cvttpd_epi32(floor_x), first_row[h] = _mm256_cvttpd_epi32(floor_y);
        weight_x[h] = _mm256_cvtpd_ps(_mm256_sub_pd(x, floor_x)), weight_y[h] = _mm256_cvtpd_ps(_mm256_sub_pd(y, floor_y));
    }
    // x in [0, width] and y in [0, height]: linear's first texel is at -1 to width - 1, closest's at 0 to width.
    const __m256i j0 = _mm256_set_m128i(first_column[1], first_column[0]);
    const __m256i i0 = _mm256_set_m128i(first_row[1], first_row[0]);
    const __m256i w = _mm256_set1_epi32(tex.width), h = _mm256_set1_epi32(tex.height), ones = _mm256_set1_epi32(1);
    fx = _mm256_set_m128(weight_x[1], weight_x[0]), fy = _mm256_set_m128(weight_y[1], weight_y[0]);
    if (filter == TextureFilter::closest) {
        rows[0] = _mm256_min_epi32(i0, _mm256_sub_epi32(h, ones)), columns[0] = _mm256_min_epi32(j0, _mm256_sub_epi32(w, ones));
        return;
    }
    // extended() under repeat: -1 is the last texel, width the first.
    const __m256i zero = _mm256_setzero_si256();
    columns[0] = _mm256_add_epi32(j0, _mm256_and_si256(_mm256_cmpgt_epi32(zero, j0), w));
    columns[1] = _mm256_andnot_si256(_mm256_cmpeq_epi32(_mm256_add_epi32(j0, ones), w), _mm256_add_epi32(j0, ones));
    rows[0] = _mm256_add_epi32(i0, _mm256_and_si256(_mm256_cmpgt_epi32(zero, i0), h));
    rows[1] = _mm256_andnot_si256(_mm256_cmpeq_epi32(_mm256_add_epi32(i0, ones), h), _mm256_add_epi32(i0, ones));
}

// The same texels' colours, gathered lane by lane, into rgb.
ALBEDO_LANES void sample_lanes(const TexelLanes& tex, TextureFilter filter, __m256 u, __m256 v, __m256 rgb[3]) {
    __m256i rows[2], columns[2];
    __m256 fx, fy;
    texel_coordinates(tex, filter, u, v, rows, columns, fx, fy);
    if (filter == TextureFilter::closest) {
        texel_lanes(tex, rows[0], columns[0], rgb);
        return;
    }
    __m256 corner[2][2][3];
    for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b) texel_lanes(tex, rows[a], columns[b], corner[a][b]);
    for (int c = 0; c < 3; ++c) {
        const __m256 top = _mm256_add_ps(corner[0][0][c], _mm256_mul_ps(_mm256_sub_ps(corner[0][1][c], corner[0][0][c]), fx));
        const __m256 bottom = _mm256_add_ps(corner[1][0][c], _mm256_mul_ps(_mm256_sub_ps(corner[1][1][c], corner[1][0][c]), fx));
        rgb[c] = _mm256_add_ps(top, _mm256_mul_ps(_mm256_sub_ps(bottom, top), fy));
    }
}

// corner[0] b[0] + corner[stride] b[1] + corner[2 stride] b[2]: a corner value blended as albedo_row does.
ALBEDO_LANES inline __m256 blend_lanes(const float* corner, int stride, const __m256 b[3]) {
    return _mm256_add_ps(_mm256_add_ps(_mm256_mul_ps(_mm256_set1_ps(corner[0]), b[0]),
                                       _mm256_mul_ps(_mm256_set1_ps(corner[stride]), b[1])),
                         _mm256_mul_ps(_mm256_set1_ps(corner[2 * stride]), b[2]));
}

// saturate: NaN and -0 to 0 (max's second operand), above 1 to 1.
ALBEDO_LANES inline __m128 saturated(__m128 v) { return _mm_min_ps(_mm_max_ps(v, _mm_setzero_ps()), _mm_set1_ps(1.f)); }

// Eight pixels' albedo from the texture's RGBA copy (Textures::rgba): the lanes give each pixel its
// texels, and each pixel's colour is one vector of its channels, its texels read by one load each
// (gathers cost more). Pixels [0, count) into out.
ALBEDO_LANES void albedo_from_rgba(const TexelLanes& tex, const float* rgba, TextureFilter filter, __m256 u, __m256 v,
                                   const float* const b[3], const float* c, int count, Vec3* out) {
    __m256i rows[2], columns[2];
    __m256 fx, fy;
    texel_coordinates(tex, filter, u, v, rows, columns, fx, fy);
    alignas(32) std::int32_t at[2][2][8];
    alignas(32) float weight_x[8], weight_y[8];
    const int corners = filter == TextureFilter::closest ? 1 : 2;
    for (int a = 0; a < corners; ++a)
        for (int k = 0; k < corners; ++k)
            _mm256_store_si256(reinterpret_cast<__m256i*>(at[a][k]),
                               _mm256_slli_epi32(_mm256_add_epi32(_mm256_mullo_epi32(rows[a], _mm256_set1_epi32(tex.width)),
                                                                  columns[k]), 2));
    _mm256_store_ps(weight_x, fx), _mm256_store_ps(weight_y, fy);
    __m128 corner_colour[3];
    if (c != nullptr)
        for (int k = 0; k < 3; ++k) corner_colour[k] = _mm_setr_ps(c[3 * k], c[3 * k + 1], c[3 * k + 2], 0.f);
    alignas(16) float colour[4];
    for (int j = 0; j < count; ++j) {
        __m128 rgb;
        if (filter == TextureFilter::closest) {
            rgb = _mm_loadu_ps(rgba + at[0][0][j]);
        } else {
            const __m128 wx = _mm_set1_ps(weight_x[j]);
            const __m128 c00 = _mm_loadu_ps(rgba + at[0][0][j]), c01 = _mm_loadu_ps(rgba + at[0][1][j]);
            const __m128 c10 = _mm_loadu_ps(rgba + at[1][0][j]), c11 = _mm_loadu_ps(rgba + at[1][1][j]);
            const __m128 top = _mm_add_ps(c00, _mm_mul_ps(_mm_sub_ps(c01, c00), wx));
            const __m128 bottom = _mm_add_ps(c10, _mm_mul_ps(_mm_sub_ps(c11, c10), wx));
            rgb = _mm_add_ps(top, _mm_mul_ps(_mm_sub_ps(bottom, top), _mm_set1_ps(weight_y[j])));
        }
        if (c != nullptr)
            rgb = _mm_mul_ps(rgb, _mm_add_ps(_mm_add_ps(_mm_mul_ps(corner_colour[0], _mm_set1_ps(b[0][j])),
                                                        _mm_mul_ps(corner_colour[1], _mm_set1_ps(b[1][j]))),
                                             _mm_mul_ps(corner_colour[2], _mm_set1_ps(b[2][j]))));
        _mm_store_ps(colour, saturated(rgb));
        out[j] = {colour[0], colour[1], colour[2]};
    }
}

// albedo_row's loop in lanes (albedo_in_lanes).
ALBEDO_LANES void albedo_lanes(const Scene& scene, std::int32_t t, const Material& material, int row, int x0, int x1,
                               Vec3* out, std::int64_t& lookups, bool avx512) {
    const Triangle& tri = scene.triangles[std::size_t(t)];
    const bool textured = material.texture.texture >= 0;
    const float* uv = textured ? scene.uv + 6 * std::size_t(t) : nullptr;
    const float* c = material.corner_color ? scene.corner_color + 9 * std::size_t(t) : nullptr;
    TexelLanes tex{};
    const float* rgba = nullptr;
    if (textured) {
        const TextureDesc& desc = scene.textures.list[std::size_t(material.texture.texture)];
        tex = {desc.bytes, desc.floats, scene.textures.srgb_to_linear, desc.width, desc.height, desc.channels,
               desc.width * desc.height * desc.channels - 4};
        const std::vector<float>& copy = scene.textures.rgba[std::size_t(material.texture.texture)];
        if (!copy.empty()) rgba = copy.data();
        lookups += std::int64_t(x1 - x0) * (material.texture.filter == TextureFilter::closest ? 1 : 4);
    }
    const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.f);
    alignas(64) double bary[3][albedo_chunk];
    double* const bary_rows[3] = {bary[0], bary[1], bary[2]};
    alignas(32) float weight[3][8];
    alignas(32) float rgb_out[3][8];
    for (int first = x0; first < x1; first += albedo_chunk) {
        const int n = std::min(albedo_chunk, x1 - first);
        const int lanes = (n + 7) / 8 * 8;  // every lane a pixel's
        if (avx512) barycentrics_avx512(tri, first, row, lanes, bary_rows);
        else barycentrics_avx2(tri, first, row, lanes, bary_rows);
        for (int i = 0; i < n; i += 8) {
            __m256 b[3];
            for (int k = 0; k < 3; ++k) {  // rounded to float, as shaded_barycentrics does
                b[k] = _mm256_set_m128(_mm256_cvtpd_ps(_mm256_load_pd(bary[k] + i + 4)), _mm256_cvtpd_ps(_mm256_load_pd(bary[k] + i)));
                _mm256_store_ps(weight[k], b[k]);
            }
            Vec3* colours = out + (first - x0 + i);
            const int count = std::min(8, n - i);
            if (rgba != nullptr) {
                const float* const weights[3] = {weight[0], weight[1], weight[2]};
                albedo_from_rgba(tex, rgba, material.texture.filter, blend_lanes(uv, 2, b), blend_lanes(uv + 1, 2, b),
                                 weights, c, count, colours);
                continue;
            }
            __m256 rgb[3] = {one, one, one};
            if (textured) sample_lanes(tex, material.texture.filter, blend_lanes(uv, 2, b), blend_lanes(uv + 1, 2, b), rgb);
            for (int k = 0; k < 3; ++k) {
                if (c != nullptr) rgb[k] = _mm256_mul_ps(rgb[k], blend_lanes(c + k, 3, b));
                // saturate: NaN and -0 to 0 (max's second operand), above 1 to 1.
                _mm256_store_ps(rgb_out[k], _mm256_min_ps(_mm256_max_ps(rgb[k], zero), one));
            }
            for (int j = 0; j < count; ++j) colours[j] = {rgb_out[0][j], rgb_out[1][j], rgb_out[2][j]};
        }
    }
}

}  // namespace

void albedo_row(const Scene& scene, std::int32_t t, const Material& material, int row, int x0, int x1, Vec3* out,
                std::int64_t& lookups, InstructionSet isa) {
    if (isa != InstructionSet::baseline && albedo_in_lanes(scene, material)) {
        albedo_lanes(scene, t, material, row, x0, x1, out, lookups, isa == InstructionSet::avx512);
        return;
    }
    const Triangle& tri = scene.triangles[std::size_t(t)];
    const float* uv = material.texture.texture >= 0 ? scene.uv + 6 * std::size_t(t) : nullptr;
    const float* c = material.corner_color ? scene.corner_color + 9 * std::size_t(t) : nullptr;
    constexpr int chunk = 64;  // pixels whose uv are formed before their texels are read
    float bary[chunk][3], u[chunk], v[chunk];
    for (int first = x0; first < x1; first += chunk) {
        const int n = std::min(chunk, x1 - first);
        for (int i = 0; i < n; i += 2) {  // those surface_point shades with, two at a time
            __m128 pair[3];
            shaded_barycentrics_pair(tri, first + i, row, tri, std::min(first + i + 1, x1 - 1), row, pair);
            alignas(16) float lanes[3][4];
            for (int k = 0; k < 3; ++k) _mm_store_ps(lanes[k], pair[k]);
            for (int j = i; j < std::min(i + 2, n); ++j)
                for (int k = 0; k < 3; ++k) bary[j][k] = lanes[k][j - i];
        }
        for (int i = 0; i < n; ++i) {
            if (uv != nullptr) {
                const float b0 = bary[i][0], b1 = bary[i][1], b2 = bary[i][2];
                u[i] = uv[0] * b0 + uv[2] * b1 + uv[4] * b2, v[i] = uv[1] * b0 + uv[3] * b1 + uv[5] * b2;
            }
        }
        Vec3* colours = out + (first - x0);
        if (uv != nullptr) scene.textures.sample(material.texture, u, v, n, colours, lookups);
        else std::fill(colours, colours + n, Vec3{1.f, 1.f, 1.f});
        if (c != nullptr) {
            const Vec3 corner[3] = {{c[0], c[1], c[2]}, {c[3], c[4], c[5]}, {c[6], c[7], c[8]}};
            for (int i = 0; i < n; ++i)
                colours[i] = mul(colours[i], corner[0] * bary[i][0] + corner[1] * bary[i][1] + corner[2] * bary[i][2]);
        }
        for (int i = 0; i < n; ++i) colours[i] = saturate(colours[i]);
    }
}

}  // namespace adaptive
