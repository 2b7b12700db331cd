"""addon/batch.py with the bpy module (`.venv/bin/python addon/batch.py SCENE.blend --out DIR ...`): files,
exit statuses, chunk merges, a killed worker, jitter checks and bad input."""

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

from addon.io.overlay import class_overlay, class_overlay_display, to_display_uint8

ROOT = Path(__file__).resolve().parents[2]
BATCH = ROOT / "addon" / "batch.py"
ANIMATED = ROOT / "blend_scenes" / "animated_lights.blend"
SMALL = ["--resolution-percent", "25"]


def batch(*args, home, timeout=600):
    return subprocess.run([sys.executable, str(BATCH), *map(str, args)], capture_output=True, text=True,
                          env={"HOME": str(home), "PATH": os.environ.get("PATH", "/usr/bin:/bin")}, timeout=timeout)


@pytest.fixture
def home(tmp_path):
    h = tmp_path / "home"
    h.mkdir()
    return h


def error_lines(run):
    return [l for l in run.stderr.splitlines() if l.strip()]


def test_files_frame_counts_and_exit_zero(tmp_path, home):
    out = tmp_path / "out"
    run = batch(ANIMATED, "--out", out, "--frames", "2-5", "--reference", *SMALL, home=home)
    assert run.returncode == 0, run.stderr
    progress = [l for l in run.stdout.splitlines() if l.startswith("[")]
    assert len(progress) == 4 and progress[0].startswith("[1/4] frame 2:")
    for n in range(2, 6):
        for suffix in (".png", "_classes.png", ".exr"):
            assert (out / f"{n:04d}{suffix}").is_file()
        assert (out / "frames" / f"{n:04d}.json").is_file()
    for name in ("stats.json", "stats.csv", "stats.png", "timings.json", "flicker_worst.png"):
        assert (out / name).is_file(), name
    assert not (out / "pipe_timeline.png").exists()  # the hardware model only with --hardware
    stats = json.loads((out / "stats.json").read_text())
    assert [f["frame"] for f in stats["frames"]] == [2, 3, 4, 5]
    assert stats["settings"]["mode"] == "adaptive_1d" and stats["summary"]["frames"] == 4
    first = stats["frames"][0]
    assert first["flicker_p99"] is not None  # frame 2 pairs with frame 1, rendered for the pair only
    assert not (out / "0001.png").exists()
    assert {"max_error", "mean_error", "psnr_db", "over_threshold", "over_8bit", "flip_mean"} <= first.keys()
    assert "time_ms" not in first
    rows = (out / "stats.csv").read_text().splitlines()
    assert len(rows) == 5 and rows[0].startswith("frame,sampled_fraction")

    # The EXR is linear and holds result, reference, error and sample class; the PNG is its result
    # display-encoded.
    exr = oiio.ImageInput.open(str(out / "0003.exr"))
    names = exr.spec().channelnames
    pixels = exr.read_image("float")
    exr.close()
    assert {"R", "G", "B", "reference.R", "reference.G", "reference.B", "error", "sample_class", "flicker"} <= set(names)
    result = pixels[..., [names.index(c) for c in "RGB"]]
    png = oiio.ImageBuf(str(out / "0003.png")).get_pixels(oiio.UINT8)
    assert np.array_equal(png[..., :3], to_display_uint8(result))
    classes = pixels[..., names.index("sample_class")]
    assert set(np.unique(classes)) <= {0, 1, 2, 3, 4}
    # The overlay PNG (written from a table of display colours) is the SPEC 6 overlay, encoded.
    overlay = oiio.ImageBuf(str(out / "0003_classes.png")).get_pixels(oiio.UINT8)
    expected = to_display_uint8(class_overlay(result, classes.astype(np.uint8)))
    assert len(np.unique(classes)) >= 4 and np.array_equal(overlay, expected)


def test_jitter_tolerance_exceeded_exits_three_and_still_writes_the_report(tmp_path, home):
    out = tmp_path / "out"
    run = batch(ANIMATED, "--out", out, "--frames", "1-3", "--jitter-tolerance", "1e-6", *SMALL, home=home)
    assert run.returncode == 3, run.stderr
    assert "jitter check FAILED" in run.stderr
    stats = json.loads((out / "stats.json").read_text())
    assert stats["jitter"]["passed"] is False and stats["jitter"]["frames_over_tolerance"] == [2, 3]
    # The verdict speaks /255 and gives the largest single-pixel flicker beside the 99th percentile.
    jitter = stats["jitter"]
    assert f"largest p99 {255 * jitter['flicker_p99']['max']:.2f}/255" in run.stderr
    assert f"largest single-pixel flicker {255 * jitter['flicker_max']['max']:.1f}/255" in run.stderr
    assert (out / "flicker_worst.png").is_file()


def test_disjoint_chunks_merge_into_the_stats_of_one_full_run(tmp_path, home):
    full, chunked = tmp_path / "full", tmp_path / "chunked"
    args = ["--jitter-tolerance", "0.5", *SMALL]
    assert batch(ANIMATED, "--out", full, "--frames", "1-6", *args, home=home).returncode == 0
    # Chunks out of order: 4-6 first, whose frame 4 pairs with frame 3 before any chunk has it.
    assert batch(ANIMATED, "--out", chunked, "--frames", "4-6", *args, home=home).returncode == 0
    assert batch(ANIMATED, "--out", chunked, "--frames", "1-3", *args, home=home).returncode == 0
    merged = batch(ANIMATED, "--out", chunked, "--merge-only", "--jitter-tolerance", "0.5", home=home)
    assert merged.returncode == 0, merged.stderr
    assert (full / "stats.json").read_bytes() == (chunked / "stats.json").read_bytes()
    stats = json.loads((full / "stats.json").read_text())
    assert [f["frame"] for f in stats["frames"] if f.get("flicker_p99") is not None] == [2, 3, 4, 5, 6]


def test_a_killed_worker_leaves_no_truncated_result_and_a_rerun_resumes(tmp_path, home):
    out = tmp_path / "out"
    clean = tmp_path / "clean"
    args = ["--frames", "1-12", "--reference", "--resolution-percent", "50"]
    worker = subprocess.Popen([sys.executable, str(BATCH), str(ANIMATED), "--out", str(out), *args],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env={"HOME": str(home), "PATH": os.environ.get("PATH", "/usr/bin:/bin")})
    for line in worker.stdout:  # kill it as soon as it is well into its frames
        if line.startswith("[5/12]"):
            break
    worker.send_signal(signal.SIGKILL)
    worker.wait()
    done = sorted(p.stem for p in (out / "frames").glob("*.json"))
    assert 1 <= len(done) < 12
    assert not (out / "stats.json").exists()  # nothing pretends the run is complete
    for name in done:  # a frame with a record has every file
        for suffix in (".png", "_classes.png", ".exr"):
            assert (out / f"{name}{suffix}").is_file()
    for path in out.iterdir():  # a file under a final name is whole (unfinished ones are hidden)
        if path.is_file() and not path.name.startswith(".") and path.suffix in (".png", ".exr"):
            image = oiio.ImageInput.open(str(path))
            assert image is not None and image.read_image("float") is not None, path
            image.close()
    rerun = batch(ANIMATED, "--out", out, *args, home=home)
    assert rerun.returncode == 0, rerun.stderr
    kept = [l for l in rerun.stdout.splitlines() if "kept" in l]
    assert len(kept) == len(done)
    assert not list(out.glob(".*partial*"))
    assert batch(ANIMATED, "--out", clean, *args, home=home).returncode == 0
    assert (out / "stats.json").read_bytes() == (clean / "stats.json").read_bytes()


MAKE_POPPING_SCENE = r"""
import math, sys
import bpy
bpy.ops.wm.read_factory_settings(use_empty=True)
scene = bpy.context.scene
scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 96, 72, 100
scene.frame_start, scene.frame_end = 1, 8
bpy.ops.mesh.primitive_plane_add(size=8)
bpy.ops.object.mode_set(mode="EDIT"); bpy.ops.mesh.subdivide(number_cuts=7); bpy.ops.object.mode_set(mode="OBJECT")
light = bpy.data.objects.new("Lamp", bpy.data.lights.new("Lamp", "POINT"))
light.data.energy = 40.0
scene.collection.objects.link(light)
for frame in range(1, 9):  # rising away from the plane: the light fades through the attenuation cull
    light.location = (0.0, 0.0, 1.5 + 0.5 * frame)
    light.keyframe_insert("location", frame=frame)
cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
cam.location = (0.0, -7.0, 6.0)
cam.rotation_euler = (math.radians(50), 0.0, 0.0)
scene.collection.objects.link(cam)
scene.camera = cam
bpy.ops.wm.save_as_mainfile(filepath=sys.argv[-1])
"""


@pytest.fixture
def popping_scene(tmp_path, home):
    path = tmp_path / "popping.blend"
    made = subprocess.run([sys.executable, "-c", MAKE_POPPING_SCENE, str(path)], capture_output=True, text=True,
                          env={"HOME": str(home), "PATH": "/usr/bin:/bin"})
    assert made.returncode == 0, made.stderr
    return path


def test_lights_switched_by_culling_are_caught_as_popping(tmp_path, home, popping_scene):
    out = tmp_path / "culled"
    run = batch(popping_scene, "--out", out, "--frames", "all", "--cull-tolerance", "0.1", "--jitter-tolerance",
                "0.01", home=home)
    assert run.returncode == 3, run.stdout + run.stderr
    stats = json.loads((out / "stats.json").read_text())
    assert stats["jitter"]["popping_frames"], "the light crossing its attenuation cull pops"
    assert "POPPING" in run.stdout


def test_a_stable_animation_passes(tmp_path, home, popping_scene):
    out = tmp_path / "stable"
    run = batch(popping_scene, "--out", out, "--frames", "all", "--no-local-lighting", "--jitter-tolerance", "0.01",
                home=home)
    assert run.returncode == 0, run.stdout + run.stderr
    stats = json.loads((out / "stats.json").read_text())
    assert stats["jitter"]["passed"] is True and not stats["jitter"]["popping_frames"]
    assert stats["jitter"]["frames_checked"] == 7


@pytest.mark.parametrize("args,message", [
    (["{missing}", "--out", "{out}"], "no such .blend file"),
    (["{corrupt}", "--out", "{out}"], "cannot open it"),
    (["{scene}", "--out", "{out}", "--colour", "red"], "unrecognized arguments"),
    (["{scene}"], "--out"),
    (["{scene}", "--out", "{out}", "--frames", "3-1"], "runs backwards"),
    (["{scene}", "--out", "{out}", "--frames", "one"], "not a frame number"),
    (["{scene}", "--out", "{out}", "--distance", "0"], "settings.sample_distance"),
    (["{scene}", "--out", "{out}", "--threshold", "-1"], "settings.threshold"),
    (["{scene}", "--out", "{out}", "--mode", "gouraud"], "invalid choice"),
    (["{scene}", "--out", "{out}", "--resolution-percent", "0"], "--resolution-percent"),
    (["{scene}", "--out", "{file}"], "not a folder"),
    (["{nocamera}", "--out", "{out}"], "no camera"),
    (["{scene}", "--out", "{out}", "--merge-only"], "no rendered frames"),
])
def test_bad_input_exits_two_with_one_clear_line(tmp_path, home, args, message):
    corrupt = tmp_path / "corrupt.blend"
    corrupt.write_bytes(b"BLENDER-v300 this is not a blend file")
    a_file = tmp_path / "a_file"
    a_file.write_text("x")
    nocamera = tmp_path / "nocamera.blend"
    if "{nocamera}" in args:
        made = subprocess.run([sys.executable, "-c", "import bpy, sys; bpy.ops.wm.read_factory_settings(use_empty=True);"
                               "bpy.ops.mesh.primitive_cube_add(); bpy.ops.wm.save_as_mainfile(filepath=sys.argv[-1])",
                               str(nocamera)], capture_output=True, env={"HOME": str(home), "PATH": "/usr/bin:/bin"})
        assert made.returncode == 0
    values = {"missing": tmp_path / "missing.blend", "corrupt": corrupt, "scene": ANIMATED, "out": tmp_path / "out",
              "file": a_file, "nocamera": nocamera}
    run = batch(*[a.format(**values) for a in args], home=home)
    assert run.returncode == 2
    lines = error_lines(run)
    assert len(lines) == 1 and lines[0].startswith("batch.py: error:") and message in lines[0], run.stderr
    assert "Traceback" not in run.stdout + run.stderr
    assert not (tmp_path / "out" / "stats.json").exists()


def test_certified_animation_flickers_at_most_twice_the_threshold_on_every_frame(tmp_path, home):
    """SPEC 4.1: each frame is within t (+ lights x cull tolerance) of per-pixel Phong, so the flicker of every
    frame, its maximum and not only its 99th percentile, is at most twice that. The paper rule alone breaks it."""
    for certify in (True, False):
        out = tmp_path / f"certify_{certify}"
        run = batch(ANIMATED, "--out", out, "--frames", "1-8", "--jitter-tolerance", "0.5", "--distance", "16",
                    "--certify" if certify else "--no-certify", *SMALL, home=home)
        assert run.returncode == 0, run.stderr
        stats = json.loads((out / "stats.json").read_text())
        assert stats["settings"]["certify"] is certify
        frames = [f for f in stats["frames"] if f.get("flicker_max") is not None]
        assert [f["frame"] for f in frames] == list(range(2, 9))
        lights = frames[0]["lights"]
        bound = 2 * (0.085 + lights / 512) + 2e-5
        worst = max(f["flicker_max"] for f in frames)
        if certify:
            assert all(f["max_error"] <= bound / 2 for f in stats["frames"])
            assert worst <= bound, worst
        else:
            assert worst > bound, worst


def test_hardware_model_on_request(tmp_path, home):
    out = tmp_path / "out"
    run = batch(ANIMATED, "--out", out, "--frames", "3", "--hardware", *SMALL, home=home)
    assert run.returncode == 0, run.stderr
    record = json.loads((out / "stats.json").read_text())["frames"][0]
    assert record["hardware"]["cycles"] > 0 and record["hardware"]["phong_cycles"] == record["covered_pixels"] * 3
    assert (out / "pipe_timeline.png").is_file()


def test_the_overlay_display_of_a_frame_is_its_overlay_encoded():
    """class_overlay_display (a table lookup a pixel, the batch's overlay PNGs) gives the bytes of the
    SPEC 6 overlay encoded for display, for every class, and for results outside [0, 1]."""
    rng = np.random.default_rng(7)
    image = rng.uniform(-0.2, 1.4, (37, 53, 3)).astype(np.float32)
    classes = rng.integers(0, 5, (37, 53)).astype(np.uint8)
    expected = to_display_uint8(class_overlay(image, classes))
    got = class_overlay_display(image, classes)
    assert got.shape == (37, 53, 4) and got.dtype == np.uint8 and set(np.unique(classes)) == {0, 1, 2, 3, 4}
    assert np.array_equal(got, expected)


def test_the_blends_settings_are_kept_and_a_flag_overrides_only_its_own(tmp_path, home):
    """As `blender -b f.blend -a` does: the batch tool renders with scene.adaptive_shading, and a flag
    changes only its own setting; stats.json says where each came from."""
    tuned = tmp_path / "tuned.blend"
    save = ("import sys, bpy; import addon; addon.register(); "
            "bpy.ops.wm.open_mainfile(filepath=sys.argv[2]); p = bpy.context.scene.adaptive_shading; "
            "p.threshold, p.span, p.sample_distance, p.certify = 0.2, 'surface', 8, False; "
            "bpy.ops.wm.save_as_mainfile(filepath=sys.argv[3])")
    made = subprocess.run([sys.executable, "-c", save, str(ROOT), str(ANIMATED), str(tuned)], capture_output=True,
                          text=True, env={"HOME": str(home), "PATH": os.environ.get("PATH", "/usr/bin:/bin")})
    assert made.returncode == 0, made.stderr
    run = batch(tuned, "--out", tmp_path / "file", "--frames", "1", *SMALL, home=home)
    assert run.returncode == 0, run.stderr
    stats = json.loads((tmp_path / "file" / "stats.json").read_text())
    settings, sources = stats["settings"], stats["settings_source"]
    assert (np.float32(settings["threshold"]), settings["span"], settings["sample_distance"], settings["certify"]) == \
        (np.float32(0.2), "surface", 8, False)  # a FloatProperty holds float32
    assert set(sources.values()) == {"file"} and "threshold" in sources
    assert stats["frames"][0]["threshold"] == np.float32(0.2)  # the core rendered with it

    run = batch(tuned, "--out", tmp_path / "flag", "--frames", "1", "--threshold", "0.05", *SMALL, home=home)
    assert run.returncode == 0, run.stderr
    assert "but threshold from flags" in run.stdout
    stats = json.loads((tmp_path / "flag" / "stats.json").read_text())
    assert stats["settings"]["threshold"] == 0.05 and stats["settings_source"]["threshold"] == "flag"
    assert (stats["settings"]["span"], stats["settings"]["sample_distance"], stats["settings"]["certify"]) == \
        ("surface", 8, False)
    assert {k for k, v in stats["settings_source"].items() if v == "flag"} == {"threshold"}
    # --print-settings says the same without rendering (slurm.py asks it before submitting).
    asked = batch(tuned, "--out", tmp_path / "asked", "--print-settings", "--no-certify", "--span", "triangle",
                  home=home)
    line = next(l for l in asked.stdout.splitlines() if l.startswith("batch.py settings: "))
    printed = json.loads(line[len("batch.py settings: "):])
    assert printed["settings"]["span"] == "triangle" and printed["settings"]["threshold"] == np.float32(0.2)
    assert printed["settings_source"]["span"] == printed["settings_source"]["certify"] == "flag"
    assert not (tmp_path / "asked").exists()


TEXTURED_SCENE = ROOT / "tests" / "batch" / "textured_scene.py"


def test_approximations_go_to_stderr_once_and_into_stats_json(tmp_path, home):
    scene = tmp_path / "approximated.blend"
    made = subprocess.run([sys.executable, str(TEXTURED_SCENE), str(scene), "--approximated-only"],
                          capture_output=True, text=True, env={"HOME": str(home), "PATH": "/usr/bin:/bin"})
    assert made.returncode == 0, made.stderr
    run = batch(scene, "--out", tmp_path / "out", "--frames", "1-2", home=home)
    assert run.returncode == 0, run.stderr
    said = [l for l in run.stderr.splitlines() if l.startswith("batch.py: approximation")]
    assert len(said) == 2, run.stderr  # once a run, not once a frame
    assert any("Light 'Softbox'" in l and "area light" in l for l in said)
    assert any("Material 'Marble', node 'Noise Texture'" in l for l in said)
    stats = json.loads((tmp_path / "out" / "stats.json").read_text())
    assert sorted((a["subject"], a["name"], a["node"]) for a in stats["approximations"]) == [
        ("light", "Softbox", ""), ("material", "Marble", "Noise Texture")]
    assert all("message" in a and a["message"] for a in stats["approximations"])
