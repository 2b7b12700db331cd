// Visibility (SPEC 1.3, 2): every pixel's nearest triangle, resolved before any lighting.
#pragma once

#include <algorithm>
#include <cstdint>
#include <vector>

#include "buffer.h"
#include "cpu_features.h"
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

}  // namespace adaptive
