#include "lighting.h"

#include <algorithm>
#include <cmath>

#include "visibility.h"

namespace adaptive {

SurfacePoint surface_point(const Scene& scene, const Triangle& tri, int column, int row) {
    double b[3];
    pixel_barycentrics(tri, column, row, b);
    // A pixel centre may sit a snapping step outside the triangle: shade a point on it
    // instead of extrapolating, so that local light analysis over the triangle stays exact.
    for (double& v : b) v = std::max(v, 0.0);
    const double sum = b[0] + b[1] + b[2];
    const double inv = sum > 0.0 ? 1.0 / sum : 0.0;
    const float b0 = float(b[0] * inv), b1 = float(b[1] * inv), b2 = float(b[2] * inv);
    SurfacePoint sp;
    sp.position = tri.corner[0] * b0 + tri.corner[1] * b1 + tri.corner[2] * b2;
    const Camera& cam = scene.camera;
    sp.view = cam.orthographic ? cam.view_axis : normalize_or(cam.eye - sp.position, cam.view_axis);
    const Vec3 interpolated = tri.normal[0] * b0 + tri.normal[1] * b1 + tri.normal[2] * b2;
    // Opposing corner normals can cancel: fall back to the face, then to facing the viewer.
    sp.normal = normalize_or(interpolated, normalize_or(tri.face_normal, sp.view));
    sp.reflected = sp.normal * (2.f * dot(sp.normal, sp.view)) - sp.view;
    return sp;
}

Vec3 light_contribution(const SurfacePoint& point, const Material& material, const Light& light,
                        std::uint8_t components) {
    Vec3 to_light;
    float attenuation = 1.f;
    if (light.type == LightType::sun) {
        to_light = light.to_light;
    } else {
        const Vec3 d = light.position - point.position;
        const float distance = length(d);
        to_light = distance > 0.f ? d * (1.f / distance) : point.normal;
        const float denominator = light.k0 + light.k1 * distance + light.k2 * distance * distance;
        attenuation = 1.f / std::max(denominator, 1e-30f);
    }
    float spot = 1.f;
    if (light.has_cone) {
        const float cos_angle = -dot(to_light, light.spot_direction);
        if (cos_angle < light.cos_cutoff) return Vec3{};
        spot = std::pow(std::max(cos_angle, 0.f), light.spot_exponent);
    }
    const float factor = attenuation * spot;
    if (factor == 0.f) return Vec3{};

    Vec3 sum;
    if (components & component_ambient) sum += mul(material.ambient, light.ambient);
    const float n_dot_l = dot(point.normal, to_light);
    if (n_dot_l > 0.f) {
        if (components & component_diffuse) sum += mul(material.diffuse, light.diffuse * n_dot_l);
        if (components & component_specular) {
            const float m_dot_l = std::max(dot(point.reflected, to_light), 0.f);
            sum += mul(material.specular, light.specular * std::pow(m_dot_l, material.shininess));
        }
    }
    return sum * factor;
}

}  // namespace adaptive
