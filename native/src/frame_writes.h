// Writing the frame's image rows with streaming stores: each frame writes the whole image once
// and reads none of it back, so ordinary stores would first read every cache line they fill
// (twice the memory traffic) and push the worker's own data out of the cache. Whole cache lines go
// out as non-temporal stores, a row's unaligned head and tail as plain ones; the bytes are the
// same. A worker calls streamed_writes_done() before its results are read (the stores are weakly
// ordered).
#pragma once

#include <cstddef>
#include <cstdint>

#include <emmintrin.h>

namespace adaptive {

namespace frame_writes_detail {

constexpr std::size_t line_floats = 64 / sizeof(float);

// Floats before p reaches a cache line, at most n.
inline std::size_t to_line(const float* p, std::size_t n) {
    const std::size_t off = (reinterpret_cast<std::uintptr_t>(p) / sizeof(float)) % line_floats;
    const std::size_t head = off == 0 ? 0 : line_floats - off;
    return head < n ? head : n;
}

}  // namespace frame_writes_detail

// n zeros from dst on.
inline void stream_zeros(float* dst, std::size_t n) {
    using namespace frame_writes_detail;
    // A float's address is a multiple of 4, so whole lines start where to_line says.
    if (reinterpret_cast<std::uintptr_t>(dst) % sizeof(float) != 0) {
        for (std::size_t k = 0; k < n; ++k) dst[k] = 0.f;
        return;
    }
    std::size_t k = to_line(dst, n);
    for (std::size_t i = 0; i < k; ++i) dst[i] = 0.f;
    const __m128 zero = _mm_setzero_ps();
    for (; k + line_floats <= n; k += line_floats)
        for (std::size_t j = 0; j < line_floats; j += 4) _mm_stream_ps(dst + k + j, zero);
    for (; k < n; ++k) dst[k] = 0.f;
}

// n floats from src to dst.
inline void stream_copy(float* dst, const float* src, std::size_t n) {
    using namespace frame_writes_detail;
    if (reinterpret_cast<std::uintptr_t>(dst) % sizeof(float) != 0) {
        for (std::size_t k = 0; k < n; ++k) dst[k] = src[k];
        return;
    }
    std::size_t k = to_line(dst, n);
    for (std::size_t i = 0; i < k; ++i) dst[i] = src[i];
    for (; k + line_floats <= n; k += line_floats)
        for (std::size_t j = 0; j < line_floats; j += 4) _mm_stream_ps(dst + k + j, _mm_loadu_ps(src + k + j));
    for (; k < n; ++k) dst[k] = src[k];
}

// Orders this thread's streamed stores before whatever it does next (a worker's last act).
inline void streamed_writes_done() { _mm_sfence(); }

}  // namespace adaptive
