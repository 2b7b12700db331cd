// 1D Adaptive Sample Shading (SPEC 4; paper 2.1): every run of a row gets edge and regular
// samples, binary subdivision where neighbouring samples differ, and linear interpolation.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>

#include <emmintrin.h>

#include "certification.h"
#include "util/frame_writes.h"
#include "interpolation.h"
#include "shading.h"

namespace adaptive {

// The bounds of stretches of a row (SPEC 4.1), remembered: a refused segment is split at the middle
// that its own halving used, so its halves' stretches are the ones it bounded. A bound is a pure
// function of the channel and the stretch (without shadow states, which differ by segment), so a
// miss only costs time. Direct-mapped; `pieces` false: only the merged bound is known.
struct StretchMemo {
    struct Entry {
        int row = -1, c = 0, p = 0, q = 0;
        bool merged = false, pieces = false;  // which ranges are known
        ChannelInterval merged_range, pieces_range;
    };
    static constexpr std::size_t size = 512;
    std::vector<Entry> entries = std::vector<Entry>(size);
    Entry& at(int row, int c, int p, int q) {
        Entry& e = entries[(std::size_t(p) * 31 + std::size_t(q) * 7 + std::size_t(c) * 131) % size];
        if (e.row != row || e.c != c || e.p != p || e.q != q) e = Entry{}, e.row = row, e.c = c, e.p = p, e.q = q;
        return e;
    }
};

struct ScanlineScratch {
    std::vector<Vec3> values;            // channels x width
    std::vector<Vec3> tested;            // width: with parts, a channel's A + S where it is computed
    std::vector<std::uint8_t> computed;  // channels x width
    std::vector<std::uint8_t> adaptive;  // width: some channel took an adaptive sample here
    std::vector<int> positions;
    std::vector<Gap> stack;
    std::vector<Run> runs;
    std::vector<std::int32_t> pipe_index;  // channels x width: the row's pipe sample computed there
    std::vector<Vec3> composed, albedo;    // a run's colours where composed, and a stretch's albedo
    ContinuesMemo joins;
    StretchMemo stretches;
    std::optional<Certifier> certifier;  // only with certify: its remembered ranges are 230 KB to set up
    std::optional<ShadowProof> shadows;  // only with certify and shadows (SPEC 13)
    bool shadow_refused = false;         // the last segment refused had a light of unknown visibility

    explicit ScanlineScratch(const FrameContext& ctx) {
        if (ctx.certify()) certifier.emplace(ctx);
        if (ctx.certify() && ctx.scene.any_shadow()) shadows.emplace(ctx);
    }
};

ScanlineShader::ScanlineShader(const FrameContext& ctx) : ctx_(ctx), scratch_(new ScanlineScratch(ctx)) {
    const std::size_t width = std::size_t(ctx.vis.width);
    scratch_->values.resize(std::size_t(ctx.channels) * width);
    scratch_->computed.resize(std::size_t(ctx.channels) * width);
    scratch_->adaptive.resize(width);
    if (ctx.parts != 1) scratch_->tested.resize(width);
    scratch_->pipe_index.resize(std::size_t(ctx.channels) * width);
}

ScanlineShader::~ScanlineShader() = default;

namespace {
// The final classes of a run's n pixels: edge and regular samples stay; the rest become adaptive
// where a subdivision lit them (adaptive[x] != 0), else interpolated. 16 at a time by SSE2 selects.
void mark_adaptive(std::uint8_t* classes, const std::uint8_t* adaptive, int n) {
    const __m128i edge = _mm_set1_epi8(char(class_edge)), regular = _mm_set1_epi8(char(class_regular));
    const __m128i lit = _mm_set1_epi8(char(class_adaptive)), filled = _mm_set1_epi8(char(class_interpolated));
    const __m128i zero = _mm_setzero_si128();
    int x = 0;
    for (; x + 16 <= n; x += 16) {
        const __m128i k = _mm_loadu_si128(reinterpret_cast<const __m128i*>(classes + x));
        const __m128i exact = _mm_or_si128(_mm_cmpeq_epi8(k, edge), _mm_cmpeq_epi8(k, regular));
        const __m128i unlit = _mm_cmpeq_epi8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(adaptive + x)), zero);
        const __m128i other = _mm_or_si128(_mm_and_si128(unlit, filled), _mm_andnot_si128(unlit, lit));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(classes + x), _mm_or_si128(_mm_and_si128(exact, k), _mm_andnot_si128(exact, other)));
    }
    for (; x < n; ++x) {
        const std::uint8_t k = classes[x];
        if (k != class_edge && k != class_regular) classes[x] = adaptive[x] ? std::uint8_t(class_adaptive) : std::uint8_t(class_interpolated);
    }
}

enum class BoundLevel { triangles, quarters, pieces };

// The bounds certified_segment tries for channel c between the samples at a and b of a row.
struct SegmentBounds {
    const FrameContext& ctx;
    Certifier& certifier;
    int c;
    const std::int32_t* ids;
    int row, a, b;
    const Vec3* values;  // the channel's parts, a row apart
    double allowed;
    StretchMemo* memo;   // null where the bounds are not the same from segment to segment (shadows)

    // The interpolation of value `part` over [p, q] lies between its values at p and q.
    void interpolated(int part, int p, int q, Vec3& low, Vec3& high) const {
        const Vec3* v = values + std::size_t(part) * std::size_t(ctx.vis.width);
        const Vec3 lp = interpolate_linear(v[a], v[b], a, b, p), lq = interpolate_linear(v[a], v[b], a, b, q);
        low = min(lp, lq), high = max(lp, lq);
    }

    double deviation(const ChannelInterval& range, int p, int q) const {
        Vec3 low, high;
        interpolated(0, p, q, low, high);
        if (ctx.parts == 1) return worst_deviation(range, low, high);
        Vec3 specular_low, specular_high;
        interpolated(1, p, q, specular_low, specular_high);
        return worst_deviation(range, low, high, specular_low, specular_high);
    }

    PatchHull piece_hull(int first, int last) const {
        const Triangle& tri = ctx.scene.triangles[std::size_t(ids[first])];
        PatchHull hull;
        hull.add_pixel_and_shaded(tri, first, row);
        if (last != first) hull.add_pixel_and_shaded(tri, last, row);
        return hull;
    }

    // Over a few pieces (of one material), their own bounds start with one over all their points:
    // where the surface is smooth it is about as tight as theirs, and it costs one. False where that
    // bound says nothing (too many pieces, materials differ).
    static constexpr int merged_pieces = 6;
    bool merged_range(int p, int q, ChannelInterval& range) const {
        std::int32_t triangles[merged_pieces];
        PatchHull hulls[merged_pieces];
        int count = 0;  // merged_pieces + 1: too many
        for (int first = p; first <= q && count <= merged_pieces; ++count) {
            const int last = end_of_triangle(ids, first, q + 1) - 1;
            if (count < merged_pieces) triangles[count] = ids[first], hulls[count] = piece_hull(first, last);
            first = last + 1;
        }
        return count <= merged_pieces && certifier.pieces_bound(c, triangles, hulls, count, range);
    }

    // The union of the ranges of the pieces' whole triangles, their quarters, or the pieces' own
    // bounds over [p, q].
    ChannelInterval united_range(int p, int q, BoundLevel level) const {
        ChannelInterval range;
        for (int first = p; first <= q;) {
            const int last = end_of_triangle(ids, first, q + 1) - 1;
            if (level == BoundLevel::triangles) {
                range.unite(certifier.triangle_range(c, ids[first]));
            } else if (level == BoundLevel::quarters) {
                const Triangle& tri = ctx.scene.triangles[std::size_t(ids[first])];
                double from[3], to[3];
                pixel_barycentrics(tri, first, row, from), pixel_barycentrics(tri, last, row, to);
                certifier.unite_quarters(c, ids[first], from, to, range);
            } else {
                range.unite(certifier.bound(c, ids[first], piece_hull(first, last)));
            }
            first = last + 1;
        }
        return range;
    }

    // The deviation over [p, q] from the ranges of the pieces' whole triangles, their quarters, or
    // the pieces' own bounds (over several pieces, first the merged bound where it passes).
    double worst_over(int p, int q, BoundLevel level) const {
        if (level != BoundLevel::pieces) return deviation(united_range(p, q, level), p, q);
        StretchMemo::Entry scratch;
        StretchMemo::Entry& known = memo ? memo->at(row, c, p, q) : scratch;
        if (!known.pieces && end_of_triangle(ids, p, q + 1) <= q) {
            if (!known.merged) known.merged = merged_range(p, q, known.merged_range);
            if (known.merged) {
                const double merged = deviation(known.merged_range, p, q);
                if (merged <= allowed) return merged;
            }
        }
        if (!known.pieces) known.pieces_range = united_range(p, q, BoundLevel::pieces), known.pieces = true;
        return deviation(known.pieces_range, p, q);
    }

    // The least deviation any bound over [p, q] can show (certification.h's least_deviation).
    double least_deviation(int p, int q) const {
        double least = 0.0;
        for (int part = 0; part < ctx.parts; ++part) {
            Vec3 low, high;
            interpolated(part, p, q, low, high);
            least += adaptive::least_deviation(low, high);
        }
        return least;
    }

    // Whether [p, q] passes as three stretches bounded on their own, each cut again where it nearly
    // passed (`whole`, its own bound's deviation, within refine_factor of the allowed error) or where
    // no bound over it could pass (the interpolation itself rises too far across it). A stretch's
    // bound shrinks with its length, so the stretches follow a highlight or a gradient that one bound
    // over the whole cannot. The cut is subdivision's own: the middle pixel, and the pixels either
    // side of it, which are the halves' interiors once the middle is sampled (so the memo serves them).
    static constexpr int deepest = 10;
    bool stretches_pass(int p, int q, double whole, int depth) const {
        if (q <= p || whole > refine_factor * allowed || depth == deepest) return false;
        const int middle = (p + q) / 2;
        for (const auto& [from, to] : {std::pair{p, middle - 1}, std::pair{middle, middle}, std::pair{middle + 1, q}}) {
            if (to < from) continue;
            if (least_deviation(from, to) > allowed) {
                if (!stretches_pass(from, to, 0.0, depth + 1)) return false;
                continue;
            }
            const double part = worst_over(from, to, BoundLevel::pieces);
            if (!(part <= allowed) && !stretches_pass(from, to, part, depth + 1)) return false;
        }
        return true;
    }

    // Over many small triangles (pieces of 4 pixels or less on average) whose ranges are not all
    // remembered (they rarely are), one bound over all their corners, or where that nearly passed,
    // one over each half; fewer or larger ones are cheaper one by one, and more have too many corners.
    static constexpr int group_from = 3, group_to = 20, group_piece = 4;
    double group_deviation(int p, int q, bool fall_back, bool remembered) const {
        std::int32_t group[group_to];
        int triangles = 0;  // group_to + 1: too many
        for (int x = p; x <= q && triangles <= group_to; x = end_of_triangle(ids, x, q + 1), ++triangles)
            if (triangles < group_to) group[triangles] = ids[x];
        const bool small = triangles >= group_from && triangles <= group_to && q - p + 1 <= group_piece * triangles;
        ChannelInterval range;
        if (small && !std::all_of(group, group + triangles, [&](std::int32_t t) { return certifier.remembers_triangle(c, t); }) &&
            certifier.group_bound(c, group, triangles, range))
            return deviation(range, p, q);
        return fall_back ? worst_over(p, q, remembered ? BoundLevel::triangles : BoundLevel::pieces) : std::numeric_limits<double>::infinity();
    }
};

// SPEC 13: each shadowed light's visibility over the pieces of pixels [first, last] (the exact
// points of a piece's pixels lie on the segment between its ends' points).
const ShadowState* segment_shadow_states(const FrameContext&, ShadowProof& proof, int c, const std::int32_t* ids,
                                         int row, int first, int last) {
    proof.start(c, row, first, last);
    for (int p = first; p <= last;) {
        const int q = end_of_triangle(ids, p, last + 1) - 1;
        proof.add_row_piece(ids, row, p, q);
        p = q + 1;
    }
    return proof.states();
}

}  // namespace

// SPEC 4.1: whether channel c may be interpolated between the samples at a and b (values va, vb).
// Over any stretch of the pixels between, the interpolation lies between its values at the
// stretch's ends, and the channel within the bound of the stretch's triangle pieces (each bounded
// on its own: its pixel centres lie on a segment of its triangle's plane); the segment is certified
// when no stretch can be off by more than the allowed error. Cheapest first: where the segment
// crosses many small triangles, one bound over all their corners (their ranges are rarely
// remembered); the ranges of the pieces' whole triangles, then of the quarters of them the pieces
// lie in (both remembered from segment to segment); the pieces' own bounds over the whole; then
// shorter stretches, cut as subdivision would cut the segment, where the whole nearly passed or
// where the line rises too far across it for any one bound (the deviation of the line from the
// channel, which the oracle of SPEC 4.3 tests, is what such stretches follow).
bool ScanlineShader::certified_segment(int c, const std::int32_t* ids, int row, int a, int b, const Vec3* values) const {
    Certifier& certifier = *scratch_->certifier;
    const int first = a + 1, last = b - 1, count = last - first + 1;
    // The ranges remembered per triangle and stretch assume no light is blocked, so they are used
    // only where every light is proven lit.
    const ShadowState* states = nullptr;
    if (scratch_->shadows) {
        states = segment_shadow_states(ctx_, *scratch_->shadows, c, ids, row, first, last);
        scratch_->shadow_refused = scratch_->shadows->any_unknown();
    }
    struct StatesInUse {
        Certifier& certifier;
        ~StatesInUse() { certifier.set_shadow_states(nullptr); }
    } in_use{certifier};
    certifier.set_shadow_states(states);
    const bool remembered = states == nullptr;
    const SegmentBounds bounds{ctx_, certifier, c, ids, row, a, b, values,
                               allowed_error(ctx_, certifier, c, ids + first, count),
                               remembered ? &scratch_->stretches : nullptr};
    const double allowed = bounds.allowed;
    if (bounds.least_deviation(first, last) > allowed) return bounds.stretches_pass(first, last, 0.0, 0);
    const double grouped = bounds.group_deviation(first, last, false, remembered);
    if (grouped <= allowed) return true;
    if (std::isfinite(grouped) && grouped <= refine_factor * allowed && count >= 2) {
        const int middle = first + count / 2;
        if (bounds.group_deviation(first, middle - 1, true, remembered) <= allowed &&
            bounds.group_deviation(middle, last, true, remembered) <= allowed)
            return true;
    }
    if (remembered && bounds.worst_over(first, last, BoundLevel::triangles) <= allowed) return true;
    if (remembered && bounds.worst_over(first, last, BoundLevel::quarters) <= allowed) return true;
    const double whole = bounds.worst_over(first, last, BoundLevel::pieces);
    if (whole <= allowed) return true;
    return bounds.stretches_pass(first, last, whole, 0);
}

void ScanlineShader::shade_row(int row, SampleShader& shader, WorkerTally& tally, FrameOutput out) {
    using Clock = std::chrono::steady_clock;
    const auto start = Clock::now();
    ScanlineScratch& ws = *scratch_;
    const int width = ctx_.vis.width;
    const std::int32_t* ids = ctx_.vis.triangle_id.data() + std::size_t(row) * width;
    float* image_row = out.image + std::size_t(row) * width * 3;
    std::uint8_t* class_row = out.classes + std::size_t(row) * width;

    // Small triangles: the row's (and their edge neighbours) asked for at once, so that their misses
    // overlap; the run search would read them one after another.
    const int covered_begin = ctx_.vis.covered_begin[std::size_t(row)], covered_end = ctx_.vis.covered_end[std::size_t(row)];
    if (ctx_.small_triangles) prefetch_triangles(ctx_.scene, ids, covered_begin, covered_end);
    find_runs(ids, covered_begin, covered_end, [&](std::int32_t a, std::int32_t b) { return ws.joins.continues(ctx_, a, b); }, ws.runs);
    // The image row is written once: background here (unless the caller's arrays hold it), the runs
    // when they are interpolated.
    if (ctx_.background_kept) {
        for (const Run& run : ws.runs) std::fill(class_row + run.first, class_row + run.last + 1, std::uint8_t(class_background));
    } else {
        std::fill(class_row, class_row + width, std::uint8_t(class_background));
        int background_from = 0;
        for (const Run& run : ws.runs) {
            stream_zeros(image_row + 3 * std::size_t(background_from), 3 * std::size_t(run.first - background_from));
            background_from = run.last + 1;
        }
        stream_zeros(image_row + 3 * std::size_t(background_from), 3 * std::size_t(width - background_from));
    }
    std::fill(ws.computed.begin(), ws.computed.end(), 0);
    std::fill(ws.adaptive.begin(), ws.adaptive.end(), 0);
    if (ws.shadows) ws.shadows->forget();
    std::uint8_t* computed = ws.computed.data();
    const bool phong = ctx_.settings.mode == Mode::phong;
    std::vector<PipeSample>* pipe = out.pipe_rows && !phong ? &(*out.pipe_rows)[std::size_t(row)] : nullptr;
    if (pipe) pipe->clear();
    std::int32_t span = 0;
    light_exact_samples(row, ids, class_row, shader);
    for (const Run& run : ws.runs) {
        tally.covered += run.last - run.first + 1;
        if (phong) {
            for (int c = 0; c < ctx_.channels; ++c)
                std::fill(computed + std::size_t(c) * width + run.first, computed + std::size_t(c) * width + run.last + 1, std::uint8_t(1));
            std::fill(class_row + run.first, class_row + run.last + 1, std::uint8_t(class_regular));
            continue;
        }
        subdivide_run(run, row, ids, class_row, span, pipe, shader, tally);
        ++span;
        mark_adaptive(class_row + run.first, ws.adaptive.data() + run.first, run.last - run.first + 1);
    }
    const auto sampled = Clock::now();
    write_runs(row, ids, image_row, class_row, tally);
    tally.lighting_seconds += std::chrono::duration<double>(sampled - start).count();
    if (ws.shadows) tally.shadow_seconds += ws.shadows->seconds, ws.shadows->seconds = 0;
    tally.interpolation_seconds += std::chrono::duration<double>(Clock::now() - sampled).count();
}

// The run's edge and regular samples into ws.positions (and their classes). Without the regular
// grid (sample_distance 0, certify), a run is sampled at its ends only.
void ScanlineShader::find_base_samples(const Run& run, const std::int32_t* ids, std::uint8_t* class_row) {
    const int distance = ctx_.settings.sample_distance;
    const int step = ctx_.guard_distance > 0 ? ctx_.guard_distance : distance > 0 ? distance : ctx_.vis.width + 1;
    auto is_regular = [&](int x) { return (distance > 0 && x % distance == 0) || ctx_.guarded(ids[x]); };
    base_samples(run, step, is_regular, scratch_->positions, class_row);
}

// Exact samples are lit first, together across the row's runs (short runs would leave one
// waiting each); each run's positions are found again after, for its subdivision and its records.
void ScanlineShader::light_exact_samples(int row, const std::int32_t* ids, std::uint8_t* class_row, SampleShader& shader) {
    ScanlineScratch& ws = *scratch_;
    const int width = ctx_.vis.width;
    Vec3* values = ws.values.data();
    SampleQueue row_queue(shader, ctx_.scene.triangles.begin());
    for (const Run& run : ws.runs) {
        if (ctx_.settings.mode == Mode::phong) {
            for (int x = run.first; x <= run.last; ++x) row_queue.add(ids[x], x, row, values + x, std::size_t(width));
        } else {
            find_base_samples(run, ids, class_row);
            for (int x : ws.positions) row_queue.add(ids[x], x, row, values + x, std::size_t(width));
        }
    }
    row_queue.finish();
}

// A run's exact samples recorded (computed, and for the hardware model), then every lit channel
// subdivided between them.
void ScanlineShader::subdivide_run(const Run& run, int row, const std::int32_t* ids, std::uint8_t* class_row,
                                   std::int32_t span, std::vector<PipeSample>* pipe, SampleShader& shader,
                                   WorkerTally& tally) {
    ScanlineScratch& ws = *scratch_;
    const int width = ctx_.vis.width, channels = ctx_.channels;
    std::uint8_t* computed = ws.computed.data();
    find_base_samples(run, ids, class_row);
    for (int x : ws.positions) {
        for (int c = 0; c < channels; ++c) computed[std::size_t(c) * width + x] = 1;
        if (pipe) {
            // An edge or regular sample is lit for every light at once.
            int work = 0;
            for (int c = 0; c < channels; ++c) work += shader.work(c, ids[x]);
            for (int c = 0; c < channels; ++c) ws.pipe_index[std::size_t(c) * width + x] = std::int32_t(pipe->size());
            pipe->push_back({span, x, row, -1, -1, work, class_row[x]});
        }
    }
    for (int k = 0; k < ctx_.lit_channels(); ++k) subdivide_run_channel(k, row, ids, span, pipe, shader, tally);
}

// Binary subdivision of lit channel k between the run's samples in ws.positions.
void ScanlineShader::subdivide_run_channel(int k, int row, const std::int32_t* ids, std::int32_t span,
                                           std::vector<PipeSample>* pipe, SampleShader& shader, WorkerTally& tally) {
    ScanlineScratch& ws = *scratch_;
    const int width = ctx_.vis.width;
    Vec3* values = ws.values.data();
    std::uint8_t* computed = ws.computed.data();
    const int c = k * ctx_.parts;  // the channel's first value
    Vec3* tested = values + std::size_t(c) * width;
    if (ctx_.parts != 1) {
        tested = ws.tested.data();
        for (int x : ws.positions) tested[x] = tested_value(ctx_, values + x, std::size_t(width), k);
    }
    std::int32_t* index = ws.pipe_index.data() + std::size_t(c) * width;
    const Subdivision added = subdivide(
        ws.positions, ctx_.levels, ctx_.threshold, tested, ws.stack, ctx_.certify(), !ctx_.certificate_alone(),
        [&](int x, const Gap& g) {
            for (int part = c; part < c + ctx_.parts; ++part) {
                values[std::size_t(part) * width + x] = shader.channel(part, ids[x], x, row);
                computed[std::size_t(part) * width + x] = 1;
            }
            if (ctx_.parts != 1) tested[x] = tested_value(ctx_, values + x, std::size_t(width), k);
            ws.adaptive[x] = 1;
            if (pipe) {
                index[x] = std::int32_t(pipe->size());
                pipe->push_back({span, x, row, index[g.left], index[g.right], shader.work(c, ids[x]), class_adaptive});
            }
        },
        [&](int a, int b) {
            const bool certified = certified_segment(k, ids, row, a, b, values + std::size_t(c) * width);
            if (!certified && ws.shadow_refused) ++tally.shadow_certify_splits;
            return certified;
        });
    if (ctx_.per_light) tally.adaptive_light_samples += added.added;
    tally.certify_splits += added.certify_splits;
}

// The row's runs interpolated, composed and written, and their pixels counted by class.
void ScanlineShader::write_runs(int row, const std::int32_t* ids, float* image_row, const std::uint8_t* class_row,
                                WorkerTally& tally) {
    ScanlineScratch& ws = *scratch_;
    const int width = ctx_.vis.width;
    Vec3* values = ws.values.data();
    const std::uint8_t* computed = ws.computed.data();
    std::int64_t by_class[class_interpolated + 1] = {}, all_lit = 0;
    for (const Run& run : ws.runs) {
        for (int c = 0; c < ctx_.channels; ++c)
            interpolate_run(run.first, run.last, computed + std::size_t(c) * width, values + std::size_t(c) * width);
        const int n = run.last - run.first + 1;
        if (!ctx_.composed() && n >= 8) {
            static_assert(sizeof(Vec3) == 3 * sizeof(float), "a row of Vec3 is a row of RGB floats");
            stream_copy(image_row + 3 * std::size_t(run.first), &values[run.first].x, 3 * std::size_t(n));
        } else {
            ws.composed.resize(std::size_t(width));
            compose_row(ctx_, values + run.first, std::size_t(width), ids + run.first, run.first, row, n,
                        ws.composed.data(), ws.albedo, tally.texture_lookups);
            if (n >= 8) stream_copy(image_row + 3 * std::size_t(run.first), &ws.composed[0].x, 3 * std::size_t(n));
            else
                for (int x = run.first; x <= run.last; ++x) write_pixel(image_row + 3 * x, ws.composed[std::size_t(x - run.first)]);
        }
        for (int x = run.first; x <= run.last;) {  // triangle by triangle
            const int next = end_of_triangle(ids, x, run.last + 1);
            all_lit += std::int64_t(next - x) * ctx_.local.all_components[std::size_t(ids[x])];
            x = next;
        }
        // A long run's classes by compares, a short one's (a small triangle's) by the histogram.
        if (n >= 16) {
            count_classes(class_row + run.first, n, by_class);
        } else {
            for (int x = run.first; x <= run.last; ++x) ++by_class[class_row[x]];
        }
    }
    tally.count_pixels(by_class, all_lit);
}

}  // namespace adaptive
