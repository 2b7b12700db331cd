#include "visibility.h"

#include <algorithm>
#include <cmath>
#include <limits>

// GCC 12's AVX-512 headers warn about their own deliberately undefined registers (GCC bug 105593).
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop

#include "util/frame_writes.h"
#include "util/id_rows.h"
#include "util/parallel.h"

namespace adaptive {

namespace {

constexpr int subpixel_bits = 8;
constexpr std::int64_t subpixel_one = std::int64_t(1) << subpixel_bits;
constexpr int band_rows = 8;

struct ClipVertex {
    double c[4];  // clip-space x, y, z, w
};

// A piece of a clipped triangle in snapped screen coordinates, oriented so that its edge
// functions are positive inside.
struct ScreenTriangle {
    std::int32_t x[3], y[3];  // within the guard band: below 2^28 in magnitude
    std::int32_t triangle;
    int row_min, row_max, column_min, column_max;
    // Wound on screen as a Blender back face (its front faces run counter-clockwise in NDC): for a
    // closed mesh seen from outside, a face turned away. Merged after the others, and passed over
    // where the depths already there are all nearer than it can be (depth_floor_of).
    bool turned_away;
};

// A float no greater than the depth merge_row computes at any pixel centre inside `st`, or -inf
// where none is proved. The depth there is the ratio of two affine functions of the pixel
// position, evaluated with three roundings each: within `slack` (far above 3 units in the last
// place) of the sums of their terms' magnitudes. With the denominator positive over the triangle,
// the exact ratio's least value is at a corner, and the evaluated one is bounded from it.
float depth_floor_of(const Triangle& tri, const ScreenTriangle& st) {
    constexpr double slack = 1e-14;
    const double* dn = tri.depth_numerator;
    double dd[3];
    tri.depth_denominator(dd);
    double reach_x = 0, reach_y = 0;
    for (int k = 0; k < 3; ++k) {
        reach_x = std::max(reach_x, std::fabs(double(st.x[k]) / subpixel_one) + 1.0);
        reach_y = std::max(reach_y, std::fabs(double(st.y[k]) / subpixel_one) + 1.0);
    }
    const double num_error = slack * (std::fabs(dn[0]) * reach_x + std::fabs(dn[1]) * reach_y + std::fabs(dn[2]));
    const double den_error = slack * (std::fabs(dd[0]) * reach_x + std::fabs(dd[1]) * reach_y + std::fabs(dd[2]));
    const float none = -std::numeric_limits<float>::infinity();
    double den_low = std::numeric_limits<double>::infinity(), ratio_low = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3; ++k) {
        const double px = double(st.x[k]) / subpixel_one, py = double(st.y[k]) / subpixel_one;
        const double den = dd[0] * px + dd[1] * py + dd[2], num = dn[0] * px + dn[1] * py + dn[2];
        if (!(num - num_error > 0.0)) return none;
        den_low = std::min(den_low, den - den_error);
        ratio_low = std::min(ratio_low, (num - num_error) / (den + den_error));
    }
    // At a pixel, (ratio * den - num_error) / (den + den_error) grows with den and with the ratio.
    const double least = ratio_low * den_low;
    if (!(den_low > den_error) || !(num_error < 0.5 * least) || !std::isfinite(least)) return none;
    const double bound = (least - num_error) / (den_low + den_error) * (1.0 - 1e-12);
    float f = float(bound);
    if (double(f) > bound) f = std::nextafter(f, none);
    return f;
}

// Clip planes as signed distances: near (z >= -w), w > 0, and a guard band that keeps
// snapped coordinates small enough for exact 64-bit edge functions. The guard band lies far
// outside the image, so its new edges never touch a pixel.
struct ClipPlanes {
    double guard_x, guard_y;
    static constexpr int count = 6;
    double distance(int plane, const ClipVertex& v) const {
        const double x = v.c[0], y = v.c[1], z = v.c[2], w = v.c[3];
        switch (plane) {
            case 0: return z + w;
            case 1: return w - 1e-30;
            case 2: return guard_x * w + x;
            case 3: return guard_x * w - x;
            case 4: return guard_y * w + y;
            default: return guard_y * w - y;
        }
    }
};

// Always computed from the inside vertex towards the outside one, so the two triangles on a
// shared edge get bit-identical clipped points and stay watertight.
ClipVertex intersect(const ClipPlanes& planes, int plane, const ClipVertex& inside, const ClipVertex& outside) {
    const double di = planes.distance(plane, inside), dout = planes.distance(plane, outside);
    const double t = di / (di - dout);
    ClipVertex r;
    for (int k = 0; k < 4; ++k) r.c[k] = inside.c[k] + t * (outside.c[k] - inside.c[k]);
    return r;
}

int clip_polygon(const ClipPlanes& planes, ClipVertex* poly, int n) {
    // Most triangles lie inside every plane (kept as they are) or wholly outside one (gone): what
    // the clipping loop below gives them too, without its copies.
    bool inside_all = true;
    for (int plane = 0; plane < ClipPlanes::count; ++plane) {
        int inside = 0;
        for (int i = 0; i < n; ++i) inside += planes.distance(plane, poly[i]) >= 0.0;
        if (inside == 0) return 0;
        inside_all &= inside == n;
    }
    if (inside_all) return n;
    ClipVertex scratch[16];
    for (int plane = 0; plane < ClipPlanes::count && n > 0; ++plane) {
        int m = 0;
        for (int i = 0; i < n; ++i) {
            const ClipVertex& cur = poly[i];
            const ClipVertex& prev = poly[(i + n - 1) % n];
            const bool cur_in = planes.distance(plane, cur) >= 0.0;
            const bool prev_in = planes.distance(plane, prev) >= 0.0;
            if (cur_in) {
                if (!prev_in) scratch[m++] = intersect(planes, plane, cur, prev);
                scratch[m++] = cur;
            } else if (prev_in) {
                scratch[m++] = intersect(planes, plane, prev, cur);
            }
        }
        std::copy(scratch, scratch + m, poly);
        n = m;
    }
    return n;
}

inline std::int64_t edge_function(std::int64_t ax, std::int64_t ay, std::int64_t bx, std::int64_t by, std::int64_t px,
                                  std::int64_t py) {
    return (bx - ax) * (py - ay) - (by - ay) * (px - ax);
}

// Top-left rule for edges of positively oriented triangles in y-down screen space: a left
// edge goes up, a top edge is horizontal and goes right.
inline bool is_top_left(std::int64_t dx, std::int64_t dy) { return dy < 0 || (dy == 0 && dx > 0); }

// First pixel index whose centre is at or after the snapped coordinate v.
inline int first_pixel_at_or_after(std::int64_t v) {
    const std::int64_t half = subpixel_one / 2;
    // centre of pixel j is j * one + half; want smallest j with that >= v.
    const std::int64_t num = v - half;
    return int(num >= 0 ? (num + subpixel_one - 1) / subpixel_one : -((-num) / subpixel_one));
}
inline int last_pixel_at_or_before(std::int64_t v) {
    const std::int64_t half = subpixel_one / 2;
    const std::int64_t num = v - half;
    return int(num >= 0 ? num / subpixel_one : -((-num + subpixel_one - 1) / subpixel_one));
}

// std::llround without the library call, for |v| below 2^52 (the guard band keeps snapped
// coordinates near 2^28): truncate, then step away from zero when the dropped part is at least a
// half. v - trunc(v) is exact there, so this rounds exactly as llround does.
inline std::int64_t round_half_away(double v) {
    const std::int64_t whole = std::int64_t(v);
    const double rest = v - double(whole);
    return whole + (rest >= 0.5 ? 1 : 0) - (rest <= -0.5 ? 1 : 0);
}

// The screen triangles of chunks of triangles, each chunk's in triangle order: the first ones (as
// many as the chunk has triangles; clipping rarely makes more) in one array for all chunks, from
// the frame's memory; any beyond in the chunk's own list.
class ChunkPieces {
public:
    ChunkPieces(std::size_t triangles, MemoryPool* memory)
        : slots_(triangles, memory), filled_(std::size_t(chunk_count(triangles)), 0), more_(filled_.size()) {}
    std::size_t chunks() const { return filled_.size(); }
    // Where chunk c's pieces go, one after another (chunk c's triangles are parallel_for_chunks').
    struct Writer {
        ScreenTriangle* slots;
        std::size_t capacity;
        std::size_t& used;
        std::vector<ScreenTriangle>& more;
        void push_back(const ScreenTriangle& st) {
            if (used < capacity) slots[used++] = st;
            else more.push_back(st);
        }
    };
    Writer writer(int c) {
        const std::size_t begin = first_slot(c), end = std::min(slots_.size(), begin + chunk_items);
        return {slots_.data() + begin, end - begin, filled_[std::size_t(c)], more_[std::size_t(c)]};
    }
    template <typename Visit>
    void for_each(int c, Visit&& visit) const {
        const ScreenTriangle* first = slots_.data() + first_slot(c);
        for (std::size_t i = 0; i < filled_[std::size_t(c)]; ++i) visit(first[i]);
        for (const ScreenTriangle& st : more_[std::size_t(c)]) visit(st);
    }

private:
    static std::size_t first_slot(int c) { return std::size_t(c) * chunk_items; }

    Buffer<ScreenTriangle> slots_;
    std::vector<std::size_t> filled_;
    std::vector<std::vector<ScreenTriangle>> more_;
};

void emit_screen_triangles(const Scene& scene, std::int32_t id, const ClipVertex* poly, int n, ChunkPieces::Writer& out) {
    const int width = scene.camera.width, height = scene.camera.height;
    std::int64_t sx[16], sy[16];
    for (int i = 0; i < n; ++i) {
        const double inv_w = 1.0 / poly[i].c[3];
        const double px = (poly[i].c[0] * inv_w + 1.0) * 0.5 * width;
        const double py = (1.0 - poly[i].c[1] * inv_w) * 0.5 * height;
        sx[i] = round_half_away(px * double(subpixel_one));
        sy[i] = round_half_away(py * double(subpixel_one));
    }
    for (int i = 1; i + 1 < n; ++i) {
        ScreenTriangle st;
        st.x[0] = sx[0], st.y[0] = sy[0];
        st.x[1] = sx[i], st.y[1] = sy[i];
        st.x[2] = sx[i + 1], st.y[2] = sy[i + 1];
        const std::int64_t area = edge_function(st.x[0], st.y[0], st.x[1], st.y[1], st.x[2], st.y[2]);
        if (area == 0) continue;
        st.turned_away = area > 0;
        if (area < 0) {
            std::swap(st.x[1], st.x[2]);
            std::swap(st.y[1], st.y[2]);
        }
        st.triangle = id;
        st.column_min = std::max(0, first_pixel_at_or_after(std::min({st.x[0], st.x[1], st.x[2]})));
        st.column_max = std::min(width - 1, last_pixel_at_or_before(std::max({st.x[0], st.x[1], st.x[2]})));
        st.row_min = std::max(0, first_pixel_at_or_after(std::min({st.y[0], st.y[1], st.y[2]})));
        st.row_max = std::min(height - 1, last_pixel_at_or_before(std::max({st.y[0], st.y[1], st.y[2]})));
        if (st.column_min > st.column_max || st.row_min > st.row_max) continue;
        out.push_back(st);
    }
}

// Floor of a / b for b > 0, exact for negative a.
inline std::int64_t floor_div(std::int64_t a, std::int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

// floor(n / d) for d > 0 while n grows by a constant step each row: one division to start, then
// exact integer stepping (quotient and remainder) instead of a division per row.
struct SteppedFloor {
    std::int64_t quotient = 0, remainder = 0, divisor = 1, step_quotient = 0, step_remainder = 0;
    SteppedFloor(std::int64_t n, std::int64_t d, std::int64_t step) : divisor(d) {
        quotient = floor_div(n, d), remainder = n - quotient * d;
        step_quotient = floor_div(step, d), step_remainder = step - step_quotient * d;
    }
    void next() {  // the carry as a select, not a branch: it changes every few rows along an edge
        quotient += step_quotient, remainder += step_remainder;
        const bool carry = remainder >= divisor;
        remainder -= carry ? divisor : 0, quotient += carry;
    }
};

// A worker's band of rows while it is rasterised: depths and triangle ids, `stride` entries a row
// (the width rounded up to whole blocks of merge_block, so that a block never leaves its row).
constexpr int merge_block = 8;
struct Band {
    int stride = 0;
    std::vector<float> depth;
    std::vector<std::int32_t> ids;
    std::vector<float> farthest;  // per row and block: the farthest depth there once the first pieces are in
    // Per row, the blocks [reach_begin, reach_end) that pieces have reached: only there are ids kept
    // (-1 from when a piece first reaches them); the rest of the row is background. A mesh that
    // covers a third of the frame is not cleared, scanned and copied across all of it.
    std::vector<int> reach_begin, reach_end;

    // Row `row` (of the band) is about to merge columns [first, last]: their blocks are reached.
    void reach(int row, int first, int last) {
        const int b0 = first / merge_block, b1 = last / merge_block + 1;
        int& begin = reach_begin[std::size_t(row)];
        int& end = reach_end[std::size_t(row)];
        std::int32_t* row_ids = ids.data() + std::size_t(row) * stride;
        const auto clear = [&](int from, int to) { std::fill(row_ids + from * merge_block, row_ids + to * merge_block, -1); };
        if (begin >= end) {
            clear(b0, b1), begin = b0, end = b1;
            return;
        }
        if (b0 < begin) clear(b0, begin), begin = b0;
        if (b1 > end) clear(end, b1), end = b1;
    }
};

// The depth of triangle `id` at column `col` of a row (ny = dn[1] * py, dy = dd[1] * py): the same
// expression in every lane of every instruction set. Where the plane is edge-on (den == 0) the
// depth is 0; dividing by 1 there keeps the lanes free of branches.
__attribute__((always_inline)) inline float depth_at(const double* dn, const double* dd, double ny, double dy, int col) {
    const double px = col + 0.5;
    const double den = dd[0] * px + dy + dd[2];
    const double num = dn[0] * px + ny + dn[2];
    const double quotient = num / (den != 0.0 ? den : 1.0);
    return den != 0.0 ? float(quotient) : 0.f;
}

// Depth-tests pixels [first, last] of one band row against triangle `id`; the nearest depth wins,
// an exact tie the lower id (a lexicographic minimum, so the order triangles come in never matters).
// Baseline: one column at a time, without branches.
__attribute__((always_inline)) inline void merge_row_baseline(const double* dn, const double* dd, double py, int first,
                                                              int last, std::int32_t id, std::int32_t* ids, float* depths) {
    const double ny = dn[1] * py, dy = dd[1] * py;
    for (int col = first; col <= last; ++col) {
        const float depth = depth_at(dn, dd, ny, dy, col);
        const std::int32_t current = ids[col];
        const float nearest = depths[col];
        const bool take = (current < 0) | (depth < nearest) | ((depth == nearest) & (id < current));
        ids[col] = take ? id : current;
        depths[col] = take ? depth : nearest;
    }
}

// AVX2 and AVX-512: whole blocks of merge_block columns from the block holding `first`, the columns
// outside [first, last] masked off (the band's rows are padded to whole blocks). The doubles run in
// two halves of four (AVX2) or one vector of eight (AVX-512), each lane as depth_at.
#define MERGE_TARGET(set) __attribute__((target(set), always_inline)) inline
MERGE_TARGET("avx2") __m256d depth_numbers_avx2(const double* c, double row_term, __m256d px) {
    return _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(_mm256_set1_pd(c[0]), px), _mm256_set1_pd(row_term)),
                         _mm256_set1_pd(c[2]));
}
MERGE_TARGET("avx2") __m128 depths_avx2(const double* dn, const double* dd, double ny, double dy, __m256d px) {
    const __m256d den = depth_numbers_avx2(dd, dy, px), num = depth_numbers_avx2(dn, ny, px);
    const __m256d flat = _mm256_cmp_pd(den, _mm256_setzero_pd(), _CMP_EQ_OQ);
    const __m256d quotient = _mm256_div_pd(num, _mm256_blendv_pd(den, _mm256_set1_pd(1.0), flat));
    return _mm256_cvtpd_ps(_mm256_blendv_pd(quotient, _mm256_setzero_pd(), flat));
}
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"  // GCC bug 105593, as above
MERGE_TARGET("avx512f") __m256 depths_avx512(const double* dn, const double* dd, double ny, double dy, __m256i column) {
    const __m512d px = _mm512_add_pd(_mm512_cvtepi32_pd(column), _mm512_set1_pd(0.5));
    const __m512d den = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(_mm512_set1_pd(dd[0]), px), _mm512_set1_pd(dy)),
                                      _mm512_set1_pd(dd[2]));
    const __m512d num = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(_mm512_set1_pd(dn[0]), px), _mm512_set1_pd(ny)),
                                      _mm512_set1_pd(dn[2]));
    const __mmask8 flat = _mm512_cmp_pd_mask(den, _mm512_setzero_pd(), _CMP_EQ_OQ);
    const __m512d quotient = _mm512_div_pd(num, _mm512_mask_blend_pd(flat, den, _mm512_set1_pd(1.0)));
    return _mm512_cvtpd_ps(_mm512_mask_blend_pd(flat, quotient, _mm512_setzero_pd()));
}
// The lexicographic minimum of one block, in 8 lanes of AVX2 integer and float compares.
MERGE_TARGET("avx2") void merge_block_lanes(__m256 depth, __m256i column, int first, int last, std::int32_t id,
                                            std::int32_t* ids, float* depths) {
    const __m256i current = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(ids));
    const __m256 nearest = _mm256_loadu_ps(depths);
    const __m256i mine = _mm256_set1_epi32(id);
    const __m256i inside = _mm256_andnot_si256(
        _mm256_or_si256(_mm256_cmpgt_epi32(_mm256_set1_epi32(first), column), _mm256_cmpgt_epi32(column, _mm256_set1_epi32(last))),
        _mm256_set1_epi32(-1));
    const __m256 nearer = _mm256_cmp_ps(depth, nearest, _CMP_LT_OQ);
    const __m256 tied = _mm256_and_ps(_mm256_cmp_ps(depth, nearest, _CMP_EQ_OQ), _mm256_castsi256_ps(_mm256_cmpgt_epi32(current, mine)));
    const __m256 empty = _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_setzero_si256(), current));
    const __m256 take = _mm256_and_ps(_mm256_castsi256_ps(inside), _mm256_or_ps(empty, _mm256_or_ps(nearer, tied)));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(ids),
                        _mm256_castps_si256(_mm256_blendv_ps(_mm256_castsi256_ps(current), _mm256_castsi256_ps(mine), take)));
    _mm256_storeu_ps(depths, _mm256_blendv_ps(nearest, depth, take));
}
// A row of a few pixels (a small triangle's) costs less one column at a time, with the same bits.
constexpr int short_row = 3;
#define MERGE_BLOCKS(depths_of_block)                                                                   \
    if (last - first < short_row) return merge_row_baseline(dn, dd, py, first, last, id, ids, depths); \
    const double ny = dn[1] * py, dy = dd[1] * py;                                                     \
    const __m256i lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);                                   \
    for (int b = first - first % merge_block; b <= last; b += merge_block) {                            \
        const __m256i column = _mm256_add_epi32(_mm256_set1_epi32(b), lane);                           \
        merge_block_lanes(depths_of_block, column, first, last, id, ids + b, depths + b);              \
    }
__attribute__((target("avx2"))) void merge_row_avx2(const double* dn, const double* dd, double py, int first, int last,
                                                    std::int32_t id, std::int32_t* ids, float* depths) {
    MERGE_BLOCKS(_mm256_set_m128(depths_avx2(dn, dd, ny, dy, _mm256_set_pd(b + 7.5, b + 6.5, b + 5.5, b + 4.5)),
                                 depths_avx2(dn, dd, ny, dy, _mm256_set_pd(b + 3.5, b + 2.5, b + 1.5, b + 0.5))))
}
__attribute__((target("avx512f"))) void merge_row_avx512(const double* dn, const double* dd, double py, int first,
                                                        int last, std::int32_t id, std::int32_t* ids, float* depths) {
    MERGE_BLOCKS(depths_avx512(dn, dd, ny, dy, column))
}
#pragma GCC diagnostic pop
#undef MERGE_BLOCKS
#undef MERGE_TARGET

using MergeRow = void (*)(const double*, const double*, double, int, int, std::int32_t, std::int32_t*, float*);

// Rasterises the rows of `st` in [row_begin, row_end) into the band that starts at row_begin.
// Pieces turned away come after the farthest depths are taken, and skip blocks all nearer than they
// can be: no pixel there would take them, so the ids come out as if they had been merged.
template <MergeRow merge, bool turned_away>
__attribute__((always_inline)) inline void rasterize(const Scene& scene, const ScreenTriangle& st, int row_begin,
                                                     int row_end, Band& band) {
    const Triangle& tri = scene.triangles[st.triangle];
    const int r0 = std::max(st.row_min, row_begin), r1 = std::min(st.row_max, row_end - 1);
    if (r0 > r1) return;
    const auto farthest_of_row = [&](int row) {  // per block of the row: see resolve_band
        return band.farthest.data() + std::size_t(row - row_begin) * std::size_t(band.stride / merge_block);
    };
    constexpr float infinity = std::numeric_limits<float>::infinity();
    float depth_floor = -infinity;
    bool floor_known = false;
    // A piece of a few pixels (a large mesh's) is left to the rows: its box would cost about as much.
    constexpr int box_pixels = 16;
    if (turned_away && (r1 - r0 + 1) * (st.column_max - st.column_min + 1) >= box_pixels) {
        // Behind what is there across its whole box (a closed mesh's far side): every row below would
        // pass it over, so its edges are not even set up. Compares, not a running maximum: no chain
        // of dependent operations, and the search ends with the row that holds a block not nearer.
        const int b0 = st.column_min / merge_block, b1 = st.column_max / merge_block;
        depth_floor = depth_floor_of(tri, st), floor_known = true;
        bool behind = depth_floor > -infinity;
        for (int row = r0; row <= r1 && behind; ++row) {
            const float* farthest = farthest_of_row(row);
            for (int b = b0; b <= b1; ++b) behind &= !(farthest[b] >= depth_floor);
        }
        if (behind) return;
    }
    const std::int64_t columns = st.column_max - st.column_min;
    const std::int64_t px0 = st.column_min * subpixel_one + subpixel_one / 2;
    const std::int64_t py0 = r0 * subpixel_one + subpixel_one / 2;
    // Per edge, the columns where e(x) = e + x * step_x passes (e >= bias) are x >= ceil((bias - e) /
    // step_x) = -floor((e - bias) / step_x) for step_x > 0, x <= floor((e - bias) / -step_x) for
    // step_x < 0, and all or none for 0; e grows by step_y a row.
    SteppedFloor lower[3] = {{0, 1, 0}, {0, 1, 0}, {0, 1, 0}}, upper[3] = {{0, 1, 0}, {0, 1, 0}, {0, 1, 0}};
    std::int64_t flat_e[3] = {}, flat_step[3] = {}, flat_bias[3] = {};
    int lower_count = 0, upper_count = 0, flat_count = 0;
    for (int k = 0; k < 3; ++k) {
        // Edge k runs from corner k+1 to corner k+2, opposite corner k.
        const int a = (k + 1) % 3, b = (k + 2) % 3;
        const std::int64_t dx = st.x[b] - st.x[a], dy = st.y[b] - st.y[a];
        const std::int64_t step_x = -dy * subpixel_one, step_y = dx * subpixel_one;
        const std::int64_t bias = is_top_left(dx, dy) ? 0 : 1;
        const std::int64_t e = edge_function(st.x[a], st.y[a], st.x[b], st.y[b], px0, py0);
        if (step_x > 0) {
            lower[lower_count++] = SteppedFloor(e - bias, step_x, step_y);
        } else if (step_x < 0) {
            upper[upper_count++] = SteppedFloor(e - bias, -step_x, step_y);
        } else {
            flat_e[flat_count] = e, flat_step[flat_count] = step_y, flat_bias[flat_count] = bias, ++flat_count;
        }
    }
    const double* dn = tri.depth_numerator;
    double dd[3];
    tri.depth_denominator(dd);
    for (int row = r0; row <= r1; ++row) {
        std::int64_t lo = 0, hi = columns;
        for (int i = 0; i < lower_count; ++i) lo = std::max(lo, -lower[i].quotient);
        for (int i = 0; i < upper_count; ++i) hi = std::min(hi, upper[i].quotient);
        for (int i = 0; i < flat_count; ++i)
            if (flat_e[i] + (row - r0) * flat_step[i] < flat_bias[i]) hi = -1;
        for (int i = 0; i < lower_count; ++i) lower[i].next();
        for (int i = 0; i < upper_count; ++i) upper[i].next();
        if (lo > hi) continue;
        int first = st.column_min + int(lo), last = st.column_min + int(hi);
        if (turned_away) {
            const float* farthest = farthest_of_row(row);
            int b0 = first / merge_block, b1 = last / merge_block;
            // Only a finite depth at an end can be nearer: the floor is worked out when one is met.
            if (!floor_known && (farthest[b0] < infinity || farthest[b1] < infinity))
                depth_floor = depth_floor_of(tri, st), floor_known = true;
            while (b0 <= b1 && farthest[b0] < depth_floor) ++b0;
            while (b1 >= b0 && farthest[b1] < depth_floor) --b1;
            if (b0 > b1) continue;
            first = std::max(first, b0 * merge_block), last = std::min(last, b1 * merge_block + merge_block - 1);
        }
        band.reach(row - row_begin, first, last);
        const std::size_t at = std::size_t(row - row_begin) * band.stride;
        merge(dn, dd, row + 0.5, first, last, st.triangle, band.ids.data() + at, band.depth.data() + at);
    }
}

// One band: the pieces that reach it merged in (those turned away last, past the blocks already
// nearer), then its ids put in the frame, the triangles they name marked in `shown` and each row's
// covered extent noted.
template <MergeRow merge>
__attribute__((always_inline)) inline void resolve_band(const Scene& scene, const ScreenTriangle* const* pieces,
                                                        std::size_t facing, std::size_t turned_away, int row_begin,
                                                        int row_end, Band& band,
                                                        VisibilityBuffer& vis, std::uint8_t* shown) {
    std::int32_t* frame_ids = vis.triangle_id.data();
    const int width = scene.camera.width;
    // Nothing is reached yet. Ids are cleared as pieces reach them (Band::reach), depths never: a
    // pixel without a triangle (-1) takes the first one whatever its depth says.
    std::fill_n(band.reach_begin.begin(), row_end - row_begin, 0);
    std::fill_n(band.reach_end.begin(), row_end - row_begin, 0);
    // A band's pieces come from all over the triangle array (a large mesh's triangles each cover a
    // pixel or two), and each first reads its triangle's depth planes: both are fetched ahead, the
    // piece 16 places and its triangle's planes (the second and third cache lines) 8 places ahead.
    const std::size_t pieces_in_band = facing + turned_away;
    const auto fetch_ahead = [&](std::size_t i) {
        if (i + 16 < pieces_in_band) __builtin_prefetch(pieces[i + 16]);
        if (i + 8 < pieces_in_band) prefetch_triangle(scene.triangles.begin(), pieces[i + 8]->triangle, 1, 2);
    };
    static_assert(offsetof(Triangle, bary) >= 64 && sizeof(Triangle) == 192, "the planes lie in the last two lines");
    for (std::size_t i = 0; i < facing; ++i) {
        fetch_ahead(i);
        rasterize<merge, false>(scene, *pieces[i], row_begin, row_end, band);
    }
    if (turned_away > 0) {
        const int row_blocks = band.stride / merge_block;
        for (int row = 0; row < row_end - row_begin; ++row) {
            float* farthest = band.farthest.data() + std::size_t(row) * row_blocks;
            const int begin = band.reach_begin[std::size_t(row)], end = std::max(begin, band.reach_end[std::size_t(row)]);
            std::fill(farthest, farthest + begin, std::numeric_limits<float>::infinity());  // empty
            for (int b = begin; b < end; ++b) {
                const std::size_t at = std::size_t(row) * band.stride + std::size_t(b) * merge_block;
                const float* d = band.depth.data() + at;
                const std::int32_t* id = band.ids.data() + at;
                float deepest = -std::numeric_limits<float>::infinity();
                bool empty = false;
                for (int k = 0; k < merge_block; ++k) deepest = std::max(deepest, d[k]), empty |= id[k] < 0;
                farthest[b] = empty ? std::numeric_limits<float>::infinity() : deepest;
            }
            std::fill(farthest + end, farthest + row_blocks, std::numeric_limits<float>::infinity());
        }
    }
    for (std::size_t i = facing; i < pieces_in_band; ++i) {
        fetch_ahead(i);
        rasterize<merge, true>(scene, *pieces[i], row_begin, row_end, band);
    }
    for (int row = row_begin; row < row_end; ++row) {
        const std::size_t band_row = std::size_t(row - row_begin);
        const std::int32_t* ids = band.ids.data() + band_row * band.stride;
        std::int32_t* frame_row = frame_ids + std::size_t(row) * width;
        // The reached columns [from, to) are copied, the background around them streamed.
        const int from = std::min(width, band.reach_begin[band_row] * merge_block);
        const int to = std::max(from, std::min(width, band.reach_end[band_row] * merge_block));
        stream_fill(frame_row, std::size_t(from), -1);
        std::copy(ids + from, ids + to, frame_row + from);
        stream_fill(frame_row + to, std::size_t(width - to), -1);
        // Only where the id changes (bit masks of 64 columns against their left neighbours) can a
        // triangle first show, a covered stretch begin or end.
        int begin = -1, end = 0;
        if (from < to && ids[from] >= 0) shown[ids[from]] = 1, begin = from;
        for (int x = from + 1; x < to; x += 64)
            for (std::uint64_t m = difference_mask(ids + x, ids + x - 1, std::min(64, to - x)); m != 0; m &= m - 1) {
                const int at = x + __builtin_ctzll(m);
                if (ids[at] >= 0) {
                    shown[ids[at]] = 1;
                    if (begin < 0) begin = at;
                } else {
                    end = at;  // a covered stretch ends here
                }
            }
        if (from < to && ids[to - 1] >= 0) end = to;
        vis.covered_begin[std::size_t(row)] = std::max(begin, 0), vis.covered_end[std::size_t(row)] = end;
    }
    streamed_writes_done();  // the background ids were streamed
}

using ResolveBand = void (*)(const Scene&, const ScreenTriangle* const*, std::size_t, std::size_t, int, int, Band&,
                             VisibilityBuffer&, std::uint8_t*);
#define RESOLVE_BAND_ARGS                                                                                    \
    const Scene &scene, const ScreenTriangle *const *pieces, std::size_t facing, std::size_t turned_away, \
        int row_begin, int row_end, Band &band, VisibilityBuffer &vis, std::uint8_t *shown
void resolve_band_baseline(RESOLVE_BAND_ARGS) {
    resolve_band<merge_row_baseline>(scene, pieces, facing, turned_away, row_begin, row_end, band, vis, shown);
}
__attribute__((target("avx2"))) void resolve_band_avx2(RESOLVE_BAND_ARGS) {
    resolve_band<merge_row_avx2>(scene, pieces, facing, turned_away, row_begin, row_end, band, vis, shown);
}
__attribute__((target("avx512f"))) void resolve_band_avx512(RESOLVE_BAND_ARGS) {
    resolve_band<merge_row_avx512>(scene, pieces, facing, turned_away, row_begin, row_end, band, vis, shown);
}
#undef RESOLVE_BAND_ARGS

}  // namespace

VisibilityBuffer resolve_visibility(const Scene& scene, int threads, InstructionSet isa, std::int32_t* triangle_id_into) {
    const ResolveBand resolve = for_instruction_set<ResolveBand>(isa, resolve_band_baseline, resolve_band_avx2, resolve_band_avx512);
    VisibilityBuffer vis;
    vis.width = scene.camera.width;
    vis.height = scene.camera.height;
    const std::size_t pixels = std::size_t(vis.width) * vis.height;
    vis.triangle_id = triangle_id_into ? Buffer<std::int32_t>::borrow(triangle_id_into, pixels) : Buffer<std::int32_t>(pixels);

    // |px| stays below about 2^20 pixels, so snapped products fit in 64 bits.
    ClipPlanes planes;
    planes.guard_x = double(1 << 20) / vis.width;
    planes.guard_y = double(1 << 20) / vis.height;

    // Clipped and snapped in chunks of triangles on all threads (a small mesh's on this one, as its
    // setup); the chunks stay where they are.
    const std::size_t triangle_count = scene.triangles.size();
    ChunkPieces chunk_pieces(triangle_count, scene.memory);
    parallel_for_chunks(triangle_count, threads_for_setup(triangle_count, threads), [&](int c, std::size_t begin, std::size_t end, int) {
        ChunkPieces::Writer out = chunk_pieces.writer(c);
        for (std::size_t t = begin; t < end; ++t) {
            const Triangle& tri = scene.triangles[t];
            if (!tri.projectable) continue;
            ClipVertex poly[16];
            for (int k = 0; k < 3; ++k)
                scene.camera.world_to_clip.transform_point({tri.corner[k].x, tri.corner[k].y, tri.corner[k].z}, poly[k].c);
            const int n = clip_polygon(planes, poly, 3);
            if (n >= 3) emit_screen_triangles(scene, std::int32_t(t), poly, n, out);
        }
    });

    // Bin the pieces into bands of rows, in triangle order; each band is rasterised by one thread.
    const int bands = (vis.height + band_rows - 1) / band_rows;
    // A band's list holds the pieces merged first, then those turned away: slot 2 b + turned_away.
    const int lists = 2 * bands;
    // On every thread, a chunk at a time: each chunk counts its pieces per list, then places them
    // after the earlier chunks' share of each list, so a list keeps triangle order. (A small mesh's
    // few chunks stay on this thread, as the shown list below: starting threads would cost more.)
    const int list_threads = threads_for_light_pass(triangle_count, threads);
    const std::size_t chunks = chunk_pieces.chunks();
    std::vector<std::size_t> cursor(chunks * std::size_t(lists), 0);  // per chunk: counts, then next places
    const auto lists_of = [&](const ScreenTriangle& st, auto&& visit) {
        for (int b = st.row_min / band_rows; b <= st.row_max / band_rows; ++b) visit(2 * b + int(st.turned_away));
    };
    parallel_for(int(chunks), list_threads, [&](int c, int) {
        std::size_t* count = cursor.data() + std::size_t(c) * lists;
        chunk_pieces.for_each(c, [&](const ScreenTriangle& st) { lists_of(st, [&](int l) { ++count[l]; }); });
    });
    const std::vector<std::size_t> band_start = bucket_starts(cursor, chunks, std::size_t(lists));
    Buffer<const ScreenTriangle*> band_pieces(band_start.back(), scene.memory);
    parallel_for(int(chunks), list_threads, [&](int c, int) {
        std::size_t* fill = cursor.data() + std::size_t(c) * lists;
        chunk_pieces.for_each(c, [&](const ScreenTriangle& st) { lists_of(st, [&](int l) { band_pieces[fill[l]++] = &st; }); });
    });

    const int workers = std::max(1, std::min(threads, bands));
    vis.covered_begin.assign(std::size_t(vis.height), 0);
    vis.covered_end.assign(std::size_t(vis.height), 0);
    std::vector<Buffer<std::uint8_t>> shown;
    for (int w = 0; w < workers; ++w) {
        shown.emplace_back(scene.triangles.size(), scene.memory);
        std::fill(shown.back().begin(), shown.back().end(), std::uint8_t(0));
    }
    // Depths live only while their band is rasterised: one band's worth a worker, in cache.
    std::vector<Band> band_of(workers);
    for (Band& b : band_of) {
        b.stride = (vis.width + merge_block - 1) / merge_block * merge_block;
        b.depth.resize(std::size_t(band_rows) * b.stride);
        b.ids.resize(std::size_t(band_rows) * b.stride);
        b.farthest.resize(std::size_t(band_rows) * b.stride / merge_block);
        b.reach_begin.resize(band_rows), b.reach_end.resize(band_rows);
    }
    parallel_for(bands, workers, [&](int band, int worker) {
        const int row_begin = band * band_rows, row_end = std::min(vis.height, row_begin + band_rows);
        resolve(scene, band_pieces.data() + band_start[2 * band], band_start[2 * band + 1] - band_start[2 * band],
                band_start[2 * band + 2] - band_start[2 * band + 1], row_begin, row_end,
                band_of[worker], vis, shown[worker].data());
    });
    // The shown triangles in index order: counted per chunk on every thread, then listed.
    const std::size_t triangles = scene.triangles.size();
    const auto shown_anywhere = [&](std::size_t t) {
        bool any = false;
        for (const auto& flags : shown) any |= flags[t] != 0;
        return any;
    };
    std::vector<std::size_t> shown_before(std::size_t(chunk_count(triangles)) + 1, 0);
    parallel_for_chunks(triangles, list_threads, [&](int c, std::size_t begin, std::size_t end, int) {
        std::size_t count = 0;
        for (std::size_t t = begin; t < end; ++t) count += shown_anywhere(t);
        shown_before[std::size_t(c) + 1] = count;
    });
    for (std::size_t c = 1; c < shown_before.size(); ++c) shown_before[c] += shown_before[c - 1];
    vis.visible.resize(shown_before.back());
    parallel_for_chunks(triangles, list_threads, [&](int c, std::size_t begin, std::size_t end, int) {
        std::int32_t* out = vis.visible.data() + shown_before[std::size_t(c)];
        for (std::size_t t = begin; t < end; ++t)
            if (shown_anywhere(t)) *out++ = std::int32_t(t);
    });
    return vis;
}

}  // namespace adaptive
