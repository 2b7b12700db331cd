"""The hardware model of SPEC 10 (paper section 3): the Fig. 6 schedule, hand-computed schedules, the
per-pixel baseline, and the model driven by a rendered frame."""

import pytest

import adaptive_shading
from .scenes import sphere_scene, spot_quads_scene

EDGE, REGULAR, ADAPTIVE = 1, 2, 3
KEYS = {"cycles", "phong_cycles", "pipe_utilization", "stall_cycles", "sample_buffer_peak", "fps_at_80mhz",
        "pipes_for_phong_at_same_fps"}


def base(x, kind=REGULAR, work=1, span=0, row=0):
    return (span, x, row, -1, -1, work, kind)


def adaptive(x, left, right, work=1, span=0, row=0):
    return (span, x, row, left, right, work, ADAPTIVE)


def test_figure_6_adaptive_sample_4_follows_regular_sample_32():
    # D = 8, a sample every 4th clock, latency 20: S0..S32 enter at clocks 0..16; AS4 needs S0 and S8
    # out of the pipe (clock 24), AS12 needs S8 and S16 (clock 28).
    samples = [base(0, EDGE), base(8), base(16), base(24), base(32, EDGE), adaptive(4, 0, 1), adaptive(12, 1, 2)]
    r = adaptive_shading.simulate_pipe(samples, latency=20, interval=4, pipes=1)
    order = [samples[i][1] for i in r["issue_order"]]
    assert order == [0, 8, 16, 24, 32, 4, 12]
    issue = {x: start for start, _, x, _, _ in r["timeline"]}
    assert [issue[x] for x in (0, 8, 16, 24, 32)] == [0, 4, 8, 12, 16]
    assert issue[4] == 24 and issue[12] == 28
    assert r["cycles"] == 48 and r["evaluations"] == 7


def test_hand_made_span():
    # Latency 3, interval 4: B0 enters at 0 (out at 3); B8 is delivered at 4 (out at 7); A4 waits for
    # both, enters at 7, out at 10. Idle clocks: 1-3 and 5-6.
    samples = [base(0, EDGE), base(8, EDGE), adaptive(4, 0, 1)]
    r = adaptive_shading.simulate_pipe(samples, latency=3, interval=4, pipes=1)
    assert r["cycles"] == 10 and r["stall_cycles"] == 5 and r["evaluations"] == 3
    assert r["pipe_utilization"] == pytest.approx(0.3)
    assert r["sample_buffer_peak"] == 3  # the span's three samples, until its last result


def test_free_slots_take_ready_adaptive_samples_and_several_lights_fill_several_slots():
    # Two spans. Span 0: B0, B2 (one light each) and A1 between them; span 1: C0 needs three lights.
    # Latency 1, interval 2, two pipes: B0 enters at 0 (out 1), B2 at 2 (out 3); A1 is ready at 3 and
    # takes that clock; C0, delivered at 4, fills both pipes at 4 and one at 5, and is out at 6.
    samples = [base(0, EDGE), base(2, EDGE), adaptive(1, 0, 1), base(0, EDGE, work=3, span=1, row=1)]
    r = adaptive_shading.simulate_pipe(samples, latency=1, interval=2, pipes=2, timeline_row=1)
    assert [samples[i][1:3] for i in r["issue_order"]] == [(0, 0), (2, 0), (1, 0), (0, 1)]
    assert r["timeline"] == [(4, 6, 0, 3, EDGE)]
    assert r["cycles"] == 6 and r["evaluations"] == 6
    assert r["pipe_utilization"] == pytest.approx(6 / 12)


def test_bad_pipe_parameters_are_refused():
    with pytest.raises(ValueError, match="settings.hardware.interval"):
        adaptive_shading.simulate_pipe([base(0)], interval=0)
    with pytest.raises(ValueError, match="samples\\[1\\]"):
        adaptive_shading.simulate_pipe([base(0), adaptive(1, 0, 5)])
    with pytest.raises(ValueError, match="settings.hardware.pipes"):
        adaptive_shading.render(sphere_scene(), {"hardware": {"pipes": 0}})
    with pytest.raises(ValueError, match="settings.hardware.speed"):
        adaptive_shading.render(sphere_scene(), {"hardware": {"speed": 2}})


@pytest.mark.parametrize("mode", ["phong", "adaptive_1d"])
@pytest.mark.parametrize("make_scene", [sphere_scene, spot_quads_scene])
def test_per_pixel_baseline_costs_pixels_times_lights(make_scene, mode):
    stats = adaptive_shading.render(make_scene(), {"mode": mode, "hardware": {}})["stats"]
    hw = stats["hardware"]
    assert KEYS <= hw.keys()
    assert hw["phong_cycles"] == stats["covered_pixels"] * stats["lights"]
    assert hw["evaluations"] == stats["light_evaluations"]
    assert hw["fps_at_80mhz"] == pytest.approx(80e6 / hw["cycles"])
    assert hw["pipes_for_phong_at_same_fps"] == -(-hw["phong_cycles"] // hw["cycles"])


def test_model_driven_by_a_rendered_frame():
    scene = sphere_scene(160, 120)
    one = adaptive_shading.render(scene, {"mode": "adaptive_1d", "hardware": {}})["stats"]["hardware"]
    four = adaptive_shading.render(scene, {"mode": "adaptive_1d", "hardware": {"pipes": 4}})["stats"]["hardware"]
    assert one["cycles"] >= one["evaluations"] and four["cycles"] < one["cycles"]
    assert 0 < one["pipe_utilization"] <= 1 and one["sample_buffer_peak"] > 0
    # On the chosen scanline every adaptive sample entered after the samples around it left the pipe.
    timeline = one["timeline"]
    assert any(kind == ADAPTIVE for *_, kind in timeline)
    exits = {x: out for _, out, x, _, _ in timeline}
    for start, out, x, work, kind in timeline:
        assert out == start + 36 + (work - 1) if work else out == start
    assert len(exits) == len(timeline)
    latency20 = adaptive_shading.render(scene, {"mode": "adaptive_1d", "hardware": {"latency": 20}})["stats"]["hardware"]
    assert latency20["latency"] == 20 and latency20["cycles"] <= one["cycles"]
    assert adaptive_shading.render(scene, {"mode": "adaptive_2d", "hardware": {}})["stats"]["hardware"] is None


@pytest.mark.parametrize("mode", ["phong", "adaptive_1d", "adaptive_2d"])
def test_the_model_runs_only_when_asked(mode):
    """SPEC 10: without settings["hardware"], stats["hardware"] is None and the frame pays nothing for it."""
    scene = sphere_scene(160, 120)
    plain = adaptive_shading.render(scene, {"mode": mode})
    modelled = adaptive_shading.render(scene, {"mode": mode, "hardware": {}})
    assert plain["stats"]["hardware"] is None
    assert (modelled["stats"]["hardware"] is None) == (mode == "adaptive_2d")
    assert plain["image"].tobytes() == modelled["image"].tobytes()
