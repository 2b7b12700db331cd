"""The textured scene in the bench (SPEC 12): blend_scenes/textured_8lights.blend as the add-on exports
it at 1920 x 1080 (a tiled byte image on the floor and wall, corner colours on a sphere, a Closest label
on a box, eight lights), against two twins of the same export, each variant alternating with them:

- untextured: the keys of SPEC 12 removed (uv, corner_color, textures, each material's texture and
  corner colours), so the core lights one value a channel and composes nothing; the frame-time goal
  "texture lookups add at most 15 %" is textured / untextured;
- white: every texture a 1 x 1 white texel and every corner colour white, so the lighting is sampled
  in two parts exactly as textured; the certified cost ratio must equal the textured one, since a
  texture never forces a sample.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import adaptive_shading

from bench.exported import exported, without_shadows
from bench.twins import time_twins

ROOT = Path(__file__).resolve().parents[1]
BLEND = ROOT / "blend_scenes" / "textured_8lights.blend"
SIZE = (1920, 1080)
VARIANTS = {
    "1d_triangle": {"mode": "adaptive_1d", "span": "triangle"},
    "1d_surface": {"mode": "adaptive_1d", "span": "surface"},
    "1d_surface_certify": {"mode": "adaptive_1d", "span": "surface", "certify": True},
    "2d_surface": {"mode": "adaptive_2d", "span": "surface"},
}

def exported_scene() -> tuple[dict, list]:
    """The .blend's export at 1080p, its lights' shadows off: (scene, approximations)."""
    scene, approximations = exported(BLEND.stem, *SIZE)
    # Without shadows: the texture's cost alone (shadows have their own scene and goals).
    return without_shadows(scene), list(approximations)


def untextured_twin(scene: dict) -> dict:
    """The scene without SPEC 12's keys (unchanged when it has none)."""
    plain = {k: v for k, v in scene.items() if k not in ("uv", "corner_color", "textures")}
    plain["materials"] = [{k: v for k, v in m.items() if k not in ("diffuse_texture", "use_corner_color")}
                          for m in scene["materials"]]
    return plain


def white_twin(scene: dict) -> dict:
    white = dict(scene, textures=[np.ones((1, 1, 3), np.float32) for _ in scene["textures"]])
    if "corner_color" in scene:
        white["corner_color"] = np.ones_like(scene["corner_color"])
    return white


def bench_textured(repeats: int) -> dict:
    scene, approximations = exported_scene()
    twins = {"textured": scene, "untextured": untextured_twin(scene), "white": white_twin(scene)}
    ms, stats = time_twins(twins, VARIANTS, SIZE, repeats,
                           ("light_evaluations", "cost_ratio", "sampled_fraction", "texture_lookups", "covered_pixels"))
    return {"scene": "textured_8lights", "resolution": "1080p", "triangles": len(scene["triangles"]),
            "lights": len(scene["lights"]), "approximations": approximations,
            "ms": ms, "stats": stats}


def goals(textured: dict, goal) -> None:
    """The texture goals, per variant: frame time over the untextured twin's, and the certified cost
    ratio against the white twin's (equal) and the untextured twin's (reported)."""
    for v, ms in textured["ms"].items():
        goal("textured / untextured frame, textured_8lights, 1080p", v, ms["textured"] / ms["untextured"], 1.15)
    for v in ("1d_surface_certify",):
        cost = {name: s["cost_ratio"] for name, s in textured["stats"][v].items()}
        goal("certified cost ratio, textured / white-textured twin, textured_8lights, 1080p", v,
             cost["textured"] / cost["white"], 1.0)
        goal("certified cost ratio, textured / untextured twin, textured_8lights, 1080p", v,
             cost["textured"] / cost["untextured"], 1.0, at_most=False)


def markdown(textured: dict) -> str:
    lines = [f"Textured scene ({textured['scene']}, {textured['resolution']}, {textured['triangles']} triangles, "
             f"{textured['lights']} lights), median ms of each variant and its twins, alternating, and the "
             "certified cost ratio and texel reads of each:", "",
             "| variant | textured | untextured | white | textured / untextured | cost ratio textured | "
             "cost ratio untextured | cost ratio white | texel reads |", "|---|---|---|---|---|---|---|---|---|"]
    for v, ms in textured["ms"].items():
        cost = {name: s["cost_ratio"] for name, s in textured["stats"][v].items()}
        lines.append(f"| {v} | {ms['textured']:.1f} | {ms['untextured']:.1f} | {ms['white']:.1f} | "
                     f"{ms['textured'] / ms['untextured']:.2f} | {cost['textured']:.2f} | {cost['untextured']:.2f} | "
                     f"{cost['white']:.2f} | {textured['stats'][v]['textured']['texture_lookups']} |")
    lines += ["", "Approximations the export named: " + "; ".join(textured["approximations"]) + "."]
    return "\n".join(lines)
