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
