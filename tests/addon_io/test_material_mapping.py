"""addon/io/material_mapping.py: the Principled BSDF, lights and spot shapes as SPEC 3 terms, against
the formulas its docstring states, computed here on their own."""

import math

import pytest

from addon.io import material_mapping as mm


@pytest.mark.parametrize("roughness", [0.05, 0.2, 0.5, 0.9, 1.0])
def test_shininess_matches_ggx_over_four(roughness):
    alpha = roughness ** 2
    expected = min(max((2 / alpha ** 2 - 2) / 4, 1.0), 2048.0)
    assert mm.shininess_from_roughness(roughness) == pytest.approx(expected, rel=1e-12)


def test_shininess_limits():
    assert mm.shininess_from_roughness(0.0) == 2048.0
    assert mm.shininess_from_roughness(-1.0) == 2048.0
    assert mm.shininess_from_roughness(0.01) == 2048.0  # (2 / 1e-8 - 2) / 4 is far above the limit
    assert mm.shininess_from_roughness(1.0) == 1.0  # (2 - 2) / 4 = 0, clamped up


def test_principled_dielectric_and_metal():
    base = (0.8, 0.4, 0.2)
    plastic = mm.principled_to_phong(base, metallic=0.0, roughness=0.5, specular_level=0.5, specular_tint=(1, 1, 1))
    assert plastic["diffuse"] == pytest.approx(base) and plastic["ambient"] == pytest.approx(base)
    assert plastic["specular"] == pytest.approx((0.5, 0.5, 0.5))
    metal = mm.principled_to_phong(base, metallic=1.0, specular_level=0.5)
    assert metal["diffuse"] == pytest.approx((0, 0, 0)) and metal["specular"] == pytest.approx(base)
    half = mm.principled_to_phong(base, metallic=0.5, specular_level=0.4, specular_tint=(1.0, 0.5, 0.0))
    dielectric = (0.4, 0.2, 0.0)
    assert half["diffuse"] == pytest.approx(tuple(0.5 * b for b in base))
    assert half["specular"] == pytest.approx(tuple(d + (b - d) * 0.5 for d, b in zip(dielectric, base)))


def test_blender_3_specular_tint_is_a_mix_towards_the_base_colour():
    base = (0.6, 0.2, 0.1)
    tinted = mm.principled_to_phong(base, specular_level=1.0, specular_tint=0.25)
    assert tinted["specular"] == pytest.approx(tuple(1 + (b - 1) * 0.25 for b in base))


def test_emission_and_clamps():
    m = mm.principled_to_phong((0.5, 0.5, 0.5), metallic=2.0, specular_level=-1.0, emission_color=(1, 0.5, 0.25),
                               emission_strength=4.0)
    assert m["diffuse"] == pytest.approx((0, 0, 0))  # metallic clamped to 1
    assert m["emission"] == pytest.approx((4.0, 2.0, 1.0))
    assert min(m["specular"]) >= 0.0
    dark = mm.principled_to_phong((0.5, 0.5, 0.5), emission_color=(1, 1, 1), emission_strength=-3.0)
    assert dark["emission"] == (0.0, 0.0, 0.0)


def test_light_intensities():
    colour = (1.0, 0.5, 0.25)
    assert mm.positional_intensity(colour, 1000.0) == pytest.approx(tuple(c * 1000 / (4 * math.pi ** 2) for c in colour))
    assert mm.area_intensity(colour, 100.0) == pytest.approx(tuple(c * 100 / math.pi ** 2 for c in colour))
    assert mm.sun_intensity(colour, 3.0) == pytest.approx(tuple(c * 3 / math.pi for c in colour))
    assert mm.positional_intensity(colour, -5.0) == (0.0, 0.0, 0.0)
    assert mm.sun_intensity(colour, -1.0) == (0.0, 0.0, 0.0)
    assert mm.area_intensity(colour, -1.0) == (0.0, 0.0, 0.0)


def test_spot_cutoff_is_half_the_cone():
    assert mm.spot_cutoff_degrees(math.radians(60)) == pytest.approx(30.0)
    assert mm.spot_cutoff_degrees(math.radians(250)) == 90.0
    assert mm.spot_cutoff_degrees(-1.0) == 0.0


@pytest.mark.parametrize("blend, cutoff", [(0.15, 30.0), (0.5, 45.0), (0.9, 20.0)])
def test_spot_exponent_dims_the_cone_edge_by_the_blend(blend, cutoff):
    e = mm.spot_exponent(blend, cutoff)
    assert math.cos(math.radians(cutoff)) ** e == pytest.approx(1 - blend, rel=1e-9)


def test_spot_exponent_limits():
    assert mm.spot_exponent(0.0, 30.0) == 0.0
    assert mm.spot_exponent(0.5, 120.0) == 0.0  # a cone past 90 degrees: no edge to dim
    assert mm.spot_exponent(1.0, 30.0) == 128.0
    assert mm.spot_exponent(0.5, 0.0) == 128.0
    assert mm.spot_exponent(0.999999, 1.0) == 128.0  # log(1e-6) / log(cos 1 degree) is far above 128


def test_the_defaults_are_blenders_principled_defaults():
    m = mm.principled_to_phong((0.5, 0.5, 0.5))
    assert set(m) == {"ambient", "diffuse", "specular", "emission", "shininess"}
    assert m["specular"] == pytest.approx((0.5, 0.5, 0.5))  # specular level 0.5, white tint
    assert m["shininess"] == pytest.approx((2 / 0.5 ** 4 - 2) / 4)  # roughness 0.5
    assert m["emission"] == (0.0, 0.0, 0.0)
    assert mm.principled_to_phong((0.5, 0.5, 0.5), emission_color=(1, 1, 1))["emission"] == (0.0, 0.0, 0.0)  # strength 0


def test_rgba_colours_give_rgb_terms():
    # Blender's colour sockets hold four values: the alpha never becomes a fourth channel.
    m = mm.principled_to_phong((0.8, 0.4, 0.2, 1.0), metallic=0.5, specular_tint=(1.0, 1.0, 1.0, 1.0),
                               emission_color=(1, 1, 1, 1), emission_strength=1.0)
    assert all(len(m[key]) == 3 for key in ("ambient", "diffuse", "specular", "emission"))
    assert len(mm.sun_intensity((1, 1, 1, 1), 1.0)) == 3
