// Writing the frame's rows with streaming stores: each frame writes the whole image (and the
// background of its triangle ids) once and reads none of it back, so ordinary stores would first read
// every cache line they fill (twice the memory traffic) and push the worker's own data out of the
// cache. Whole cache lines go out as non-temporal stores, a row's unaligned head and tail as plain
// ones; the bytes are the same. Every array the core writes is aligned to its element (its own, or
// a caller's, which the bindings refuse otherwise). A worker calls streamed_writes_done() before its
// results are read (the stores are weakly ordered).
#pragma once

#include <cstddef>
#include <cstdint>

#include <emmintrin.h>

namespace adaptive {

namespace frame_writes_detail {

// dst[k] = value_at(k) for k < n, for 4-byte elements; on whole lines, stream_four(dst + k, k) stores
// elements k .. k + 3.
template <typename T, typename ValueAt, typename StreamFour>
inline void stream_words(T* dst, std::size_t n, ValueAt&& value_at, StreamFour&& stream_four) {
    static_assert(sizeof(T) == 4, "four elements a 16-byte store");
    constexpr std::size_t line = 64 / sizeof(T);
    const std::size_t off = (reinterpret_cast<std::uintptr_t>(dst) / sizeof(T)) % line;
    std::size_t k = off == 0 ? 0 : line - off;  // elements before the first line boundary
    if (k > n) k = n;
    for (std::size_t i = 0; i < k; ++i) dst[i] = value_at(i);
    for (; k + line <= n; k += line)
        for (std::size_t j = 0; j < line; j += 4) stream_four(dst + k + j, k + j);
    for (; k < n; ++k) dst[k] = value_at(k);
}

}  // namespace frame_writes_detail

// n zeros from dst on.
inline void stream_zeros(float* dst, std::size_t n) {
    frame_writes_detail::stream_words(dst, n, [](std::size_t) { return 0.f; },
                                      [](float* at, std::size_t) { _mm_stream_ps(at, _mm_setzero_ps()); });
}

// n floats from src to dst.
inline void stream_copy(float* dst, const float* src, std::size_t n) {
    frame_writes_detail::stream_words(dst, n, [src](std::size_t k) { return src[k]; },
                                      [src](float* at, std::size_t k) { _mm_stream_ps(at, _mm_loadu_ps(src + k)); });
}

// n copies of `value` from dst on.
inline void stream_fill(std::int32_t* dst, std::size_t n, std::int32_t value) {
    const __m128i four = _mm_set1_epi32(value);
    frame_writes_detail::stream_words(dst, n, [value](std::size_t) { return value; },
                                      [four](std::int32_t* at, std::size_t) { _mm_stream_si128(reinterpret_cast<__m128i*>(at), four); });
}

// Orders this thread's streamed stores before whatever it does next (a worker's last act).
inline void streamed_writes_done() { _mm_sfence(); }

}  // namespace adaptive
