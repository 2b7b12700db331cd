// Scans of rows of triangle ids (the visibility buffer's), four ids at a time by SSE2 compares, which
// every x86-64 CPU has: covered pixels, runs of one triangle, and bit masks of where ids differ.
#pragma once

#include <emmintrin.h>

#include <cstdint>

namespace adaptive {

// The first x in [from, width) with ids[x] >= 0 (a covered pixel), or width: background is skipped
// by its sign bits.
inline int next_covered(const std::int32_t* ids, int from, int width) {
    int x = from;
    for (; x + 4 <= width; x += 4) {
        const int background = _mm_movemask_ps(_mm_castsi128_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(ids + x))));
        if (background != 0xF) return x + __builtin_ctz(~background & 0xF);
    }
    while (x < width && ids[x] < 0) ++x;
    return x;
}

// The first x in (from, width) whose id differs from ids[from], or width.
inline int end_of_triangle(const std::int32_t* ids, int from, int width) {
    const __m128i id = _mm_set1_epi32(ids[from]);
    int x = from + 1;
    for (; x + 4 <= width; x += 4) {
        const int same = _mm_movemask_ps(_mm_castsi128_ps(
            _mm_cmpeq_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(ids + x)), id)));
        if (same != 0xF) return x + __builtin_ctz(~same & 0xF);
    }
    while (x < width && ids[x] == ids[from]) ++x;
    return x;
}

// Bit k set (k < n <= 64) where a[k] != b[k]; where a[k] != value; where a[k] < 0.
inline std::uint64_t difference_mask(const std::int32_t* a, const std::int32_t* b, int n) {
    std::uint64_t mask = 0;
    int k = 0;
    for (; k + 4 <= n; k += 4) {
        const int same = _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(a + k)),
                                                                          _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + k)))));
        mask |= std::uint64_t(~same & 0xF) << k;
    }
    for (; k < n; ++k) mask |= std::uint64_t(a[k] != b[k]) << k;
    return mask;
}
inline std::uint64_t difference_mask(const std::int32_t* a, std::int32_t value, int n) {
    std::uint64_t mask = 0;
    int k = 0;
    const __m128i v = _mm_set1_epi32(value);
    for (; k + 4 <= n; k += 4) {
        const int same = _mm_movemask_ps(_mm_castsi128_ps(_mm_cmpeq_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(a + k)), v)));
        mask |= std::uint64_t(~same & 0xF) << k;
    }
    for (; k < n; ++k) mask |= std::uint64_t(a[k] != value) << k;
    return mask;
}
inline std::uint64_t sign_mask(const std::int32_t* a, int n) {
    std::uint64_t mask = 0;
    int k = 0;
    for (; k + 4 <= n; k += 4)
        mask |= std::uint64_t(_mm_movemask_ps(_mm_castsi128_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(a + k))))) << k;
    for (; k < n; ++k) mask |= std::uint64_t(a[k] < 0) << k;
    return mask;
}

}  // namespace adaptive
