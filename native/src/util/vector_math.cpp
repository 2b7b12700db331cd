#include "util/vector_math.h"

#include <utility>

namespace adaptive {

bool invert(const Mat4& a, Mat4& inverse) {
    // Gauss-Jordan elimination with partial pivoting, in double.
    double w[4][8];
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) {
            w[i][j] = a.m[i][j];
            w[i][j + 4] = (i == j) ? 1.0 : 0.0;
        }
    for (int col = 0; col < 4; ++col) {
        int pivot = col;
        for (int r = col + 1; r < 4; ++r)
            if (std::fabs(w[r][col]) > std::fabs(w[pivot][col])) pivot = r;
        if (!(std::fabs(w[pivot][col]) > 1e-300)) return false;
        if (pivot != col)
            for (int j = 0; j < 8; ++j) std::swap(w[col][j], w[pivot][j]);
        const double inv = 1.0 / w[col][col];
        for (int j = 0; j < 8; ++j) w[col][j] *= inv;
        for (int r = 0; r < 4; ++r) {
            if (r == col) continue;
            const double f = w[r][col];
            if (f == 0.0) continue;
            for (int j = 0; j < 8; ++j) w[r][j] -= f * w[col][j];
        }
    }
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) inverse.m[i][j] = w[i][j + 4];
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j)
            if (!std::isfinite(inverse.m[i][j])) return false;
    return true;
}

}  // namespace adaptive
