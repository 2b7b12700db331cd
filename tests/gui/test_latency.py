"""How fast the Rendered viewport follows a moved light at 960 x 540 in a real Blender window
(tests/gui/latency_driver.py). The goal (median <= 150 ms, 95th percentile <= 250 ms, quiet and with
a busy process on every core) is measured by tests/gui/measure_latency.py; on a shared machine this
test asserts a correctness bound and records the percentiles."""

import numpy as np

from .blender_window import run_driver
from .measure_latency import WINDOW


def test_twelve_light_moves_show_within_a_bounded_time(tmp_path, record_property):
    report, _ = run_driver(tmp_path, "latency_driver.py", *WINDOW, args=("12",))
    assert report["region"] == [960, 540]
    moves = report["light_move_ms"]
    assert len(moves) == 12 and all(m > 0 for m in moves)
    median, p95 = float(np.median(moves)), float(np.percentile(moves, 95))
    record_property("median_ms", round(median, 1))
    record_property("p95_ms", round(p95, 1))
    print(f"light moves: median {median:.0f} ms, p95 {p95:.0f} ms: {[round(m) for m in moves]}")
    assert max(moves) < 2000, moves
    # Every move was answered by a frame requested after it, rendered by the core in the worker.
    assert all(b["to_request_ms"] >= 0 and b["render_ms"] > 0 for b in report["breakdown"])
