// Lighting (SPEC 1.5, 3; paper 3.3): the OpenGL 1.2 equation with the paper's (m.l) specular,
// evaluated at one sample for one light and the components local light analysis left on.
#pragma once

#include <cstdint>
#include <vector>

#include "util/cpu_features.h"

#include "scene.h"

namespace adaptive {

// Lighting components a (triangle, light) pair needs (paper 2.2).
enum Component : std::uint8_t {
    component_ambient = 1,
    component_diffuse = 2,
    component_specular = 4,
    component_all = 7,
};

// A sample's position, unit normal, unit eye vector and reflected eye vector M.
struct SurfacePoint {
    Vec3 position, normal, view, reflected;
};

// Perspective-correct camera-relative position and renormalised normal at the pixel centre.
SurfacePoint surface_point(const Scene& scene, const Triangle& tri, int column, int row);

// How far a shaded position may lie off the exact point of its clamped barycentrics on the triangle,
// relative to the largest coordinate of the triangle's corners: float barycentrics (summing to 1
// within a few units in the last place) times float corners, summed in float, is within about
// 5 float steps of that coordinate; this allows some 30.
constexpr double shaded_position_slack = 4e-6;

// One light's unclamped contribution att * spot * (ka La + kd Ld diff + ks Ls spec), with the
// components not in `components` left out.
Vec3 light_contribution(const SurfacePoint& point, const Material& material, const Light& light,
                        std::uint8_t components);

// The same split as SPEC 12 needs it: the part the albedo scales (ambient and diffuse) and the
// specular part, each times att * spot.
void light_contribution_parts(const SurfacePoint& point, const Material& material, const Light& light,
                              std::uint8_t components, Vec3& ambient_diffuse, Vec3& specular);

// The scene's lights as structure-of-arrays, padded to a multiple of 16, for the vector paths.
struct LightLanes {
    static constexpr int width = 16;
    int count = 0, padded = 0;
    std::vector<float> px, py, pz, tx, ty, tz, sx, sy, sz;  // position, to_light (sun), spot direction
    std::vector<float> ar, ag, ab, dr, dg, db, sr, sg, sb;  // ambient, diffuse, specular
    std::vector<float> k0, k1, k2, cos_cutoff, spot_exponent;
    std::vector<std::int32_t> is_sun, has_cone;  // all ones or zero, as lane masks
    explicit LightLanes(const std::vector<Light>& lights);
};

// Every light's contribution at one sample into out[l] (Vec3{} where components[l] is 0): the same
// bits as light_contribution, eight lights at a time with AVX2 and sixteen with AVX-512 when `isa`
// says so.
void light_contributions(InstructionSet isa, const SurfacePoint& point, const Material& material,
                         const std::vector<Light>& lights, const LightLanes& lanes, const std::uint8_t* components,
                         Vec3* out);

// Every light's two parts (light_contribution_parts) into lit[l] and specular[l], by the same lanes:
// the same bits.
void light_contribution_parts(InstructionSet isa, const SurfacePoint& point, const Material& material,
                              const std::vector<Light>& lights, const LightLanes& lanes, const std::uint8_t* components,
                              Vec3* lit, Vec3* specular);

// Samples lit side by side, one a vector lane ("pixels across lanes"): up to `width` pixels, each
// with its triangle, that triangle's material and its lights' components (components[lane][light]).
struct SampleLanes {
    static constexpr int width = 16;
    int count = 0;
    const Triangle* triangle[width];
    const Material* material[width];
    const std::uint8_t* components[width];
    int column[width], row[width];
};

// SPEC 13's shadow test for the lanes' samples.
class LaneShadows {
public:
    // Whether light l, with shadow on, is blocked at sample `lane` (at `point`), where its contribution
    // is `contribution` (light_contribution, or with parts the sum of the two).
    virtual bool blocked(int lane, int l, const SurfacePoint& point, const Vec3& contribution) = 0;
    // Around each light's rays for the lanes (the time of shadow rays, stats time_ms["shadows"]).
    virtual void rays_begin() = 0;
    virtual void rays_end() = 0;

protected:
    ~LaneShadows() = default;
};

// The samples' values, each lane the bits of surface_point and light_contributions summed as a sample
// of SampleShader sums them: the material's base plus every lit, unblocked light's contribution in
// light order, saturated, into colour[lane]; with `specular` (SPEC 12's two parts), the lit parts
// summed from zero into colour[lane] and the specular parts into specular[lane], each at most FLT_MAX.
// Every light at sixteen samples a step (AVX-512, or two AVX2 registers a value): `isa` is avx2 or
// avx512. `shadows` (null without shadows) is asked at every lane a light with shadow on lights.
void light_sample_lanes(InstructionSet isa, const Scene& scene, const LightLanes& lanes, const SampleLanes& samples,
                        LaneShadows* shadows, Vec3* colour, Vec3* specular);

}  // namespace adaptive
