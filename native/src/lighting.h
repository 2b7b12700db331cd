// Lighting (SPEC 1.5, 3; paper 3.3): the OpenGL 1.2 equation with the paper's (m.l) specular,
// evaluated at one sample for one light and the components local light analysis left on.
#pragma once

#include <cstdint>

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

// Perspective-correct world position and renormalised normal at the pixel centre.
SurfacePoint surface_point(const Scene& scene, const Triangle& tri, int column, int row);

// One light's unclamped contribution att * spot * (ka La + kd Ld diff + ks Ls spec), with the
// components not in `components` left out.
Vec3 light_contribution(const SurfacePoint& point, const Material& material, const Light& light,
                        std::uint8_t components);

}  // namespace adaptive
