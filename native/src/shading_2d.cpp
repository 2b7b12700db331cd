// 2D Adaptive Sample Shading (SPEC 4; paper Figs. 10-12 and its chunk-based future work): per
// cell of the screen-aligned grid and per span in it, a quadtree that splits where the corner
// samples differ by more than the threshold, bilinear interpolation in the leaves, and exact
// samples on every span boundary so that no interpolation crosses an edge.
#include <algorithm>
#include <chrono>
#include <numeric>

#include "interpolation.h"
#include "shading.h"

namespace ass {

namespace {

struct Node {
    int x0, y0, x1, y1;  // corner points, inclusive
    int level;           // threshold splits so far
    int begin, end;      // its pixels in TileScratch::pending
};

int find_root(std::vector<int>& parent, int i) {
    while (parent[i] != i) {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    return i;
}

}  // namespace

struct TileScratch {
    int size = 0;                         // D: tile pixels are size x size at most
    std::vector<int> parent;              // union-find over tile pixels
    std::vector<int> region;              // tile pixel -> region index, -1 background
    std::vector<int> region_pixels;       // tile pixels grouped by region, scan order inside
    std::vector<int> region_start;        // region r owns region_pixels[region_start[r] .. [r + 1])
    std::vector<std::uint8_t> kind;       // per tile pixel: its class once known
    std::vector<Vec3> values;             // channels x tile pixels
    std::vector<std::uint8_t> computed;   // channels x tile pixels
    std::vector<Vec3> point_values;       // channels x (size + 1)^2 quadtree corner points
    std::vector<std::uint32_t> point_stamp;
    std::uint32_t stamp = 0;
    std::vector<int> pending;             // pixels waiting for a leaf
    std::vector<int> pending_all;         // the span's pixels that no channel has sampled yet
    std::vector<int> fill;
    std::vector<Node> stack;
};

TileShader::TileShader(const FrameContext& ctx) : ctx_(ctx), scratch_(new TileScratch) {
    TileScratch& ws = *scratch_;
    ws.size = ctx.settings.sample_distance;
    const std::size_t pixels = std::size_t(ws.size) * ws.size;
    const std::size_t points = std::size_t(ws.size + 1) * (ws.size + 1);
    ws.parent.resize(pixels);
    ws.region.resize(pixels);
    ws.kind.resize(pixels);
    ws.values.resize(std::size_t(ctx.channels) * pixels);
    ws.computed.resize(std::size_t(ctx.channels) * pixels);
    ws.point_values.resize(std::size_t(ctx.channels) * points);
    ws.point_stamp.assign(std::size_t(ctx.channels) * points, 0);
}

TileShader::~TileShader() = default;

void TileShader::shade_tile(int tile_x, int tile_y, SampleShader& shader, WorkerTally& tally, FrameOutput out) {
    using Clock = std::chrono::steady_clock;
    const auto start = Clock::now();
    TileScratch& ws = *scratch_;
    const VisibilityBuffer& vis = ctx_.vis;
    const int W = vis.width, H = vis.height, D = ws.size;
    const int x0 = tile_x * D, y0 = tile_y * D;
    const int tw = std::min(D, W - x0), th = std::min(D, H - y0);  // owned pixels
    const int X1 = std::min(x0 + D, W - 1), Y1 = std::min(y0 + D, H - 1);  // corner points
    const int channels = ctx_.channels;
    const std::size_t tile_pixels = std::size_t(D) * D;
    const int point_row = D + 1;
    auto id_at = [&](int x, int y) { return vis.triangle_id[std::size_t(y) * W + x]; };
    auto local = [&](int x, int y) { return (y - y0) * D + (x - x0); };

    for (int ly = 0; ly < th; ++ly) {
        const std::size_t row = std::size_t(y0 + ly) * W + x0;
        std::fill(out.image + 3 * row, out.image + 3 * (row + tw), 0.f);
        std::fill(out.classes + row, out.classes + row + tw, std::uint8_t(class_background));
    }
    // Spans in this tile: connected pixels that continue into each other (SPEC 4 runs, in 2D).
    for (int ly = 0; ly < th; ++ly)
        for (int lx = 0; lx < tw; ++lx) {
            const int i = ly * D + lx;
            ws.parent[i] = i;
            const std::int32_t id = id_at(x0 + lx, y0 + ly);
            if (id < 0) continue;
            if (lx > 0 && id_at(x0 + lx - 1, y0 + ly) >= 0 && ctx_.continues(id_at(x0 + lx - 1, y0 + ly), id))
                ws.parent[find_root(ws.parent, i)] = find_root(ws.parent, i - 1);
            if (ly > 0 && id_at(x0 + lx, y0 + ly - 1) >= 0 && ctx_.continues(id_at(x0 + lx, y0 + ly - 1), id))
                ws.parent[find_root(ws.parent, i)] = find_root(ws.parent, i - D);
        }
    int region_count = 0;
    std::vector<int>& root_region = ws.pending;  // reused as a root -> region map
    root_region.assign(tile_pixels, -1);
    for (int ly = 0; ly < th; ++ly)
        for (int lx = 0; lx < tw; ++lx) {
            const int i = ly * D + lx;
            if (id_at(x0 + lx, y0 + ly) < 0) {
                ws.region[i] = -1;
                continue;
            }
            const int root = find_root(ws.parent, i);
            if (root_region[root] < 0) root_region[root] = region_count++;
            ws.region[i] = root_region[root];
        }
    ws.region_start.assign(region_count + 1, 0);
    for (int ly = 0; ly < th; ++ly)
        for (int lx = 0; lx < tw; ++lx)
            if (ws.region[ly * D + lx] >= 0) ++ws.region_start[ws.region[ly * D + lx] + 1];
    for (int r = 0; r < region_count; ++r) ws.region_start[r + 1] += ws.region_start[r];
    ws.region_pixels.resize(ws.region_start[region_count]);
    ws.fill.assign(ws.region_start.begin(), ws.region_start.end() - 1);
    for (int ly = 0; ly < th; ++ly)
        for (int lx = 0; lx < tw; ++lx)
            if (ws.region[ly * D + lx] >= 0) ws.region_pixels[ws.fill[ws.region[ly * D + lx]]++] = ly * D + lx;

    for (int r = 0; r < region_count; ++r) {
        const int* pix = ws.region_pixels.data() + ws.region_start[r];
        const int count = ws.region_start[r + 1] - ws.region_start[r];
        tally.covered += count;
        bool single_triangle = true, guarded = false;
        const std::int32_t first_id = id_at(x0 + pix[0] % D, y0 + pix[0] / D);
        for (int k = 0; k < count; ++k) {
            const std::int32_t id = id_at(x0 + pix[k] % D, y0 + pix[k] / D);
            single_triangle &= id == first_id;
            guarded |= ctx_.guarded(id);
        }
        for (int k = 0; k < count; ++k)
            for (int c = 0; c < channels; ++c) ws.computed[c * tile_pixels + pix[k]] = 0;

        // Exact samples: span boundaries and the image border (edge), the grid point (regular).
        std::vector<int>& pending = ws.pending;
        pending.clear();
        for (int k = 0; k < count; ++k) {
            const int i = pix[k], x = x0 + i % D, y = y0 + i / D;
            const std::int32_t id = id_at(x, y);
            bool boundary = x == 0 || y == 0 || x == W - 1 || y == H - 1;
            if (!boundary) {
                const std::int32_t n[4] = {id_at(x - 1, y), id_at(x + 1, y), id_at(x, y - 1), id_at(x, y + 1)};
                for (std::int32_t q : n) boundary |= q < 0 || !ctx_.continues(id, q);
            }
            if (boundary || (x % D == 0 && y % D == 0)) {
                ws.kind[i] = boundary ? class_edge : class_regular;
                shader.all_channels(id, x, y, ws.values.data() + i, tile_pixels);
                for (int c = 0; c < channels; ++c) ws.computed[c * tile_pixels + i] = 1;
            } else {
                ws.kind[i] = class_interpolated;
                pending.push_back(i);
            }
        }
        if (pending.empty()) continue;

        // The triangle a corner point is lit with: its own if it shows this span, else the span's
        // triangle nearest to it.
        auto triangle_for = [&](int px, int py, SampleSite& site) -> std::int32_t {
            const bool owned = px < x0 + tw && py < y0 + th;
            if (owned && ws.region[local(px, py)] == r) {
                site = SampleSite::own_pixel;
                return id_at(px, py);
            }
            std::int32_t t = first_id;
            if (!single_triangle) {
                int best = INT32_MAX;
                for (int k = 0; k < count; ++k) {
                    const int d = std::abs(x0 + pix[k] % D - px) + std::abs(y0 + pix[k] / D - py);
                    if (d < best) best = d, t = id_at(x0 + pix[k] % D, y0 + pix[k] / D);
                }
            }
            site = id_at(px, py) == t ? SampleSite::covered_elsewhere : SampleSite::outside;
            return t;
        };
        if (++ws.stamp == 0) {  // wrapped: forget every stamp
            std::fill(ws.point_stamp.begin(), ws.point_stamp.end(), 0);
            ws.stamp = 1;
        }
        // Channel c at a corner point, lit once per span; `all` lights every channel (grid and
        // guard points are shared by all lights), else only c. `klass` is what the point becomes
        // when it is one of the span's pending pixels.
        auto point = [&](int c, int px, int py, bool all, std::uint8_t klass) -> const Vec3& {
            const std::size_t p = std::size_t(py - y0) * point_row + (px - x0);
            const std::size_t stride = std::size_t(point_row) * point_row;
            if (ws.point_stamp[c * stride + p] != ws.stamp) {
                SampleSite site;
                const std::int32_t t = triangle_for(px, py, site);
                const bool pending_pixel = site == SampleSite::own_pixel && ws.kind[local(px, py)] == class_interpolated;
                for (int k = all ? 0 : c; k < (all ? channels : c + 1); ++k) {
                    if (ws.point_stamp[k * stride + p] == ws.stamp) continue;
                    const std::size_t i = pending_pixel ? std::size_t(local(px, py)) : 0;
                    const bool known = pending_pixel && ws.computed[k * tile_pixels + i];
                    ws.point_values[k * stride + p] = known ? ws.values[k * tile_pixels + i] : shader.channel(k, t, px, py, site);
                    ws.point_stamp[k * stride + p] = ws.stamp;
                    if (pending_pixel && !known) {
                        ws.values[k * tile_pixels + i] = ws.point_values[k * stride + p];
                        ws.computed[k * tile_pixels + i] = 1;
                        if (klass == class_adaptive && ctx_.per_light) ++tally.adaptive_light_samples;
                    }
                }
                if (pending_pixel && klass == class_regular) ws.kind[local(px, py)] = class_regular;
                if (pending_pixel && klass == class_adaptive && ws.kind[local(px, py)] == class_interpolated)
                    ws.kind[local(px, py)] = class_adaptive;
            }
            return ws.point_values[c * stride + p];
        };
        // Values of the already computed samples become corner points without a second lighting.
        for (int k = 0; k < count; ++k) {
            const int i = pix[k];
            if (ws.kind[i] == class_interpolated) continue;
            const std::size_t p = std::size_t(i / D) * point_row + (i % D);
            for (int c = 0; c < channels; ++c) {
                ws.point_values[c * std::size_t(point_row) * point_row + p] = ws.values[c * tile_pixels + i];
                ws.point_stamp[c * std::size_t(point_row) * point_row + p] = ws.stamp;
            }
        }
        for (int corner = 0; corner < 4; ++corner) point(0, corner & 1 ? X1 : x0, corner & 2 ? Y1 : y0, true, class_regular);

        ws.pending_all.assign(pending.begin(), pending.end());
        for (int c = 0; c < channels; ++c) {
            // Pixels still to interpolate for this channel.
            pending.clear();
            for (int i : ws.pending_all)
                if (!ws.computed[c * tile_pixels + i]) pending.push_back(i);
            ws.stack.clear();
            ws.stack.push_back({x0, y0, X1, Y1, 0, 0, int(pending.size())});
            while (!ws.stack.empty()) {
                Node n = ws.stack.back();
                ws.stack.pop_back();
                // Drop pixels a split has turned into samples.
                n.end = int(std::stable_partition(pending.begin() + n.begin, pending.begin() + n.end,
                                                  [&](int i) { return !ws.computed[c * tile_pixels + i]; }) -
                            pending.begin());
                if (n.begin == n.end) continue;
                const Vec3 v00 = point(c, n.x0, n.y0, false, class_adaptive), v10 = point(c, n.x1, n.y0, false, class_adaptive);
                const Vec3 v01 = point(c, n.x0, n.y1, false, class_adaptive), v11 = point(c, n.x1, n.y1, false, class_adaptive);
                const int w = n.x1 - n.x0, h = n.y1 - n.y0;
                const bool forced = guarded && ctx_.guard_distance > 0 && (w > ctx_.guard_distance || h > ctx_.guard_distance);
                bool split = forced;
                if (!split && n.level < ctx_.levels && (w >= 2 || h >= 2)) {
                    const float t = ctx_.threshold;
                    split = max_abs_difference(v00, v10) > t || max_abs_difference(v00, v01) > t ||
                            max_abs_difference(v00, v11) > t || max_abs_difference(v10, v01) > t ||
                            max_abs_difference(v10, v11) > t || max_abs_difference(v01, v11) > t;
                }
                if (!split || (w < 2 && h < 2)) {
                    for (int k = n.begin; k < n.end; ++k) {
                        const int i = pending[k], x = x0 + i % D, y = y0 + i / D;
                        ws.values[c * tile_pixels + i] = interpolate_bilinear(v00, v10, v01, v11, n.x0, n.y0, n.x1, n.y1, x, y);
                    }
                    continue;
                }
                const int mx = w >= 2 ? (n.x0 + n.x1) / 2 : -1, my = h >= 2 ? (n.y0 + n.y1) / 2 : -1;
                const int level = forced ? n.level : n.level + 1;
                const std::uint8_t klass = forced ? class_regular : class_adaptive;
                const bool all = forced;
                // New corner points: the midpoints of the split edges and the centre.
                if (mx >= 0) point(c, mx, n.y0, all, klass), point(c, mx, n.y1, all, klass);
                if (my >= 0) point(c, n.x0, my, all, klass), point(c, n.x1, my, all, klass);
                if (mx >= 0 && my >= 0) point(c, mx, my, all, klass);
                // Partition the pixels: left of mx / right, then above my / below.
                auto first = pending.begin() + n.begin, last = pending.begin() + n.end;
                auto x_split = mx >= 0 ? std::stable_partition(first, last, [&](int i) { return x0 + i % D < mx; }) : last;
                auto push_columns = [&](std::vector<int>::iterator a, std::vector<int>::iterator b, int cx0, int cx1) {
                    auto y_split = my >= 0 ? std::stable_partition(a, b, [&](int i) { return y0 + i / D < my; }) : b;
                    const int ia = int(a - pending.begin()), iy = int(y_split - pending.begin()), ib = int(b - pending.begin());
                    if (my >= 0) {
                        ws.stack.push_back({cx0, my, cx1, n.y1, level, iy, ib});
                        ws.stack.push_back({cx0, n.y0, cx1, my, level, ia, iy});
                    } else {
                        ws.stack.push_back({cx0, n.y0, cx1, n.y1, level, ia, ib});
                    }
                };
                if (mx >= 0) {
                    push_columns(x_split, last, mx, n.x1);
                    push_columns(first, x_split, n.x0, mx);
                } else {
                    push_columns(first, last, n.x0, n.x1);
                }
            }
        }
    }
    const auto sampled = Clock::now();

    // Compose and write out the tile.
    for (int r = 0; r < region_count; ++r) {
        for (int k = ws.region_start[r]; k < ws.region_start[r + 1]; ++k) {
            const int i = ws.region_pixels[k], x = x0 + i % D, y = y0 + i / D;
            write_pixel(out.image + (std::size_t(y) * W + x) * 3, compose_pixel(ctx_, ws.values.data() + i, tile_pixels, id_at(x, y)));
            out.classes[std::size_t(y) * W + x] = ws.kind[i];
            tally.count_pixel(ws.kind[i], ctx_.local.all_components[std::size_t(id_at(x, y))]);
        }
    }
    tally.lighting_seconds += std::chrono::duration<double>(sampled - start).count();
    tally.interpolation_seconds += std::chrono::duration<double>(Clock::now() - sampled).count();
}

}  // namespace ass
