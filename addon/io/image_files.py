"""Image and stats files, written atomically through OpenImageIO (no bpy).

Every file is written to a temporary name beside its target and renamed into place, so a
killed process never leaves a truncated file under the final name.
"""

from __future__ import annotations

import json
import math
import os
import socket
from pathlib import Path

import numpy as np

from .overlay import class_overlay_display, to_display_uint8


PARTIAL = ".partial"


def _writer_tag() -> str:
    return f"{socket.gethostname()}-{os.getpid()}"


def temporary_beside(path: Path) -> Path:
    """A hidden name beside `path` for writing it before the rename; it names the host and process,
    so that farm workers sharing a folder never touch each other's. Keeps the extension (OpenImageIO
    picks the format from it)."""
    path = Path(path)
    return path.with_name(f".{path.stem}.{_writer_tag()}{PARTIAL}{path.suffix}")


def remove_stale_partials(folder) -> int:
    """Deletes the unfinished files that processes of this host which are no longer running left in
    `folder` (a killed worker's), and returns how many."""
    folder = Path(folder)
    host = socket.gethostname()
    removed = 0
    for path in folder.glob(f".*.{host}-*{PARTIAL}*") if folder.is_dir() else []:
        try:
            pid = int(path.name.split(f".{host}-", 1)[1].split(PARTIAL, 1)[0])
        except (IndexError, ValueError):
            continue
        if pid == os.getpid() or _running(pid):
            continue
        path.unlink(missing_ok=True)
        removed += 1
    return removed


def _running(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


# PNG row filters (libpng's bits, as OpenImageIO's "png:filter" takes them). libpng's default tries
# all five on every row; one fixed filter writes a 720p frame in a third to a half of the time: "sub"
# suits rendered images (smooth gradients; smaller files than the default, too), "none" flat colours.
PNG_FILTER_NONE, PNG_FILTER_SUB = 8, 16


def _write_pixels(path: Path, pixels: np.ndarray, pixel_type: str, channel_names=None,
                  png_filter: int = PNG_FILTER_SUB) -> None:
    import OpenImageIO as oiio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    pixels = np.ascontiguousarray(pixels)
    height, width = pixels.shape[:2]
    channels = 1 if pixels.ndim == 2 else pixels.shape[2]
    spec = oiio.ImageSpec(width, height, channels, pixel_type)
    if channel_names:
        spec.channelnames = tuple(channel_names)
    if path.suffix.lower() == ".png":
        spec.attribute("png:compressionLevel", 3)  # a third of the default's time, 1.5x its size
        spec.attribute("png:filter", png_filter)
    temporary = temporary_beside(path)
    out = oiio.ImageOutput.create(str(temporary))
    if out is None:
        raise OSError(f"OpenImageIO cannot write {path.suffix} files: {oiio.geterror()}")
    try:
        if not out.open(str(temporary), spec) or not out.write_image(pixels):
            raise OSError(f"cannot write {path}: {out.geterror()}")
    finally:
        out.close()
    os.replace(temporary, path)


def write_display_png(path, linear_rgb_or_rgba: np.ndarray) -> None:
    """An 8-bit PNG, sRGB-encoded as Blender's Standard view shows the linear image."""
    _write_pixels(Path(path), to_display_uint8(linear_rgb_or_rgba), "uint8")


def write_overlay_png(path, image: np.ndarray, sample_class: np.ndarray) -> None:
    """The sample-class overlay of SPEC 6 as an 8-bit RGBA PNG (flat colours: no row filter)."""
    _write_pixels(Path(path), class_overlay_display(image, sample_class), "uint8", png_filter=PNG_FILTER_NONE)


def write_linear_exr(path, channels: dict) -> None:
    """One multi-channel float EXR: ``channels`` maps names (e.g. "R", "reference.R") to (H, W) arrays."""
    names = list(channels)
    stacked = np.stack([np.asarray(channels[n], dtype=np.float32) for n in names], axis=-1)
    _write_pixels(Path(path), stacked, "float", names)


def json_safe(value):
    """JSON has no inf or NaN (a PSNR of an exact frame is inf): they become null. numpy scalars
    and arrays become plain numbers and lists."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value


def write_json(path, data) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = temporary_beside(path)
    temporary.write_text(json.dumps(json_safe(data), indent=2, allow_nan=False) + "\n")
    os.replace(temporary, path)


def read_exr_channels(path) -> dict:
    """{channel name: (H, W) float32} of a one-part EXR (as write_linear_exr writes them)."""
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(str(path))
    if inp is None:
        raise OSError(f"cannot read {path}: {oiio.geterror()}")
    try:
        spec = inp.spec()
        pixels = inp.read_image("float")
        if pixels is None:
            raise OSError(f"cannot read {path}: {inp.geterror()}")
        pixels = np.asarray(pixels, dtype=np.float32).reshape(spec.height, spec.width, spec.nchannels)
        return {name: pixels[..., i] for i, name in enumerate(spec.channelnames)}
    finally:
        inp.close()
