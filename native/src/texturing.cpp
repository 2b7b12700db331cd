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

Vec3 Textures::texel(const TextureDesc& tex, int row, int column) const {
    const std::size_t at = (std::size_t(row) * std::size_t(tex.width) + std::size_t(column)) * std::size_t(tex.channels);
    if (tex.bytes != nullptr)
        return {srgb_to_linear[tex.bytes[at]], srgb_to_linear[tex.bytes[at + 1]], srgb_to_linear[tex.bytes[at + 2]]};
    return {tex.floats[at], tex.floats[at + 1], tex.floats[at + 2]};
}

Vec3 Textures::sample(const TextureMap& map, float u_in, float v_in, std::int64_t& lookups) const {
    const TextureDesc& tex = list[std::size_t(map.texture)];
    double u = u_in, v = v_in;
    if (map.extension == TextureExtension::clip && !(u >= 0.0 && u <= 1.0 && v >= 0.0 && v <= 1.0)) return Vec3{};
    if (map.extension == TextureExtension::repeat) u -= floor_of(u), v -= floor_of(v);
    // Texel (row i, column j) has its centre at u = (j + 0.5) / w, v = 1 - (i + 0.5) / h. Beyond a
    // texel past the edge, extend reads the same texels (and keeps the indices within int).
    double x = u * tex.width, y = (1.0 - v) * tex.height;
    if (map.extension == TextureExtension::extend)
        x = std::clamp(x, -1.0, tex.width + 1.0), y = std::clamp(y, -1.0, tex.height + 1.0);
    if (map.filter == TextureFilter::closest) {
        // The cell that holds (u, v); its far edge (u or v exactly 1 under clip) is the last texel's.
        const int j = extended(std::min(int(floor_of(x)), tex.width - 1), tex.width, map.extension);
        const int i = extended(std::min(int(floor_of(y)), tex.height - 1), tex.height, map.extension);
        if (i < 0 || j < 0) return Vec3{};
        ++lookups;
        return texel(tex, i, j);
    }
    const double xs = x - 0.5, ys = y - 0.5;
    const double j0 = floor_of(xs), i0 = floor_of(ys);
    const float fx = float(xs - j0), fy = float(ys - i0);
    const int columns[2] = {extended(int(j0), tex.width, map.extension), extended(int(j0) + 1, tex.width, map.extension)};
    const int rows[2] = {extended(int(i0), tex.height, map.extension), extended(int(i0) + 1, tex.height, map.extension)};
    Vec3 corner[2][2];
    for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b)
            if (rows[a] >= 0 && columns[b] >= 0) corner[a][b] = texel(tex, rows[a], columns[b]), ++lookups;
    const Vec3 top = corner[0][0] + (corner[0][1] - corner[0][0]) * fx;
    const Vec3 bottom = corner[1][0] + (corner[1][1] - corner[1][0]) * fx;
    return top + (bottom - top) * fy;
}

Vec3 albedo(const Scene& scene, std::int32_t t, const Material& material, int column, int row, std::int64_t& lookups) {
    const Triangle& tri = scene.triangles[std::size_t(t)];
    float b[3];
    shaded_barycentrics(tri, column, row, b);  // those surface_point shades with
    const float b0 = b[0], b1 = b[1], b2 = b[2];
    Vec3 colour{1.f, 1.f, 1.f};
    if (material.texture.texture >= 0) {
        const float* uv = scene.uv + 6 * std::size_t(t);
        const float u = uv[0] * b0 + uv[2] * b1 + uv[4] * b2, v = uv[1] * b0 + uv[3] * b1 + uv[5] * b2;
        colour = scene.textures.sample(material.texture, u, v, lookups);
    }
    if (material.corner_color) {
        const float* c = scene.corner_color + 9 * std::size_t(t);
        const Vec3 corner[3] = {{c[0], c[1], c[2]}, {c[3], c[4], c[5]}, {c[6], c[7], c[8]}};
        colour = mul(colour, corner[0] * b0 + corner[1] * b1 + corner[2] * b2);
    }
    return saturate(colour);
}

}  // namespace adaptive
