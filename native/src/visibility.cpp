#include "visibility.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "parallel.h"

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
    std::int64_t x[3], y[3];
    std::int32_t triangle;
    int row_min, row_max, column_min, column_max;
};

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

void emit_screen_triangles(const Scene& scene, std::int32_t id, const ClipVertex* poly, int n,
                           std::vector<ScreenTriangle>& out) {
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

// Floor and ceiling of a / b for b > 0, exact for negative a.
inline std::int64_t floor_div(std::int64_t a, std::int64_t b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }
inline std::int64_t ceil_div(std::int64_t a, std::int64_t b) { return a >= 0 ? (a + b - 1) / b : -((-a) / b); }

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

// Depth-tests pixels [first, last] of one row against triangle `id`: the same depth expression for
// every pixel, and the test without branches, so that the compiler makes vector code of it. Compiled
// once per instruction set (below); each gives the same bits.
__attribute__((always_inline)) inline void merge_row(const double* dn, const double* dd, double py, int first,
                                                     int last, std::int32_t id, std::int32_t* ids, float* depths) {
    const double ny = dn[1] * py, dy = dd[1] * py;
    for (int col = first; col <= last; ++col) {
        const double px = col + 0.5;
        const double den = dd[0] * px + dy + dd[2];
        const double num = dn[0] * px + ny + dn[2];
        // Dividing by 1 where the plane is edge-on (den == 0, depth 0) keeps the loop free of branches.
        const double quotient = num / (den != 0.0 ? den : 1.0);
        const float depth = den != 0.0 ? float(quotient) : 0.f;
        const std::int32_t current = ids[col];
        const float nearest = depths[col];
        const bool take = (current < 0) | (depth < nearest) | ((depth == nearest) & (id < current));
        ids[col] = take ? id : current;
        depths[col] = take ? depth : nearest;
    }
}

using MergeRow = void (*)(const double*, const double*, double, int, int, std::int32_t, std::int32_t*, float*);

void merge_row_baseline(const double* dn, const double* dd, double py, int first, int last, std::int32_t id,
                        std::int32_t* ids, float* depths) {
    merge_row(dn, dd, py, first, last, id, ids, depths);
}

__attribute__((target("avx2"))) void merge_row_avx2(const double* dn, const double* dd, double py, int first,
                                                    int last, std::int32_t id, std::int32_t* ids, float* depths) {
    merge_row(dn, dd, py, first, last, id, ids, depths);
}

__attribute__((target("avx512f"))) void merge_row_avx512(const double* dn, const double* dd, double py, int first,
                                                        int last, std::int32_t id, std::int32_t* ids, float* depths) {
    merge_row(dn, dd, py, first, last, id, ids, depths);
}

// `band_depth`: the depths of rows [row_begin, row_end), width floats a row.
void rasterize(const Scene& scene, const ScreenTriangle& st, int row_begin, int row_end, VisibilityBuffer& vis,
               float* band_depth, MergeRow merge) {
    const Triangle& tri = scene.triangles[st.triangle];
    const int r0 = std::max(st.row_min, row_begin), r1 = std::min(st.row_max, row_end - 1);
    if (r0 > r1) return;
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
    const int width = vis.width;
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
        merge(dn, dd, row + 0.5, st.column_min + int(lo), st.column_min + int(hi), st.triangle,
                  vis.triangle_id.data() + std::size_t(row) * width, band_depth + std::size_t(row - row_begin) * width);
    }
}

}  // namespace

VisibilityBuffer resolve_visibility(const Scene& scene, int threads, InstructionSet isa, std::int32_t* triangle_id_into) {
    const MergeRow merge = for_instruction_set<MergeRow>(isa, merge_row_baseline, merge_row_avx2, merge_row_avx512);
    VisibilityBuffer vis;
    vis.width = scene.camera.width;
    vis.height = scene.camera.height;
    const std::size_t pixels = std::size_t(vis.width) * vis.height;
    vis.triangle_id = triangle_id_into ? Buffer<std::int32_t>::borrow(triangle_id_into, pixels) : Buffer<std::int32_t>(pixels);

    // |px| stays below about 2^20 pixels, so snapped products fit in 64 bits.
    ClipPlanes planes;
    planes.guard_x = double(1 << 20) / vis.width;
    planes.guard_y = double(1 << 20) / vis.height;

    // Clipped and snapped in chunks of triangles on all threads; the chunks stay where they are.
    const std::size_t triangle_count = scene.triangles.size();
    std::vector<std::vector<ScreenTriangle>> chunk_pieces(static_cast<std::size_t>(chunk_count(triangle_count)));
    parallel_for_chunks(triangle_count, threads, [&](int c, std::size_t begin, std::size_t end, int) {
        std::vector<ScreenTriangle>& out = chunk_pieces[std::size_t(c)];
        out.reserve(end - begin);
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
    std::vector<std::size_t> band_start(bands + 1, 0);
    for (const auto& part : chunk_pieces)
        for (const ScreenTriangle& st : part)
            for (int b = st.row_min / band_rows; b <= st.row_max / band_rows; ++b) ++band_start[b + 1];
    for (int b = 0; b < bands; ++b) band_start[b + 1] += band_start[b];
    std::vector<const ScreenTriangle*> band_pieces(band_start[bands]);
    std::vector<std::size_t> fill(band_start.begin(), band_start.end() - 1);
    for (const auto& part : chunk_pieces)
        for (const ScreenTriangle& st : part)
            for (int b = st.row_min / band_rows; b <= st.row_max / band_rows; ++b) band_pieces[fill[b]++] = &st;

    const int workers = std::max(1, std::min(threads, bands));
    std::vector<std::vector<std::uint8_t>> shown(workers, std::vector<std::uint8_t>(scene.triangles.size(), 0));
    std::vector<float> band_depth(std::size_t(workers) * band_rows * std::size_t(vis.width));
    parallel_for(bands, workers, [&](int band, int worker) {
        const int row_begin = band * band_rows, row_end = std::min(vis.height, row_begin + band_rows);
        const std::size_t first = std::size_t(row_begin) * vis.width, last = std::size_t(row_end) * vis.width;
        std::fill(vis.triangle_id.data() + first, vis.triangle_id.data() + last, -1);
        // Depths live only while the band is rasterised: one band's worth a worker, in cache.
        float* depth = band_depth.data() + std::size_t(worker) * band_rows * vis.width;
        std::fill(depth, depth + (last - first), std::numeric_limits<float>::infinity());
        for (std::size_t i = band_start[band]; i < band_start[band + 1]; ++i)
            rasterize(scene, *band_pieces[i], row_begin, row_end, vis, depth, merge);
        std::uint8_t* mine = shown[worker].data();
        const std::int32_t* ids = vis.triangle_id.data();
        for (std::size_t p = first; p < last; ++p) {
            const std::int32_t id = ids[p];
            if (id >= 0) mine[id] = 1;
        }
    });
    for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
        bool any = false;
        for (const auto& flags : shown) any |= flags[t] != 0;
        if (any) vis.visible.push_back(std::int32_t(t));
    }
    return vis;
}

}  // namespace adaptive
