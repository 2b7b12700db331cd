// What the 1D (scanline) and 2D (tile) samplers share: the frame they shade, per-worker counters,
// and the shader that lights one sample (paper Fig. 5: sample generation feeding the lighting pipe).
#pragma once

#include <emmintrin.h>

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "hardware_model.h"
#include "lighting.h"
#include "local_lighting.h"
#include "sample_generation.h"
#include "scene.h"
#include "settings.h"
#include "visibility.h"

namespace adaptive {

// Sample values already lit this frame, per pixel and channel, so a threshold search under a
// frame budget reuses them instead of lighting again. Each pixel is only ever written by the
// worker that owns its row or tile.
struct SampleCache {
    std::vector<Vec3> values;          // channels x pixels
    std::vector<std::uint8_t> filled;  // channels x pixels
};

// 2D: the samples a tile shares with its neighbours, lit once per frame before the tiles so that
// no tile lights again a corner its neighbour owns. They are the pixels on the grid
// x = y = 0 (mod D) and on the image's last column and row, where the last tiles' far corners lie;
// each is an edge or regular sample of the tile that owns it.
struct GridSamples {
    int distance = 1, width = 0, height = 0, columns = 0, rows = 0, channels = 1;
    std::vector<Vec3> values;  // channels x rows x columns, for the triangle visible there

    GridSamples(int width_, int height_, int distance_, int channels_);
    int column_of(int x) const { return x % distance == 0 ? x / distance : (x == width - 1 ? columns - 1 : -1); }
    int row_of(int y) const { return y % distance == 0 ? y / distance : (y == height - 1 ? rows - 1 : -1); }
    int x_of(int column) const { return std::min(column * distance, width - 1); }
    int y_of(int row) const { return std::min(row * distance, height - 1); }
    std::size_t stride() const { return std::size_t(rows) * columns; }
    Vec3* at(int column, int row) { return values.data() + std::size_t(row) * columns + column; }
    const Vec3* at(int column, int row) const { return values.data() + std::size_t(row) * columns + column; }
};

// 2D: the quadtree points on the cell lines x = iD and y = jD (i, j >= 1) that are no grid points.
// A cell lights those on its right and bottom borders for the cell they belong to, which takes them
// as its samples: each point is lit once per frame, with the triangle it shows. So a cell is shaded
// after the cell to its left and the one above, and an owner finds every point lit for it, whatever
// the thread count. The tile rows are shaded in bands of band_rows, a band chunk by chunk of
// chunk_tiles columns (every row of the band over the chunk, top to bottom). A chunk is ready once
// the band above has shaded it; a worker claims a band whose next chunk is ready and shades its
// chunks while they are ready, then claims again (claim_band): the workers meet once a chunk, and
// one held up (by the band above, or by the machine) does not hold up the others while any band
// within `window` of the first unfinished one is ready. The points of tile row r (its first row
// and its stretches of the lines x = iD) are kept in slot r % slots, which the band holding row
// r - 1 clears when it opens; the window keeps row r - slots, the slot's last user, done by then.
struct BorderSamples {
    static constexpr int no_band_ready = -1, all_bands_done = -2;  // claim_band's
    int distance = 1, width = 0, height = 0, channels = 1;
    int columns = 0;                   // the lines x = iD inside the image
    int tile_rows = 0, tile_columns = 0, slots = 0;
    int band_rows = 1, bands = 0;      // tile rows a band, bands a frame
    int chunk_tiles = 1, chunks = 0;   // tile columns a chunk, chunks a band
    int window = 1;                    // bands open at once at most
    std::vector<Vec3> values;          // slots x channels x slot_points()
    std::vector<std::uint8_t> lit;     // the same
    // Per band, on a cache line of its own (the workers write their bands' as they go): how many of
    // its chunks are shaded, whether a worker holds it, and (for its holder) whether it was opened.
    struct alignas(64) Progress {
        std::atomic<int> chunks_done{0};
        std::atomic<bool> claimed{false};
        bool opened = false;
    };
    std::unique_ptr<Progress[]> progress;
    std::atomic<int> first_unfinished{0};  // every band before it is done
    std::atomic<bool> failed{false};       // a worker threw: the others stop
    // The rows of ctx.grid, lit by the workers before they shade (a band needs the rows of its cells'
    // corners lit first): the next one to light, and which are lit.
    int grid_rows = 0;
    std::atomic<int> next_grid_row{0};
    std::unique_ptr<std::atomic<bool>[]> grid_row_lit;

    BorderSamples(int width_, int height_, int distance_, int channels_, int workers);
    std::size_t slot_points() const { return std::size_t(width) + std::size_t(columns) * distance; }
    // Pixel (x, y)'s point (channel c at index + c * slot_points()), or -1 off the lines and on grid
    // points (GridSamples holds those).
    std::ptrdiff_t index(int x, int y) const {
        const bool on_column = x % distance == 0, on_row = y % distance == 0;
        if ((on_column || x == width - 1) && (on_row || y == height - 1)) return -1;
        std::ptrdiff_t local;
        if (on_column && x > 0) local = width + std::ptrdiff_t(x / distance - 1) * distance + y % distance;
        else if (on_row && y > 0) local = x;
        else return -1;
        return slot_start(y / distance) + local;
    }
    // Where tile row r's slot starts.
    std::ptrdiff_t slot_start(int r) const { return std::ptrdiff_t(r % slots) * channels * std::ptrdiff_t(slot_points()); }
    // The index of the point at offset `along` on the tile row's stretch of the line x = iD (i >= 1),
    // relative to slot_start.
    std::ptrdiff_t column_point(int i, int along) const { return width + std::ptrdiff_t(i - 1) * distance + along; }
    // Before a pass over a grid of `rows` rows: no grid row lit, no chunk shaded, no band held.
    void start_pass(int rows);
    // A band, now held by the caller, whose next chunk is ready; or no_band_ready, or all_bands_done.
    int claim_band();
    // Whether band b's next chunk, `chunk`, is ready: the band above has shaded it, and (for its
    // first) the grid rows of the band's cells are lit.
    bool chunk_ready(int b, int chunk) const {
        if (chunk == 0) {
            const int last = std::min((b + 1) * band_rows, grid_rows - 1);
            for (int row = b * band_rows; row <= last; ++row)
                if (!grid_row_lit[std::size_t(row)].load(std::memory_order_acquire)) return false;
        }
        return b == 0 || progress[std::size_t(b - 1)].chunks_done.load(std::memory_order_acquire) > chunk;
    }
    // Before band b lights anything: the slots of its rows after its first and of the row below it
    // (and row 0's, for b = 0) cleared.
    void open_band(int b);
};

struct FrameContext {
    const Scene& scene;
    const Settings& settings;
    const LocalLighting& local;
    const VisibilityBuffer& vis;
    float threshold = 0.f;
    int levels = 0;
    // The values a sample holds: `parts` per channel, a channel the final colour or, with
    // threshold_on = per_light, one light. Where some material's albedo varies per pixel (SPEC 12),
    // a channel is lit, tested and interpolated as two parts, its ambient-and-diffuse part A (at
    // 2k) and its specular part S (at 2k + 1), and the albedo is applied per pixel.
    int channels = 1;
    int parts = 1;
    bool per_light = false;
    int guard_distance = 0;  // regular sample distance on triangles the highlight guard flags
    SampleCache* cache = nullptr;
    GridSamples* grid = nullptr;  // 2D only
    BorderSamples* border = nullptr;  // 2D only
    const LightLanes* lanes = nullptr;  // the lights for the vector path
    InstructionSet isa = InstructionSet::baseline;
    // Whether the visible triangles are small on screen (below 16 pixels each on average): then a
    // row or tile crosses one every few pixels, each read first where it is met, and the shaders
    // ask for a row's or the next tile's triangles ahead (prefetch_triangles).
    bool small_triangles = false;
    // Whether the caller's arrays already hold this frame's background pixels (CoverageRecord):
    // then only covered pixels are written.
    bool background_kept = false;

    // The layout for `lit` channels (the final colour: 1), in two parts where materials vary per pixel.
    void lay_out_channels(int lit, bool materials_per_pixel) {
        parts = materials_per_pixel ? 2 : 1;
        channels = lit * parts;
    }
    int lit_channels() const { return channels / parts; }
    // Whether a pixel's colour is composed from its values (compose_pixel), not the one value itself.
    bool composed() const { return per_light || parts != 1; }
    bool surface() const { return settings.span == Span::surface; }
    bool certify() const { return settings.certify && settings.mode != Mode::phong; }
    // Without the regular grid (SPEC 4.2) the certificate alone decides where to split; with it,
    // the paper's threshold test splits too (SPEC 4.1).
    bool certificate_alone() const { return certify() && settings.sample_distance == 0; }
    // Whether neighbouring pixels of triangles a and b shade as one span.
    bool continues(std::int32_t a, std::int32_t b) const { return a == b || (surface() && scene.joins(a, b)); }
    bool guarded(std::int32_t triangle) const {
        return !local.highlight_possible.empty() && local.highlight_possible[std::size_t(triangle)];
    }
    const Material& material_of(std::int32_t triangle) const {
        return scene.materials[std::size_t(scene.triangles[std::size_t(triangle)].material)];
    }
};

// FrameContext::continues for one worker, its answers for triangles that meet at a corner only
// (Scene::share_smooth_corner) remembered (direct-mapped): working them out reads both triangles,
// and the same pair is asked again along their common pixels, from both sides (the answer is
// symmetric), and by the 2D span search and its boundary test. A pure function of the pair within
// a frame: a miss costs only time.
class ContinuesMemo {
public:
    bool continues(const FrameContext& ctx, std::int32_t a, std::int32_t b) {
        if (a == b) return true;
        if (!ctx.surface()) return false;
        if (ctx.scene.join_by_edge(a, b)) return true;
        const std::uint64_t key = std::uint64_t(std::uint32_t(std::min(a, b))) << 32 | std::uint32_t(std::max(a, b));
        Slot& slot = slots_[std::size_t((key * 0x9e3779b97f4a7c15ull) >> (64 - slot_bits))];
        if (slot.key != key) slot.key = key, slot.joined = ctx.scene.share_smooth_corner(a, b);
        return slot.joined;
    }

private:
    static constexpr int slot_bits = 12;
    struct Slot {
        std::uint64_t key = ~std::uint64_t(0);  // no pair: triangle indices are below 2^31
        bool joined = false;
    };
    std::vector<Slot> slots_ = std::vector<Slot>(std::size_t(1) << slot_bits);
};

// Asks for the lines of the triangles ids[begin, end) show that the joins read (corners, normals,
// flags, edge neighbours), once per stretch of one triangle.
inline void prefetch_triangles(const Scene& scene, const std::int32_t* ids, int begin, int end) {
    const bool adjacency = !scene.smooth_neighbours.empty();
    for (int x = begin; x < end; x = end_of_triangle(ids, x, end)) {
        if (ids[x] < 0) continue;
        prefetch_triangle(scene.triangles.begin(), ids[x], 0, 2);
        if (adjacency) __builtin_prefetch(&scene.smooth_neighbours[std::size_t(ids[x])]);
    }
}

// Per-worker counters, summed after the frame; integer sums keep them thread-count independent.
// Each worker's tally and shader sit on their own cache lines: adjacent ones written on every
// sample would share lines between cores.
struct alignas(64) WorkerTally {
    std::int64_t edge = 0, regular = 0, adaptive = 0, interpolated = 0, covered = 0;
    std::int64_t light_evaluations = 0, diffuse = 0, specular = 0, adaptive_light_samples = 0, outside = 0;
    std::int64_t border = 0, certify_splits = 0;
    std::int64_t all_components = 0;  // covered pixels whose triangle lost no component to a cull
    std::int64_t texture_lookups = 0;
    std::int64_t shadow_rays = 0, shadow_rays_blocked = 0, shadow_certify_splits = 0;  // SPEC 13
    std::vector<std::int64_t> per_light;
    double lighting_seconds = 0, interpolation_seconds = 0, shadow_seconds = 0;

    void reset(int lights) { *this = WorkerTally{}, per_light.assign(lights, 0); }

    // Covered pixels counted by class (by_class[class_edge] .. [class_interpolated]), all_lit of them
    // on triangles that lost no lighting component.
    void count_pixels(const std::int64_t* by_class, std::int64_t all_lit) {
        all_components += all_lit;
        edge += by_class[class_edge], regular += by_class[class_regular], adaptive += by_class[class_adaptive];
        interpolated += by_class[class_interpolated];
    }
};

// Adds to by_class[k] how many of kinds[0, n) are class k, for k from edge to interpolated: 16
// kinds at a time by SSE2 compares, each lane counting its matches in a byte (255 blocks at most)
// that one sum of absolute differences adds up, rather than a histogram's increments of one
// counter after another (and no bit count, which baseline x86-64 lacks as an instruction).
inline void count_classes(const std::uint8_t* kinds, int n, std::int64_t* by_class) {
    constexpr int classes = class_interpolated - class_edge + 1, most_blocks = 255;
    const __m128i zero = _mm_setzero_si128();
    int k = 0;
    while (k + 16 <= n) {
        __m128i matches[classes];
        for (__m128i& m : matches) m = zero;
        for (int blocks = 0; blocks < most_blocks && k + 16 <= n; ++blocks, k += 16) {
            const __m128i block = _mm_loadu_si128(reinterpret_cast<const __m128i*>(kinds + k));
            for (int j = 0; j < classes; ++j)  // a match is -1: subtracting it counts one
                matches[j] = _mm_sub_epi8(matches[j], _mm_cmpeq_epi8(block, _mm_set1_epi8(char(class_edge + j))));
        }
        for (int j = 0; j < classes; ++j) {
            const __m128i sums = _mm_sad_epu8(matches[j], zero);
            by_class[class_edge + j] += _mm_cvtsi128_si32(sums) + _mm_cvtsi128_si32(_mm_srli_si128(sums, 8));
        }
    }
    for (; k < n; ++k)
        if (kinds[k] >= class_edge && kinds[k] <= class_interpolated) ++by_class[kinds[k]];
}

// A pixel's colour from its values (value c at values[c * stride]): the final colour, or in
// per-light mode the lights' contributions summed onto the light-independent terms, clamped (SPEC 4).
// With parts (SPEC 12), ke + T (ka global_ambient + the A parts) + the S parts, T the albedo there.
inline Vec3 composed_colour(const FrameContext& ctx, const Material& mat, const Vec3* values, std::size_t stride,
                            const Vec3& albedo) {
    if (ctx.parts == 2) {
        Vec3 lit = mat.global_ambient_term, specular;
        for (int c = 0; c < ctx.channels; c += 2)
            lit += values[std::size_t(c) * stride], specular += values[std::size_t(c + 1) * stride];
        return saturate(mat.emission + mul(albedo, lit) + specular);
    }
    if (!ctx.per_light) return values[0];
    Vec3 colour = mat.base;
    for (int c = 0; c < ctx.channels; ++c) colour += values[std::size_t(c) * stride];
    return saturate(colour);
}

// composed_colour with parts (SPEC 12) for pixels [0, n) of one material (albedo null: white), into out:
// four pixels' twelve floats at a time in three SSE2 vectors, each float its channel's scalar operations
// in the same order (the constants repeat every three floats, so vector k of a block starts at
// channel k).
inline void compose_parts(const FrameContext& ctx, const Material& mat, const Vec3* values, std::size_t stride,
                          const Vec3* albedo, int n, Vec3* out) {
    static_assert(sizeof(Vec3) == 3 * sizeof(float), "a row of Vec3 is a row of RGB floats");
    const auto pattern = [](const Vec3& v, int k) {
        const float c[3] = {v.x, v.y, v.z};
        return _mm_setr_ps(c[k % 3], c[(k + 1) % 3], c[(k + 2) % 3], c[k % 3]);
    };
    const __m128 zero = _mm_setzero_ps(), one = _mm_set1_ps(1.f);
    __m128 ambient[3], emission[3];
    for (int k = 0; k < 3; ++k) ambient[k] = pattern(mat.global_ambient_term, 4 * k), emission[k] = pattern(mat.emission, 4 * k);
    const float* const first = &values[0].x;
    const float* const shade = albedo != nullptr ? &albedo[0].x : nullptr;
    float* const into = &out[0].x;
    int x = 0;
    for (; x + 4 <= n; x += 4)
        for (int k = 0; k < 3; ++k) {
            const std::size_t at = 3 * std::size_t(x) + 4 * std::size_t(k);
            __m128 lit = ambient[k], specular = zero;
            for (int c = 0; c < ctx.channels; c += 2) {
                lit = _mm_add_ps(lit, _mm_loadu_ps(first + std::size_t(c) * 3 * stride + at));
                specular = _mm_add_ps(specular, _mm_loadu_ps(first + std::size_t(c + 1) * 3 * stride + at));
            }
            const __m128 scaled = shade != nullptr ? _mm_mul_ps(_mm_loadu_ps(shade + at), lit) : _mm_mul_ps(one, lit);
            // saturate: NaN and -0 to 0 (max's second operand), above 1 to 1.
            const __m128 colour = _mm_add_ps(_mm_add_ps(emission[k], scaled), specular);
            _mm_storeu_ps(into + at, _mm_min_ps(_mm_max_ps(colour, zero), one));
        }
    for (; x < n; ++x)
        out[x] = composed_colour(ctx, mat, values + x, stride, albedo != nullptr ? albedo[x] : Vec3{1.f, 1.f, 1.f});
}

// composed_colour for pixels [0, n) of a row, starting at `column` (ids[i] < 0: background, black),
// into out: the albedo is read a stretch of one triangle at a time (albedo_row, into `albedo`; its
// texels read count in `lookups`), 1 where the material does not vary per pixel.
inline void compose_row(const FrameContext& ctx, const Vec3* values, std::size_t stride, const std::int32_t* ids,
                        int column, int row, int n, Vec3* out, std::vector<Vec3>& albedo, std::int64_t& lookups) {
    const Vec3 white{1.f, 1.f, 1.f};
    for (int i = 0; i < n;) {
        const int next = end_of_triangle(ids, i, n);
        if (ids[i] < 0) {
            std::fill(out + i, out + next, Vec3{});
            i = next;
            continue;
        }
        const Material& mat = ctx.material_of(ids[i]);
        const bool varies = ctx.parts == 2 && mat.per_pixel();
        if (varies) {
            if (albedo.size() < std::size_t(next - i)) albedo.resize(std::size_t(n));
            albedo_row(ctx.scene, ids[i], mat, row, column + i, column + next, albedo.data(), lookups, ctx.isa);
        }
        if (ctx.parts == 2) {
            compose_parts(ctx, mat, values + i, stride, varies ? albedo.data() : nullptr, next - i, out + i);
        } else {
            for (int x = i; x < next; ++x)
                out[x] = composed_colour(ctx, mat, values + x, stride, varies ? albedo[std::size_t(x - i)] : white);
        }
        i = next;
    }
}

// A sample's test value for channel k: its one value, or with parts A + S (SPEC 12: the threshold
// test and the certificate judge the lighting the albedo has not yet scaled).
inline Vec3 tested_value(const FrameContext& ctx, const Vec3* values, std::size_t stride, int k) {
    if (ctx.parts == 1) return values[std::size_t(k) * stride];
    return values[std::size_t(2 * k) * stride] + values[std::size_t(2 * k + 1) * stride];
}

inline void write_pixel(float* rgb, const Vec3& colour) {
    rgb[0] = colour.x, rgb[1] = colour.y, rgb[2] = colour.z;
}

// Where a sample lies relative to the triangle it is lit for.
enum class SampleSite {
    own_pixel,          // a pixel showing the triangle, shaded by this worker (its value may be cached)
    covered_elsewhere,  // a pixel showing the triangle, shaded by another tile (BorderSamples: lit for it)
    outside,            // a point the triangle does not cover, lit at its nearest point (2D takes the span's
                        // nearest pixel instead: none is lit so)
};

// A sample waiting to be lit: every channel of triangle t at pixel (x, y), into out[c * stride].
struct QueuedSample {
    std::int32_t t;
    int x, y;
    Vec3* out;
    std::size_t stride;
};

// Lights one sample: channel c of triangle t at pixel (column, row). Every call is one sample's
// worth of lighting and is counted as such, whether its value was lit now or taken from the cache.
class alignas(64) SampleShader {
public:
    SampleShader(const FrameContext& ctx, WorkerTally& tally) : ctx_(ctx), tally_(tally) {}

    Vec3 channel(int c, std::int32_t t, int column, int row, SampleSite site = SampleSite::own_pixel);

    // (sample, light) evaluations one sample of channel c takes on triangle t (for the hardware model).
    int work(int c, std::int32_t t) const;

    // Every channel at once into out[c * stride], as an edge or regular sample needs them.
    void all_channels(std::int32_t t, int column, int row, Vec3* out, std::size_t stride,
                      SampleSite site = SampleSite::own_pixel) {
        for (int c = 0; c < ctx_.channels; ++c) out[std::size_t(c) * stride] = channel(c, t, column, row, site);
    }

    // Whether samples_in_lanes may light samples: one value a sample (or its two parts), not per light,
    // without a sample cache, on a vector instruction set.
    bool lights_samples_in_lanes() const {
        return !ctx_.per_light && ctx_.cache == nullptr && ctx_.isa != InstructionSet::baseline;
    }
    // Every channel of samples[0, n) (n at most SampleLanes::width), as all_channels gives them, lit
    // side by side in vector lanes (light_sample_lanes).
    void samples_in_lanes(const QueuedSample* samples, int n);

    // Adds the samples counted but not yet in the tally; the pass calls it once its workers are done.
    void flush_counts();

    // Channel c of triangle t at a pixel another cell lit (SampleSite::covered_elsewhere, counted as
    // border) becomes a sample of the cell it belongs to: no longer counted as border.
    void taken_as_sample(int c, std::int32_t t);

private:
    void count(int c, std::int32_t t, SampleSite site);
    // Adds `samples` samples of triangle t, `outside` and `border` of them at those sites, for lights
    // [first, last).
    void add_counts(std::int32_t t, int first, int last, std::int64_t samples, std::int64_t outside, std::int64_t border);
    Vec3 light(int c, std::int32_t t, int column, int row);
    // Value c of a sample where channels are lit in two parts: both parts lit at once, kept for the
    // call that asks for the other.
    Vec3 lit_part(int c, std::int32_t t, int column, int row);
    // The final colour from lights' contributions: the material's base plus each lit one, in light order.
    Vec3 summed(const Material& mat, const std::uint8_t* masks, const std::vector<Vec3>& contributions) const;
    const SurfacePoint& point(std::int32_t t, int column, int row);
    // SPEC 13: whether light l, whose contribution at the point on triangle t is `contribution`, has
    // shadow on, reaches the point (a nonzero contribution) and is blocked there: a shadow ray, counted.
    bool shadowed(std::int32_t t, const SurfacePoint& point, int l, const Vec3& contribution);
    // Zeroes contributions[l] of each light l < lights with shadow on whose contribution at the point is
    // not zero already and whose shadow ray is blocked.
    void apply_shadows(std::int32_t t, const SurfacePoint& point, Vec3* contributions, int lights);

    const FrameContext& ctx_;
    WorkerTally& tally_;
    // The samples of one triangle not yet in the tally, by site: its lights' masks are added once
    // per run of samples on it, not once per sample (a tenth of a Phong frame).
    std::int32_t counted_triangle_ = -1;
    std::int64_t counted_[3] = {0, 0, 0};
    // Per light, the contributions of the vector path (in two parts, the lit parts here and the
    // specular parts in _b).
    std::vector<Vec3> contributions_, contributions_b_;
    // The last surface point, reused while the channels of one sample are lit one after another.
    std::int32_t point_triangle_ = -1;
    int point_column_ = 0, point_row_ = 0;
    SurfacePoint point_;
    // The two parts of the last channel lit in parts.
    std::int32_t parts_triangle_ = -1;
    int parts_column_ = 0, parts_row_ = 0, parts_channel_ = -1;
    Vec3 parts_[2];
};

// Edge, regular and grid samples (and per-pixel Phong's pixels), every channel of each: sixteen at a
// time side by side in vector lanes where the shader lights samples so
// (SampleShader::samples_in_lanes), else one by one as they come. finish() lights those left waiting.
class SampleQueue {
public:
    SampleQueue(SampleShader& shader, const Triangle* triangles)
        : shader_(shader), in_lanes_(shader.lights_samples_in_lanes()), triangles_(triangles) {}
    // Every channel of triangle t at pixel (x, y) into out[c * stride], by finish() at the latest. The
    // samples wait in a queue whose triangles are fetched as they enter (a large mesh's samples each
    // lie on a triangle from elsewhere in the array).
    void add(std::int32_t t, int x, int y, Vec3* out, std::size_t stride) {
        if (!in_lanes_) {
            shader_.all_channels(t, x, y, out, stride);
            return;
        }
        prefetch_triangle(triangles_, t);
        queue_[count_++] = {t, x, y, out, stride};
        if (count_ == SampleLanes::width) finish();
    }
    void finish() {
        if (count_ > 0) shader_.samples_in_lanes(queue_, count_);
        count_ = 0;
    }

private:
    SampleShader& shader_;
    bool in_lanes_;
    const Triangle* triangles_;
    QueuedSample queue_[SampleLanes::width];
    int count_ = 0;
};

// One row (1D, SPEC 4 runs) and one D x D tile (2D quadtree) of the frame: samples, lighting and
// interpolation, with the results written into the frame's image and class rows.
struct FrameOutput {
    float* image = nullptr;           // height x width x 3
    std::uint8_t* classes = nullptr;  // height x width
    // 1D: per row, its samples for the hardware model, spans numbered within the row and
    // dependencies as indices within the row.
    std::vector<std::vector<PipeSample>>* pipe_rows = nullptr;
};

struct ScanlineScratch;
struct TileScratch;
struct QuadtreeNode;

// 1D (shading_1d.cpp): the runs of one row.
class ScanlineShader {
public:
    explicit ScanlineShader(const FrameContext& ctx);
    ~ScanlineShader();
    void shade_row(int row, SampleShader& shader, WorkerTally& tally, FrameOutput out);

private:
    // Channel c between samples a and b, its values (all its parts, a row apart) at `values`.
    bool certified_segment(int c, const std::int32_t* ids, int row, int a, int b, const Vec3* values) const;
    void find_base_samples(const Run& run, const std::int32_t* ids, std::uint8_t* class_row);
    void light_exact_samples(int row, const std::int32_t* ids, std::uint8_t* class_row, SampleShader& shader);
    void subdivide_run(const Run& run, int row, const std::int32_t* ids, std::uint8_t* class_row, std::int32_t span,
                       std::vector<PipeSample>* pipe, SampleShader& shader, WorkerTally& tally);
    void subdivide_run_channel(int k, int row, const std::int32_t* ids, std::int32_t span, std::vector<PipeSample>* pipe,
                               SampleShader& shader, WorkerTally& tally);
    void write_runs(int row, const std::int32_t* ids, float* image_row, const std::uint8_t* class_row, WorkerTally& tally);

    const FrameContext& ctx_;
    std::unique_ptr<ScanlineScratch> scratch_;
};

// 2D (shading_2d.cpp): one cell of the screen-aligned sample grid, every span in it.
class TileShader {
public:
    explicit TileShader(const FrameContext& ctx);
    ~TileShader();
    // Lights row `row` of ctx.grid.
    static void light_grid_row(const FrameContext& ctx, int row, SampleShader& shader);
    // Rows of ctx.grid while any is left, then chunks of the bands of ctx.border, as they are ready,
    // until every band is done.
    void shade_bands(SampleShader& shader, WorkerTally& tally, FrameOutput out);

private:
    struct Tile;
    struct Span;
    void find_spans(const Tile& tile);
    // Whether the whole tile is one span, with the tally find_spans keeps for that case.
    bool tile_is_one_span(const Tile& tile);
    // Runs of tile rows that continue each other, joined into regions by union-find.
    void join_runs(const Tile& tile);
    // The regions of join_runs numbered by first pixel, and their pixels in scan order.
    void group_regions();
    // Span `region` of the tile into `span`, its exact samples placed (lit through `queue`).
    void place_span(const Tile& tile, int region, Span& span, SampleQueue& queue, SampleShader& shader,
                    WorkerTally& tally);
    // The span's pixels of the tile's first row and column that the cells before lit: their values.
    void take_border_points(const Tile& tile, const Span& span, SampleShader& shader);
    // The quadtree of a placed span, once every exact sample of the tile is lit.
    void shade_span(const Tile& tile, const Span& span, SampleShader& shader, WorkerTally& tally);
    bool place_exact_samples(const Tile& tile, const Span& span, SampleQueue& queue, SampleShader& shader);
    void place_exact_sample(const Tile& tile, int i, int lx, int ly, bool boundary, SampleQueue& queue,
                            SampleShader& shader);
    bool place_rim_samples(const Tile& tile, SampleQueue& queue, SampleShader& shader);
    void mark_rim_edges(const Tile& tile);
    bool place_span_samples(const Tile& tile, const Span& span, SampleQueue& queue, SampleShader& shader);
    const Vec3& corner_value(const Tile& tile, const Span& span, int c, int px, int py, bool all, std::uint8_t klass,
                             SampleShader& shader, WorkerTally& tally);
    std::int32_t corner_pixel(const Tile& tile, const Span& span, int& px, int& py) const;
    void subdivide_channel(const Tile& tile, const Span& span, int c, SampleShader& shader, WorkerTally& tally);
    bool node_still_pending(const Tile& tile, int c, QuadtreeNode& n);
    // Whether certify refuses the node's cell; `counted`: a refusal is a certify split (the threshold
    // test passed it).
    bool certificate_refuses(const Tile& tile, int c, const QuadtreeNode& n, const int cell[4], const Vec3 corners[4],
                             const Vec3* specular, bool counted, WorkerTally& tally);
    void interpolate_node(const Tile& tile, int c, const QuadtreeNode& n, const Vec3 corners[4], const Vec3 specular[4]);
    // `axes`: split_x, split_y or both (shading_2d.cpp).
    void split_node(const Tile& tile, const Span& span, int c, const QuadtreeNode& n, bool forced, int axes,
                    SampleShader& shader, WorkerTally& tally);
    // `c`: the channel's first value; `specular`: with parts (SPEC 12), the corners' S parts, else null.
    double cell_deviation(const Tile& tile, int c, const int cell[4], const Vec3 v[4], const Vec3* specular, int begin,
                          int end, const int quadrant[4], bool whole_triangles) const;
    bool certified_cell(const Tile& tile, int c, const int cell[4], const Vec3 v[4], const Vec3* specular, int begin,
                        int end) const;
    // Whether the box's four quadrants pass the `allowed` error, each bounded on its own and cut again
    // where it nearly passed (`whole`: the box's own deviation) or where no bound over it can pass.
    bool quadrants_pass(const Tile& tile, int c, const int cell[4], const Vec3 v[4], const Vec3* specular, int begin,
                        int end, const int box[4], double allowed, double whole, int depth) const;
    void write_tile(const Tile& tile, WorkerTally& tally, FrameOutput out);
    // Tiles [tile_x_begin, tile_x_end) of tile row `tile_y`, left to right.
    void shade_tiles(int tile_y, int tile_x_begin, int tile_x_end, SampleShader& shader, WorkerTally& tally,
                     FrameOutput out);

    const FrameContext& ctx_;
    std::unique_ptr<TileScratch> scratch_;
    std::vector<Span> spans_;  // the tile's spans, their exact samples placed
};

}  // namespace adaptive
