// Interpolation (SPEC 1.6, 4; paper 3.4): pixels that are not samples take the linear
// interpolation, in screen x, of the computed samples around them.
#pragma once

#include <cstdint>

#include "vector_math.h"

namespace ass {

// The linear interpolation between samples a (value va) and b (value vb) at column x.
inline Vec3 interpolate_linear(const Vec3& va, const Vec3& vb, int a, int b, int x) {
    const float f = float(x - a) / float(b - a);
    return va + (vb - va) * f;
}

// Fills values[x] for every x in [first, last] with computed[x] == 0; both ends are computed.
void interpolate_run(int first, int last, const std::uint8_t* computed, Vec3* values);

}  // namespace ass
