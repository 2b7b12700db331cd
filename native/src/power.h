// The lighting's own x^y (spot falloff and specular exponent), so that no libm routine decides its
// bits: glibc's powf picks a different code path on CPUs with and without FMA. Double precision
// inside (log2 by a series in (m-1)/(m+1), exp2 by a Taylor polynomial, both about 1e-12 relative),
// rounded to float once; results below FLT_MIN are flushed to 0, which also keeps the slow
// subnormals out of the products that follow. lighting.cpp has its AVX2 twin, which runs the same
// operations in the same order on four lanes: both give the same bits on every x86-64 CPU.
#pragma once

#include <cfloat>
#include <cstdint>
#include <cstring>
#include <limits>

namespace adaptive {

namespace power_detail {

constexpr double sqrt2 = 1.4142135623730951;
constexpr double inverse_ln2 = 1.4426950408889634;
constexpr double ln2 = 0.6931471805599453;
// ln(m) = 2 t (1 + t^2/3 + t^4/5 + ... + t^12/13), t = (m - 1) / (m + 1); highest power first.
constexpr double log_series[] = {1.0 / 13, 1.0 / 11, 1.0 / 9, 1.0 / 7, 1.0 / 5, 1.0 / 3, 1.0};
// e^g = sum g^k / k!, k = 12 down to 0.
constexpr double exp_series[] = {1.0 / 479001600, 1.0 / 39916800, 1.0 / 3628800, 1.0 / 362880, 1.0 / 40320,
                                 1.0 / 5040,      1.0 / 720,      1.0 / 120,     1.0 / 24,     1.0 / 6,
                                 1.0 / 2,         1.0,            1.0};
constexpr double lowest_exponent = -150.0;  // below: 0 (under FLT_MIN anyway)
constexpr double highest_exponent = 128.0;  // above: +inf (over FLT_MAX)

inline double bits_to_double(std::uint64_t bits) {
    double d;
    std::memcpy(&d, &bits, sizeof d);
    return d;
}
inline std::uint64_t double_to_bits(double d) {
    std::uint64_t bits;
    std::memcpy(&bits, &d, sizeof bits);
    return bits;
}

}  // namespace power_detail

// x^y for finite x and y >= 0: 1 when y == 0, 0 when x <= 0.
inline float power_of(float x, float y) {
    using namespace power_detail;
    if (y == 0.f) return 1.f;
    if (!(x > 0.f)) return 0.f;
    // log2(x) = e + log2(m), m in [sqrt(1/2), sqrt(2)); float subnormals are normal doubles.
    const std::uint64_t bits = double_to_bits(double(x));
    double e = double(std::int32_t(bits >> 52) - 1023);
    double m = bits_to_double((bits & 0x000FFFFFFFFFFFFFull) | 0x3FF0000000000000ull);
    if (m > sqrt2) m = m * 0.5, e = e + 1.0;
    const double t = (m - 1.0) / (m + 1.0), t2 = t * t;
    double series = log_series[0];
    for (int k = 1; k < 7; ++k) series = series * t2 + log_series[k];
    const double z = double(y) * (e + (2.0 * t) * series * inverse_ln2);
    if (z < lowest_exponent) return 0.f;
    if (z > highest_exponent) return std::numeric_limits<float>::infinity();
    // 2^z = 2^n e^(f ln 2), n = floor(z), f in [0, 1).
    double n = double(std::int32_t(z));
    if (n > z) n = n - 1.0;
    const double g = (z - n) * ln2;
    double p = exp_series[0];
    for (int k = 1; k < 13; ++k) p = p * g + exp_series[k];
    const double scale = bits_to_double(std::uint64_t(std::int64_t(std::int32_t(n) + 1023)) << 52);
    const float result = float(p * scale);
    return result < FLT_MIN ? 0.f : result;
}

}  // namespace adaptive
