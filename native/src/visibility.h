// Visibility (SPEC 1.3, 2): every pixel's nearest triangle, resolved before any lighting.
#pragma once

#include <cstdint>
#include <vector>

#include "scene.h"

namespace ass {

struct VisibilityBuffer {
    int width = 0, height = 0;
    std::vector<std::int32_t> triangle_id;  // row-major, row 0 at the top; -1 is background
    std::vector<float> depth;               // camera-space distance along -Z of the visible surface
};

// Clips every triangle against the near plane (and a guard band far outside the image),
// rasterises it with the top-left fill rule in exact fixed point, and keeps per pixel the
// smallest depth, ties going to the lower triangle index.
VisibilityBuffer resolve_visibility(const Scene& scene, int threads);

// Perspective-correct barycentrics of the pixel centre (column + 0.5, row + 0.5).
void pixel_barycentrics(const Triangle& tri, int column, int row, double out[3]);

}  // namespace ass
