"""The Rendered viewport's worker (blender/viewport.py), headless: a half-size preview goes first once a
full frame was slow, and a newer request replaces what is still waiting."""

import time

import bpy
import pytest

from addon.blender import viewport

from .conftest import add_light, export


@pytest.fixture
def lit(scene):
    bpy.ops.mesh.primitive_uv_sphere_add(segments=24, ring_count=12, radius=1.2)
    add_light(scene, "POINT", location=(2, -3, 2), energy=600.0)
    return export(scene)[0]


def run(renderer, scene_dict, settings):
    generations = renderer.request(scene_dict, settings, "RESULT", 1.0)
    assert renderer.wait(generations[-1], 30.0)
    return generations


def test_a_slow_frame_gets_a_half_size_preview_first(scene, lit):
    landed = []
    renderer = viewport.ViewportRenderer(lambda: landed.append(renderer.latest()))
    settings = scene.adaptive_shading.core_settings()
    assert len(run(renderer, lit, settings)) == 1  # the first frame: no preview
    width, height = int(lit["camera"]["width"]), int(lit["camera"]["height"])
    assert renderer.latest().rgba.shape[:2] == (height, width) and not renderer.latest().preview
    renderer.last_full_seconds = viewport.PREVIEW_AFTER_S + 0.05  # as if that frame had been slow
    landed.clear()
    generations = run(renderer, lit, settings)
    assert len(generations) == 2
    preview, full = landed[-2], landed[-1]
    assert preview.preview and preview.rgba.shape[:2] == (height // 2, width // 2)
    assert not full.preview and full.rgba.shape[:2] == (height, width) and full.generation == generations[-1]
    # The worker measured the full frame again (fast here): no preview for the next one.
    assert renderer.last_full_seconds < viewport.PREVIEW_AFTER_S
    assert len(run(renderer, lit, settings)) == 1


def test_a_newer_request_replaces_the_waiting_ones(scene, lit):
    landed = []
    renderer = viewport.ViewportRenderer(lambda: landed.append(renderer.latest().generation))
    settings = scene.adaptive_shading.core_settings()
    asked = [renderer.request(lit, settings, "RESULT", 1.0)[-1] for _ in range(6)]
    assert renderer.wait(asked[-1], 30.0)
    time.sleep(0.05)
    # The first went to the worker at once; of the five queued behind it only the newest was rendered.
    assert landed[-1] == asked[-1] and len(landed) <= 2, landed
