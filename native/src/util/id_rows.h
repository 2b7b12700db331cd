// Scans of rows of triangle ids (the visibility buffer's), sixteen ids at a time (then four) by SSE2
// compares, which every x86-64 CPU has: covered pixels, runs of one triangle, and bit masks of where
// ids differ.
#pragma once

#include <emmintrin.h>

#include <cstdint>

namespace adaptive {

// Sixteen ids at a time: four compares (or the ids themselves, for their signs) packed into one
// byte mask by saturating packs, which keep every lane's sign (a compare's 0 or -1 stays so).
inline int packed_mask(__m128i a, __m128i b, __m128i c, __m128i d) {
    return _mm_movemask_epi8(_mm_packs_epi16(_mm_packs_epi32(a, b), _mm_packs_epi32(c, d)));
}
inline __m128i load4(const std::int32_t* p) { return _mm_loadu_si128(reinterpret_cast<const __m128i*>(p)); }
// Bit k (k < 16) set where p[k] < 0.
inline int sign_bits16(const std::int32_t* p) { return packed_mask(load4(p), load4(p + 4), load4(p + 8), load4(p + 12)); }
// Bit k (k < 16) set where p[k] == q[k], or where p[k] == the value in every lane of v.
inline int equal_bits16(const std::int32_t* p, const std::int32_t* q) {
    return packed_mask(_mm_cmpeq_epi32(load4(p), load4(q)), _mm_cmpeq_epi32(load4(p + 4), load4(q + 4)),
                       _mm_cmpeq_epi32(load4(p + 8), load4(q + 8)), _mm_cmpeq_epi32(load4(p + 12), load4(q + 12)));
}
inline int equal_bits16(const std::int32_t* p, __m128i v) {
    return packed_mask(_mm_cmpeq_epi32(load4(p), v), _mm_cmpeq_epi32(load4(p + 4), v), _mm_cmpeq_epi32(load4(p + 8), v),
                       _mm_cmpeq_epi32(load4(p + 12), v));
}

// The first x in [from, width) with ids[x] >= 0 (a covered pixel), or width: background is skipped
// by its sign bits.
inline int next_covered(const std::int32_t* ids, int from, int width) {
    int x = from;
    for (; x + 16 <= width; x += 16) {
        const int background = sign_bits16(ids + x);
        if (background != 0xFFFF) return x + __builtin_ctz(~background & 0xFFFF);
    }
    for (; x + 4 <= width; x += 4) {
        const int background = _mm_movemask_ps(_mm_castsi128_ps(load4(ids + x)));
        if (background != 0xF) return x + __builtin_ctz(~background & 0xF);
    }
    while (x < width && ids[x] < 0) ++x;
    return x;
}

// The first x in (from, width) whose id differs from ids[from], or width.
inline int end_of_triangle(const std::int32_t* ids, int from, int width) {
    const __m128i id = _mm_set1_epi32(ids[from]);
    int x = from + 1;
    for (; x + 16 <= width; x += 16) {
        const int same = equal_bits16(ids + x, id);
        if (same != 0xFFFF) return x + __builtin_ctz(~same & 0xFFFF);
    }
    for (; x + 4 <= width; x += 4) {
        const int same = _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(load4(ids + x), id)));
        if (same != 0xF) return x + __builtin_ctz(~same & 0xF);
    }
    while (x < width && ids[x] == ids[from]) ++x;
    return x;
}

// Bit k set (k < n <= 64) where a[k] != b[k]; where a[k] != value; where a[k] < 0.
inline std::uint64_t difference_mask(const std::int32_t* a, const std::int32_t* b, int n) {
    std::uint64_t mask = 0;
    int k = 0;
    for (; k + 16 <= n; k += 16) mask |= std::uint64_t(~equal_bits16(a + k, b + k) & 0xFFFF) << k;
    for (; k + 4 <= n; k += 4) {
        const int same = _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(load4(a + k), load4(b + k))));
        mask |= std::uint64_t(~same & 0xF) << k;
    }
    for (; k < n; ++k) mask |= std::uint64_t(a[k] != b[k]) << k;
    return mask;
}
inline std::uint64_t difference_mask(const std::int32_t* a, std::int32_t value, int n) {
    std::uint64_t mask = 0;
    int k = 0;
    const __m128i v = _mm_set1_epi32(value);
    for (; k + 16 <= n; k += 16) mask |= std::uint64_t(~equal_bits16(a + k, v) & 0xFFFF) << k;
    for (; k + 4 <= n; k += 4) {
        const int same = _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(load4(a + k), v)));
        mask |= std::uint64_t(~same & 0xF) << k;
    }
    for (; k < n; ++k) mask |= std::uint64_t(a[k] != value) << k;
    return mask;
}
inline std::uint64_t sign_mask(const std::int32_t* a, int n) {
    std::uint64_t mask = 0;
    int k = 0;
    for (; k + 16 <= n; k += 16) mask |= std::uint64_t(sign_bits16(a + k)) << k;
    for (; k + 4 <= n; k += 4) mask |= std::uint64_t(_mm_movemask_ps(_mm_castsi128_ps(load4(a + k)))) << k;
    for (; k < n; ++k) mask |= std::uint64_t(a[k] < 0) << k;
    return mask;
}

}  // namespace adaptive
