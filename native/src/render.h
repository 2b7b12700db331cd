// One frame through the whole pipeline (SPEC 1, paper Fig. 5): scene setup, visibility, local
// light analysis of the triangles that show, then sample generation with lighting and
// interpolation, row by row (1D) or tile by tile (2D).
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "util/buffer.h"
#include "hardware_model.h"
#include "local_lighting.h"
#include "geometry_cache.h"
#include "scene.h"
#include "settings.h"

namespace adaptive {

struct StageTimes {
    double setup = 0, local_lighting = 0, visibility = 0, lighting = 0, interpolation = 0, total = 0;  // ms
    double budget_search = 0;  // the threshold search under a frame budget, before the final pass
    double shadows = 0;        // SPEC 13: the casters' BVH built, shadow rays and certification's proofs
};

struct RenderStats {
    int width = 0, height = 0;
    std::int64_t triangles = 0, lights = 0;
    std::int64_t visible_triangles = 0;  // triangles that show in some pixel: the ones analysed and lit
    std::int64_t covered_pixels = 0;
    std::int64_t edge_samples = 0, regular_samples = 0, adaptive_samples = 0, interpolated_pixels = 0;
    std::int64_t light_evaluations = 0;  // (sample, light) pairs lit
    std::int64_t phong_light_evaluations = 0;
    std::int64_t diffuse_evaluations = 0, specular_evaluations = 0;
    std::vector<std::int64_t> light_evaluations_per_light;
    // Per-light mode: adaptive samples summed over lights (a pixel may be one for several).
    std::int64_t adaptive_light_samples = 0;
    // 2D mode: evaluations at grid points that no pixel of the shaded triangle covers, and at
    // pixels of a neighbouring tile's border (quadtree points there, which that tile may light too).
    // light_evaluations = samples x lights + outside + border with every light on, threshold_on final.
    std::int64_t outside_evaluations = 0, border_evaluations = 0;
    // Certified interpolation (SPEC 4.1): subdivisions made because a bound refused what the threshold test passed.
    std::int64_t certify_splits = 0;
    std::int64_t texture_lookups = 0;  // texels read (SPEC 12)
    // SPEC 13: shadow rays traced, those blocked, and with certify, the certify_splits made in segments
    // or cells where some shadowed light's visibility was not proven constant (shadow edges).
    std::int64_t shadow_rays = 0, shadow_rays_blocked = 0, shadow_certify_splits = 0;
    CullCounts culled;
    std::int64_t all_components_pixels = 0;  // covered pixels whose triangle lost no component to a cull
    float threshold = 0.f;                   // the threshold used (chosen by the core under a budget)
    int subdivision_levels = 0;
    int guard_distance = 0;                  // regular distance on guarded triangles (0: no guard)
    std::int64_t guarded_triangles = 0;
    // Under a budget: the passes the search took and whether the cost ratio landed within 2 %.
    int budget_passes = 0;
    bool budget_met = false;
    bool surface_topology_reused = false;  // surface spans took their topology from the cache
    bool geometry_reused = false;  // the triangles, adjacency and visibility came from the cache
    bool background_kept = false;  // the caller's arrays held this coverage's background and ids (CoverageRecord)
    InstructionSet instruction_set = InstructionSet::baseline;  // what the vector code ran with
    StageTimes time_ms;
    // The frame on the paper's lighting pipeline (per-pixel Phong and adaptive 1D; none in 2D), when
    // the settings ask for it.
    std::optional<PipeReport> hardware;

    double sampled_fraction() const;
    double cost_ratio() const;
    double all_components_fraction() const;
};

struct RenderResult {
    int width = 0, height = 0;
    Buffer<float> image;                // height x width x 3, clamped to [0, 1]
    Buffer<std::uint8_t> sample_class;  // height x width, SampleClass codes
    Buffer<std::int32_t> triangle_id;   // height x width, -1 for background
    RenderStats stats;
};

// Arrays a caller keeps from frame to frame, written instead of fresh ones (any may be null): the
// image (height x width x 3), the sample classes and the triangle ids (height x width); and the
// blocks its large per-frame buffers come from, the previous frame's (buffer.h).
class CoverageRecord;

struct FrameOutputs {
    float* image = nullptr;
    std::uint8_t* sample_class = nullptr;
    std::int32_t* triangle_id = nullptr;
    MemoryPool* memory = nullptr;
    CoverageRecord* coverage = nullptr;
    bool complete() const { return image && sample_class && triangle_id; }
};

// What a caller's output arrays last held (render's out["coverage"], SPEC 7): the visibility they
// were last written from, whole, and where they lie. A frame with that visibility again (one a
// GeometryCache reuses: the same geometry and camera) leaves their background pixels and their
// triangle ids as they are. Only the caller knows that nothing else wrote into them: it asks.
class CoverageRecord {
public:
    bool holds(const std::shared_ptr<const VisibilityBuffer>& visibility, const FrameOutputs& outputs) const {
        return visibility && outputs.complete() && visibility_.lock() == visibility && image_ == outputs.image &&
               classes_ == outputs.sample_class && ids_ == outputs.triangle_id;
    }
    // From a frame's start until it ends whole, the arrays hold a mix.
    void forget() { visibility_.reset(); }
    void written(const std::shared_ptr<const VisibilityBuffer>& visibility, const FrameOutputs& outputs) {
        if (!visibility || !outputs.complete()) return;
        visibility_ = visibility;
        image_ = outputs.image, classes_ = outputs.sample_class, ids_ = outputs.triangle_id;
    }

private:
    std::weak_ptr<const VisibilityBuffer> visibility_;
    const void* image_ = nullptr;
    const void* classes_ = nullptr;
    const void* ids_ = nullptr;
};

// Throws InputError for any bad scene field or setting. With a cache, a frame whose triangle arrays
// and camera equal the previous frame's, byte for byte, reuses its triangle setup, smooth adjacency
// and visibility; one whose positions alone are equal reuses the surface topology.
RenderResult render(const SceneDesc& scene, const Settings& settings, GeometryCache* geometry = nullptr,
                    const FrameOutputs& outputs = {});

// SPEC 4.1's bound on its own, for inspection and tests: per channel of the frame (the final
// colour, or each light with threshold_on = per_light) and RGB, the range certification gives over
// the surface points of `triangle` in the convex hull of the barycentric points (count of them, at
// most 8). Throws InputError for a bad scene, setting, triangle or point.
struct CertifiedRange {
    std::vector<double> low, high;  // channels x 3
};
CertifiedRange certified_range(const SceneDesc& scene, const Settings& settings, std::int32_t triangle,
                               const double (*barycentrics)[3], int count);

}  // namespace adaptive
