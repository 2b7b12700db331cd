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
// The same at two pixels, side by side in vector lanes: the same bits as two surface_point calls.
void surface_points(const Scene& scene, const Triangle& ta, int xa, int ya, const Triangle& tb, int xb, int yb,
                    SurfacePoint& pa, SurfacePoint& pb);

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

// The same at two points (each with its material and components), both in one set of sixteen lanes
// eight lights at a time: one AVX-512 register (at most eight lights) or two AVX2 ones a value. The
// same bits as two light_contributions calls.
void light_contributions_pair(InstructionSet isa, const SurfacePoint& point_a, const Material& material_a,
                              const std::uint8_t* components_a, const SurfacePoint& point_b, const Material& material_b,
                              const std::uint8_t* components_b, const std::vector<Light>& lights, const LightLanes& lanes,
                              Vec3* out_a, Vec3* out_b);

}  // namespace adaptive
