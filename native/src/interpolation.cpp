#include "interpolation.h"

#include <emmintrin.h>

#include <cstring>

namespace adaptive {

namespace {
// interpolate_linear's arithmetic for pixels [from, to) between samples a and b: va + (vb - va) * f,
// f = (x - a) / (b - a). Four pixels at a time, their twelve floats in three vectors: one division
// of four lanes, and the blend's lanes lined up with the pixels' channels by shuffles. Every lane is
// the scalar operation on the same operands, so the bits are interpolate_linear's.
void blend_between(const Vec3& va, const Vec3& vb, int a, int b, int from, int to, Vec3* values) {
    const Vec3 d = vb - va;
    const float span = float(b - a);
    int x = from;
    if (to - x >= 4) {
        const __m128 base0 = _mm_setr_ps(va.x, va.y, va.z, va.x), base1 = _mm_setr_ps(va.y, va.z, va.x, va.y),
                     base2 = _mm_setr_ps(va.z, va.x, va.y, va.z);
        const __m128 step0 = _mm_setr_ps(d.x, d.y, d.z, d.x), step1 = _mm_setr_ps(d.y, d.z, d.x, d.y),
                     step2 = _mm_setr_ps(d.z, d.x, d.y, d.z);
        const __m128 denominator = _mm_set1_ps(span);
        for (; x + 4 <= to; x += 4) {
            const __m128 offsets = _mm_setr_ps(float(x - a), float(x + 1 - a), float(x + 2 - a), float(x + 3 - a));
            const __m128 f = _mm_div_ps(offsets, denominator);
            const __m128 f0 = _mm_shuffle_ps(f, f, _MM_SHUFFLE(1, 0, 0, 0));  // f0 f0 f0 f1
            const __m128 f1 = _mm_shuffle_ps(f, f, _MM_SHUFFLE(2, 2, 1, 1));  // f1 f1 f2 f2
            const __m128 f2 = _mm_shuffle_ps(f, f, _MM_SHUFFLE(3, 3, 3, 2));  // f2 f3 f3 f3
            float* out = &values[x].x;
            _mm_storeu_ps(out, _mm_add_ps(base0, _mm_mul_ps(step0, f0)));
            _mm_storeu_ps(out + 4, _mm_add_ps(base1, _mm_mul_ps(step1, f1)));
            _mm_storeu_ps(out + 8, _mm_add_ps(base2, _mm_mul_ps(step2, f2)));
        }
    }
    for (; x < to; ++x) values[x] = interpolate_linear(va, vb, a, b, x);
}
}  // namespace

void blend_row(const Vec3* top, const Vec3* rise, float f, int count, const std::uint8_t* computed, Vec3* values) {
    // Four pixels at a time where none of them is a sample: twelve floats, lane by lane the scalar
    // operations (the same bits).
    const __m128 factor = _mm_set1_ps(f);
    int x = 0;
    for (; x + 4 <= count; x += 4) {
        std::uint32_t samples;
        std::memcpy(&samples, computed + x, sizeof samples);
        if (samples != 0) {
            for (int k = x; k < x + 4; ++k)
                if (!computed[k]) values[k] = top[k] + rise[k] * f;
            continue;
        }
        const float* t = &top[x].x;
        const float* r = &rise[x].x;
        float* out = &values[x].x;
        for (int j = 0; j < 12; j += 4)
            _mm_storeu_ps(out + j, _mm_add_ps(_mm_loadu_ps(t + j), _mm_mul_ps(_mm_loadu_ps(r + j), factor)));
    }
    for (; x < count; ++x)
        if (!computed[x]) values[x] = top[x] + rise[x] * f;
}

void interpolate_run(int first, int last, const std::uint8_t* computed, Vec3* values) {
    static_assert(sizeof(Vec3) == 3 * sizeof(float), "a row of Vec3 is a row of floats");
    int a = first;
    while (a < last) {
        int b = a + 1;
        while (!computed[b]) ++b;
        if (b > a + 1) blend_between(values[a], values[b], a, b, a + 1, b, values);
        a = b;
    }
}

}  // namespace adaptive
