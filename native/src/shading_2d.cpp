// 2D Adaptive Sample Shading (SPEC 4; paper Figs. 10-12 and its chunk-based future work): per
// cell of the screen-aligned grid and per span in it, a quadtree that splits where the corner
// samples differ by more than the threshold (or, with certify, where no bound proves the cell
// flat), bilinear interpolation in the leaves, and exact samples on every span boundary so that no
// interpolation crosses an edge.
#include <algorithm>
#include <chrono>
#include <climits>
#include <cstring>
#include <optional>
#include <thread>

#include "certification.h"
#include "util/frame_writes.h"
#include "interpolation.h"
#include "shading.h"

namespace adaptive {

struct QuadtreeNode {
    int x0, y0, x1, y1;  // corner points, inclusive
    int level;           // threshold splits so far
    int begin, end;      // its pixels in TileScratch::pending (a continuous tile: its rectangle's)
};

namespace {

// Sets a tw x th tile's pixels in a D-wide scratch array: one fill where the tile is D wide (its rows
// lie end to end), not one (a library call) a row.
void fill_tile(std::uint8_t* pixels, int D, int tw, int th, std::uint8_t value) {
    if (tw == D) return void(std::fill_n(pixels, std::size_t(D) * th, value));
    for (int ly = 0; ly < th; ++ly) std::fill_n(pixels + std::size_t(ly) * D, tw, value);
}

// The root of run r in a union-find over runs, halving the path on the way.
int root_of(std::vector<int>& parent, int r) {
    while (parent[std::size_t(r)] != r) r = parent[std::size_t(r)] = parent[std::size_t(parent[std::size_t(r)])];
    return r;
}

// A quadtree node's rectangle of pixels: from its first corner up to its far corner, which belongs
// to the next node unless it lies on the tile's far side (owned up to the tile's edge). Calls
// row(y, end of its pixels in x) per row.
template <typename Tile, typename Row>
void for_node_rows(const Tile& tile, const QuadtreeNode& n, Row&& row) {
    const int xe = n.x1 == tile.X1 ? tile.x0 + tile.tw : n.x1, ye = n.y1 == tile.Y1 ? tile.y0 + tile.th : n.y1;
    for (int y = n.y0; y < ye; ++y) row(y, xe);
}

// The pixels of a node's rectangle not yet computed, in scan order, until visit(i, x, y) says stop.
template <typename Tile, typename Visit>
void for_node_pixels(const Tile& tile, int D, const std::uint8_t* computed, const QuadtreeNode& n, Visit&& visit) {
    bool more = true;
    for_node_rows(tile, n, [&](int y, int xe) {
        for (int x = n.x0, i = (y - tile.y0) * D + (n.x0 - tile.x0); x < xe && more; ++x, ++i)
            if (!computed[i]) more = visit(i, x, y);
    });
}

// Whether any two of a cell's four corner values differ by more than the threshold.
bool corners_differ(const Vec3& t00, const Vec3& t10, const Vec3& t01, const Vec3& t11, float t) {
    return max_abs_difference(t00, t10) > t || max_abs_difference(t00, t01) > t || max_abs_difference(t00, t11) > t ||
           max_abs_difference(t10, t01) > t || max_abs_difference(t10, t11) > t || max_abs_difference(t01, t11) > t;
}

// The axes a node splits along: both, or with certify (the certificate, not the split, bounds the
// error) only x or only y where its corners differ by more than t across that axis alone and it can
// be halved along it.
constexpr int split_x = 1, split_y = 2, split_both_axes = split_x | split_y;
int axes_to_split(const QuadtreeNode& n, const Vec3& t00, const Vec3& t10, const Vec3& t01, const Vec3& t11, float t) {
    const bool across_x = max_abs_difference(t00, t10) > t || max_abs_difference(t01, t11) > t;
    const bool across_y = max_abs_difference(t00, t01) > t || max_abs_difference(t10, t11) > t;
    if (across_x && !across_y && n.x1 - n.x0 >= 2) return split_x;
    if (across_y && !across_x && n.y1 - n.y0 >= 2) return split_y;
    return split_both_axes;
}

// Calls visit(lx, ly) for each pixel of a tw x th tile's rim, in scan order.
template <typename Visit>
void for_rim(int tw, int th, Visit&& visit) {
    for (int lx = 0; lx < tw; ++lx) visit(lx, 0);
    for (int ly = 1; ly + 1 < th; ++ly) {
        visit(0, ly);
        if (tw > 1) visit(tw - 1, ly);
    }
    if (th > 1)
        for (int lx = 0; lx < tw; ++lx) visit(lx, th - 1);
}

// The range of the bilinear interpolation of `corners` over `cell` on the pixels of `box`: it takes
// its extremes at the box's corners.
void bilinear_range(const Vec3 corners[4], const int cell[4], const int box[4], Vec3& low, Vec3& high) {
    low = Vec3{1e30f, 1e30f, 1e30f}, high = Vec3{-1e30f, -1e30f, -1e30f};
    for (const int x : {box[0], box[2]})
        for (const int y : {box[1], box[3]}) {
            const Vec3 l = interpolate_bilinear(corners[0], corners[1], corners[2], corners[3], cell[0], cell[1], cell[2],
                                                cell[3], x, y);
            low = min(low, l), high = max(high, l);
        }
}

// The least deviation any bound over the box can show (certification.h), per part.
double least_cell_deviation(const int cell[4], const Vec3 v[4], const Vec3* specular, const int box[4]) {
    double least = 0.0;
    for (const Vec3* at : {v, specular}) {
        if (at == nullptr) continue;
        Vec3 low, high;
        bilinear_range(at, cell, box, low, high);
        least += least_deviation(low, high);
    }
    return least;
}

}  // namespace

GridSamples::GridSamples(int width_, int height_, int distance_, int channels_)
    : distance(distance_), width(width_), height(height_), channels(channels_) {
    columns = width > 0 ? (width - 1) / distance + 1 + ((width - 1) % distance != 0) : 0;
    rows = height > 0 ? (height - 1) / distance + 1 + ((height - 1) % distance != 0) : 0;
    values.resize(std::size_t(channels) * stride());
}

BorderSamples::BorderSamples(int width_, int height_, int distance_, int channels_, int workers)
    : distance(distance_), width(width_), height(height_), channels(channels_) {
    columns = width > 0 ? (width - 1) / distance : 0;
    tile_rows = height > 0 ? (height - 1) / distance + 1 : 0;
    tile_columns = width > 0 ? columns + 1 : 0;
    // Bands of up to 4 tile rows, at least 4 a worker where the frame has them; chunks of an eighth
    // of a row; one band more open than workers, so that one held up leaves the others a band to
    // go on with. The open bands' rows and the row below them have slots (each slot is the
    // channels' values of a row's points, 50 KB a channel at 1080p, set up every frame).
    const int threads = std::max(1, workers);
    band_rows = std::clamp(tile_rows / (4 * threads), 1, 4);
    bands = (tile_rows + band_rows - 1) / band_rows;
    chunk_tiles = std::max(1, tile_columns / 8);
    chunks = (tile_columns + chunk_tiles - 1) / chunk_tiles;
    window = threads == 1 ? 1 : threads + 1;
    slots = std::max(1, std::min(tile_rows, window * band_rows + 1));
    values.resize(std::size_t(slots) * channels * slot_points());
    lit.resize(values.size());
    progress.reset(new Progress[std::size_t(std::max(bands, 1))]);
}

void BorderSamples::start_pass(int rows) {
    if (rows != grid_rows) grid_rows = rows, grid_row_lit.reset(new std::atomic<bool>[std::size_t(std::max(rows, 1))]);
    for (int row = 0; row < grid_rows; ++row) grid_row_lit[std::size_t(row)].store(false, std::memory_order_relaxed);
    next_grid_row.store(0, std::memory_order_relaxed);
    for (int b = 0; b < bands; ++b) {
        Progress& p = progress[std::size_t(b)];
        p.chunks_done.store(0, std::memory_order_relaxed), p.claimed.store(false, std::memory_order_relaxed);
        p.opened = false;
    }
    first_unfinished.store(0, std::memory_order_relaxed), failed.store(false, std::memory_order_relaxed);
}

int BorderSamples::claim_band() {
    const auto done = [&](int b) { return progress[std::size_t(b)].chunks_done.load(std::memory_order_acquire) >= chunks; };
    int first = first_unfinished.load(std::memory_order_acquire);
    while (first < bands && done(first))
        if (first_unfinished.compare_exchange_weak(first, first + 1, std::memory_order_acq_rel)) ++first;
    if (first >= bands) return all_bands_done;
    // The first band ready from the top: the frame's bands finish in order, and the window opens.
    for (int b = first; b < std::min(bands, first + window); ++b) {
        Progress& p = progress[std::size_t(b)];
        if (p.claimed.load(std::memory_order_relaxed)) continue;
        const int next = p.chunks_done.load(std::memory_order_acquire);
        if (next >= chunks || !chunk_ready(b, next)) continue;
        bool free = false;
        if (p.claimed.compare_exchange_strong(free, true, std::memory_order_acq_rel)) return b;
    }
    return no_band_ready;
}

void BorderSamples::open_band(int b) {
    const std::size_t slot = std::size_t(channels) * slot_points();
    const int first = b * band_rows, last = std::min(first + band_rows, tile_rows - 1);  // the rows cleared, past `first`
    const auto clear = [&](int row) { std::fill_n(lit.begin() + std::ptrdiff_t(std::size_t(row % slots) * slot), slot, std::uint8_t(0)); };
    if (b == 0) clear(0);
    // Row `row - slots` used the slot last: within the window, its band is done.
    for (int row = first + 1; row <= last; ++row) clear(row);
}

// The tile's owned pixels [x0, x0 + tw) x [y0, y0 + th) and its corner points x0, X1 and y0, Y1.
struct TileShader::Tile {
    int x0, y0, tw, th, X1, Y1;
};

// The span being shaded: its pixels in the tile and what holds for all of them.
struct TileShader::Span {
    int region = 0;
    const int* pixels = nullptr;
    int count = 0;
    std::int32_t first_id = -1;
    bool single_triangle = true, guarded = false;
    bool waiting = false;  // some pixel waits for the quadtree
};

// A run of a tile row (find_spans): pixels [first, last] of row `row`, in `region` once known.
struct TileRun {
    int row, first, last, region = -1;
};

struct TileScratch {
    int size = 0;                         // D: tile pixels are size x size at most
    std::vector<TileRun> runs;            // the runs of a tile that is not one span
    std::vector<int> parent;              // union-find over those runs
    // Of those tiles, per row and 64 columns: bit k where pixel k continues the one to its left, or
    // the one above (both covered).
    std::vector<std::uint64_t> joins_left, joins_up;
    std::vector<int> region;              // tile pixel -> region index, -1 background
    int region_count = 0;
    std::vector<int> region_pixels;       // tile pixels grouped by region, scan order inside
    std::vector<int> region_start;        // region r owns region_pixels[region_start[r] .. [r + 1])
    // Covered, every neighbouring pixel pair continues: one span, the whole tile. Its pixels are
    // visited row by row, and no region or pixel list is kept.
    bool continuous = false;
    bool single_triangle = false, guarded = false;  // of a continuous tile: one triangle; any guarded
    std::int64_t all_lit = 0;                       // of a continuous tile: its pixels lit with every component
    std::vector<int> local_x, local_y;    // tile pixel i = local_y * size + local_x: no division per pixel
    std::vector<std::uint8_t> kind;       // per tile pixel: its class once known
    std::vector<Vec3> values;             // channels x tile pixels
    std::vector<std::uint8_t> computed;   // channels x tile pixels
    std::vector<Vec3> point_values;       // channels x (size + 1)^2 quadtree corner points
    std::vector<std::uint32_t> point_stamp;
    std::uint32_t stamp = 0;
    std::vector<int> pending;             // pixels waiting for a leaf
    std::vector<int> pending_all;         // the span's pixels some channel has not sampled yet
    std::vector<std::int32_t> pending_triangles;  // certified_cell's: the triangles of a cell's pending pixels
    std::vector<int> fill;
    std::vector<int> taken;               // a span's pixels whose values came from ctx.border
    std::vector<QuadtreeNode> stack;
    std::vector<Vec3> column_top, column_rise;  // a leaf's blends along x, per column, and bottom - top
    std::vector<Vec3> composed;                 // a tile row's colours where composed (per light, parts)
    std::vector<Vec3> albedo;                   // a stretch's albedo (SPEC 12)
    ContinuesMemo joins;
    std::optional<Certifier> certifier;  // only with certify: its remembered ranges are 230 KB to set up
    std::optional<ShadowProof> shadows;  // only with certify and shadows (SPEC 13)
    bool shadow_refused = false;         // the last cell refused had a light of unknown visibility

    explicit TileScratch(const FrameContext& ctx) {
        if (ctx.certify()) certifier.emplace(ctx);
        if (ctx.certify() && ctx.scene.any_shadow()) shadows.emplace(ctx);
    }
};

TileShader::TileShader(const FrameContext& ctx) : ctx_(ctx), scratch_(new TileScratch(ctx)) {
    TileScratch& ws = *scratch_;
    ws.size = cell_size(ctx.settings);
    const std::size_t pixels = std::size_t(ws.size) * ws.size;
    const std::size_t points = std::size_t(ws.size + 1) * (ws.size + 1);
    ws.local_x.resize(pixels), ws.local_y.resize(pixels);
    for (std::size_t i = 0; i < pixels; ++i) ws.local_x[i] = int(i % std::size_t(ws.size)), ws.local_y[i] = int(i / std::size_t(ws.size));
    ws.runs.reserve(pixels), ws.parent.reserve(pixels);
    ws.region.resize(pixels);
    ws.kind.resize(pixels);
    ws.values.resize(std::size_t(ctx.channels) * pixels);
    ws.computed.resize(std::size_t(ctx.channels) * pixels);
    ws.point_values.resize(std::size_t(ctx.channels) * points);
    ws.column_top.resize(std::size_t(ws.size) + 1), ws.column_rise.resize(std::size_t(ws.size) + 1);
    ws.composed.resize(std::size_t(ws.size));
    ws.point_stamp.assign(std::size_t(ctx.channels) * points, 0);
}

TileShader::~TileShader() = default;

void TileShader::light_grid_row(const FrameContext& ctx, int row, SampleShader& shader) {
    GridSamples& grid = *ctx.grid;
    const int y = grid.y_of(row);
    SampleQueue queue(shader, ctx.scene.triangles.begin());
    for (int column = 0; column < grid.columns; ++column) {
        const int x = grid.x_of(column);
        const std::int32_t id = ctx.vis.id_at(x, y);
        if (id >= 0) queue.add(id, x, y, grid.at(column, row), grid.stride());
    }
    queue.finish();
}

// Spans in this tile: connected pixels that continue into each other (SPEC 4 runs, in 2D).
void TileShader::find_spans(const Tile& tile) {
    TileScratch& ws = *scratch_;
    ws.continuous = tile_is_one_span(tile);
    if (ws.continuous) {
        ws.region_count = 1;
        return;
    }
    join_runs(tile);
    group_regions();
}

bool TileShader::tile_is_one_span(const Tile& tile) {
    TileScratch& ws = *scratch_;
    const VisibilityBuffer& vis = ctx_.vis;
    // A tile covered everywhere whose neighbouring pixels all continue each other, both ways (one
    // triangle, or triangles joined by smooth edges) is one span: no union-find needed, and no pixel
    // off the tile's rim can end it. Each row is checked run by run of one triangle, against its own
    // next run and the row above.
    bool uniform = true;
    const std::int32_t* above = nullptr;
    const std::int32_t first = vis.id_at(tile.x0, tile.y0);
    ws.single_triangle = true, ws.guarded = false;
    ws.all_lit = 0;
    // The same pair comes back row after row along an edge: the last few answers are kept.
    struct Answer {
        std::int32_t a = -1, b = -1;
        bool joined = false;
    } answers[4];
    int oldest = 0;
    const auto both_ways = [&](std::int32_t a, std::int32_t b) {
        for (const Answer& known : answers)
            if (known.a == a && known.b == b) return known.joined;
        const bool joined = ws.joins.continues(ctx_, a, b) && ws.joins.continues(ctx_, b, a);
        answers[oldest] = {a, b, joined}, oldest = (oldest + 1) % 4;
        return joined;
    };
    const bool any_guarded = !ctx_.local.highlight_possible.empty();
    for (int ly = 0; ly < tile.th && uniform; ++ly) {
        const std::int32_t* ids = vis.triangle_id.data() + std::size_t(tile.y0 + ly) * vis.width + tile.x0;
        // 64 pixels at a time, as bit masks: background, a change to the right, a change from above.
        for (int c0 = 0; c0 < tile.tw && uniform; c0 += 64) {
            const int n = std::min(64, tile.tw - c0), right = std::min(n, tile.tw - 1 - c0);
            const std::int32_t* row = ids + c0;
            uniform = sign_mask(row, n) == 0;
            ws.single_triangle &= difference_mask(row, first, n) == 0;
            // Run by run of one triangle: whether it is guarded, its pixels lit with every component
            // (for the tally), and whether it continues into the next (both read only if the tile
            // stays one span).
            int from = 0;
            for (std::uint64_t m = uniform ? difference_mask(row, row + 1, right) : 0; m != 0 && uniform; m &= m - 1) {
                const int k = __builtin_ctzll(m);
                ws.guarded |= any_guarded && ctx_.guarded(row[from]);
                ws.all_lit += std::int64_t(k + 1 - from) * ctx_.local.all_components[std::size_t(row[from])];
                from = k + 1;
                uniform = both_ways(row[k], row[k + 1]);
            }
            if (uniform) {
                ws.guarded |= any_guarded && ctx_.guarded(row[from]);
                ws.all_lit += std::int64_t(n - from) * ctx_.local.all_components[std::size_t(row[from])];
            }
            // Against the row above: a pair that differs is asked once per change along the row.
            const std::uint64_t vertical = above && uniform ? difference_mask(above + c0, row, n) : 0;
            for (std::uint64_t m = vertical; m != 0 && uniform; m &= m - 1) {
                const int k = __builtin_ctzll(m);
                const bool repeated = k > 0 && (vertical >> (k - 1) & 1) && above[c0 + k] == above[c0 + k - 1] && row[k] == row[k - 1];
                if (!repeated) uniform = above[c0 + k] >= 0 && both_ways(above[c0 + k], row[k]);
            }
        }
        above = ids;
    }
    return uniform;
}

void TileShader::join_runs(const Tile& tile) {
    TileScratch& ws = *scratch_;
    const VisibilityBuffer& vis = ctx_.vis;
    const int D = ws.size;
    // By runs: stretches of a row whose neighbouring pixels continue each other, joined
    // to the runs above them where a pixel continues the one above it (union-find over runs). The
    // regions, numbered by their first pixel in scan order, and their pixels in scan order, are
    // those of a union-find over the pixels; whether two pixels continue is asked only where their
    // triangles differ.
    std::vector<TileRun>& runs = ws.runs;
    std::vector<int>& parent = ws.parent;  // per run
    std::vector<int>& run_of = ws.region;  // per pixel: its run, until it becomes its region below
    runs.clear(), parent.clear();
    const int chunks = (tile.tw + 63) / 64;
    ws.joins_left.assign(std::size_t(tile.th) * chunks, 0);
    ws.joins_up.assign(std::size_t(tile.th) * chunks, 0);
    for (int ly = 0; ly < tile.th; ++ly) {
        const std::int32_t* row = vis.triangle_id.data() + std::size_t(tile.y0 + ly) * vis.width + tile.x0;
        const std::int32_t* up = ly > 0 ? row - vis.width : nullptr;
        int* runs_here = run_of.data() + std::size_t(ly) * D;
        std::fill_n(runs_here, tile.tw, -1);
        int open = -1;  // the run of the row's last covered pixel so far
        std::int32_t last_joined[2] = {-1, -1};  // the last pair of runs (here, above) joined
        for (int c0 = 0; c0 < tile.tw; c0 += 64) {
            const int n = std::min(64, tile.tw - c0);
            const std::uint64_t all = n == 64 ? ~std::uint64_t(0) : (std::uint64_t(1) << n) - 1;
            const std::uint64_t covered = ~sign_mask(row + c0, n) & all;
            // Bit k: pixel c0 + k differs from its left neighbour (bit 0 of the first chunk: none).
            const std::uint64_t differs_left = c0 > 0 ? difference_mask(row + c0, row + c0 - 1, n)
                                                      : n > 1 ? difference_mask(row + 1, row, n - 1) << 1 : 0;
            std::uint64_t& joined_left = ws.joins_left[std::size_t(ly) * chunks + std::size_t(c0 / 64)];
            for (std::uint64_t m = covered; m != 0; m &= m - 1) {
                const int k = __builtin_ctzll(m), x = c0 + k;
                const bool joined = open >= 0 && row[x - 1] >= 0 &&
                                    (!(differs_left >> k & 1) || ws.joins.continues(ctx_, row[x - 1], row[x]));
                if (!joined) {
                    open = int(runs.size());
                    runs.push_back({ly, x, x});
                    parent.push_back(open);
                } else {
                    runs[std::size_t(open)].last = x;
                    joined_left |= std::uint64_t(1) << k;
                }
                runs_here[x] = open;
            }
            if (!up) continue;
            const std::uint64_t both = covered & ~sign_mask(up + c0, n) & all;
            const std::uint64_t differs_up = difference_mask(row + c0, up + c0, n);
            // Every covered pair continues where the ids agree; where they differ, it is asked.
            std::uint64_t& joined_up = ws.joins_up[std::size_t(ly) * chunks + std::size_t(c0 / 64)];
            joined_up = both & ~differs_up;
            for (std::uint64_t m = both & differs_up; m != 0; m &= m - 1) {
                const int k = __builtin_ctzll(m), x = c0 + k;
                if (ws.joins.continues(ctx_, up[x], row[x])) joined_up |= std::uint64_t(1) << k;
            }
            for (std::uint64_t m = joined_up; m != 0; m &= m - 1) {
                const int k = __builtin_ctzll(m), x = c0 + k;
                const int here = runs_here[x], above = runs_here[x - D];
                if (here == last_joined[0] && above == last_joined[1]) continue;
                last_joined[0] = here, last_joined[1] = above;
                const int a = root_of(parent, here), b = root_of(parent, above);
                if (a != b) parent[std::size_t(std::max(a, b))] = std::min(a, b);
            }
        }
    }
}

void TileShader::group_regions() {
    TileScratch& ws = *scratch_;
    const int D = ws.size;
    std::vector<TileRun>& runs = ws.runs;
    // Regions by first run (runs are in scan order), then each run's pixels into its region's list.
    ws.region_count = 0;
    std::vector<int>& region_of_root = ws.pending;  // reused as a root -> region map
    region_of_root.assign(runs.size(), -1);
    ws.region_start.assign(runs.size() + 1, 0);
    for (std::size_t r = 0; r < runs.size(); ++r) {
        const int root = root_of(ws.parent, int(r));
        if (region_of_root[std::size_t(root)] < 0) region_of_root[std::size_t(root)] = ws.region_count++;
        runs[r].region = region_of_root[std::size_t(root)];
        ws.region_start[std::size_t(runs[r].region) + 1] += runs[r].last - runs[r].first + 1;
    }
    ws.region_start.resize(std::size_t(ws.region_count) + 1);
    for (int r = 0; r < ws.region_count; ++r) ws.region_start[std::size_t(r) + 1] += ws.region_start[std::size_t(r)];
    ws.region_pixels.resize(std::size_t(ws.region_start[std::size_t(ws.region_count)]));
    ws.fill.assign(ws.region_start.begin(), ws.region_start.end() - 1);
    for (const TileRun& run : runs) {
        int* at = ws.region_pixels.data() + ws.fill[std::size_t(run.region)];
        for (int lx = run.first; lx <= run.last; ++lx) {
            ws.region[std::size_t(run.row) * D + lx] = run.region;
            *at++ = run.row * D + lx;
        }
        ws.fill[std::size_t(run.region)] += run.last - run.first + 1;
    }
}

// Exact samples: span boundaries and the image border (edge), the grid point (regular). Grid
// points come lit from ctx.grid. Every other pixel waits: in ws.pending, or in a continuous tile
// wherever its kind stays interpolated. Returns whether any pixel waits.
bool TileShader::place_exact_samples(const Tile& tile, const Span& span, SampleQueue& queue, SampleShader& shader) {
    scratch_->pending.clear();
    return scratch_->continuous ? place_rim_samples(tile, queue, shader) : place_span_samples(tile, span, queue, shader);
}

// Pixel i at (lx, ly) becomes an exact sample: an edge one at a boundary, else the regular one. Its
// values lit by a cell before (take_border_points) are kept; the rest are lit.
void TileShader::place_exact_sample(const Tile& tile, int i, int lx, int ly, bool boundary, SampleQueue& queue,
                                    SampleShader& shader) {
    TileScratch& ws = *scratch_;
    const std::size_t tile_pixels = std::size_t(ws.size) * ws.size;
    const int x = tile.x0 + lx, y = tile.y0 + ly;
    ws.kind[i] = boundary ? class_edge : class_regular;
    const int gx = ctx_.grid->column_of(x), gy = ctx_.grid->row_of(y);
    int known = 0;
    for (int c = 0; c < ctx_.channels; ++c) known += ws.computed[c * tile_pixels + i];
    if (gx >= 0 && gy >= 0) {
        const Vec3* lit = ctx_.grid->at(gx, gy);
        for (int c = 0; c < ctx_.channels; ++c) ws.values[c * tile_pixels + i] = lit[c * ctx_.grid->stride()];
    } else if (known == 0) {
        queue.add(ctx_.vis.id_at(x, y), x, y, ws.values.data() + i, tile_pixels);
    } else {
        for (int c = 0; c < ctx_.channels; ++c)
            if (!ws.computed[c * tile_pixels + i]) ws.values[c * tile_pixels + i] = shader.channel(c, ctx_.vis.id_at(x, y), x, y);
    }
    for (int c = 0; c < ctx_.channels; ++c) ws.computed[c * tile_pixels + i] = 1;
}

// A continuous tile: its own pixels continue each other, so only its rim can touch a boundary,
// where a neighbour off the tile (or the image's border) ends the span. Boundaries are marked as
// edge kinds first, side by side, then the samples are placed in scan order.
bool TileShader::place_rim_samples(const Tile& tile, SampleQueue& queue, SampleShader& shader) {
    TileScratch& ws = *scratch_;
    const int D = ws.size;
    mark_rim_edges(tile);
    const std::uint8_t* kind = ws.kind.data();
    bool waiting = false;
    for_rim(tile.tw, tile.th, [&](int lx, int ly) {
        const int i = ly * D + lx;
        if (kind[i] == class_edge || (lx == 0 && ly == 0))  // tiles start on grid points
            place_exact_sample(tile, i, lx, ly, kind[i] == class_edge, queue, shader);
        else waiting = true;
    });
    return waiting || (tile.tw > 2 && tile.th > 2);  // the inner pixels
}

// A continuous tile's kinds: interpolated, but edge where the rim meets a boundary.
void TileShader::mark_rim_edges(const Tile& tile) {
    TileScratch& ws = *scratch_;
    const VisibilityBuffer& vis = ctx_.vis;
    const int W = vis.width, H = vis.height, D = ws.size;
    std::uint8_t* kind = ws.kind.data();
    fill_tile(kind, D, tile.tw, tile.th, std::uint8_t(class_interpolated));
    const auto row_of = [&](int y) { return vis.triangle_id.data() + std::size_t(y) * W; };
    const auto mark = [&](int lx, int ly, std::int32_t q) {  // q: the neighbour off the tile
        if (q < 0 || !ws.joins.continues(ctx_, row_of(tile.y0 + ly)[tile.x0 + lx], q)) kind[ly * D + lx] = class_edge;
    };
    for (int side = 0; side < 2; ++side) {  // the top row against the row above, the bottom one against below
        const int ly = side == 0 ? 0 : tile.th - 1, outside = tile.y0 + (side == 0 ? -1 : tile.th);
        const std::int32_t* own = row_of(tile.y0 + ly) + tile.x0;
        if (outside < 0 || outside >= H) {
            std::fill_n(kind + ly * D, tile.tw, std::uint8_t(class_edge));
            continue;
        }
        const std::int32_t* other = row_of(outside) + tile.x0;
        for (int c0 = 0; c0 < tile.tw; c0 += 64)
            for (std::uint64_t m = difference_mask(other + c0, own + c0, std::min(64, tile.tw - c0)); m != 0; m &= m - 1)
                mark(c0 + __builtin_ctzll(m), ly, other[c0 + __builtin_ctzll(m)]);
    }
    for (int side = 0; side < 2; ++side) {  // the left column against the one before, the right one against after
        const int lx = side == 0 ? 0 : tile.tw - 1, outside = tile.x0 + (side == 0 ? -1 : tile.tw);
        for (int ly = 0; ly < tile.th; ++ly) {
            const std::int32_t* row = row_of(tile.y0 + ly);
            if (outside < 0 || outside >= W) kind[ly * D + lx] = class_edge;
            else if (row[outside] != row[tile.x0 + lx]) mark(lx, ly, row[outside]);
        }
    }
}

// A span of a tile that is not one span: its boundary pixels (and the tile's first) become exact
// samples, the rest wait in ws.pending.
bool TileShader::place_span_samples(const Tile& tile, const Span& span, SampleQueue& queue, SampleShader& shader) {
    TileScratch& ws = *scratch_;
    const VisibilityBuffer& vis = ctx_.vis;
    const int W = vis.width, H = vis.height;
    bool waiting = false;
    const int chunks = (tile.tw + 63) / 64;  // find_spans' masks of neighbours that continue
    for (int k = 0; k < span.count; ++k) {
        const int i = span.pixels[k], lx = ws.local_x[i], ly = ws.local_y[i], x = tile.x0 + lx, y = tile.y0 + ly;
        // Inside the tile, whether neighbours continue each other is what the span search found
        // (continues is symmetric); a neighbour off the tile is asked here.
        const auto joined = [&](const std::vector<std::uint64_t>& rows, int bx, int by) {
            return (rows[std::size_t(by) * chunks + std::size_t(bx / 64)] >> (bx % 64) & 1) != 0;
        };
        const auto off_tile = [&](int nx, int ny) {
            const std::int32_t n = vis.id_at(nx, ny);
            return n < 0 || !ws.joins.continues(ctx_, vis.id_at(x, y), n);
        };
        const bool boundary = x == 0 || y == 0 || x == W - 1 || y == H - 1 ||
                              (lx > 0 ? !joined(ws.joins_left, lx, ly) : off_tile(x - 1, y)) ||
                              (lx + 1 < tile.tw ? !joined(ws.joins_left, lx + 1, ly) : off_tile(x + 1, y)) ||
                              (ly > 0 ? !joined(ws.joins_up, lx, ly) : off_tile(x, y - 1)) ||
                              (ly + 1 < tile.th ? !joined(ws.joins_up, lx, ly + 1) : off_tile(x, y + 1));
        if (boundary || (lx == 0 && ly == 0)) {  // tiles start on grid points
            place_exact_sample(tile, i, lx, ly, boundary, queue, shader);
        } else {
            ws.kind[i] = class_interpolated;
            ws.pending.push_back(i);
            waiting = true;
        }
    }
    return waiting;
}

// Channel c at a quadtree corner point, once per span. The point takes the value of a pixel
// (corner_pixel): a pixel of the tile not yet computed is lit and becomes a sample (of `klass`, or
// adaptive where it stands in for another point), a pixel of the next cell is lit once for that cell
// (ctx.border), a grid point comes from ctx.grid. `all` lights every channel (grid and guard points
// are shared by all lights), else only c.
const Vec3& TileShader::corner_value(const Tile& tile, const Span& span, int c, int px, int py, bool all,
                                     std::uint8_t klass, SampleShader& shader, WorkerTally& tally) {
    TileScratch& ws = *scratch_;
    const int D = ws.size;
    const std::size_t tile_pixels = std::size_t(D) * D;
    const std::size_t stride = std::size_t(D + 1) * (D + 1);
    const std::size_t p = std::size_t(py - tile.y0) * (D + 1) + (px - tile.x0);
    if (ws.point_stamp[c * stride + p] == ws.stamp) return ws.point_values[c * stride + p];

    int qx = px, qy = py;
    const std::int32_t t = corner_pixel(tile, span, qx, qy);
    const std::uint8_t becomes = qx == px && qy == py ? klass : std::uint8_t(class_adaptive);
    const bool in_tile = qx < tile.x0 + tile.tw && qy < tile.y0 + tile.th;
    const int local = (qy - tile.y0) * D + (qx - tile.x0);
    // Off the tile: on its right or bottom border, a grid point or the next cell's point.
    const int gx = ctx_.grid->column_of(qx), gy = ctx_.grid->row_of(qy);
    const Vec3* grid = !in_tile && gx >= 0 && gy >= 0 ? ctx_.grid->at(gx, gy) : nullptr;
    BorderSamples& border = *ctx_.border;
    const std::size_t shared = in_tile || grid ? 0 : std::size_t(border.index(qx, qy));
    bool sampled = false;
    for (int k = all ? 0 : c; k < (all ? ctx_.channels : c + ctx_.parts); ++k) {
        if (ws.point_stamp[k * stride + p] == ws.stamp) continue;
        Vec3& value = ws.point_values[k * stride + p];
        if (in_tile) {
            const std::size_t at = k * tile_pixels + std::size_t(local);
            if (!ws.computed[at]) {
                ws.values[at] = shader.channel(k, t, qx, qy);
                ws.computed[at] = 1, sampled = true;
                if (becomes == class_adaptive && ctx_.per_light && k % ctx_.parts == 0) ++tally.adaptive_light_samples;
            }
            value = ws.values[at];
        } else if (grid) {
            value = grid[k * ctx_.grid->stride()];
        } else {
            const std::size_t at = k * border.slot_points() + shared;
            if (!border.lit[at]) {
                border.values[at] = shader.channel(k, t, qx, qy, SampleSite::covered_elsewhere);
                border.lit[at] = 1;
            }
            value = border.values[at];
        }
        ws.point_stamp[k * stride + p] = ws.stamp;
    }
    if (sampled && becomes == class_regular) ws.kind[std::size_t(local)] = class_regular;
    if (sampled && ws.kind[std::size_t(local)] == class_interpolated) ws.kind[std::size_t(local)] = class_adaptive;
    return ws.point_values[c * stride + p];
}

// The pixel whose value corner point (px, py) of the span takes, and the triangle it is lit with: the
// point itself where it shows the span's triangle or one the span continues into (a pixel of the span,
// of another span of the tile, or of the next cell), else the span's pixel nearest to it (the least
// distance along x plus y, the first in scan order): its exact value stands in, where the triangle
// lit at a point it does not cover would be one evaluation more and no sample. px, py become that pixel.
std::int32_t TileShader::corner_pixel(const Tile& tile, const Span& span, int& px, int& py) const {
    const TileScratch& ws = *scratch_;
    const VisibilityBuffer& vis = ctx_.vis;
    const bool owned = px < tile.x0 + tile.tw && py < tile.y0 + tile.th;
    const std::int32_t shown = vis.id_at(px, py);
    if (owned && (ws.continuous || ws.region[std::size_t((py - tile.y0) * ws.size + (px - tile.x0))] == span.region))
        return shown;
    if (span.single_triangle && shown >= 0 && ctx_.continues(span.first_id, shown)) return shown;
    int qx = px, qy = py;
    if (ws.continuous) {
        // The span is the whole tile: its nearest pixel is the point clamped into the tile.
        qx = std::clamp(px, tile.x0, tile.x0 + tile.tw - 1), qy = std::clamp(py, tile.y0, tile.y0 + tile.th - 1);
    } else {
        int best = INT_MAX;
        for (int k = 0; k < span.count; ++k) {
            const int x = tile.x0 + ws.local_x[span.pixels[k]], y = tile.y0 + ws.local_y[span.pixels[k]];
            const int d = std::abs(x - px) + std::abs(y - py);
            if (d < best) best = d, qx = x, qy = y;
        }
    }
    const std::int32_t nearest = vis.id_at(qx, qy);
    if (shown >= 0 && ctx_.continues(nearest, shown)) return shown;
    px = qx, py = qy;
    return nearest;
}

// SPEC 4.1: the most the bilinear interpolation of the corner values v (v00, v10, v01, v11 of the
// cell x0..x1, y0..y1) can be off at the cell's pending pixels in pending[begin, end) that lie in
// [qx0, qx1] x [qy0, qy1]. Per triangle, those pixels lie in the hull of their bounding box on the
// triangle's plane, so the channel there lies in that hull's bound; the interpolation over the box
// lies between its values at the box's corners. With `whole_triangles`, the ranges of the pieces'
// whole triangles instead (remembered from cell to cell): looser, and nearly free.
double TileShader::cell_deviation(const Tile& tile, int c, const int cell[4], const Vec3 v[4], const Vec3* specular,
                                  int begin, int end, const int quadrant[4], bool whole_triangles) const {
    TileScratch& ws = *scratch_;
    struct Piece {
        std::int32_t triangle;
        int xa, ya, xb, yb;  // bounding box of its pixels
    };
    constexpr int max_pieces = 8;
    Piece pieces[max_pieces];
    int count = 0;
    for (int k = begin; k < end; ++k) {
        const int i = ws.pending[k], x = tile.x0 + ws.local_x[i], y = tile.y0 + ws.local_y[i];
        if (x < quadrant[0] || y < quadrant[1] || x > quadrant[2] || y > quadrant[3]) continue;
        const std::int32_t t = ctx_.vis.id_at(x, y);
        Piece* piece = nullptr;
        for (int p = 0; p < count && !piece; ++p)
            if (pieces[p].triangle == t) piece = &pieces[p];
        if (!piece) {
            if (count == max_pieces) return 1e300;
            piece = &pieces[count++];
            *piece = Piece{t, x, y, x, y};
        }
        piece->xa = std::min(piece->xa, x), piece->xb = std::max(piece->xb, x);
        piece->ya = std::min(piece->ya, y), piece->yb = std::max(piece->yb, y);
    }
    if (count == 0) return 0.0;
    const int channel = c / ctx_.parts;  // the certifier's
    ChannelInterval range;
    int xa = INT_MAX, ya = INT_MAX, xb = INT_MIN, yb = INT_MIN;
    for (int p = 0; p < count; ++p) {
        const Piece& piece = pieces[p];
        if (whole_triangles) {
            range.unite(ws.certifier->triangle_range(channel, piece.triangle));
        } else {
            const Triangle& tri = ctx_.scene.triangles[std::size_t(piece.triangle)];
            PatchHull hull;
            hull.add_pixel(tri, piece.xa, piece.ya), hull.add_pixel(tri, piece.xb, piece.ya);
            hull.add_pixel(tri, piece.xa, piece.yb), hull.add_pixel(tri, piece.xb, piece.yb);
            range.unite(ws.certifier->bound(channel, piece.triangle, hull));
        }
        xa = std::min(xa, piece.xa), xb = std::max(xb, piece.xb), ya = std::min(ya, piece.ya), yb = std::max(yb, piece.yb);
    }
    const int box[4] = {xa, ya, xb, yb};
    Vec3 low, high;
    bilinear_range(v, cell, box, low, high);
    if (specular == nullptr) return worst_deviation(range, low, high);
    Vec3 specular_low, specular_high;
    bilinear_range(specular, cell, box, specular_low, specular_high);
    return worst_deviation(range, low, high, specular_low, specular_high);
}

// Whether the cell's bilinear interpolation is certified for its pending pixels: by the ranges of
// their whole triangles, over the whole cell, or, where that nearly passed, over each of its quarters.
bool TileShader::certified_cell(const Tile& tile, int c, const int cell[4], const Vec3 v[4], const Vec3* specular,
                                int begin, int end) const {
    TileScratch& ws = *scratch_;
    double allowed = ctx_.threshold;
    if (ctx_.per_light) {
        ws.pending_triangles.clear();
        for (int k = begin; k < end; ++k)
            ws.pending_triangles.push_back(ctx_.vis.id_at(tile.x0 + ws.local_x[ws.pending[k]], tile.y0 + ws.local_y[ws.pending[k]]));
        allowed = allowed_error(ctx_, *ws.certifier, c / ctx_.parts, ws.pending_triangles.data(), int(ws.pending_triangles.size()));
    }
    const int whole_box[4] = {cell[0], cell[1], cell[2], cell[3]};
    // SPEC 13: each shadowed light's visibility over the pieces (a piece's pixels lie in the hull of
    // its bounding box's corners on its triangle's plane); the ranges remembered per triangle assume
    // none is blocked, so they are used only where every light is proven lit.
    const ShadowState* states = nullptr;
    ws.shadow_refused = false;
    if (ws.shadows) {
        struct Piece {
            std::int32_t triangle;
            int xa, ya, xb, yb;
            double slack;
        };
        constexpr int max_pieces = 8, max_rows = 64;
        Piece pieces[max_pieces];
        int count = 0;
        for (int k = begin; k < end && count <= max_pieces; ++k) {
            const int i = ws.pending[k], x = tile.x0 + ws.local_x[i], y = tile.y0 + ws.local_y[i];
            const std::int32_t t = ctx_.vis.id_at(x, y);
            Piece* piece = nullptr;
            for (int p = 0; p < count && !piece; ++p)
                if (pieces[p].triangle == t) piece = &pieces[p];
            if (!piece) {
                if (count == max_pieces) return false;  // as cell_deviation
                piece = &pieces[count++];
                *piece = Piece{t, x, y, x, y, 0.0};
            }
            piece->xa = std::min(piece->xa, x), piece->xb = std::max(piece->xb, x);
            piece->ya = std::min(piece->ya, y), piece->yb = std::max(piece->yb, y);
            piece->slack = std::max(piece->slack, 2 * clamp_shift(ctx_.scene.triangles[std::size_t(t)], x, y));
        }
        ShadowProof& proof = *ws.shadows;
        proof.start(c / ctx_.parts);
        for (int p = 0; p < count; ++p) {
            const Piece& piece = pieces[p];
            const Triangle& tri = ctx_.scene.triangles[std::size_t(piece.triangle)];
            const int around[4][2] = {{piece.xa, piece.ya}, {piece.xb, piece.ya}, {piece.xb, piece.yb}, {piece.xa, piece.yb}};
            Vec3d corners[4];
            bool placed = true;
            for (int k = 0; k < 4 && placed; ++k) placed = plane_point(ctx_.scene.camera, tri, around[k][0], around[k][1], corners[k]);
            // Each row's stretch of the piece, for lights the whole piece leaves unknown.
            const int row_count = piece.yb - piece.ya + 1;
            Vec3d rows[2 * max_rows];
            int rows_placed = 0;
            if (placed && row_count > 1 && row_count <= max_rows) {
                int first[max_rows], last[max_rows];
                std::fill(first, first + row_count, INT_MAX), std::fill(last, last + row_count, INT_MIN);
                for (int k = begin; k < end; ++k) {
                    const int i = ws.pending[k], x = tile.x0 + ws.local_x[i], y = tile.y0 + ws.local_y[i];
                    if (ctx_.vis.id_at(x, y) != piece.triangle) continue;
                    first[y - piece.ya] = std::min(first[y - piece.ya], x), last[y - piece.ya] = std::max(last[y - piece.ya], x);
                }
                for (int r = 0; r < row_count; ++r) {
                    if (first[r] > last[r]) continue;
                    const int y = piece.ya + r;
                    if (!plane_point(ctx_.scene.camera, tri, first[r], y, rows[2 * rows_placed]) ||
                        !plane_point(ctx_.scene.camera, tri, last[r], y, rows[2 * rows_placed + 1])) {
                        rows_placed = 0;
                        break;
                    }
                    ++rows_placed;
                }
            }
            proof.add_piece(piece.triangle, corners, placed ? 4 : 0, piece.slack, rows, rows_placed);
        }
        states = proof.states();
        ws.shadow_refused = proof.any_unknown();
    }
    struct StatesInUse {
        Certifier& certifier;
        ~StatesInUse() { certifier.set_shadow_states(nullptr); }
    } in_use{*ws.certifier};
    ws.certifier->set_shadow_states(states);
    if (least_cell_deviation(cell, v, specular, whole_box) > allowed)
        return quadrants_pass(tile, c, cell, v, specular, begin, end, whole_box, allowed, 0.0, 0);
    if (states == nullptr && cell_deviation(tile, c, cell, v, specular, begin, end, whole_box, true) <= allowed) return true;
    const double whole = cell_deviation(tile, c, cell, v, specular, begin, end, whole_box, false);
    if (whole <= allowed) return true;
    return quadrants_pass(tile, c, cell, v, specular, begin, end, whole_box, allowed, whole, 0);
}

bool TileShader::quadrants_pass(const Tile& tile, int c, const int cell[4], const Vec3 v[4], const Vec3* specular,
                                int begin, int end, const int box[4], double allowed, double whole, int depth) const {
    constexpr int deepest = 4;  // quadrants of a 64-pixel cell down to 4 pixels
    if (whole > refine_factor * allowed || (box[2] <= box[0] && box[3] <= box[1]) || depth == deepest) return false;
    const int mx = (box[0] + box[2] + 1) / 2, my = (box[1] + box[3] + 1) / 2;
    const int quadrants[4][4] = {{box[0], box[1], mx - 1, my - 1}, {mx, box[1], box[2], my - 1},
                                 {box[0], my, mx - 1, box[3]}, {mx, my, box[2], box[3]}};
    for (const auto& quadrant : quadrants) {
        if (quadrant[2] < quadrant[0] || quadrant[3] < quadrant[1]) continue;
        if (least_cell_deviation(cell, v, specular, quadrant) > allowed) {
            if (!quadrants_pass(tile, c, cell, v, specular, begin, end, quadrant, allowed, 0.0, depth + 1)) return false;
            continue;
        }
        const double part = cell_deviation(tile, c, cell, v, specular, begin, end, quadrant, false);
        if (!(part <= allowed) && !quadrants_pass(tile, c, cell, v, specular, begin, end, quadrant, allowed, part, depth + 1))
            return false;
    }
    return true;
}

// The quadtree of channel c over the span's pixels that no exact sample covers. A node's pixels
// are its share of pending (split by stable partitions, so in scan order), or in a continuous
// tile those of its rectangle not yet computed, visited in scan order: the same pixels either way.
void TileShader::subdivide_channel(const Tile& tile, const Span& span, int c, SampleShader& shader, WorkerTally& tally) {
    TileScratch& ws = *scratch_;
    const int D = ws.size;
    const std::size_t tile_pixels = std::size_t(D) * D;
    const std::uint8_t* computed = ws.computed.data() + c * tile_pixels;
    const bool dense = ws.continuous;
    std::vector<int>& pending = ws.pending;
    pending.clear();
    if (!dense)
        for (int i : ws.pending_all)
            if (!computed[i]) pending.push_back(i);
    auto corner = [&](int px, int py) -> const Vec3& {
        return corner_value(tile, span, c, px, py, false, class_adaptive, shader, tally);
    };
    // With parts (SPEC 12), the S part of a corner corner() has lit: beside its A part.
    const std::size_t point_stride = std::size_t(D + 1) * (D + 1);
    const auto specular_corner = [&](int px, int py) {
        return ws.point_values[std::size_t(c + 1) * point_stride + std::size_t(py - tile.y0) * (D + 1) + (px - tile.x0)];
    };
    ws.stack.clear();
    ws.stack.push_back({tile.x0, tile.y0, tile.X1, tile.Y1, 0, 0, int(pending.size())});
    while (!ws.stack.empty()) {
        QuadtreeNode n = ws.stack.back();
        ws.stack.pop_back();
        if (!node_still_pending(tile, c, n)) continue;
        // Top-left, top-right, bottom-left, bottom-right, lit in that order.
        const Vec3 corners[4] = {corner(n.x0, n.y0), corner(n.x1, n.y0), corner(n.x0, n.y1), corner(n.x1, n.y1)};
        const int corner_x[4] = {n.x0, n.x1, n.x0, n.x1}, corner_y[4] = {n.y0, n.y0, n.y1, n.y1};
        Vec3 specular[4], t[4];  // t: the values the threshold test compares (with parts, A + S)
        for (int k = 0; k < 4; ++k) {
            if (ctx_.parts != 1) specular[k] = specular_corner(corner_x[k], corner_y[k]);
            t[k] = ctx_.parts == 1 ? corners[k] : corners[k] + specular[k];
        }
        // A corner may have been one of them (only certify asks, in a continuous tile).
        const bool left = (dense && !ctx_.certify()) || node_still_pending(tile, c, n);
        const int w = n.x1 - n.x0, h = n.y1 - n.y0;
        const bool divisible = w >= 2 || h >= 2;
        const bool forced = span.guarded && ctx_.guard_distance > 0 && (w > ctx_.guard_distance || h > ctx_.guard_distance);
        const bool differ = n.level < ctx_.levels && divisible && corners_differ(t[0], t[1], t[2], t[3], ctx_.threshold);
        bool split = forced || (differ && !ctx_.certificate_alone());
        const int axes = split && !forced && ctx_.certify() ? axes_to_split(n, t[0], t[1], t[2], t[3], ctx_.threshold) : split_both_axes;
        const int cell[4] = {n.x0, n.y0, n.x1, n.y1};
        if (!split && divisible && left && ctx_.certify())
            split = certificate_refuses(tile, c, n, cell, corners, ctx_.parts == 1 ? nullptr : specular, !differ, tally);
        if (!split || !divisible) interpolate_node(tile, c, n, corners, specular);
        else split_node(tile, span, c, n, forced, axes, shader, tally);
    }
}

// Drops the node's pixels that a split has turned into samples (keeping the order of the rest:
// what lies past the new end is never read again); whether any is left.
bool TileShader::node_still_pending(const Tile& tile, int c, QuadtreeNode& n) {
    TileScratch& ws = *scratch_;
    const std::uint8_t* computed = ws.computed.data() + c * std::size_t(ws.size) * ws.size;
    if (ws.continuous) {
        bool any = false;
        for_node_pixels(tile, ws.size, computed, n, [&](int, int, int) { return !(any = true); });
        return any;
    }
    std::vector<int>& pending = ws.pending;
    n.end = int(std::remove_if(pending.begin() + n.begin, pending.begin() + n.end,
                               [&](int i) { return computed[i] != 0; }) -
                pending.begin());
    return n.begin < n.end;
}

bool TileShader::certificate_refuses(const Tile& tile, int c, const QuadtreeNode& n, const int cell[4],
                                     const Vec3 corners[4], const Vec3* specular, bool counted, WorkerTally& tally) {
    TileScratch& ws = *scratch_;
    std::vector<int>& pending = ws.pending;
    int begin = n.begin, end = n.end;
    if (ws.continuous) {  // certified_cell reads the pixels from pending
        const std::uint8_t* computed = ws.computed.data() + c * std::size_t(ws.size) * ws.size;
        pending.clear();
        for_node_pixels(tile, ws.size, computed, n, [&](int i, int, int) { return pending.push_back(i), true; });
        begin = 0, end = int(pending.size());
    }
    if (certified_cell(tile, c, cell, corners, specular, begin, end)) return false;
    if (counted) ++tally.certify_splits;
    if (counted && ws.shadow_refused) ++tally.shadow_certify_splits;
    return true;
}

// A leaf: its pending pixels interpolated bilinearly. Each part from its own corners; the pending
// pixels are the same for both (a part's pixels are computed together), so the last part's
// interpolation leaves them pending.
void TileShader::interpolate_node(const Tile& tile, int c, const QuadtreeNode& n, const Vec3 corners[4],
                                  const Vec3 specular[4]) {
    TileScratch& ws = *scratch_;
    const int D = ws.size;
    const std::size_t tile_pixels = std::size_t(D) * D;
    const std::uint8_t* computed = ws.computed.data() + c * tile_pixels;
    for (int part = ctx_.parts - 1; part >= 0; --part) {
        const Vec3* at = part == 0 ? corners : specular;
        Vec3* values = ws.values.data() + (c + part) * tile_pixels;
        if (ws.continuous) {
            // interpolate_bilinear's arithmetic, lerp(top, bottom, fy), with the blends along x
            // and their differences (bottom - top) made once per column.
            Vec3* top = ws.column_top.data();
            Vec3* rise = ws.column_rise.data();
            for (int x = n.x0; x <= n.x1; ++x) {
                const float fx = n.x1 > n.x0 ? float(x - n.x0) / float(n.x1 - n.x0) : 0.f;
                top[x - n.x0] = lerp(at[0], at[1], fx), rise[x - n.x0] = lerp(at[2], at[3], fx) - top[x - n.x0];
            }
            for_node_rows(tile, n, [&](int y, int xe) {
                const float fy = n.y1 > n.y0 ? float(y - n.y0) / float(n.y1 - n.y0) : 0.f;
                const int i = (y - tile.y0) * D + (n.x0 - tile.x0);
                blend_row(top, rise, fy, xe - n.x0, computed + i, values + i);
            });
        } else {
            for (int k = n.begin; k < n.end; ++k) {
                const int i = ws.pending[k], x = tile.x0 + ws.local_x[i], y = tile.y0 + ws.local_y[i];
                values[i] = interpolate_bilinear(at[0], at[1], at[2], at[3], n.x0, n.y0, n.x1, n.y1, x, y);
            }
        }
    }
}

// A node split at its midpoints along `axes`: the new corner points lit, its children pushed. A forced split
// (guard distance) lights every channel there and keeps the level.
void TileShader::split_node(const Tile& tile, const Span& span, int c, const QuadtreeNode& n, bool forced, int axes,
                            SampleShader& shader, WorkerTally& tally) {
    TileScratch& ws = *scratch_;
    const bool dense = ws.continuous;
    std::vector<int>& pending = ws.pending;
    const int w = n.x1 - n.x0, h = n.y1 - n.y0;
    const int mx = w >= 2 && (axes & split_x) ? (n.x0 + n.x1) / 2 : -1;
    const int my = h >= 2 && (axes & split_y) ? (n.y0 + n.y1) / 2 : -1;
    const int level = forced ? n.level : n.level + 1;
    const std::uint8_t klass = forced ? class_regular : class_adaptive;
    const auto corner = [&](int px, int py) { corner_value(tile, span, c, px, py, forced, klass, shader, tally); };
    // New corner points: the midpoints of the split edges and the centre.
    if (mx >= 0) corner(mx, n.y0), corner(mx, n.y1);
    if (my >= 0) corner(n.x0, my), corner(n.x1, my);
    if (mx >= 0 && my >= 0) corner(mx, my);
    // Partition the pixels: left of mx / right, then above my / below (a continuous tile's
    // children are their rectangles).
    auto first = pending.begin() + n.begin, last = pending.begin() + n.end;
    auto x_split = mx >= 0 && !dense ? std::stable_partition(first, last, [&](int i) { return tile.x0 + ws.local_x[i] < mx; }) : last;
    auto push_columns = [&](std::vector<int>::iterator a, std::vector<int>::iterator b, int cx0, int cx1) {
        auto y_split = my >= 0 && !dense ? std::stable_partition(a, b, [&](int i) { return tile.y0 + ws.local_y[i] < my; }) : b;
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

void TileShader::place_span(const Tile& tile, int region, Span& span, SampleQueue& queue, SampleShader& shader,
                            WorkerTally& tally) {
    TileScratch& ws = *scratch_;
    const int D = ws.size;
    const std::size_t tile_pixels = std::size_t(D) * D;
    span = Span{};
    span.region = region;
    if (ws.continuous) {
        span.count = tile.tw * tile.th;
        span.first_id = ctx_.vis.id_at(tile.x0, tile.y0);
        span.single_triangle = ws.single_triangle, span.guarded = ws.guarded;
        for (int c = 0; c < ctx_.channels; ++c)
            fill_tile(ws.computed.data() + c * tile_pixels, D, tile.tw, tile.th, std::uint8_t(0));
    } else {
        auto id_of = [&](int i) { return ctx_.vis.id_at(tile.x0 + ws.local_x[i], tile.y0 + ws.local_y[i]); };
        span.pixels = ws.region_pixels.data() + ws.region_start[region];
        span.count = ws.region_start[region + 1] - ws.region_start[region];
        span.first_id = id_of(span.pixels[0]);
        for (int k = 0; k < span.count; ++k) {
            span.single_triangle &= id_of(span.pixels[k]) == span.first_id;
            span.guarded |= ctx_.guarded(id_of(span.pixels[k]));
        }
        for (int k = 0; k < span.count; ++k)
            for (int c = 0; c < ctx_.channels; ++c) ws.computed[c * tile_pixels + span.pixels[k]] = 0;
    }
    tally.covered += span.count;

    take_border_points(tile, span, shader);
    span.waiting = place_exact_samples(tile, span, queue, shader);
    // The points taken that no exact sample covers are adaptive samples, for the channels lit.
    for (int i : ws.taken) {
        if (ws.kind[std::size_t(i)] != class_interpolated) continue;
        ws.kind[std::size_t(i)] = class_adaptive;
        if (ctx_.per_light)
            for (int c = 0; c < ctx_.channels; c += ctx_.parts) tally.adaptive_light_samples += ws.computed[c * tile_pixels + std::size_t(i)];
    }
}

void TileShader::take_border_points(const Tile& tile, const Span& span, SampleShader& shader) {
    TileScratch& ws = *scratch_;
    const int D = ws.size, W = ctx_.vis.width, H = ctx_.vis.height;
    const std::size_t tile_pixels = std::size_t(D) * D;
    const BorderSamples& border = *ctx_.border;
    ws.taken.clear();
    // The tile's first row lies on the line y = y0 and its first column on x = x0 (both multiples of
    // D), so its points there are BorderSamples::index's without a division a pixel: the row's at x,
    // the column's at its stretch's offset ly. Their first pixel and the image's last column and row
    // are grid points (ctx.grid).
    const std::ptrdiff_t slot = border.slot_start(tile.y0 / D);
    const std::ptrdiff_t column = tile.x0 > 0 ? border.column_point(tile.x0 / D, 0) : 0;
    const auto take = [&](int i, int lx, int ly) {
        const int x = tile.x0 + lx, y = tile.y0 + ly;
        if (ly == 0 ? lx == 0 || x == W - 1 : y == H - 1) return;
        const std::size_t point = std::size_t(slot + (ly == 0 ? x : column + ly));
        bool any = false;
        for (int c = 0; c < ctx_.channels; ++c) {
            const std::size_t at = std::size_t(c) * border.slot_points() + point;
            if (!border.lit[at]) continue;
            ws.values[c * tile_pixels + std::size_t(i)] = border.values[at];
            ws.computed[c * tile_pixels + std::size_t(i)] = 1, any = true;
            shader.taken_as_sample(c, ctx_.vis.id_at(x, y));
        }
        if (any) ws.taken.push_back(i);
    };
    // Only the tile's first row and column lie on the right or bottom border of a cell before it.
    if (ws.continuous) {
        if (tile.y0 > 0)
            for (int lx = 1; lx < tile.tw; ++lx) take(lx, lx, 0);
        if (tile.x0 > 0)
            for (int ly = 1; ly < tile.th; ++ly) take(ly * D, 0, ly);
    } else {
        for (int k = 0; k < span.count; ++k) {
            const int i = span.pixels[k], lx = ws.local_x[std::size_t(i)], ly = ws.local_y[std::size_t(i)];
            if ((ly == 0 && tile.y0 > 0) || (lx == 0 && tile.x0 > 0)) take(i, lx, ly);
        }
    }
}

void TileShader::shade_span(const Tile& tile, const Span& span, SampleShader& shader, WorkerTally& tally) {
    TileScratch& ws = *scratch_;
    const int D = ws.size;
    const std::size_t tile_pixels = std::size_t(D) * D;
    if (!span.waiting) return;
    if (!ws.continuous) {  // its pixels that wait, in span order, as placing them found them
        ws.pending_all.clear();
        for (int k = 0; k < span.count; ++k)  // adaptive already: taken from ctx.border for some channels
            if (ws.kind[span.pixels[k]] == class_interpolated || ws.kind[span.pixels[k]] == class_adaptive)
                ws.pending_all.push_back(span.pixels[k]);
    }

    if (++ws.stamp == 0) {  // wrapped: forget every stamp
        std::fill(ws.point_stamp.begin(), ws.point_stamp.end(), 0);
        ws.stamp = 1;
    }
    // Values of the already computed samples become corner points without a second lighting.
    const std::size_t points = std::size_t(D + 1) * (D + 1);
    const auto known_corner = [&](int i) {
        if (ws.kind[i] == class_interpolated) return;
        const std::size_t p = std::size_t(ws.local_y[i]) * (D + 1) + std::size_t(ws.local_x[i]);
        for (int c = 0; c < ctx_.channels; ++c) {
            if (!ws.computed[c * tile_pixels + i]) continue;  // taken from ctx.border for other channels
            ws.point_values[c * points + p] = ws.values[c * tile_pixels + i];
            ws.point_stamp[c * points + p] = ws.stamp;
        }
    };
    if (ws.continuous) {  // only its rim holds exact samples
        for_rim(tile.tw, tile.th, [&](int lx, int ly) { known_corner(ly * D + lx); });
    } else {
        for (int k = 0; k < span.count; ++k) known_corner(span.pixels[k]);
    }
    for (int corner = 0; corner < 4; ++corner)
        corner_value(tile, span, 0, corner & 1 ? tile.X1 : tile.x0, corner & 2 ? tile.Y1 : tile.y0, true, class_regular,
                     shader, tally);
    for (int c = 0; c < ctx_.channels; c += ctx_.parts) subdivide_channel(tile, span, c, shader, tally);
}

void TileShader::write_tile(const Tile& tile, WorkerTally& tally, FrameOutput out) {
    TileScratch& ws = *scratch_;
    const int W = ctx_.vis.width, D = ws.size;
    const std::size_t tile_pixels = std::size_t(D) * D;
    std::int64_t all_lit = ws.all_lit;
    if (!ws.continuous) {
        // Its background pixels take their class (and, where the values are written as they are,
        // black), and the pixels lit with every component are counted over its spans.
        all_lit = 0;
        for (int ly = 0; ly < tile.th; ++ly) {
            const std::int32_t* ids = ctx_.vis.triangle_id.data() + std::size_t(tile.y0 + ly) * W + tile.x0;
            for (int lx = 0; lx < tile.tw; ++lx) {
                const int i = ly * D + lx;
                if (ws.region[i] >= 0) {
                    all_lit += ctx_.local.all_components[std::size_t(ids[lx])];
                } else {
                    ws.kind[i] = std::uint8_t(class_background);
                    if (!ctx_.composed()) ws.values[i] = Vec3{};  // composed rows compose background as black
                }
            }
        }
    }
    // Each pixel is written once, whole rows of the tile as they lie in it (streamed, as the
    // background's): a tile's rows lie far apart in the image, and plain stores would first read
    // each of their lines.
    std::vector<Vec3>& composed = ws.composed;
    for (int ly = 0; ly < tile.th; ++ly) {
        const std::size_t at = std::size_t(tile.y0 + ly) * W + tile.x0;
        const Vec3* values = ws.values.data() + ly * D;
        if (ctx_.composed()) {
            compose_row(ctx_, values, tile_pixels, ctx_.vis.triangle_id.data() + at, tile.x0, tile.y0 + ly, tile.tw,
                        composed.data(), ws.albedo, tally.texture_lookups);
            values = composed.data();
        }
        static_assert(sizeof(Vec3) == 3 * sizeof(float), "a row of Vec3 is a row of RGB floats");
        stream_copy(out.image + 3 * at, &values[0].x, 3 * std::size_t(tile.tw));
        std::memcpy(out.classes + at, ws.kind.data() + ly * D, std::size_t(tile.tw));
    }
    std::int64_t by_class[class_interpolated + 1] = {};
    // The tile's kinds are one run of memory when it is D wide.
    if (tile.tw == D) count_classes(ws.kind.data(), D * tile.th, by_class);
    else
        for (int ly = 0; ly < tile.th; ++ly) count_classes(ws.kind.data() + ly * D, tile.tw, by_class);
    tally.count_pixels(by_class, all_lit);
}

void TileShader::shade_bands(SampleShader& shader, WorkerTally& tally, FrameOutput out) {
    using Clock = std::chrono::steady_clock;
    BorderSamples& border = *ctx_.border;
    // A chunk is ready within a chunk's time (tens of microseconds): the worker spins for it, and
    // only past spin_limit gives its core away. On a busy machine a yield loses it for a time
    // slice (milliseconds: measured 3 ms a yield at a load of 10 on 2 cores), longer than most
    // frames' wait.
    constexpr std::chrono::microseconds spin_limit{200};
    std::optional<Clock::time_point> idle_since;
    try {
        // The grid rows first, shared out one at a time, in the same threads as the bands (a
        // thread started for them alone, and waited for, would cost a time slice on a busy machine).
        for (int row = border.next_grid_row.fetch_add(1); row < border.grid_rows && !border.failed.load(std::memory_order_relaxed);
             row = border.next_grid_row.fetch_add(1)) {
            light_grid_row(ctx_, row, shader);
            border.grid_row_lit[std::size_t(row)].store(true, std::memory_order_release);
        }
        while (!border.failed.load(std::memory_order_relaxed)) {
            const int band = border.claim_band();
            if (band == BorderSamples::all_bands_done) break;
            if (band == BorderSamples::no_band_ready) {
                const Clock::time_point now = Clock::now();
                if (!idle_since) idle_since = now;
                if (now - *idle_since < spin_limit) {
                    for (int k = 0; k < 16; ++k) _mm_pause();
                } else {
                    std::this_thread::yield();
                }
                continue;
            }
            idle_since.reset();
            BorderSamples::Progress& progress = border.progress[std::size_t(band)];
            if (!progress.opened) border.open_band(band), progress.opened = true;
            const int first = band * border.band_rows, last = std::min(first + border.band_rows, border.tile_rows);
            // Only this worker writes the band's count while it holds the band.
            int chunk = progress.chunks_done.load(std::memory_order_relaxed);
            for (; chunk < border.chunks && border.chunk_ready(band, chunk); ++chunk) {
                const int begin = chunk * border.chunk_tiles, end = std::min(begin + border.chunk_tiles, border.tile_columns);
                for (int tile_y = first; tile_y < last; ++tile_y) shade_tiles(tile_y, begin, end, shader, tally, out);
                progress.chunks_done.store(chunk + 1, std::memory_order_release);
            }
            progress.claimed.store(false, std::memory_order_release);
        }
    } catch (...) {
        border.failed.store(true, std::memory_order_relaxed);
        throw;
    }
}

void TileShader::shade_tiles(int tile_y, int tile_x_begin, int tile_x_end, SampleShader& shader, WorkerTally& tally,
                             FrameOutput out) {
    using Clock = std::chrono::steady_clock;
    const VisibilityBuffer& vis = ctx_.vis;
    const int W = vis.width, H = vis.height, D = scratch_->size;
    const int y0 = tile_y * D, th = std::min(D, H - y0);
    // A tile is all background when no row of it meets a covered pixel (the rows' covered extents
    // say where to look).
    const auto covered = [&](int x0, int tw) {
        for (int y = y0; y < y0 + th; ++y) {
            const int from = std::max(x0, int(vis.covered_begin[std::size_t(y)]));
            const int to = std::min(x0 + tw, int(vis.covered_end[std::size_t(y)]));
            if (from < to && next_covered(vis.triangle_id.data() + std::size_t(y) * W + from, 0, to - from) < to - from)
                return true;
        }
        return false;
    };
    // Runs of background tiles are cleared together, row by row, when the run ends.
    int background_from = -1;
    const auto clear_background = [&](int x_end) {
        if (background_from < 0) return;
        if (!ctx_.background_kept)  // else the caller's arrays hold it (CoverageRecord)
            for (int y = y0; y < y0 + th; ++y) {
                const std::size_t row = std::size_t(y) * W + std::size_t(background_from);
                const std::size_t n = std::size_t(x_end - background_from);
                stream_zeros(out.image + 3 * row, 3 * n);
                std::memset(out.classes + row, class_background, n);
            }
        background_from = -1;
    };
    // Small triangles: the next tile's (and their edge neighbours) asked for while this one is
    // shaded; its span search would read them first, each a miss.
    const int x_end = std::min(W, tile_x_end * D);
    const auto prefetch_tile = [&](int x0) {
        if (!ctx_.small_triangles || x0 >= x_end) return;
        for (int y = y0; y < y0 + th; ++y)
            prefetch_triangles(ctx_.scene, vis.triangle_id.data() + std::size_t(y) * W, x0, std::min(x0 + D, W));
    };
    prefetch_tile(tile_x_begin * D);
    // The ids a tile reads (its own, the columns beside it and the rows above and below) lie on a
    // line a row, rows a frame width apart: more streams than the hardware prefetcher follows. The
    // next tile's lines and the column right of it are asked for while this one is shaded.
    const int first_row = std::max(0, y0 - 1), end_row = std::min(H, y0 + th + 1);
    const auto prefetch_ids = [&](int x0) {
        if (x0 >= W) return;
        const int x1 = std::min(W - 1, x0 + D);
        for (int y = first_row; y < end_row; ++y) {
            const std::int32_t* row = vis.triangle_id.data() + std::size_t(y) * W;
            for (int x = x0; x <= x1; x += 16) __builtin_prefetch(row + x);
            __builtin_prefetch(row + x1);
        }
    };
    // Each covered tile's sampling runs from the end of the one before to `sampled`, its writing
    // (with the clearing of the background tiles before it) from there to its end: two clock reads
    // a covered tile.
    auto start = Clock::now();
    for (int tile_x = tile_x_begin; tile_x < tile_x_end; ++tile_x) {
        Tile tile;
        tile.x0 = tile_x * D, tile.y0 = y0;
        tile.tw = std::min(D, W - tile.x0), tile.th = th;
        tile.X1 = std::min(tile.x0 + D, W - 1), tile.Y1 = std::min(tile.y0 + D, H - 1);
        prefetch_ids(tile.x0 + D);
        if (!covered(tile.x0, tile.tw)) {
            if (background_from < 0) background_from = tile.x0;
            continue;
        }
        prefetch_tile(tile.x0 + D);
        find_spans(tile);
        // Every span's exact samples first, lit together across spans (a tile of small triangles
        // has many spans of a sample or three), then each span's quadtree.
        std::vector<Span>& spans = spans_;
        spans.resize(std::size_t(scratch_->region_count));
        SampleQueue queue(shader, ctx_.scene.triangles.begin());
        for (int r = 0; r < scratch_->region_count; ++r) place_span(tile, r, spans[std::size_t(r)], queue, shader, tally);
        queue.finish();
        for (const Span& span : spans) shade_span(tile, span, shader, tally);
        const auto sampled = Clock::now();
        clear_background(tile.x0);
        write_tile(tile, tally, out);
        const auto end = Clock::now();
        tally.lighting_seconds += std::chrono::duration<double>(sampled - start).count();
        if (scratch_->shadows) tally.shadow_seconds += scratch_->shadows->seconds, scratch_->shadows->seconds = 0;
        tally.interpolation_seconds += std::chrono::duration<double>(end - sampled).count();
        start = end;
    }
    clear_background(x_end);
    tally.interpolation_seconds += std::chrono::duration<double>(Clock::now() - start).count();
}

}  // namespace adaptive
