#include "render.h"

#include <algorithm>
#include <chrono>

#include "interpolation.h"
#include "lighting.h"
#include "parallel.h"
#include "sample_generation.h"
#include "visibility.h"

namespace ass {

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

struct FrameContext {
    const Scene& scene;
    const Settings& settings;
    const LocalLighting& local;
    const VisibilityBuffer& vis;
    int levels = 0;
    int channels = 1;  // 1 for the final colour, one per light with threshold_on = per_light
    bool per_light = false;
};

// Per-worker counters, summed after the frame; integer sums keep them thread-count independent.
struct WorkerTally {
    std::int64_t edge = 0, regular = 0, adaptive = 0, interpolated = 0, covered = 0;
    std::int64_t light_evaluations = 0, diffuse = 0, specular = 0, adaptive_light_samples = 0;
    std::vector<std::int64_t> per_light;
    double lighting_seconds = 0, interpolation_seconds = 0;
};

// Evaluates samples of one triangle at one pixel, caching the surface point per column.
class SampleShader {
public:
    SampleShader(const FrameContext& ctx, WorkerTally& tally) : ctx_(ctx), tally_(tally) {
        const int width = ctx.scene.camera.width;
        points_.resize(width);
        point_row_.assign(width, -1);
    }

    const SurfacePoint& point(int triangle, int column, int row) {
        if (point_row_[column] != row) {
            points_[column] = surface_point(ctx_.scene, ctx_.scene.triangles[triangle], column, row);
            point_row_[column] = row;
        }
        return points_[column];
    }

    // The clamped colour of SPEC 3, every light.
    Vec3 colour(int triangle, int column, int row) {
        const Triangle& tri = ctx_.scene.triangles[triangle];
        const Material& mat = ctx_.scene.materials[tri.material];
        const SurfacePoint& sp = point(triangle, column, row);
        Vec3 sum = mat.base;
        for (int l = 0; l < ctx_.local.light_count; ++l) sum += lit(triangle, l, sp, mat);
        return saturate(sum);
    }

    // One light's unclamped contribution.
    Vec3 light(int triangle, int light, int column, int row) {
        const Triangle& tri = ctx_.scene.triangles[triangle];
        const Material& mat = ctx_.scene.materials[tri.material];
        return lit(triangle, light, point(triangle, column, row), mat);
    }

    // Channel c of the sample: the colour, or light c's contribution in per-light mode.
    Vec3 channel(int c, int triangle, int column, int row) {
        return ctx_.per_light ? light(triangle, c, column, row) : colour(triangle, column, row);
    }

private:
    Vec3 lit(int triangle, int l, const SurfacePoint& sp, const Material& mat) {
        const std::uint8_t mask = ctx_.local.mask(std::size_t(triangle), l);
        if (mask == 0) return Vec3{};
        ++tally_.light_evaluations;
        ++tally_.per_light[l];
        if (mask & component_diffuse) ++tally_.diffuse;
        if (mask & component_specular) ++tally_.specular;
        return light_contribution(sp, mat, ctx_.scene.lights[l], mask);
    }

    const FrameContext& ctx_;
    WorkerTally& tally_;
    std::vector<SurfacePoint> points_;
    std::vector<int> point_row_;
};

// Scratch for one worker's rows, allocated once per frame.
struct RowWorkspace {
    std::vector<Vec3> values;             // channels x width
    std::vector<std::uint8_t> computed;   // channels x width
    std::vector<std::uint8_t> adaptive;   // width: some channel took an adaptive sample here
    std::vector<int> positions;
    std::vector<Gap> stack;
    std::vector<Run> runs;
};

void shade_row_1d(const FrameContext& ctx, int row, SampleShader& shader, RowWorkspace& ws, WorkerTally& tally,
                  float* image_row, std::uint8_t* class_row) {
    const int width = ctx.vis.width;
    const std::int32_t* ids = ctx.vis.triangle_id.data() + std::size_t(row) * width;
    const auto start = Clock::now();

    // span = triangle: a run never continues into another triangle.
    find_runs(ids, width, [](std::int32_t, std::int32_t) { return false; }, ws.runs);
    std::fill(ws.computed.begin(), ws.computed.end(), 0);
    std::fill(ws.adaptive.begin(), ws.adaptive.end(), 0);
    Vec3* values = ws.values.data();
    std::uint8_t* computed = ws.computed.data();
    const bool phong = ctx.settings.mode == Mode::phong;
    const int channels = phong ? 1 : ctx.channels;
    const float threshold = ctx.settings.threshold;

    for (const Run& run : ws.runs) {
        const int t = ids[run.first];
        tally.covered += run.last - run.first + 1;
        if (phong) {
            for (int x = run.first; x <= run.last; ++x) {
                values[x] = shader.colour(t, x, row);
                computed[x] = 1;
                class_row[x] = class_regular;
            }
            continue;
        }
        base_samples(run, ctx.settings.sample_distance, ws.positions, class_row);
        for (int c = 0; c < channels; ++c) {
            Vec3* v = values + std::size_t(c) * width;
            std::uint8_t* done = computed + std::size_t(c) * width;
            for (int x : ws.positions) {
                v[x] = shader.channel(c, t, x, row);
                done[x] = 1;
            }
            const int added = subdivide(ws.positions, ctx.levels, threshold, v, ws.stack, [&](int x, const Gap&) {
                v[x] = shader.channel(c, t, x, row);
                done[x] = 1;
                ws.adaptive[x] = 1;
            });
            if (ctx.per_light) tally.adaptive_light_samples += added;
        }
        for (int x = run.first; x <= run.last; ++x)
            if (class_row[x] != class_edge && class_row[x] != class_regular)
                class_row[x] = ws.adaptive[x] ? class_adaptive : class_interpolated;
    }
    const auto sampled = Clock::now();

    for (const Run& run : ws.runs) {
        for (int c = 0; c < channels; ++c)
            interpolate_run(run.first, run.last, computed + std::size_t(c) * width, values + std::size_t(c) * width);
        for (int x = run.first; x <= run.last; ++x) {
            Vec3 colour;
            if (ctx.per_light && !phong) {
                // Per light, then summed (SPEC 4).
                colour = ctx.scene.materials[ctx.scene.triangles[ids[x]].material].base;
                for (int c = 0; c < channels; ++c) colour += values[std::size_t(c) * width + x];
                colour = saturate(colour);
            } else {
                colour = values[x];
            }
            image_row[3 * x] = colour.x;
            image_row[3 * x + 1] = colour.y;
            image_row[3 * x + 2] = colour.z;
            switch (class_row[x]) {
                case class_edge: ++tally.edge; break;
                case class_regular: ++tally.regular; break;
                case class_adaptive: ++tally.adaptive; break;
                default: ++tally.interpolated; break;
            }
        }
    }
    tally.lighting_seconds += std::chrono::duration<double>(sampled - start).count();
    tally.interpolation_seconds += std::chrono::duration<double>(Clock::now() - sampled).count();
}

void check_supported(const Settings& s) {
    if (s.mode == Mode::adaptive_2d) throw InputError("settings.mode", "'adaptive_2d' is not available in this build");
    if (s.span == Span::surface) throw InputError("settings.span", "'surface' is not available in this build");
    if (s.highlight_guard) throw InputError("settings.highlight_guard", "is not available in this build");
    if (s.budget) throw InputError("settings.budget", "is not available in this build");
}

}  // namespace

RenderResult render(const SceneDesc& desc, const Settings& settings) {
    const auto frame_start = Clock::now();
    validate(settings);
    check_supported(settings);
    const int threads = resolve_thread_count(settings.threads);

    const Scene scene = setup_scene(desc);
    RenderResult result;
    RenderStats& stats = result.stats;
    stats.time_ms.setup = ms_since(frame_start);

    auto stage = Clock::now();
    const LocalLighting local = analyse_local_lighting(scene, settings, threads);
    stats.time_ms.local_lighting = ms_since(stage);

    stage = Clock::now();
    VisibilityBuffer vis = resolve_visibility(scene, threads);
    stats.time_ms.visibility = ms_since(stage);

    const int width = vis.width, height = vis.height;
    result.width = width;
    result.height = height;
    result.image.assign(std::size_t(width) * height * 3, 0.f);
    result.sample_class.assign(std::size_t(width) * height, class_background);

    FrameContext ctx{scene, settings, local, vis};
    ctx.levels = subdivision_levels(settings);
    ctx.per_light = settings.threshold_on == ThresholdOn::per_light && settings.mode != Mode::phong;
    ctx.channels = ctx.per_light ? std::max(1, local.light_count) : 1;
    if (ctx.per_light && local.light_count == 0) ctx.per_light = false;

    const int workers = std::max(1, std::min(threads, height));
    std::vector<WorkerTally> tallies(workers);
    std::vector<RowWorkspace> workspaces(workers);
    std::vector<SampleShader> shaders;
    shaders.reserve(workers);
    for (int w = 0; w < workers; ++w) {
        tallies[w].per_light.assign(local.light_count, 0);
        workspaces[w].values.resize(std::size_t(ctx.channels) * width);
        workspaces[w].computed.resize(std::size_t(ctx.channels) * width);
        workspaces[w].adaptive.resize(width);
        shaders.emplace_back(ctx, tallies[w]);
    }

    stage = Clock::now();
    parallel_for(height, workers, [&](int row, int w) {
        shade_row_1d(ctx, row, shaders[w], workspaces[w], tallies[w], result.image.data() + std::size_t(row) * width * 3,
                     result.sample_class.data() + std::size_t(row) * width);
    });
    const double shading_ms = ms_since(stage);

    stats.width = width;
    stats.height = height;
    stats.triangles = std::int64_t(scene.triangles.size());
    stats.lights = std::int64_t(scene.lights.size());
    stats.light_evaluations_per_light.assign(local.light_count, 0);
    double lighting_seconds = 0, interpolation_seconds = 0;
    for (const WorkerTally& t : tallies) {
        stats.covered_pixels += t.covered;
        stats.edge_samples += t.edge;
        stats.regular_samples += t.regular;
        stats.adaptive_samples += t.adaptive;
        stats.interpolated_pixels += t.interpolated;
        stats.light_evaluations += t.light_evaluations;
        stats.diffuse_evaluations += t.diffuse;
        stats.specular_evaluations += t.specular;
        stats.adaptive_light_samples += t.adaptive_light_samples;
        for (int l = 0; l < local.light_count; ++l) stats.light_evaluations_per_light[l] += t.per_light[l];
        lighting_seconds += t.lighting_seconds;
        interpolation_seconds += t.interpolation_seconds;
    }
    // Sampling with lighting and interpolation interleave row by row: split the wall time of the
    // shading pass by the share of worker time each took.
    const double busy = lighting_seconds + interpolation_seconds;
    stats.time_ms.lighting = busy > 0 ? shading_ms * lighting_seconds / busy : shading_ms;
    stats.time_ms.interpolation = busy > 0 ? shading_ms * interpolation_seconds / busy : 0.0;
    stats.phong_light_evaluations = stats.covered_pixels * stats.lights;
    stats.culled = local.culled;
    stats.threshold = settings.threshold;
    stats.subdivision_levels = ctx.levels;

    // Pixels whose triangle keeps diffuse and specular of at least one light (paper 4.2).
    std::vector<std::uint8_t> all_components(scene.triangles.size(), 0);
    for (std::size_t t = 0; t < scene.triangles.size(); ++t)
        for (int l = 0; l < local.light_count; ++l)
            if ((local.mask(t, l) & (component_diffuse | component_specular)) == (component_diffuse | component_specular))
                all_components[t] = 1;
    for (std::int32_t id : vis.triangle_id)
        if (id >= 0 && all_components[id]) ++stats.all_components_pixels;

    result.triangle_id = std::move(vis.triangle_id);
    stats.time_ms.total = ms_since(frame_start);
    return result;
}

}  // namespace ass
