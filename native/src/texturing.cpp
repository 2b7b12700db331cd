#include "texturing.h"

#include <algorithm>
#include <cmath>

#include "scene.h"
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

void albedo_row(const Scene& scene, std::int32_t t, const Material& material, int row, int x0, int x1, Vec3* out,
                std::int64_t& lookups) {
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
