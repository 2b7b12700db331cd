"""The real `blender -b` path, with Debian's Blender 3.4 (its scenes built inside it: it cannot open
files saved by 5.x). build.py's setup installs it with apt.

Debian's Blender takes its Python home from the first python3 on PATH, so a pyenv or virtual
environment there would hand it a foreign standard library: these runs get the system PATH."""

import json
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BLENDER = shutil.which("blender")
SYSTEM_PATH = "/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin"
REGISTER = "import addon; addon.register()"
# Debian's Blender finds the checkout's packages (addon, blend_scenes) on PYTHONPATH, which it reads
# only with --python-use-system-env.
CHECKOUT_ENV = {"PATH": SYSTEM_PATH, "PYTHONPATH": str(ROOT)}


def blender(*args, home, timeout=600):
    assert BLENDER, "Debian's blender is not installed: `python3 build.py setup` installs it with apt"
    return subprocess.run([BLENDER, "-b", "--python-use-system-env", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env={"HOME": str(home), **CHECKOUT_ENV})


@pytest.fixture(scope="module")
def scene_34(tmp_path_factory):
    folder = tmp_path_factory.mktemp("blender34")
    home = folder / "home"
    home.mkdir()
    made = blender("--python-exit-code", "1", "--python", ROOT / "blend_scenes" / "make_scenes.py", "--", "--out", folder, "animated_lights",
                   home=home)
    assert made.returncode == 0, made.stdout[-2000:] + made.stderr[-2000:]
    return folder / "animated_lights.blend", home


def test_batch_tool_runs_in_blender_34(scene_34, tmp_path):
    scene, home = scene_34
    assert "Blender 3.4" in blender("--version", home=home).stdout
    out = tmp_path / "out"
    run = blender(scene, "--python", ROOT / "addon" / "batch.py", "--", "--out", out, "--frames", "1-3",
                  "--jitter-tolerance", "0.5", "--resolution-percent", "25", home=home)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert len([l for l in run.stdout.splitlines() if l.startswith("[")]) == 3
    stats = json.loads((out / "stats.json").read_text())
    assert [f["frame"] for f in stats["frames"]] == [1, 2, 3] and stats["jitter"]["passed"] is True
    for n in (1, 2, 3):
        assert (out / f"{n:04d}.png").is_file() and (out / f"{n:04d}.exr").is_file()


def test_exit_statuses_in_blender_34(scene_34, tmp_path):
    scene, home = scene_34
    failed = blender(scene, "--python", ROOT / "addon" / "batch.py", "--", "--out", tmp_path / "a", "--frames", "1-2",
                     "--jitter-tolerance", "1e-7", "--resolution-percent", "25", home=home)
    assert failed.returncode == 3 and (tmp_path / "a" / "stats.json").is_file()
    bad = blender(scene, "--python", ROOT / "addon" / "batch.py", "--", "--out", tmp_path / "b", "--distance", "-1",
                  home=home)
    assert bad.returncode == 2
    ours = [l for l in bad.stderr.splitlines() if l.startswith("batch.py")]
    assert len(ours) == 1 and "settings.sample_distance" in ours[0]


def test_engine_renders_an_animation_through_blenders_own_output(scene_34, tmp_path):
    scene, home = scene_34
    run = blender(scene, "--python-expr", REGISTER, "-E", "ADAPTIVE_SAMPLE_SHADING", "-o", tmp_path / "frame_####",
                  "-F", "PNG", "-s", "1", "-e", "2", "-a", home=home)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert sorted(p.name for p in tmp_path.glob("frame_*.png")) == ["frame_0001.png", "frame_0002.png"]


def flamenco_tasks(settings):
    """The tasks Flamenco would compile from addon/farm/adaptive_shading_batch.js (run in Node.js)."""
    node = shutil.which("node")
    assert node, "Node.js runs the Flamenco job type's compiler"
    compiled = subprocess.run([node, str(Path(__file__).parent / "flamenco_harness.js"),
                               str(ROOT / "addon" / "farm" / "adaptive_shading_batch.js"), json.dumps(settings)],
                              capture_output=True, text=True, check=True)
    return json.loads(compiled.stdout)


def command_line(command):
    p = command["parameters"]
    exe = [BLENDER if p["exe"] == "{blender}" else p["exe"]]
    if command["type"] == "blender-render":
        return exe + p["exeArgs"].split() + p["argsBefore"] + [p["blendfile"]] + p["args"]
    assert command["type"] == "exec"
    return exe + p["args"]


def test_flamenco_job_type_chunks_merge_into_one_full_run(scene_34, tmp_path):
    """The job renders with the .blend's settings (it passes only those it overrides) in Blender run
    with -t 1, as slurm.py does; its chunks, run in any order, merge into the bytes of a direct run."""
    scene, home = scene_34
    settings = {"blender_cmd": "{blender}", "blendfile": str(scene), "frames": "1-6", "chunk_size": 2,
                "batch_script": str(ROOT / "addon" / "batch.py"), "output_dir": str(tmp_path / "farm"),
                "mode": "file", "sample_distance": 0, "threshold": -1.0, "span": "file",
                "reference": True, "resolution_percent": 25, "jitter_tolerance": 0.5}
    tasks = flamenco_tasks(settings)
    chunks, merge = tasks[:-1], tasks[-1]
    assert len(chunks) == 3 and merge["dependencies"] == [t["name"] for t in chunks]
    for task in chunks:
        line = command_line(task["commands"][0])
        assert line[1:4] == ["-t", "1", "-b"]
        assert not {"--mode", "--distance", "--threshold", "--span"} & set(line)  # the .blend's own
    for task in reversed(chunks):  # workers finish in any order
        run = subprocess.run(command_line(task["commands"][0]), capture_output=True, text=True,
                             env={"HOME": str(home), "PATH": SYSTEM_PATH}, timeout=600)
        assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    merged = subprocess.run(command_line(merge["commands"][0]), capture_output=True, text=True,
                            env={"HOME": str(home), "PATH": SYSTEM_PATH}, timeout=600)
    assert merged.returncode == 0, merged.stdout[-2000:] + merged.stderr[-2000:]
    direct = blender(scene, "--python", ROOT / "addon" / "batch.py", "--", "--out", tmp_path / "direct", "--frames",
                     "1-6", "--jitter-tolerance", "0.5", "--resolution-percent", "25", home=home)
    assert direct.returncode == 0
    farm_stats = (tmp_path / "farm" / "stats.json").read_bytes()
    assert farm_stats == (tmp_path / "direct" / "stats.json").read_bytes()
    assert set(json.loads(farm_stats)["settings_source"].values()) == {"file"}
    # A job setting overrides only its own: the chunk passes --threshold and nothing else.
    overridden = flamenco_tasks(dict(settings, threshold=0.2))[0]["commands"][0]["parameters"]["args"]
    assert overridden[overridden.index("--threshold") + 1] == "0.2"
    assert not {"--mode", "--distance", "--span"} & set(overridden)


def test_f12_at_1280x720_in_blender_34_costs_little_beyond_the_cores_frames(tmp_path):
    """As tests/blender/test_render.py checks for bpy 5.0.1 and 5.3: Blender 3.4's passes take the
    pixels through the buffer protocol too (its foreach_set counts only rect's outer dimension)."""
    run = blender("--factory-startup", "--python-exit-code", "1", "--python", Path(__file__).parent / "f12_timing.py",
                  "--", ROOT, home=tmp_path)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    timing = json.loads(next(l for l in run.stdout.splitlines() if l.startswith("F12_TIMING "))[len("F12_TIMING "):])
    assert timing["version"][:2] == [3, 4]
    ratios = []
    for render in timing["renders"]:
        stats = render["stats"]
        core_s = (stats["time_ms"]["total"] + stats["reference_time_ms"]) / 1000
        ratios.append(render["wall_s"] / (2 * core_s + 0.3))
        assert set(stats["render_wall_ms"]) == {"export", "core", "reference", "passes", "total"}
    assert min(ratios[1:]) <= 1.0, timing


def test_every_shipped_scene_opens_in_blender_34(tmp_path):
    """The README's `blender -b blend_scenes/NAME.blend ...` commands work on a fresh clone."""
    shipped = sorted((ROOT / "blend_scenes").glob("*.blend"))
    assert len(shipped) == 8
    check = ("import bpy, sys; s = bpy.context.scene; "
             "print('OPENED', bpy.data.filepath, s.render.engine, len(s.objects), s.camera is not None)")
    for path in shipped:
        run = blender(path, "--python-exit-code", "1", "--python-expr", check, home=tmp_path, timeout=120)
        opened = [l.split() for l in run.stdout.splitlines() if l.startswith("OPENED ")]
        assert run.returncode == 0 and opened, path.name + run.stdout[-1000:] + run.stderr[-1000:]
        _, filepath, engine, objects, has_camera = opened[0]
        assert filepath == str(path) and int(objects) > 1 and has_camera == "True", path.name


@pytest.fixture(scope="module")
def textured_34(tmp_path_factory):
    folder = tmp_path_factory.mktemp("textured34")
    home = folder / "home"
    home.mkdir()
    made = blender("--factory-startup", "--python-exit-code", "1", "--python", ROOT / "tests" / "batch" /
                   "textured_scene.py", "--", folder / "textured.blend", "--unlit", home=home)
    assert made.returncode == 0, made.stdout[-2000:] + made.stderr[-2000:]
    return folder / "textured.blend", home


def linear_rgb(path):
    import OpenImageIO as oiio

    image = oiio.ImageBuf(str(path))
    names = list(image.spec().channelnames)
    return image.get_pixels(oiio.FLOAT)[..., [names.index(c) for c in "RGB"]]


def test_textures_survive_the_batch_tool_and_render_animation_in_blender_34(textured_34, tmp_path):
    from tests.batch.textured_scene import expected_picture

    scene, home = textured_34
    inside, expected = expected_picture()
    run = blender(scene, "--python", ROOT / "addon" / "batch.py", "--", "--out", tmp_path / "batch", "--frames", "1-2",
                  home=home)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert any("Material 'Marble', node 'Noise Texture'" in l for l in run.stderr.splitlines())
    for n in (1, 2):
        assert abs(linear_rgb(tmp_path / "batch" / f"{n:04d}.exr")[inside] - expected).max() <= 2e-3
    animation = blender(scene, "--python-expr", REGISTER, "-E", "ADAPTIVE_SAMPLE_SHADING", "-o",
                        tmp_path / "frame_####", "-F", "OPEN_EXR", "-a", home=home)
    assert animation.returncode == 0, animation.stdout[-3000:] + animation.stderr[-3000:]
    frames = sorted(tmp_path.glob("frame_*.exr"))
    assert len(frames) == 2
    for frame in frames:  # half floats: within 2e-3 of values at most 1
        assert abs(linear_rgb(frame)[inside] - expected).max() <= 2e-3
