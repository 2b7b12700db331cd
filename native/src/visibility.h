// Visibility (SPEC 1.3, 2): every pixel's nearest triangle, resolved before any lighting.
#pragma once

#include <emmintrin.h>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "util/buffer.h"
#include "util/cpu_features.h"
#include "scene.h"

namespace adaptive {

struct VisibilityBuffer {
    int width = 0, height = 0;
    Buffer<std::int32_t> triangle_id;  // row-major, row 0 at the top; -1 is background
    std::vector<std::int32_t> visible;  // the triangles that show in at least one pixel, ascending
    // Per row, the columns [covered_begin, covered_end) hold every covered pixel (both 0 on an empty row).
    std::vector<std::int32_t> covered_begin, covered_end;

    // The visible triangle at pixel (x, y), -1 for background.
    std::int32_t id_at(int x, int y) const { return triangle_id[std::size_t(y) * width + x]; }
};

// Clips every triangle against the near plane (and a guard band far outside the image),
// rasterises it with the top-left fill rule in exact fixed point, and keeps per pixel the
// smallest depth, ties going to the lower triangle index.
// Its vector code runs with `isa` (baseline, avx2 or avx512; the same bytes with each).
VisibilityBuffer resolve_visibility(const Scene& scene, int threads, InstructionSet isa,
                                    std::int32_t* triangle_id_into = nullptr);

// Perspective-correct barycentrics of the pixel centre (column + 0.5, row + 0.5).
inline void pixel_barycentrics(const Triangle& tri, int column, int row, double out[3]) {
    const double px = column + 0.5, py = row + 0.5;
    double u[3];
    for (int k = 0; k < 3; ++k) u[k] = tri.bary[k][0] * px + tri.bary[k][1] * py + tri.bary[k][2];
    const double sum = u[0] + u[1] + u[2];
    const double inv = sum != 0.0 ? 1.0 / sum : 0.0;
    for (int k = 0; k < 3; ++k) out[k] = u[k] * inv;
}

// The barycentrics the shading takes at a pixel centre: a centre may sit a snapping step outside the
// triangle, so they are clamped into it and renormalised (local light analysis over the triangle
// then stays exact), and rounded to float.
inline void shaded_barycentrics(const Triangle& tri, int column, int row, float out[3]) {
    double b[3];
    pixel_barycentrics(tri, column, row, b);
    for (double& v : b) v = std::max(v, 0.0);
    const double sum = b[0] + b[1] + b[2];
    const double inv = sum > 0.0 ? 1.0 / sum : 0.0;
    for (int k = 0; k < 3; ++k) out[k] = float(b[k] * inv);
}

// shaded_barycentrics at two pixels (of triangles ta and tb) side by side in SSE2 lanes (x86-64's
// baseline), each operation the one it runs on that value: the same bits. b[k] holds corner k's
// weight for the first pixel in lane 0 and for the second in lane 1.
inline void shaded_barycentrics_pair(const Triangle& ta, int xa, int ya, const Triangle& tb, int xb, int yb, __m128 b[3]) {
    const __m128d zero = _mm_setzero_pd(), one = _mm_set1_pd(1.0);
    const __m128d px = _mm_setr_pd(xa + 0.5, xb + 0.5), py = _mm_setr_pd(ya + 0.5, yb + 0.5);
    __m128d u[3];
    for (int k = 0; k < 3; ++k)
        u[k] = _mm_add_pd(_mm_add_pd(_mm_mul_pd(_mm_setr_pd(ta.bary[k][0], tb.bary[k][0]), px),
                                     _mm_mul_pd(_mm_setr_pd(ta.bary[k][1], tb.bary[k][1]), py)),
                          _mm_setr_pd(ta.bary[k][2], tb.bary[k][2]));
    // 1 / v where `usable`, else 0.
    const auto inverse_where = [&](__m128d v, __m128d usable) { return _mm_and_pd(usable, _mm_div_pd(one, v)); };
    const __m128d sum = _mm_add_pd(_mm_add_pd(u[0], u[1]), u[2]);
    const __m128d inv = inverse_where(sum, _mm_cmpneq_pd(sum, zero));
    for (__m128d& v : u) {
        v = _mm_mul_pd(v, inv);
        v = _mm_andnot_pd(_mm_cmplt_pd(v, zero), v);  // std::max(v, 0.0): NaN and -0 kept
    }
    const __m128d clamped_sum = _mm_add_pd(_mm_add_pd(u[0], u[1]), u[2]);
    const __m128d clamped_inv = inverse_where(clamped_sum, _mm_cmpgt_pd(clamped_sum, zero));
    for (int k = 0; k < 3; ++k) b[k] = _mm_cvtpd_ps(_mm_mul_pd(u[k], clamped_inv));
}

}  // namespace adaptive
