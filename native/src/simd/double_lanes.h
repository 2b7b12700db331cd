// Double-precision lanes for passes over a block of lights, one light a lane: plain double (one
// lane), AVX2 (four) and AVX-512 (eight). A pass is written once against a lane type D and compiled
// once per instruction set; each of D's operations is one IEEE operation per lane, so every set
// gives the bits of the plain one (certification, local light analysis).
#pragma once

// GCC 12's AVX-512 headers warn about their own deliberately undefined registers (GCC bug 105593).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop

#include <cmath>
#include <cstdint>
#include <cstring>

namespace adaptive {

struct ScalarLanes {
    static constexpr int width = 1;
    using F = double;
    using M = bool;
    static F load(const double* p) { return *p; }
    static void store(double* p, F v) { *p = v; }
    static F set(double v) { return v; }
    static F add(F a, F b) { return a + b; }
    static F sub(F a, F b) { return a - b; }
    static F mul(F a, F b) { return a * b; }
    static F div(F a, F b) { return a / b; }
    static F sqrt(F a) { return std::sqrt(a); }
    static M lt(F a, F b) { return a < b; }
    static M le(F a, F b) { return a <= b; }
    static M gt(F a, F b) { return a > b; }
    static M eq(F a, F b) { return a == b; }
    static M either(M a, M b) { return a || b; }
    static M both(M a, M b) { return a && b; }
    static M inverse(M a) { return !a; }
    static M all(bool v) { return v; }
    static F select(M m, F if_set, F otherwise) { return m ? if_set : otherwise; }
    // Exact bit operations on a positive normal x: its unbiased exponent, its mantissa in [1, 2);
    // 2^n for a whole n in [-1022, 1023]; floor.
    static F exponent_of(F x) { return double(int((bits_of(x) >> 52) & 0x7FF) - 1023); }
    static F mantissa_of(F x) { return from_bits((bits_of(x) & 0x000FFFFFFFFFFFFFull) | 0x3FF0000000000000ull); }
    static F power_of_two(F n) { return from_bits(std::uint64_t(std::int64_t(n) + 1023) << 52); }
    static F floor(F x) { return std::floor(x); }

private:
    static std::uint64_t bits_of(double x) {
        std::uint64_t b;
        std::memcpy(&b, &x, sizeof b);
        return b;
    }
    static double from_bits(std::uint64_t b) {
        double x;
        std::memcpy(&x, &b, sizeof x);
        return x;
    }
};

#define LANES_TARGET __attribute__((target("avx2"), always_inline)) inline
struct Avx2Lanes {
    static constexpr int width = 4;
    using F = __m256d;
    using M = __m256d;
    LANES_TARGET static F load(const double* p) { return _mm256_loadu_pd(p); }
    LANES_TARGET static void store(double* p, F v) { _mm256_storeu_pd(p, v); }
    LANES_TARGET static F set(double v) { return _mm256_set1_pd(v); }
    LANES_TARGET static F add(F a, F b) { return _mm256_add_pd(a, b); }
    LANES_TARGET static F sub(F a, F b) { return _mm256_sub_pd(a, b); }
    LANES_TARGET static F mul(F a, F b) { return _mm256_mul_pd(a, b); }
    LANES_TARGET static F div(F a, F b) { return _mm256_div_pd(a, b); }
    LANES_TARGET static F sqrt(F a) { return _mm256_sqrt_pd(a); }
    LANES_TARGET static M lt(F a, F b) { return _mm256_cmp_pd(a, b, _CMP_LT_OQ); }
    LANES_TARGET static M le(F a, F b) { return _mm256_cmp_pd(a, b, _CMP_LE_OQ); }
    LANES_TARGET static M gt(F a, F b) { return _mm256_cmp_pd(a, b, _CMP_GT_OQ); }
    LANES_TARGET static M eq(F a, F b) { return _mm256_cmp_pd(a, b, _CMP_EQ_OQ); }
    LANES_TARGET static M either(M a, M b) { return _mm256_or_pd(a, b); }
    LANES_TARGET static M both(M a, M b) { return _mm256_and_pd(a, b); }
    LANES_TARGET static M inverse(M a) { return _mm256_xor_pd(a, _mm256_castsi256_pd(_mm256_set1_epi64x(-1))); }
    LANES_TARGET static M all(bool v) { return _mm256_castsi256_pd(_mm256_set1_epi64x(v ? -1 : 0)); }
    LANES_TARGET static M of_bits(int bits) {
        const __m256i lane_bit = _mm256_setr_epi64x(1, 2, 4, 8);
        return _mm256_castsi256_pd(_mm256_cmpeq_epi64(_mm256_and_si256(_mm256_set1_epi64x(bits), lane_bit), lane_bit));
    }
    LANES_TARGET static F select(M m, F if_set, F otherwise) { return _mm256_blendv_pd(otherwise, if_set, m); }
    // As ScalarLanes': a small whole number k in the low bits of 2^52's mantissa reads as 2^52 + k.
    LANES_TARGET static F exponent_of(F x) {
        const __m256i field = _mm256_and_si256(_mm256_srli_epi64(_mm256_castpd_si256(x), 52), _mm256_set1_epi64x(0x7FF));
        const F two52 = _mm256_set1_pd(4503599627370496.0);
        return _mm256_sub_pd(_mm256_sub_pd(_mm256_castsi256_pd(_mm256_or_si256(field, _mm256_castpd_si256(two52))), two52),
                             _mm256_set1_pd(1023.0));
    }
    LANES_TARGET static F mantissa_of(F x) {
        const __m256i bits = _mm256_and_si256(_mm256_castpd_si256(x), _mm256_set1_epi64x(0x000FFFFFFFFFFFFFll));
        return _mm256_castsi256_pd(_mm256_or_si256(bits, _mm256_set1_epi64x(0x3FF0000000000000ll)));
    }
    LANES_TARGET static F power_of_two(F n) {
        const F biased = _mm256_add_pd(_mm256_add_pd(n, _mm256_set1_pd(1023.0)), _mm256_set1_pd(4503599627370496.0));
        return _mm256_castsi256_pd(_mm256_slli_epi64(_mm256_castpd_si256(biased), 52));
    }
    LANES_TARGET static F floor(F x) { return _mm256_round_pd(x, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC); }
};
#undef LANES_TARGET

#define LANES_TARGET __attribute__((target("avx512f"), always_inline)) inline
struct Avx512Lanes {
    static constexpr int width = 8;
    using F = __m512d;
    using M = __mmask8;
    LANES_TARGET static F load(const double* p) { return _mm512_loadu_pd(p); }
    LANES_TARGET static void store(double* p, F v) { _mm512_storeu_pd(p, v); }
    LANES_TARGET static F set(double v) { return _mm512_set1_pd(v); }
    LANES_TARGET static F add(F a, F b) { return _mm512_add_pd(a, b); }
    LANES_TARGET static F sub(F a, F b) { return _mm512_sub_pd(a, b); }
    LANES_TARGET static F mul(F a, F b) { return _mm512_mul_pd(a, b); }
    LANES_TARGET static F div(F a, F b) { return _mm512_div_pd(a, b); }
    LANES_TARGET static F sqrt(F a) { return _mm512_sqrt_pd(a); }
    LANES_TARGET static M lt(F a, F b) { return _mm512_cmp_pd_mask(a, b, _CMP_LT_OQ); }
    LANES_TARGET static M le(F a, F b) { return _mm512_cmp_pd_mask(a, b, _CMP_LE_OQ); }
    LANES_TARGET static M gt(F a, F b) { return _mm512_cmp_pd_mask(a, b, _CMP_GT_OQ); }
    LANES_TARGET static M eq(F a, F b) { return _mm512_cmp_pd_mask(a, b, _CMP_EQ_OQ); }
    LANES_TARGET static M either(M a, M b) { return M(a | b); }
    LANES_TARGET static M both(M a, M b) { return M(a & b); }
    LANES_TARGET static M inverse(M a) { return M(~a); }
    LANES_TARGET static M all(bool v) { return M(v ? 0xFF : 0); }
    LANES_TARGET static M of_bits(int bits) { return M(bits); }
    LANES_TARGET static F select(M m, F if_set, F otherwise) { return _mm512_mask_blend_pd(m, otherwise, if_set); }
    LANES_TARGET static F exponent_of(F x) {
        const __m512i field = _mm512_and_si512(_mm512_srli_epi64(_mm512_castpd_si512(x), 52), _mm512_set1_epi64(0x7FF));
        const F two52 = _mm512_set1_pd(4503599627370496.0);
        return _mm512_sub_pd(_mm512_sub_pd(_mm512_castsi512_pd(_mm512_or_si512(field, _mm512_castpd_si512(two52))), two52),
                             _mm512_set1_pd(1023.0));
    }
    LANES_TARGET static F mantissa_of(F x) {
        const __m512i bits = _mm512_and_si512(_mm512_castpd_si512(x), _mm512_set1_epi64(0x000FFFFFFFFFFFFFll));
        return _mm512_castsi512_pd(_mm512_or_si512(bits, _mm512_set1_epi64(0x3FF0000000000000ll)));
    }
    LANES_TARGET static F power_of_two(F n) {
        const F biased = _mm512_add_pd(_mm512_add_pd(n, _mm512_set1_pd(1023.0)), _mm512_set1_pd(4503599627370496.0));
        return _mm512_castsi512_pd(_mm512_slli_epi64(_mm512_castpd_si512(biased), 52));
    }
    LANES_TARGET static F floor(F x) { return _mm512_roundscale_pd(x, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC); }
};
#undef LANES_TARGET

}  // namespace adaptive
