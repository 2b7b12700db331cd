"""Each build.py command installs the Debian packages it needs and no others (buildtools/environment.py)."""

from buildtools.environment import APT_GROUPS, COMMAND_NEEDS, apt_packages

HEAVY = {"slurm-wlm", "munge", "xvfb", "blender", "nodejs"}


def test_demo_build_and_package_install_only_the_compilers():
    for command in ("demo", "build", "package"):
        assert set(apt_packages(command)) == {"cmake", "g++", "ninja-build"}, command
        assert not HEAVY & set(apt_packages(command))


def test_test_installs_everything_the_tests_use_node_js_included():
    wanted = set(apt_packages("test"))
    assert wanted == {pkg for group in APT_GROUPS.values() for pkg in group}
    assert {"nodejs", "slurm-wlm", "munge", "xvfb", "blender", "xdotool"} <= wanted


def test_every_command_of_build_py_names_its_needs():
    import build

    commands = {"setup", "build", "test", "demo", "package", "bench", "docs", "cluster", "mutants"}
    assert set(COMMAND_NEEDS) == commands
    for command in commands - {"cluster"}:  # parsing each command as build.py does
        build.parse([command])
    build.parse(["cluster", "--stop"])


def test_the_tests_left_to_the_primary_runtime_exist_and_spare_the_build_comparisons_and_bpy():
    from buildtools.environment import PRIMARY, ROOT, RUNTIMES

    assert PRIMARY.primary_only == ()
    for rt in RUNTIMES[1:]:
        assert rt.primary_only, rt.name
        for test in rt.primary_only:
            path, _, name = test.partition("::")
            assert path.startswith("tests/core/") and any(path.startswith(p) for p in rt.test_paths), test
            # The wheels' agreement stays in every runtime; only the g++ build is the primary's.
            assert test != "tests/core/test_builds_agree.py" and (ROOT / path).is_file(), test
            assert path != "tests/core/test_builds_agree.py" or name.startswith("test_the_manylinux_wheel"), test
            assert not name or f"def {name}(" in (ROOT / path).read_text(), test
