// Local light analysis (SPEC 1.2, 5; paper 2.2): per triangle and light, the lighting
// components that can matter. Exact culls drop nothing visible; tolerance culls drop at most
// cull_tolerance per channel per light.
#pragma once

#include <cstdint>
#include <vector>

#include "util/cpu_features.h"
#include "lighting.h"
#include "scene.h"
#include "settings.h"

namespace adaptive {

// (triangle, light) pairs culled, by the first reason that applied.
struct CullCounts {
    std::int64_t outside_spot_cone = 0;   // exact: light off
    std::int64_t attenuation = 0;         // tolerance: light off
    std::int64_t behind_surface = 0;      // exact: diffuse and specular off
    std::int64_t specular_cone = 0;       // tolerance: specular off
    std::int64_t zero_coefficient = 0;    // exact: a component whose colour product is zero

    CullCounts& operator+=(const CullCounts& o) {
        outside_spot_cone += o.outside_spot_cone, attenuation += o.attenuation, behind_surface += o.behind_surface;
        specular_cone += o.specular_cone, zero_coefficient += o.zero_coefficient;
        return *this;
    }
};

struct LocalLighting {
    int light_count = 0;
    Buffer<std::uint8_t> masks;  // triangles x lights, Component bits; 0 means the light is off
    CullCounts culled;
    // With the highlight guard, per triangle: the bounding cone says the centre of some light's
    // highlight may lie on it (the cone of reflected eye vectors holds the light direction).
    std::vector<std::uint8_t> highlight_possible;
    // Per triangle: no light lost any component it could contribute (paper 4.2, "pixels calculated
    // with all components turned on").
    Buffer<std::uint8_t> all_components;

    std::uint8_t mask(std::size_t triangle, int light) const { return masks[triangle * light_count + light]; }
    // Every light's mask for one triangle, light by light.
    const std::uint8_t* masks_of(std::size_t triangle) const { return masks.data() + triangle * light_count; }
};

// Analyses the `visible` triangles (the others are never lit: their masks stay all on). With
// settings.local_lighting off, every component of every light stays on (the highlight guard still
// gets its flags). The tests run on `isa`'s vector lanes, a light a lane, with the same culls on any.
LocalLighting analyse_local_lighting(const Scene& scene, const Settings& settings, const std::vector<std::int32_t>& visible,
                                     int threads, InstructionSet isa);

}  // namespace adaptive
