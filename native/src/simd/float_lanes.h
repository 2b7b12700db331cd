// Float lanes for the vector lighting (light_lanes.inc), one light or one sample a lane: AVX2
// (eight), two AVX2 registers a value (sixteen) and AVX-512 (sixteen). Each operation is one instruction of its set,
// so every lane does the scalar code's IEEE operations. A mask is a lane mask: all-ones lanes for
// AVX2, a mask register for AVX-512.
#pragma once

// GCC 12's AVX-512 headers warn about their own deliberately undefined registers (GCC bug 105593).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop

#include <cstdint>

namespace adaptive {

#define LANES_TARGET __attribute__((target("avx2")))
struct Avx2FloatLanes {
    static constexpr int width = 8;
    using F = __m256;
    using I = __m256i;
    using M = __m256;
    LANES_TARGET static F set(float v) { return _mm256_set1_ps(v); }
    LANES_TARGET static F zero() { return _mm256_setzero_ps(); }
    LANES_TARGET static F load(const float* p) { return _mm256_loadu_ps(p); }
    LANES_TARGET static void store(float* p, F v) { _mm256_store_ps(p, v); }
    LANES_TARGET static M mask_of(const std::int32_t* p) {
        return _mm256_castsi256_ps(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)));
    }
    // The lanes j whose bit j is set in `bits`.
    LANES_TARGET static M of_bits(int bits) {
        const __m256i lane_bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
        return _mm256_castsi256_ps(_mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32(bits), lane_bit), lane_bit));
    }
    // p[j] rounded to float, as float(double) does.
    LANES_TARGET static F from_doubles(const double* p) {
        return _mm256_set_m128(_mm256_cvtpd_ps(_mm256_loadu_pd(p + 4)), _mm256_cvtpd_ps(_mm256_loadu_pd(p)));
    }
    LANES_TARGET static F add(F a, F b) { return _mm256_add_ps(a, b); }
    LANES_TARGET static F sub(F a, F b) { return _mm256_sub_ps(a, b); }
    LANES_TARGET static F mul(F a, F b) { return _mm256_mul_ps(a, b); }
    LANES_TARGET static F div(F a, F b) { return _mm256_div_ps(a, b); }
    LANES_TARGET static F sqrt(F a) { return _mm256_sqrt_ps(a); }
    LANES_TARGET static F floor(F a) { return _mm256_floor_ps(a); }
    LANES_TARGET static F negate(F a) { return _mm256_xor_ps(_mm256_set1_ps(-0.f), a); }
    LANES_TARGET static M lt(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_LT_OQ); }
    LANES_TARGET static M gt(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_GT_OQ); }
    LANES_TARGET static M ge(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_GE_OQ); }
    LANES_TARGET static M eq(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_EQ_OQ); }
    LANES_TARGET static M not_greater(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_NGT_UQ); }
    LANES_TARGET static M unordered(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_UNORD_Q); }
    LANES_TARGET static M either(M a, M b) { return _mm256_or_ps(a, b); }
    LANES_TARGET static M both(M a, M b) { return _mm256_and_ps(a, b); }
    LANES_TARGET static F select(M m, F if_set, F otherwise) { return _mm256_blendv_ps(otherwise, if_set, m); }
    LANES_TARGET static F keep(F v, M m) { return _mm256_and_ps(v, m); }     // 0 where m is clear
    LANES_TARGET static F drop(F v, M m) { return _mm256_andnot_ps(m, v); }  // 0 where m is set
    LANES_TARGET static I bits(F a) { return _mm256_castps_si256(a); }
    LANES_TARGET static F from_bits(I a) { return _mm256_castsi256_ps(a); }
    LANES_TARGET static I set_i(std::int32_t v) { return _mm256_set1_epi32(v); }
    LANES_TARGET static I add_i(I a, I b) { return _mm256_add_epi32(a, b); }
    LANES_TARGET static I sub_i(I a, I b) { return _mm256_sub_epi32(a, b); }
    LANES_TARGET static I and_i(I a, I b) { return _mm256_and_si256(a, b); }
    LANES_TARGET static I or_i(I a, I b) { return _mm256_or_si256(a, b); }
    LANES_TARGET static I shift_right_23(I a) { return _mm256_srli_epi32(a, 23); }
    LANES_TARGET static I shift_left_23(I a) { return _mm256_slli_epi32(a, 23); }
    LANES_TARGET static F to_float(I a) { return _mm256_cvtepi32_ps(a); }
    LANES_TARGET static I truncate(F a) { return _mm256_cvttps_epi32(a); }
    LANES_TARGET static int lane_bits(M m) { return _mm256_movemask_ps(m); }  // bit j: lane j set
};

// Sixteen lanes in two AVX2 registers a value: the sixteen samples of the AVX-512 sample lanes, whose
// two halves' chains of dependent operations overlap on CPUs without AVX-512.
struct Avx2PairFloatLanes {
    using Half = Avx2FloatLanes;
    static constexpr int width = 2 * Half::width;
    struct F {
        Half::F low, high;
    };
    struct I {
        Half::I low, high;
    };
    using M = F;
    // Each operation of Half, on both halves: (result type, operand type, name).
#define ON_BOTH_HALVES_2(R, T, op) \
    LANES_TARGET static R op(T a, T b) { return {Half::op(a.low, b.low), Half::op(a.high, b.high)}; }
#define ON_BOTH_HALVES_1(R, T, op) \
    LANES_TARGET static R op(T a) { return {Half::op(a.low), Half::op(a.high)}; }
    LANES_TARGET static F set(float v) { return {Half::set(v), Half::set(v)}; }
    LANES_TARGET static F zero() { return {Half::zero(), Half::zero()}; }
    LANES_TARGET static F load(const float* p) { return {Half::load(p), Half::load(p + Half::width)}; }
    LANES_TARGET static void store(float* p, F v) { Half::store(p, v.low), Half::store(p + Half::width, v.high); }
    LANES_TARGET static M mask_of(const std::int32_t* p) { return {Half::mask_of(p), Half::mask_of(p + Half::width)}; }
    LANES_TARGET static M of_bits(int bits) { return {Half::of_bits(bits), Half::of_bits(bits >> Half::width)}; }
    LANES_TARGET static F from_doubles(const double* p) { return {Half::from_doubles(p), Half::from_doubles(p + Half::width)}; }
    LANES_TARGET static I set_i(std::int32_t v) { return {Half::set_i(v), Half::set_i(v)}; }
    LANES_TARGET static F select(M m, F if_set, F otherwise) {
        return {Half::select(m.low, if_set.low, otherwise.low), Half::select(m.high, if_set.high, otherwise.high)};
    }
    ON_BOTH_HALVES_2(F, F, add) ON_BOTH_HALVES_2(F, F, sub) ON_BOTH_HALVES_2(F, F, mul) ON_BOTH_HALVES_2(F, F, div)
    ON_BOTH_HALVES_1(F, F, sqrt) ON_BOTH_HALVES_1(F, F, floor) ON_BOTH_HALVES_1(F, F, negate)
    ON_BOTH_HALVES_2(M, F, lt) ON_BOTH_HALVES_2(M, F, gt) ON_BOTH_HALVES_2(M, F, ge) ON_BOTH_HALVES_2(M, F, eq)
    ON_BOTH_HALVES_2(M, F, not_greater) ON_BOTH_HALVES_2(M, F, unordered)
    ON_BOTH_HALVES_2(M, M, either) ON_BOTH_HALVES_2(M, M, both)
    ON_BOTH_HALVES_2(F, F, keep) ON_BOTH_HALVES_2(F, F, drop)  // (v, mask): M is F
    ON_BOTH_HALVES_1(I, F, bits) ON_BOTH_HALVES_1(F, I, from_bits) ON_BOTH_HALVES_1(F, I, to_float)
    ON_BOTH_HALVES_1(I, F, truncate)
    ON_BOTH_HALVES_2(I, I, add_i) ON_BOTH_HALVES_2(I, I, sub_i) ON_BOTH_HALVES_2(I, I, and_i) ON_BOTH_HALVES_2(I, I, or_i)
    ON_BOTH_HALVES_1(I, I, shift_right_23) ON_BOTH_HALVES_1(I, I, shift_left_23)
#undef ON_BOTH_HALVES_2
#undef ON_BOTH_HALVES_1
    LANES_TARGET static int lane_bits(M m) { return Half::lane_bits(m.low) | Half::lane_bits(m.high) << Half::width; }
};
#undef LANES_TARGET

// AVX-512 intrinsics fill unused operands with deliberately undefined registers (GCC bug 105593).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#define LANES_TARGET __attribute__((target("avx512f")))
struct Avx512FloatLanes {
    static constexpr int width = 16;
    using F = __m512;
    using I = __m512i;
    using M = __mmask16;
    LANES_TARGET static F set(float v) { return _mm512_set1_ps(v); }
    LANES_TARGET static F zero() { return _mm512_setzero_ps(); }
    LANES_TARGET static F load(const float* p) { return _mm512_loadu_ps(p); }
    LANES_TARGET static void store(float* p, F v) { _mm512_store_ps(p, v); }
    LANES_TARGET static M mask_of(const std::int32_t* p) {
        return _mm512_cmpneq_epi32_mask(_mm512_loadu_si512(p), _mm512_setzero_si512());
    }
    LANES_TARGET static M of_bits(int bits) { return M(bits); }
    LANES_TARGET static F from_doubles(const double* p) {
        const __m256 low = _mm512_cvtpd_ps(_mm512_loadu_pd(p)), high = _mm512_cvtpd_ps(_mm512_loadu_pd(p + 8));
        return _mm512_castpd_ps(_mm512_insertf64x4(_mm512_castps_pd(_mm512_castps256_ps512(low)), _mm256_castps_pd(high), 1));
    }
    LANES_TARGET static F add(F a, F b) { return _mm512_add_ps(a, b); }
    LANES_TARGET static F sub(F a, F b) { return _mm512_sub_ps(a, b); }
    LANES_TARGET static F mul(F a, F b) { return _mm512_mul_ps(a, b); }
    LANES_TARGET static F div(F a, F b) { return _mm512_div_ps(a, b); }
    LANES_TARGET static F sqrt(F a) { return _mm512_sqrt_ps(a); }
    LANES_TARGET static F floor(F a) { return _mm512_roundscale_ps(a, _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC); }
    LANES_TARGET static F negate(F a) {
        return _mm512_castsi512_ps(_mm512_xor_si512(_mm512_set1_epi32(std::int32_t(0x80000000u)), _mm512_castps_si512(a)));
    }
    LANES_TARGET static M lt(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_LT_OQ); }
    LANES_TARGET static M gt(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_GT_OQ); }
    LANES_TARGET static M ge(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_GE_OQ); }
    LANES_TARGET static M eq(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_EQ_OQ); }
    LANES_TARGET static M not_greater(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_NGT_UQ); }
    LANES_TARGET static M unordered(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_UNORD_Q); }
    LANES_TARGET static M either(M a, M b) { return M(a | b); }
    LANES_TARGET static M both(M a, M b) { return M(a & b); }
    LANES_TARGET static F select(M m, F if_set, F otherwise) { return _mm512_mask_blend_ps(m, otherwise, if_set); }
    LANES_TARGET static F keep(F v, M m) { return _mm512_maskz_mov_ps(m, v); }
    LANES_TARGET static F drop(F v, M m) { return _mm512_maskz_mov_ps(M(~m), v); }
    LANES_TARGET static I bits(F a) { return _mm512_castps_si512(a); }
    LANES_TARGET static F from_bits(I a) { return _mm512_castsi512_ps(a); }
    LANES_TARGET static I set_i(std::int32_t v) { return _mm512_set1_epi32(v); }
    LANES_TARGET static I add_i(I a, I b) { return _mm512_add_epi32(a, b); }
    LANES_TARGET static I sub_i(I a, I b) { return _mm512_sub_epi32(a, b); }
    LANES_TARGET static I and_i(I a, I b) { return _mm512_and_si512(a, b); }
    LANES_TARGET static I or_i(I a, I b) { return _mm512_or_si512(a, b); }
    LANES_TARGET static I shift_right_23(I a) { return _mm512_srli_epi32(a, 23); }
    LANES_TARGET static I shift_left_23(I a) { return _mm512_slli_epi32(a, 23); }
    LANES_TARGET static F to_float(I a) { return _mm512_cvtepi32_ps(a); }
    LANES_TARGET static I truncate(F a) { return _mm512_cvttps_epi32(a); }
    LANES_TARGET static int lane_bits(M m) { return int(m); }
};
#pragma GCC diagnostic pop
#undef LANES_TARGET

}  // namespace adaptive
