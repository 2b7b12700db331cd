// Writing the frame's image rows with streaming stores: each frame writes the whole image once
// and reads none of it back, so ordinary stores would first read every cache line they fill
// (twice the memory traffic) and push the worker's own data out of the cache. Whole cache lines go
// out as non-temporal stores, a row's unaligned head and tail as plain ones; the bytes are the
// same. Every image the core writes is float-aligned (its own, or a caller's array, which the
// bindings refuse otherwise). A worker calls streamed_writes_done() before its results are read
// (the stores are weakly ordered).
#pragma once

#include <cstddef>
#include <cstdint>

#include <emmintrin.h>

namespace adaptive {

namespace frame_writes_detail {

constexpr std::size_t line_floats = 64 / sizeof(float);

// dst[k] = value_at(k) for k < n; four at a time, lanes_at(k) holding k .. k + 3, on whole lines.
template <typename ValueAt, typename LanesAt>
inline void stream_floats(float* dst, std::size_t n, ValueAt&& value_at, LanesAt&& lanes_at) {
    const std::size_t off = (reinterpret_cast<std::uintptr_t>(dst) / sizeof(float)) % line_floats;
    std::size_t k = off == 0 ? 0 : line_floats - off;  // floats before the first line boundary
    if (k > n) k = n;
    for (std::size_t i = 0; i < k; ++i) dst[i] = value_at(i);
    for (; k + line_floats <= n; k += line_floats)
        for (std::size_t j = 0; j < line_floats; j += 4) _mm_stream_ps(dst + k + j, lanes_at(k + j));
    for (; k < n; ++k) dst[k] = value_at(k);
}

}  // namespace frame_writes_detail

// n zeros from dst on.
inline void stream_zeros(float* dst, std::size_t n) {
    frame_writes_detail::stream_floats(dst, n, [](std::size_t) { return 0.f; }, [](std::size_t) { return _mm_setzero_ps(); });
}

// n floats from src to dst.
inline void stream_copy(float* dst, const float* src, std::size_t n) {
    frame_writes_detail::stream_floats(dst, n, [src](std::size_t k) { return src[k]; },
                                       [src](std::size_t k) { return _mm_loadu_ps(src + k); });
}

// Orders this thread's streamed stores before whatever it does next (a worker's last act).
inline void streamed_writes_done() { _mm_sfence(); }

}  // namespace adaptive
