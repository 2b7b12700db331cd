#include "render.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>

#include "certification.h"
#include "util/frame_writes.h"
#include "util/parallel.h"
#include "shading.h"
#include "visibility.h"

namespace adaptive {

double RenderStats::sampled_fraction() const {
    return covered_pixels > 0 ? double(edge_samples + regular_samples + adaptive_samples) / double(covered_pixels) : 0.0;
}

double RenderStats::cost_ratio() const {
    // Nothing to light costs what per-pixel Phong costs; a frame whose every light was culled
    // is counted as if it had taken one evaluation.
    if (phong_light_evaluations == 0) return 1.0;
    return double(phong_light_evaluations) / double(std::max<std::int64_t>(light_evaluations, 1));
}

double RenderStats::all_components_fraction() const {
    return covered_pixels > 0 ? double(all_components_pixels) / double(covered_pixels) : 0.0;
}

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point start) {
    return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// A sample cache for the budget search larger than this is not kept; the search then lights again.
constexpr std::size_t max_cache_bytes = std::size_t(1) << 30;

// The instruction set the settings ask for, `automatic` the best this CPU has.
InstructionSet instruction_set_of(const Settings& settings) {
    return settings.instruction_set == InstructionSet::automatic ? best_supported_instruction_set() : settings.instruction_set;
}

constexpr int least_rows_per_item = 8;  // the smallest block of 1D rows handed to a worker at a time

// The first rows of the 1D blocks: each about the rows left over twice the workers, at least
// least_rows_per_item ("guided" sharing). Large blocks first keep most triangles, which span
// several rows, within one worker's rows, so the ranges certification remembers per worker are
// mostly computed once; the small last blocks keep the workers finishing together.
std::vector<int> row_blocks(int height, int workers) {
    std::vector<int> first;
    for (int row = 0; row < height;) {
        first.push_back(row);
        row += std::max(least_rows_per_item, (height - row) / (2 * workers));
    }
    first.push_back(height);
    return first;
}

// One shading pass over the whole frame at the context's threshold, on `workers` threads.
class FramePass {
public:
    FramePass(FrameContext& ctx, int workers, RenderResult& result) : ctx_(ctx), result_(result) {
        workers_ = std::max(1, workers);
        tallies_.resize(workers_);
        for (int w = 0; w < workers_; ++w) {
            shaders_.emplace_back(ctx, tallies_[w]);
            if (tiled()) tiles_.emplace_back(new TileShader(ctx));
            else rows_.emplace_back(new ScanlineShader(ctx));
        }
        if (tiled()) {
            border_.reset(new BorderSamples(ctx.vis.width, ctx.vis.height, cell_size(ctx.settings), ctx.channels, workers_));
            ctx.border = border_.get();
        }
    }

    bool tiled() const { return ctx_.settings.mode == Mode::adaptive_2d; }

    RenderStats run(float threshold) {
        ctx_.threshold = threshold;
        for (WorkerTally& t : tallies_) t.reset(ctx_.local.light_count);
        FrameOutput out{result_.image.data(), result_.sample_class.data()};
        if (ctx_.settings.mode == Mode::adaptive_1d && ctx_.settings.hardware_model) {
            pipe_rows_.resize(std::size_t(ctx_.vis.height));
            out.pipe_rows = &pipe_rows_;
        }
        const auto start = Clock::now();
        if (tiled()) {
            ctx_.border->start_pass(ctx_.grid->rows);
            // Each worker lights grid rows, then shades bands until every band is done (TileShader::shade_bands).
            parallel_for(std::min(workers_, ctx_.border->bands), workers_, [&](int, int w) {
                tiles_[w]->shade_bands(shaders_[w], tallies_[w], out);
                streamed_writes_done();  // the image rows are streamed (frame_writes.h)
            });
        } else {
            const std::vector<int> first = row_blocks(ctx_.vis.height, workers_);
            parallel_for(int(first.size()) - 1, workers_, [&](int block, int w) {
                for (int row = first[std::size_t(block)]; row < first[std::size_t(block) + 1]; ++row)
                    rows_[w]->shade_row(row, shaders_[w], tallies_[w], out);
                streamed_writes_done();
            });
        }
        for (SampleShader& shader : shaders_) shader.flush_counts();
        const double pass_ms = ms_since(start);

        RenderStats st;
        st.light_evaluations_per_light.assign(ctx_.local.light_count, 0);
        double lighting = 0, interpolation = 0, shadows = 0;
        for (const WorkerTally& t : tallies_) {
            st.covered_pixels += t.covered;
            st.edge_samples += t.edge;
            st.regular_samples += t.regular;
            st.adaptive_samples += t.adaptive;
            st.interpolated_pixels += t.interpolated;
            st.light_evaluations += t.light_evaluations;
            st.diffuse_evaluations += t.diffuse;
            st.specular_evaluations += t.specular;
            st.adaptive_light_samples += t.adaptive_light_samples;
            st.outside_evaluations += t.outside;
            st.border_evaluations += t.border;
            st.certify_splits += t.certify_splits;
            st.texture_lookups += t.texture_lookups;
            st.shadow_rays += t.shadow_rays;
            st.shadow_rays_blocked += t.shadow_rays_blocked;
            st.shadow_certify_splits += t.shadow_certify_splits;
            shadows += t.shadow_seconds;
            st.all_components_pixels += t.all_components;
            for (int l = 0; l < ctx_.local.light_count; ++l) st.light_evaluations_per_light[l] += t.per_light[l];
            lighting += t.lighting_seconds;
            interpolation += t.interpolation_seconds;
        }
        // Sampling with lighting and interpolation interleave row by row (or tile by tile): split
        // the pass's wall time by the share of worker time each took.
        const double busy = lighting + interpolation;
        st.time_ms.lighting = busy > 0 ? pass_ms * lighting / busy : pass_ms;
        st.time_ms.interpolation = busy > 0 ? pass_ms * interpolation / busy : 0.0;
        st.time_ms.shadows = busy > 0 ? pass_ms * shadows / busy : 0.0;  // a share of the lighting's
        st.phong_light_evaluations = st.covered_pixels * std::int64_t(ctx_.scene.lights.size());
        st.threshold = threshold;
        return st;
    }

    // The frame on the lighting pipeline: the recorded samples through the scheduler (1D), or
    // per-pixel Phong's one evaluation per clock per light per pipe.
    std::optional<PipeReport> hardware(const RenderStats& st) const {
        const PipeParameters& p = ctx_.settings.pipe;
        if (ctx_.settings.mode == Mode::phong) return per_pixel_pipe(st.light_evaluations, p, st.phong_light_evaluations);
        if (ctx_.settings.mode != Mode::adaptive_1d) return std::nullopt;
        std::vector<PipeSample> samples;
        std::size_t total = 0;
        for (const auto& row : pipe_rows_) total += row.size();
        samples.reserve(total);
        std::int32_t span_offset = 0;
        for (const auto& row : pipe_rows_) {
            const std::int32_t offset = std::int32_t(samples.size());
            std::int32_t spans = 0;
            for (PipeSample s : row) {
                spans = std::max(spans, s.span + 1);
                s.span += span_offset;
                if (s.left >= 0) s.left += offset, s.right += offset;
                samples.push_back(s);
            }
            span_offset += spans;
        }
        PipeReport r = simulate_pipe(samples, p, st.phong_light_evaluations);
        r.issue_order.clear();  // the frame's schedule is not kept, only its figures and one scanline
        return r;
    }

private:
    FrameContext& ctx_;
    RenderResult& result_;
    int workers_ = 1;
    std::vector<WorkerTally> tallies_;
    std::vector<SampleShader> shaders_;
    std::vector<std::unique_ptr<ScanlineShader>> rows_;
    std::vector<std::unique_ptr<TileShader>> tiles_;
    std::unique_ptr<BorderSamples> border_;  // 2D: the points cells light for the cells they border
    std::vector<std::vector<PipeSample>> pipe_rows_;
};

// The threshold whose cost ratio lands nearest the budget (paper 2: "the calculation expenses
// can be bounded ... by adjusting error tolerances"). The cost ratio never falls as the
// threshold grows, so a bisection (on a log scale) finds it; lit samples are cached between passes.
RenderStats shade_under_budget(FramePass& pass, double target) {
    const double tolerance = 0.02;
    auto off_by = [&](const RenderStats& s) { return std::fabs(s.cost_ratio() / target - 1.0); };
    int passes = 0;
    auto shade = [&](float t) {
        ++passes;
        return pass.run(t);
    };
    RenderStats best = shade(0.f);
    float best_t = 0.f;
    auto consider = [&](const RenderStats& s, float t) {
        if (off_by(s) < off_by(best)) best = s, best_t = t;
    };
    if (best.cost_ratio() < target * (1.0 - tolerance)) {
        // Raise the upper end until the ratio reaches the target or stops growing.
        float hi = 1.f;
        RenderStats at_hi = shade(hi);
        consider(at_hi, hi);
        while (at_hi.cost_ratio() < target && hi < 1e6f) {
            const double before = at_hi.cost_ratio();
            hi *= 8.f;
            at_hi = shade(hi);
            consider(at_hi, hi);
            if (at_hi.cost_ratio() == before) break;
        }
        // Bisection on a log scale: the geometric mean of the ends, by a square root (IEEE, the same
        // bits on every CPU, where libm's log and exp may differ between CPUs in the last bit).
        double lo = 1e-6, high = double(hi);
        for (int i = 0; i < 40 && off_by(best) > tolerance / 2 && at_hi.cost_ratio() >= target; ++i) {
            const float mid = float(std::sqrt(lo * high));
            const RenderStats s = shade(mid);
            consider(s, mid);
            if (s.cost_ratio() < target) lo = double(mid);
            else high = double(mid);
            if (high < lo * (1.0 + 1e-7)) break;
        }
    }
    // The image and classes in the result belong to the last pass: end on the chosen threshold
    // (with the cache, a pass over samples already lit).
    RenderStats final_stats = shade(best_t);
    final_stats.budget_passes = passes;
    final_stats.budget_met = off_by(final_stats) <= tolerance;
    return final_stats;
}

// SPEC 13: the casters' BVH, with the static geometry's products (animated lights reuse it), where
// the settings and a light ask for shadows. Returns its milliseconds.
double attach_shadow_casters(const SceneDesc& desc, const Settings& settings, Scene& scene, GeometryCache::Kept& used) {
    if (!settings.shadows || !std::any_of(scene.lights.begin(), scene.lights.end(), [](const Light& l) { return l.shadow; }))
        return 0.0;
    const auto start = Clock::now();
    if (!used.shadow_casters) used.shadow_casters = std::make_shared<const ShadowCasters>(desc, scene);
    scene.shadow_casters = used.shadow_casters;
    return ms_since(start);
}

// The frame's visibility: kept, resolved into the core's own buffer for the cache to keep
// (`cached`), or resolved into `fresh`. The caller's triangle ids are in fresh.triangle_id either way.
// Returns whether the caller's arrays hold this visibility's ids and background already
// (CoverageRecord): then they are left as they are.
bool resolve_frame_visibility(const Scene& scene, int threads, InstructionSet isa, bool cached, const FrameOutputs& outputs,
                              GeometryCache::Kept& used, VisibilityBuffer& fresh) {
    const std::size_t pixels = std::size_t(scene.camera.width) * std::size_t(scene.camera.height);
    if (!used.visibility && cached) {
        // Resolved into the core's own buffer, which the cache keeps; the caller's gets a copy.
        used.visibility = std::make_shared<const VisibilityBuffer>(resolve_visibility(scene, threads, isa));
    } else if (!used.visibility) {
        fresh = resolve_visibility(scene, threads, isa, outputs.triangle_id);
    }
    // Only a kept visibility can be the one the arrays were last written from (holds checks).
    const bool kept = outputs.coverage && outputs.coverage->holds(used.visibility, outputs);
    if (outputs.coverage) outputs.coverage->forget();
    if (used.visibility) {
        const VisibilityBuffer& vis = *used.visibility;
        fresh.triangle_id = outputs.triangle_id ? Buffer<std::int32_t>::borrow(outputs.triangle_id, pixels)
                                                : Buffer<std::int32_t>(pixels);
        if (!kept) std::copy(vis.triangle_id.begin(), vis.triangle_id.end(), fresh.triangle_id.begin());
    }
    return kept;
}

// The frame's shading parameters in ctx: threshold, levels, channels, small triangles, guard.
void set_up_frame_context(FrameContext& ctx) {
    const Settings& settings = ctx.settings;
    const VisibilityBuffer& vis = ctx.vis;
    ctx.threshold = settings.threshold;
    ctx.levels = subdivision_levels(settings);
    ctx.per_light = settings.threshold_on == ThresholdOn::per_light && settings.mode != Mode::phong && ctx.local.light_count > 0;
    ctx.lay_out_channels(ctx.per_light ? ctx.local.light_count : 1, ctx.scene.materials_per_pixel);
    std::size_t covered_extent = 0;  // pixels within the rows' covered extents: at least the covered ones
    for (int y = 0; y < vis.height; ++y) covered_extent += std::size_t(vis.covered_end[std::size_t(y)] - vis.covered_begin[std::size_t(y)]);
    ctx.small_triangles = covered_extent < 16 * vis.visible.size();
    // The guard's denser regular samples; none without the regular grid, where certify decides alone.
    ctx.guard_distance = settings.highlight_guard && settings.mode != Mode::phong && settings.sample_distance > 0
                             ? std::max(1, settings.sample_distance / 4)
                             : 0;
}

// The image and class buffers of a width x height frame: the caller's where given. Every pixel is
// written by its row or tile.
void take_output_buffers(const FrameOutputs& outputs, int width, int height, RenderResult& result) {
    const std::size_t pixels = std::size_t(width) * std::size_t(height);
    result.width = width;
    result.height = height;
    result.image = outputs.image ? Buffer<float>::borrow(outputs.image, pixels * 3) : Buffer<float>(pixels * 3);
    result.sample_class = outputs.sample_class ? Buffer<std::uint8_t>::borrow(outputs.sample_class, pixels)
                                               : Buffer<std::uint8_t>(pixels);
}

// A budget's passes keep every lit sample in `cache`, where it fits in max_cache_bytes.
void attach_sample_cache(FrameContext& ctx, SampleCache& cache) {
    const std::size_t cache_entries = std::size_t(ctx.channels) * ctx.vis.triangle_id.size();
    if (cache_entries * (sizeof(Vec3) + 1) <= max_cache_bytes) {
        cache.values.resize(cache_entries);
        cache.filled.assign(cache_entries, 0);
        ctx.cache = &cache;
    }
}

// The frame's sizes and counts in its stats.
void describe_frame(const FrameContext& ctx, RenderStats& stats) {
    stats.width = ctx.vis.width;
    stats.height = ctx.vis.height;
    stats.triangles = std::int64_t(ctx.scene.triangles.size());
    stats.lights = std::int64_t(ctx.scene.lights.size());
    stats.visible_triangles = std::int64_t(ctx.vis.visible.size());
    stats.culled = ctx.local.culled;
    stats.subdivision_levels = ctx.levels;
    stats.guard_distance = ctx.guard_distance;
    for (std::uint8_t g : ctx.local.highlight_possible) stats.guarded_triangles += g;
}

}  // namespace

RenderResult render(const SceneDesc& desc, const Settings& settings, GeometryCache* geometry, const FrameOutputs& outputs) {
    const auto frame_start = Clock::now();
    validate(settings);
    if (outputs.memory) outputs.memory->start_frame();
    const int threads = resolve_thread_count(settings.threads);

    // Static geometry: what the kept frame built from the same arrays and camera is used as it is.
    const GeometryCache::Kept kept = geometry ? geometry->find(desc) : GeometryCache::Kept{};
    GeometryCache::Kept used = kept;
    const InstructionSet isa = instruction_set_of(settings);
    const int setup_threads = threads_for_setup(desc.triangle_count, threads);
    Scene scene = setup_scene(desc, setup_threads, isa, kept.triangles, kept.largest_material, outputs.memory);
    used.triangles = scene.triangles;
    const bool surface = settings.span == Span::surface;
    // Surface spans' topology and smooth adjacency depend on the triangles alone, and only the
    // shading reads them. A small mesh's are built on one thread (threads_for_setup), so with a
    // second one free they are built there, beside the visibility and local lighting (which have
    // one-thread stretches of their own); `setup` counts their own time.
    double surface_ms = 0.0;
    const auto build_surface = [&] {
        const auto start = Clock::now();
        if (!used.topology)
            used.topology = std::make_shared<const SurfaceTopology>(build_surface_topology(desc, scene.memory, setup_threads));
        used.smooth_neighbours = build_smooth_adjacency(scene, *used.topology, setup_threads);
        surface_ms = ms_since(start);
    };
    const bool surface_built = surface && !kept.smooth_neighbours.set();
    const bool built_beside = surface_built && setup_threads == 1 && threads > 1;
    BesideTask surface_task;
    if (surface && !surface_built) used.smooth_neighbours = kept.smooth_neighbours;
    else if (built_beside) surface_task.start(build_surface);
    else if (surface_built) build_surface();
    const double shadow_setup_ms = attach_shadow_casters(desc, settings, scene, used);
    RenderResult result;
    const double setup_ms = ms_since(frame_start);

    auto stage = Clock::now();
    VisibilityBuffer fresh;
    const bool background_kept = resolve_frame_visibility(scene, threads, isa, geometry != nullptr, outputs, used, fresh);
    const VisibilityBuffer& vis = used.visibility ? *used.visibility : fresh;
    const double visibility_ms = ms_since(stage);

    // Only triangles that show anywhere are ever lit, so only they are analysed.
    stage = Clock::now();
    const LocalLighting local = analyse_local_lighting(scene, settings, vis.visible, threads, isa);
    const double local_ms = ms_since(stage);
    surface_task.finish();
    if (surface) scene.smooth_neighbours = used.smooth_neighbours;
    // A kept frame always holds its visibility: only new geometry or a newly built adjacency is news.
    if (geometry != nullptr && (!kept.same_geometry || used.smooth_neighbours.set() != kept.smooth_neighbours.set() ||
                             used.shadow_casters != kept.shadow_casters))
        geometry->keep(desc, kept, used);

    const int width = vis.width, height = vis.height;
    take_output_buffers(outputs, width, height, result);

    FrameContext ctx{scene, settings, local, vis};
    const LightLanes lanes(scene.lights);
    ctx.lanes = &lanes;
    ctx.isa = isa;
    ctx.background_kept = background_kept;
    set_up_frame_context(ctx);

    std::unique_ptr<GridSamples> grid;
    if (settings.mode == Mode::adaptive_2d) {
        grid.reset(new GridSamples(width, height, cell_size(settings), ctx.channels));
        ctx.grid = grid.get();
    }

    SampleCache cache;
    const bool budgeted = settings.budget.has_value() && settings.mode != Mode::phong;
    if (budgeted) attach_sample_cache(ctx, cache);

    const int cell = cell_size(settings);
    const int rows_of_work = settings.mode == Mode::adaptive_2d ? (height + cell - 1) / cell : height;
    FramePass pass(ctx, std::min(threads, rows_of_work), result);
    stage = Clock::now();
    RenderStats stats = budgeted ? shade_under_budget(pass, *settings.budget) : pass.run(settings.threshold);
    const double search_ms = ms_since(stage) - stats.time_ms.lighting - stats.time_ms.interpolation;
    if (settings.hardware_model) stats.hardware = pass.hardware(stats);

    describe_frame(ctx, stats);
    stats.time_ms.setup = setup_ms + (built_beside ? surface_ms : 0.0);
    stats.surface_topology_reused = surface && kept.topology != nullptr;
    stats.geometry_reused = kept.same_geometry;
    stats.background_kept = background_kept;
    stats.instruction_set = isa;
    stats.time_ms.local_lighting = local_ms;
    stats.time_ms.visibility = visibility_ms;
    stats.time_ms.budget_search = budgeted ? std::max(0.0, search_ms) : 0.0;
    stats.time_ms.shadows += shadow_setup_ms;

    result.triangle_id = std::move(fresh.triangle_id);
    if (outputs.coverage) outputs.coverage->written(used.visibility, outputs);
    stats.time_ms.total = ms_since(frame_start);
    result.stats = std::move(stats);
    return result;
}

CertifiedRange certified_range(const SceneDesc& desc, const Settings& settings, std::int32_t triangle,
                               const double (*barycentrics)[3], int count) {
    validate(settings);
    const Scene scene = setup_scene(desc, 1, instruction_set_of(settings));
    if (triangle < 0 || std::size_t(triangle) >= scene.triangles.size())
        throw InputError("triangle", "must index one of the scene's " + std::to_string(scene.triangles.size()) + " triangles");
    if (count < 1 || count > PatchHull::capacity)
        throw InputError("barycentrics", "expected 1 to " + std::to_string(PatchHull::capacity) + " points");
    PatchHull hull;
    for (int k = 0; k < count; ++k) {
        const double* b = barycentrics[k];
        const double sum = b[0] + b[1] + b[2];
        if (!(std::min({b[0], b[1], b[2]}) >= 0.0) || !(std::abs(sum - 1.0) <= 1e-9))
            throw InputError("barycentrics[" + std::to_string(k) + "]", "must be non-negative and sum to 1");
        hull.add(b);
    }
    const InstructionSet isa = instruction_set_of(settings);
    const LocalLighting local = analyse_local_lighting(scene, settings, {triangle}, 1, isa);
    const VisibilityBuffer vis;
    FrameContext ctx{scene, settings, local, vis};
    ctx.isa = isa;
    ctx.per_light = settings.threshold_on == ThresholdOn::per_light && local.light_count > 0;
    ctx.lay_out_channels(ctx.per_light ? local.light_count : 1, scene.materials_per_pixel);
    Certifier certifier(ctx);
    CertifiedRange out;
    for (int c = 0; c < ctx.lit_channels(); ++c) {
        const ChannelInterval range = certifier.bound(c, triangle, hull);
        for (int k = 0; k < 3; ++k) {  // with parts (SPEC 12), the range of A + S
            const bool parts = ctx.parts == 2;
            out.low.push_back(range.lo[k] + (parts ? range.specular_lo[k] : 0.0));
            out.high.push_back(range.hi[k] + (parts ? range.specular_hi[k] : 0.0));
        }
    }
    return out;
}

}  // namespace adaptive
