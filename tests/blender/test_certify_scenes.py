"""SPEC 4.1 on every committed blend_scene, exported by the add-on from real Blender: with certify, every
covered pixel is within the threshold of per-pixel Phong (plus lights x cull tolerance with local
lighting), in 1D and 2D, triangle and surface spans, both threshold_on, at D = 8 and 16."""

import bpy
import numpy as np
import pytest

import adaptive_shading

from .conftest import ROOT, export

BLEND_SCENES = sorted(p.stem for p in (ROOT / "blend_scenes").glob("*.blend"))
assert len(BLEND_SCENES) >= 7


@pytest.fixture(scope="module", params=BLEND_SCENES)
def blend_scene(request):
    bpy.ops.wm.open_mainfile(filepath=str(ROOT / "blend_scenes" / f"{request.param}.blend"))
    bpy.context.scene.render.resolution_percentage = 50
    scene = export()[0]
    exact = adaptive_shading.render(scene, {"mode": "phong", "local_lighting": False})
    assert (exact["triangle_id"] >= 0).sum() > 1000
    return scene, exact


@pytest.mark.parametrize("distance", [8, 16])
@pytest.mark.parametrize("mode", ["adaptive_1d", "adaptive_2d"])
def test_certified_pixels_stay_within_the_threshold(blend_scene, mode, distance):
    scene, exact = blend_scene
    covered = exact["triangle_id"] >= 0
    for span in ("triangle", "surface"):
        for threshold_on in ("final", "per_light"):
            for local_lighting in (False, True):
                settings = {"mode": mode, "sample_distance": distance, "threshold": 0.085, "span": span,
                            "threshold_on": threshold_on, "local_lighting": local_lighting, "certify": True}
                result = adaptive_shading.render(scene, settings)
                error = np.abs(result["image"] - exact["image"]).max(axis=-1)[covered].max()
                bound = 0.085 + (len(scene["lights"]) / 512 if local_lighting else 0.0) + 1e-5
                assert error <= bound, (span, threshold_on, local_lighting, error)
