// Interpolation (SPEC 1.6, 4; paper 3.4): pixels that are not samples take the linear
// interpolation, in screen x, of the computed samples around them.
#pragma once

#include <cstdint>

#include "util/vector_math.h"

namespace adaptive {

// The linear interpolation between samples a (value va) and b (value vb) at column x.
inline Vec3 interpolate_linear(const Vec3& va, const Vec3& vb, int a, int b, int x) {
    const float f = float(x - a) / float(b - a);
    return va + (vb - va) * f;
}

inline Vec3 lerp(const Vec3& a, const Vec3& b, float f) { return a + (b - a) * f; }

// Bilinear interpolation (2D mode) in the cell with corner points (x0, y0) and (x1, y1) at pixel
// (x, y); v01 is the corner at (x0, y1). Equal corners give exactly their value.
inline Vec3 interpolate_bilinear(const Vec3& v00, const Vec3& v10, const Vec3& v01, const Vec3& v11, int x0, int y0,
                                 int x1, int y1, int x, int y) {
    const float fx = x1 > x0 ? float(x - x0) / float(x1 - x0) : 0.f;
    const float fy = y1 > y0 ? float(y - y0) / float(y1 - y0) : 0.f;
    return lerp(lerp(v00, v10, fx), lerp(v01, v11, fx), fy);
}

// values[x] = top[x] + rise[x] * f for every x in [0, count) with computed[x] == 0: a row of a 2D
// leaf, the last step of interpolate_bilinear's arithmetic with the blends along x made beforehand.
void blend_row(const Vec3* top, const Vec3* rise, float f, int count, const std::uint8_t* computed, Vec3* values);

// Fills values[x] for every x in [first, last] with computed[x] == 0; both ends are computed.
void interpolate_run(int first, int last, const std::uint8_t* computed, Vec3* values);

}  // namespace adaptive
