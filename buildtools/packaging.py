"""The Blender extension's zip: the add-on and the core's wheels, built and validated by Blender's
own blender_ext.py."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from .common import ROOT, SetupError, log, run
from .environment import PRIMARY, RUNTIMES

MANIFEST = ROOT / "addon" / "blender_manifest.toml"


def project_version() -> str:
    """The one version (VERSION); the manifest and bl_info repeat it as literals Blender reads."""
    return (ROOT / "VERSION").read_text().strip()


def blender_ext() -> list:
    """Blender's own extension tool (`blender --command extension`), as the primary runtime's bpy ships it."""
    found = sorted(PRIMARY.site_packages.glob("bpy/*/scripts/addons_core/bl_pkg/cli/blender_ext.py"))
    if not found:
        raise SetupError(f"bpy in {PRIMARY.name} has no blender_ext.py: `python3 build.py setup` installs bpy")
    return [str(PRIMARY.python), str(found[-1])]


def manifest_wheels() -> list:
    """The wheel names the manifest lists (one per line, as the manifest writes them)."""
    return [line.strip().strip('",').rsplit("/", 1)[-1] for line in MANIFEST.read_text().splitlines()
            if line.strip().startswith('"./wheels/')]


def stage_wheels() -> None:
    """The core's wheels into addon/wheels, where the manifest says they are."""
    wheels = [rt.wheel() for rt in RUNTIMES]
    listed = manifest_wheels()
    if sorted(w.name for w in wheels) != sorted(listed):
        raise SetupError(f"addon/blender_manifest.toml lists the wheels {listed}, but the build made "
                         f"{[w.name for w in wheels]}: update the manifest's version or wheels")
    staged = ROOT / "addon" / "wheels"
    shutil.rmtree(staged, ignore_errors=True)
    staged.mkdir()
    for wheel in wheels:
        shutil.copy2(wheel, staged / wheel.name)


def package() -> Path:
    """dist/adaptive_sample_shading-<version>.zip, built and validated by Blender's blender_ext.py from addon/
    (its manifest says what ships) with the core's wheels copied into addon/wheels."""
    stage_wheels()
    out = ROOT / "dist" / f"adaptive_sample_shading-{project_version()}.zip"
    out.parent.mkdir(exist_ok=True)
    partial = out.with_name(out.stem + ".partial.zip")
    partial.unlink(missing_ok=True)
    run([*blender_ext(), "build", "--source-dir", ROOT / "addon", "--output-filepath", partial], quiet=True)
    run([*blender_ext(), "validate", partial], quiet=True)
    os.replace(partial, out)
    log(f"wrote {out.relative_to(ROOT)} (blender_ext.py build, validated)")
    return out
