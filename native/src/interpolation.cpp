#include "interpolation.h"

namespace adaptive {

void interpolate_run(int first, int last, const std::uint8_t* computed, Vec3* values) {
    int a = first;
    while (a < last) {
        int b = a + 1;
        while (!computed[b]) ++b;
        for (int x = a + 1; x < b; ++x) values[x] = interpolate_linear(values[a], values[b], a, b, x);
        a = b;
    }
}

}  // namespace adaptive
