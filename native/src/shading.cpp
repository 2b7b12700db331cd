#include "shading.h"

#include <cfloat>
#include <chrono>
#include <optional>

#include "shadows.h"

namespace adaptive {

namespace {

bool any_lit(const std::uint8_t* masks, int lights) {
    for (int l = 0; l < lights; ++l)
        if (masks[l]) return true;
    return false;
}

bool is_zero(const Vec3& v) { return v.x == 0.f && v.y == 0.f && v.z == 0.f; }

}  // namespace

void SampleShader::count(int c, std::int32_t t, SampleSite site) {
    if (c % ctx_.parts != 0) return;  // a sample's parts are one evaluation
    c /= ctx_.parts;
    if (ctx_.per_light) {
        add_counts(t, c, c + 1, 1, site == SampleSite::outside, site == SampleSite::covered_elsewhere);
        return;
    }
    if (t != counted_triangle_) {
        flush_counts();
        counted_triangle_ = t;
    }
    ++counted_[int(site)];
}

void SampleShader::add_counts(std::int32_t t, int first, int last, std::int64_t samples, std::int64_t outside,
                              std::int64_t border) {
    const std::uint8_t* masks = ctx_.local.masks_of(std::size_t(t));
    for (int l = first; l < last; ++l) {
        if (masks[l] == 0) continue;
        tally_.light_evaluations += samples;
        tally_.per_light[l] += samples;
        if (masks[l] & component_diffuse) tally_.diffuse += samples;
        if (masks[l] & component_specular) tally_.specular += samples;
        tally_.outside += outside;
        tally_.border += border;
    }
}

void SampleShader::flush_counts() {
    if (counted_triangle_ < 0) return;
    const std::int64_t outside = counted_[int(SampleSite::outside)];
    const std::int64_t border = counted_[int(SampleSite::covered_elsewhere)];
    add_counts(counted_triangle_, 0, ctx_.local.light_count, counted_[int(SampleSite::own_pixel)] + border + outside,
               outside, border);
    counted_triangle_ = -1;
    counted_[0] = counted_[1] = counted_[2] = 0;
}

void SampleShader::taken_as_sample(int c, std::int32_t t) {
    if (c % ctx_.parts != 0) return;
    c /= ctx_.parts;
    if (ctx_.per_light) add_counts(t, c, c + 1, 0, 0, -1);
    else add_counts(t, 0, ctx_.local.light_count, 0, 0, -1);
}

int SampleShader::work(int c, std::int32_t t) const {
    if (c % ctx_.parts != 0) return 0;
    c /= ctx_.parts;
    const int first = ctx_.per_light ? c : 0;
    const int last = ctx_.per_light ? c + 1 : ctx_.local.light_count;
    int n = 0;
    for (int l = first; l < last; ++l) n += ctx_.local.mask(std::size_t(t), l) != 0;
    return n;
}

const SurfacePoint& SampleShader::point(std::int32_t t, int column, int row) {
    if (t != point_triangle_ || column != point_column_ || row != point_row_) {
        point_ = surface_point(ctx_.scene, ctx_.scene.triangles[std::size_t(t)], column, row);
        point_triangle_ = t, point_column_ = column, point_row_ = row;
    }
    return point_;
}

namespace {
// The time of a sample's shadow rays, into the tally: one clock read a sample rather than a ray
// (a read costs about a quarter of a ray).
struct ShadowClock {
    ShadowClock(WorkerTally& tally_, bool on_) : tally(tally_), on(on_) {}
    WorkerTally& tally;
    const bool on;
    const std::chrono::steady_clock::time_point start = on ? std::chrono::steady_clock::now() : std::chrono::steady_clock::time_point{};
    ~ShadowClock() {
        if (on) tally.shadow_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    }
};
}  // namespace

bool SampleShader::shadowed(std::int32_t t, const SurfacePoint& p, int l, const Vec3& contribution) {
    if (!ctx_.scene.any_shadow() || !ctx_.scene.lights[std::size_t(l)].shadow || is_zero(contribution)) return false;
    ++tally_.shadow_rays;
    const bool hit = shadow_blocker(*ctx_.scene.shadow_casters, ctx_.scene.lights[std::size_t(l)], p.position, t) >= 0;
    tally_.shadow_rays_blocked += hit;
    return hit;
}

void SampleShader::apply_shadows(std::int32_t t, const SurfacePoint& p, Vec3* contributions, int lights) {
    if (!ctx_.scene.any_shadow()) return;
    const ShadowClock clock{tally_, true};
    for (int l = 0; l < lights; ++l)
        if (shadowed(t, p, l, contributions[l])) contributions[l] = Vec3{};
}

Vec3 SampleShader::lit_part(int c, std::int32_t t, int column, int row) {
    const int k = c / 2;
    if (t != parts_triangle_ || column != parts_column_ || row != parts_row_ || k != parts_channel_) {
        const Material& mat = ctx_.material_of(t);
        const std::uint8_t* masks = ctx_.local.masks_of(std::size_t(t));
        Vec3 lit, specular;
        const SurfacePoint& p = point(t, column, row);
        if (ctx_.per_light) {
            Vec3 parts[2];
            if (masks[k]) light_contribution_parts(p, mat, ctx_.scene.lights[std::size_t(k)], masks[k], parts[0], parts[1]);
            const ShadowClock clock{tally_, ctx_.scene.any_shadow()};
            if (masks[k] && !shadowed(t, p, k, parts[0] + parts[1])) lit = parts[0], specular = parts[1];
        } else if (any_lit(masks, ctx_.local.light_count)) {
            // Every light by the chosen instruction set, then summed in light order: the same bits on every path.
            const int lights = ctx_.local.light_count;
            contributions_.resize(std::size_t(lights)), contributions_b_.resize(std::size_t(lights));
            light_contribution_parts(ctx_.isa, p, mat, ctx_.scene.lights, *ctx_.lanes, masks, contributions_.data(),
                                     contributions_b_.data());
            const ShadowClock clock{tally_, ctx_.scene.any_shadow()};
            for (int l = 0; l < lights; ++l) {
                const Vec3 a = contributions_[std::size_t(l)], s = contributions_b_[std::size_t(l)];
                if (masks[l] && !shadowed(t, p, l, a + s)) lit += a, specular += s;
            }
        }
        // Finite, so that interpolating them never takes inf - inf (an attenuation near 1e30).
        parts_[0] = min(lit, Vec3{FLT_MAX, FLT_MAX, FLT_MAX}), parts_[1] = min(specular, Vec3{FLT_MAX, FLT_MAX, FLT_MAX});
        parts_triangle_ = t, parts_column_ = column, parts_row_ = row, parts_channel_ = k;
    }
    return parts_[c % 2];
}

Vec3 SampleShader::light(int c, std::int32_t t, int column, int row) {
    if (ctx_.parts == 2) return lit_part(c, t, column, row);
    const Material& mat = ctx_.material_of(t);
    if (ctx_.per_light) {
        // Kept clamped to 1 per channel: every term is non-negative, so more cannot show in the final
        // colour, and an overflowing contribution (attenuation near 1e30) stays finite, not inf - inf
        // in the interpolation.
        const std::uint8_t mask = ctx_.local.mask(std::size_t(t), c);
        if (!mask) return Vec3{};
        const SurfacePoint& p = point(t, column, row);
        const Vec3 contribution = light_contribution(p, mat, ctx_.scene.lights[std::size_t(c)], mask);
        const ShadowClock clock{tally_, ctx_.scene.any_shadow()};
        return shadowed(t, p, c, contribution) ? Vec3{} : at_most_one(contribution);
    }
    // Every light the triangle keeps, lit by the chosen instruction set, then summed in light order:
    // the same bits on every path.
    const std::uint8_t* masks = ctx_.local.masks_of(std::size_t(t));
    if (!any_lit(masks, ctx_.local.light_count)) return saturate(mat.base);
    contributions_.resize(std::size_t(ctx_.local.light_count));
    const SurfacePoint& p = point(t, column, row);
    light_contributions(ctx_.isa, p, mat, ctx_.scene.lights, *ctx_.lanes, masks, contributions_.data());
    apply_shadows(t, p, contributions_.data(), ctx_.local.light_count);
    return summed(mat, masks, contributions_);
}

Vec3 SampleShader::summed(const Material& mat, const std::uint8_t* masks, const std::vector<Vec3>& contributions) const {
    Vec3 sum = mat.base;
    for (int l = 0; l < ctx_.local.light_count; ++l)
        if (masks[l]) sum += contributions[std::size_t(l)];
    return saturate(sum);
}

void SampleShader::samples_in_lanes(const QueuedSample* samples, int n) {
    SampleLanes lanes;
    lanes.count = n;
    for (int j = 0; j < n; ++j) {
        const std::int32_t t = samples[j].t;
        count(0, t, SampleSite::own_pixel);
        lanes.triangle[j] = &ctx_.scene.triangles[std::size_t(t)];
        lanes.material[j] = &ctx_.material_of(t);
        lanes.components[j] = ctx_.local.masks_of(std::size_t(t));
        lanes.column[j] = samples[j].x, lanes.row[j] = samples[j].y;
    }
    // The shadow rays of the lanes' samples, as this shader casts them for one sample.
    class Shadows final : public LaneShadows {
    public:
        Shadows(SampleShader& shader, const QueuedSample* samples) : shader_(shader), samples_(samples) {}
        bool blocked(int lane, int l, const SurfacePoint& point, const Vec3& contribution) override {
            return shader_.shadowed(samples_[lane].t, point, l, contribution);
        }
        void rays_begin() override { clock_.emplace(shader_.tally_, true); }
        void rays_end() override { clock_.reset(); }

    private:
        SampleShader& shader_;
        const QueuedSample* samples_;
        std::optional<ShadowClock> clock_;
    } shadows(*this, samples);
    Vec3 colour[SampleLanes::width], specular[SampleLanes::width];
    const bool parts = ctx_.parts == 2;
    light_sample_lanes(ctx_.isa, ctx_.scene, *ctx_.lanes, lanes, ctx_.scene.any_shadow() ? &shadows : nullptr, colour,
                       parts ? specular : nullptr);
    for (int j = 0; j < n; ++j) {
        samples[j].out[0] = colour[j];
        if (parts) samples[j].out[samples[j].stride] = specular[j];
    }
}

Vec3 SampleShader::channel(int c, std::int32_t t, int column, int row, SampleSite site) {
    count(c, t, site);
    if (site != SampleSite::own_pixel || ctx_.cache == nullptr) return light(c, t, column, row);
    const std::size_t index = std::size_t(c) * ctx_.vis.triangle_id.size() + std::size_t(row) * ctx_.vis.width + column;
    if (!ctx_.cache->filled[index]) {
        ctx_.cache->values[index] = light(c, t, column, row);
        ctx_.cache->filled[index] = 1;
    }
    return ctx_.cache->values[index];
}

}  // namespace adaptive
