"""The cp311 and cp313 builds of the core give the same bytes for the same input (each runtime runs
this test and asks the other)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DIGESTS = r"""
import hashlib, json, sys
sys.path.insert(0, sys.argv[1])
import adaptive_shading
from tests.core.builds_cases import cases
out = {}
for name, scene, settings in cases():
    r = adaptive_shading.render(scene, settings)
    h = hashlib.sha256()
    for key in ("image", "sample_class", "triangle_id"):
        h.update(r[key].tobytes())
    stats = {k: v for k, v in r["stats"].items() if k != "time_ms"}
    h.update(json.dumps(stats, sort_keys=True).encode())
    out[name] = h.hexdigest()
print(json.dumps(out))
"""


def digests(python: str) -> dict:
    run = subprocess.run([python, "-c", DIGESTS, str(ROOT)], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(run.stdout.strip().splitlines()[-1])


def test_cp311_and_cp313_builds_agree_bit_for_bit():
    other = ROOT / (".venv311" if sys.version_info[:2] == (3, 13) else ".venv") / "bin" / "python"
    if not other.exists():
        pytest.skip(f"the other runtime, {other}, is missing: `python3 build.py setup` makes both")
    ours, theirs = digests(sys.executable), digests(str(other))
    assert ours.keys() == theirs.keys() and len(ours) >= 6
    assert ours == theirs
