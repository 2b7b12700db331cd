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
    LANES_TARGET static F select(M m, F if_set, F otherwise) { return _mm256_blendv_pd(otherwise, if_set, m); }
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
    LANES_TARGET static F select(M m, F if_set, F otherwise) { return _mm512_mask_blend_pd(m, otherwise, if_set); }
};
#undef LANES_TARGET

}  // namespace adaptive
