"""How Blender's materials, lights and world become the OpenGL 1.2 terms of SPEC 3 (plain numbers, no bpy).

Scales are chosen so that a scene lit for Cycles looks about as bright here: a Lambertian surface
of albedo a at distance d from a point light of power P watts has radiance a P / (4 pi^2 d^2) in
Cycles, which is kd * Ld * att with Ld = P / (4 pi^2) and att = 1 / d^2 (k0, k1, k2 = 0, 0, 1).

Materials (the Principled BSDF linked to the material output, else the first one, else the
material's viewport colours):
    diffuse  = base colour * (1 - metallic)
    ambient  = diffuse (the world's colour lights it as an even environment would)
    specular = (1 - metallic) * specular level * tint + metallic * base colour
    shininess = (2 / alpha^2 - 2) / 4, alpha = roughness^2: the Blinn-Phong exponent that matches
                GGX, over 4 for the (m . l) form; clamped to [1, 2048]
    emission = emission colour * emission strength
Lights (colour * 2^exposure, times the temperature colour where Blender uses one):
    point: Ld = Ls = colour * power / (4 pi^2)
    spot:  the same; cut-off = half the cone angle; exponent e such that cos(cut-off)^e = 1 - blend,
           so the blend dims the cone's edge as Blender's blend softens it (at most 128)
    area:  a point at its centre that emits like the area's face: a spot along the light's -Z
           with a 90 degree cut-off and exponent 1 (cosine falloff), Ld = colour * power / pi^2
    sun:   Ld = colour * strength / pi, no attenuation
World: the background colour times its strength is the global ambient.
"""

from __future__ import annotations

import math

DEFAULT_ATTENUATION = (0.0, 0.0, 1.0)
MAX_SHININESS = 2048.0
MAX_SPOT_EXPONENT = 128.0


def _scaled(colour, factor):
    return tuple(float(c) * factor for c in colour[:3])


def _lerp(a, b, f):
    return tuple(float(x) + (float(y) - float(x)) * f for x, y in zip(a[:3], b[:3]))


def shininess_from_roughness(roughness: float) -> float:
    alpha = max(float(roughness), 0.0) ** 2
    if alpha <= 0.0:
        return MAX_SHININESS
    return min(max((2.0 / (alpha * alpha) - 2.0) / 4.0, 1.0), MAX_SHININESS)


def principled_to_phong(base_color, metallic=0.0, roughness=0.5, specular_level=0.5, specular_tint=(1, 1, 1),
                        emission_color=(0, 0, 0), emission_strength=0.0) -> dict:
    """The SPEC-7 material of a Principled BSDF. `specular_tint` is a colour (4.x and later) or, as in
    Blender 3.x, a number that mixes white towards the base colour."""
    metallic = min(max(float(metallic), 0.0), 1.0)
    if isinstance(specular_tint, (int, float)):
        specular_tint = _lerp((1, 1, 1), base_color, float(specular_tint))
    diffuse = _scaled(base_color, 1.0 - metallic)
    dielectric = _scaled(specular_tint, max(float(specular_level), 0.0))
    specular = _lerp(dielectric, base_color, metallic)
    return {
        "ambient": diffuse,
        "diffuse": diffuse,
        "specular": tuple(max(s, 0.0) for s in specular),
        "emission": tuple(max(e, 0.0) for e in _scaled(emission_color, max(float(emission_strength), 0.0))),
        "shininess": shininess_from_roughness(roughness),
    }


def positional_intensity(colour, power: float) -> tuple:
    return _scaled(colour, max(float(power), 0.0) / (4.0 * math.pi ** 2))


def area_intensity(colour, power: float) -> tuple:
    return _scaled(colour, max(float(power), 0.0) / math.pi ** 2)


def sun_intensity(colour, strength: float) -> tuple:
    return _scaled(colour, max(float(strength), 0.0) / math.pi)


def spot_cutoff_degrees(spot_size_radians: float) -> float:
    return min(max(math.degrees(float(spot_size_radians)) / 2.0, 0.0), 90.0)


def spot_exponent(blend: float, cutoff_degrees: float) -> float:
    blend = min(max(float(blend), 0.0), 1.0)
    cos_cutoff = math.cos(math.radians(cutoff_degrees))
    if blend <= 0.0 or cos_cutoff <= 0.0:
        return 0.0
    if cos_cutoff >= 1.0 or blend >= 1.0:
        return MAX_SPOT_EXPONENT
    return min(math.log(1.0 - blend) / math.log(cos_cutoff), MAX_SPOT_EXPONENT)
