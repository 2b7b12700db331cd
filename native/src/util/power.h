// The lighting's own x^y (spot falloff and specular exponent), so that no libm routine decides its
// bits: glibc's powf picks a different code path on CPUs with and without FMA. Single precision,
// as exp2(y log2 x): log2 by a series in (m-1)/(m+1), exp2 by a Taylor polynomial on [-1/2, 1/2],
// a few units in the last place from the exact power where the result can show (x^y >= 2^-8).
// Results below FLT_MIN are flushed to 0, which also keeps the slow subnormals out of the
// products that follow; results from 2^127.5 up are +inf. lighting.cpp has its AVX2 twin, which
// runs the same float operations in the same order on eight lanes: both give the same bits on
// every x86-64 CPU.
#pragma once

#include <cfloat>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace adaptive {

namespace power_detail {

constexpr float sqrt2 = 1.41421356f;
constexpr float inverse_ln2 = 1.44269504f;
constexpr float ln2 = 0.693147181f;
constexpr float subnormal_scale = 8388608.f;  // 2^23: a subnormal x times this is normal
// ln(m) = 2 t (1 + t^2/3 + ... + t^10/11), t = (m - 1) / (m + 1), |t| <= 0.172; highest power first.
constexpr float log_series[] = {1.f / 11, 1.f / 9, 1.f / 7, 1.f / 5, 1.f / 3, 1.f};
// e^g = sum g^k / k!, k = 8 down to 0, for |g| <= ln(2) / 2.
constexpr float exp_series[] = {1.f / 40320, 1.f / 5040, 1.f / 720, 1.f / 120, 1.f / 24, 1.f / 6, 1.f / 2, 1.f, 1.f};
constexpr float lowest_exponent = -127.f;   // below: 0 (under FLT_MIN anyway)
constexpr float highest_exponent = 127.5f;  // from here: +inf

inline float bits_to_float(std::uint32_t bits) {
    float f;
    std::memcpy(&f, &bits, sizeof f);
    return f;
}
inline std::uint32_t float_to_bits(float f) {
    std::uint32_t bits;
    std::memcpy(&bits, &f, sizeof bits);
    return bits;
}

}  // namespace power_detail

// x^y for finite x and y >= 0: 1 when y == 0, 0 when x <= 0.
inline float power_of(float x, float y) {
    using namespace power_detail;
    if (y == 0.f) return 1.f;
    if (!(x > 0.f)) return 0.f;
    const bool tiny = x < FLT_MIN;
    if (tiny) x = x * subnormal_scale;
    // log2(x) = e + log2(m), m in [sqrt(1/2), sqrt(2)).
    const std::uint32_t bits = float_to_bits(x);
    float e = float(std::int32_t(bits >> 23) - 127);
    if (tiny) e = e - 23.f;
    float m = bits_to_float((bits & 0x007FFFFFu) | 0x3F800000u);
    if (m > sqrt2) m = m * 0.5f, e = e + 1.f;
    const float t = (m - 1.f) / (m + 1.f), t2 = t * t;
    float series = log_series[0];
    for (int k = 1; k < 6; ++k) series = series * t2 + log_series[k];
    const float z = y * (e + (2.f * t) * series * inverse_ln2);
    if (z < lowest_exponent) return 0.f;
    if (z >= highest_exponent) return std::numeric_limits<float>::infinity();
    // 2^z = 2^n e^(f ln 2), n the nearest integer, f in [-1/2, 1/2].
    const float n = std::floor(z + 0.5f);
    const float g = (z - n) * ln2;
    float p = exp_series[0];
    for (int k = 1; k < 9; ++k) p = p * g + exp_series[k];
    const float result = p * bits_to_float(std::uint32_t(std::int32_t(n) + 127) << 23);
    return result < FLT_MIN ? 0.f : result;
}

}  // namespace adaptive
