"""settings['instruction_set']: each vector path the CPU offers renders the same bytes as the
baseline x86-64 one, and a set it lacks (or an unknown name) is refused with the setting's name."""

import numpy as np
import pytest

import adaptive_shading as core

from .builds_cases import cases


def outputs(result):
    return [result[k].tobytes() for k in ("image", "sample_class", "triangle_id")]


def test_every_supported_instruction_set_gives_the_baseline_bytes():
    probe = core.render(next(cases())[1], {"instruction_set": "auto"})["stats"]["instruction_set"]
    assert probe in ("baseline", "avx2")
    compared = 0
    for name, scene, settings in cases():
        baseline = core.render(scene, {**settings, "instruction_set": "baseline"})
        assert baseline["stats"]["instruction_set"] == "baseline"
        for isa in {"auto", probe}:
            other = core.render(scene, {**settings, "instruction_set": isa})
            assert other["stats"]["instruction_set"] == probe
            assert outputs(other) == outputs(baseline), (name, isa)
            compared += 1
    assert compared >= 28


def test_unknown_or_unsupported_instruction_sets_are_refused():
    scene = next(cases())[1]
    with pytest.raises(ValueError, match="settings.instruction_set: must be 'auto', 'baseline' or 'avx2'"):
        core.render(scene, {"instruction_set": "sse9"})
    with pytest.raises(ValueError, match="settings.instruction_set"):
        core.render(scene, {"instruction_set": 2})
    if core.render(scene)["stats"]["instruction_set"] != "avx2":
        with pytest.raises(ValueError, match="settings.instruction_set: avx2 is not supported by this CPU"):
            core.render(scene, {"instruction_set": "avx2"})
    else:
        assert np.array_equal(core.render(scene, {"instruction_set": "avx2"})["image"], core.render(scene)["image"])
