"""The four Image Editor images of SPEC 11 (uses bpy).

They are 8-bit sRGB images holding exactly the display-encoded pixels the batch tool writes to
its PNGs, so the Image Editor (which shows non-render images through the display transform
only, not the scene's view transform) shows the same picture as the PNG, whatever the scene's
view transform is.
"""

from __future__ import annotations

import bpy
import numpy as np

from ..io.frame import Frame
from ..io.overlay import blend_over, class_overlay, error_heatmap, to_display_uint8

RESULT = "Adaptive Shading Result"
SAMPLES = "Adaptive Shading Samples"
REFERENCE = "Adaptive Shading Reference"
ERROR = "Adaptive Shading Error"


def display_rgba(frame: Frame, which: str, overlay_opacity: float = 1.0, shown_classes=None) -> np.ndarray:
    """The 8-bit RGBA pixels (row 0 at the top) of one of the four images."""
    image = frame.result["image"]
    opaque = np.ones(image.shape[:2], bool)
    if which == RESULT:
        return to_display_uint8(_with_alpha(image, opaque))
    if which == SAMPLES:
        overlay = class_overlay(image, frame.result["sample_class"], shown_classes)
        shown = blend_over(image, overlay, overlay_opacity)
        return to_display_uint8(_with_alpha(shown, frame.result["triangle_id"] >= 0))
    if which == REFERENCE:
        return to_display_uint8(_with_alpha(frame.reference["image"], opaque))
    if which == ERROR:
        heat = error_heatmap(frame.error_map, float(frame.result["stats"]["threshold"]) or 1.0 / 255.0)
        return to_display_uint8(_with_alpha(heat, opaque))
    raise ValueError(f"unknown image {which!r}")


def _with_alpha(rgb: np.ndarray, opaque: np.ndarray) -> np.ndarray:
    return np.concatenate([rgb, opaque[..., None].astype(np.float32)], axis=-1)


def put_image(name: str, rgba8: np.ndarray) -> bpy.types.Image:
    """Creates or updates an 8-bit sRGB image with these pixels."""
    height, width = rgba8.shape[:2]
    image = bpy.data.images.get(name)
    if image is not None and (tuple(image.size) != (width, height) or image.is_float):
        bpy.data.images.remove(image)
        image = None
    if image is None:
        image = bpy.data.images.new(name, width, height, alpha=True, float_buffer=False)
    image.colorspace_settings.name = "sRGB"
    image.alpha_mode = "STRAIGHT"
    if hasattr(image, "use_view_as_render"):
        image.use_view_as_render = False
    # Blender's rows run bottom-up; an 8-bit image takes byte / 255 exactly.
    image.pixels.foreach_set((np.flipud(rgba8).astype(np.float32) / 255.0).ravel())
    image.update()
    # Kept through save and reopen: a fake user, and the pixels packed into the .blend.
    image.use_fake_user = True
    image.pack()
    return image


# Scenes whose display options (class toggles, opacity, which image shows) changed since the last
# depsgraph update: that update changes no frame, so it does not mark the figures out of date.
display_changed_scenes: set = set()


# The last frame shown per scene, so that the Samples image can be blended again when the Overlay
# Opacity changes, without rendering (the add-on's session state; the core keeps none).
_last_frames: dict = {}


def update_images(frame: Frame, overlay_opacity: float, scene_name: str = "", shown_classes=None) -> list:
    _last_frames[scene_name] = frame
    names = [RESULT, SAMPLES] + ([REFERENCE, ERROR] if frame.reference is not None else [])
    return [put_image(name, display_rgba(frame, name, overlay_opacity, shown_classes)) for name in names]


def reblend_samples(scene_name: str, overlay_opacity: float, shown_classes=None) -> bool:
    """The Samples image again at this opacity, from the scene's last frame; False if there is none
    (or its image was removed)."""
    frame = _last_frames.get(scene_name)
    if frame is None or SAMPLES not in bpy.data.images:
        return False
    put_image(SAMPLES, display_rgba(frame, SAMPLES, overlay_opacity, shown_classes))
    return True


def show_in_image_editors(context, image, keep_inspection: bool = False) -> None:
    """Shows the image in every Image Editor of the window that is not pinned to another image; with
    keep_inspection, not in those already showing one of the four inspection images either (the
    artist's choice stands across renders)."""
    screen = getattr(context, "screen", None)
    if screen is None:
        return
    ours = {RESULT, SAMPLES, REFERENCE, ERROR}
    for area in screen.areas:
        if area.type == "IMAGE_EDITOR":
            space = area.spaces.active
            chosen = keep_inspection and space.image is not None and space.image.name in ours
            if not space.use_image_pin and not chosen:
                space.image = image
            area.tag_redraw()
