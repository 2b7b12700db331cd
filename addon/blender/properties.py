"""Settings and latest stats stored in the .blend (uses bpy): scene.adaptive_shading,
material.adaptive_shading and light.adaptive_shading."""

from __future__ import annotations

import json

import bpy
import numpy as np
from bpy.props import (BoolProperty, CollectionProperty, EnumProperty, FloatProperty, FloatVectorProperty, IntProperty,
                       PointerProperty, StringProperty)

from ..io import material_mapping, overlay, settings_table
from ..io.image_files import json_safe

# Blender 5 wants a path property to say that it takes "//" (relative to the .blend).
BLEND_RELATIVE = {"PATH_SUPPORTS_BLEND_RELATIVE"} if bpy.app.version >= (5, 0, 0) else set()

class AdaptiveShadingStats(bpy.types.PropertyGroup):
    """The latest frame's figures; `as_dict()` gives every stat, errors included."""

    valid: BoolProperty(default=False, options={"SKIP_SAVE"})
    stale: BoolProperty(name="Out of Date", default=False,
                        description="The scene has changed since these figures and the inspection images were made")
    frame: IntProperty(name="Frame")
    sampled_fraction: FloatProperty(name="Sampled", subtype="FACTOR")
    cost_ratio: FloatProperty(name="Cost Ratio", description="Per-pixel Phong light evaluations per adaptive one")
    covered_pixels: IntProperty(name="Covered Pixels")
    edge_samples: IntProperty(name="Edge")
    regular_samples: IntProperty(name="Regular")
    adaptive_samples: IntProperty(name="Adaptive")
    interpolated_pixels: IntProperty(name="Interpolated")
    light_evaluations: IntProperty(name="Light Evaluations")
    threshold: FloatProperty(name="Threshold Used")
    certify: BoolProperty(name="Certified", description="Whether the frame was rendered with certify on")
    certify_splits: IntProperty(name="Certify Splits",
                                description="Subdivisions made because certification refused what the threshold "
                                            "test passed")
    shadow_rays: IntProperty(name="Shadow Rays", description="Shadow rays traced (SPEC 13)")
    shadow_certify_splits: IntProperty(name="Shadow Splits",
                                       description="Certify splits where a light's shadow was not proven constant: "
                                                   "the samples shadow edges forced")
    has_errors: BoolProperty(default=False)
    max_error: FloatProperty(name="Max Error")
    mean_error: FloatProperty(name="Mean Error")
    psnr_db: FloatProperty(name="PSNR (dB)")
    over_threshold: FloatProperty(name="Over Threshold", subtype="FACTOR")
    over_8bit: FloatProperty(name="Over 1/255", subtype="FACTOR")
    time_total_ms: FloatProperty(name="Total (ms)")
    time_visibility_ms: FloatProperty(name="Visibility (ms)")
    time_lighting_ms: FloatProperty(name="Lighting (ms)")
    time_interpolation_ms: FloatProperty(name="Interpolation (ms)")
    has_hardware: BoolProperty(default=False)
    pipe_cycles: IntProperty(name="Pipe Cycles", description="The frame on one DirectPhong lighting pipe")
    pipe_utilization: FloatProperty(name="Pipe Utilization", subtype="FACTOR")
    fps_at_80mhz: FloatProperty(name="FPS at 80 MHz")
    pipes_for_phong: IntProperty(name="Pipes Phong Needs", description="Per-pixel Phong pipes for the same frame rate")
    json: StringProperty(name="All Stats (JSON)", description="Every stat of the latest frame, as JSON")

    def as_dict(self) -> dict:
        return json.loads(self.json) if self.json else {}

    def store(self, frame_number: int, stats: dict) -> None:
        for key in ("sampled_fraction", "cost_ratio", "covered_pixels", "edge_samples", "regular_samples",
                    "adaptive_samples", "interpolated_pixels", "light_evaluations", "threshold", "certify"):
            setattr(self, key, stats[key])
        self.certify_splits = min(stats["certify_splits"], 2 ** 31 - 1)
        self.shadow_rays = min(stats.get("shadow_rays", 0), 2 ** 31 - 1)
        self.shadow_certify_splits = min(stats.get("shadow_certify_splits", 0), 2 ** 31 - 1)
        self.has_errors = "max_error" in stats
        for key in ("max_error", "mean_error", "over_threshold", "over_8bit"):
            setattr(self, key, stats.get(key, 0.0))
        psnr = stats.get("psnr_db", 0.0)
        self.psnr_db = psnr if psnr != float("inf") else 999.0
        times = stats["time_ms"]
        self.time_total_ms, self.time_visibility_ms = times["total"], times["visibility"]
        self.time_lighting_ms, self.time_interpolation_ms = times["lighting"], times["interpolation"]
        hardware = stats.get("hardware")
        self.has_hardware = bool(hardware)
        if hardware:
            self.pipe_cycles = min(hardware["cycles"], 2 ** 31 - 1)
            self.pipe_utilization = hardware["pipe_utilization"]
            self.fps_at_80mhz = hardware["fps_at_80mhz"]
            self.pipes_for_phong = hardware["pipes_for_phong_at_same_fps"]
        self.frame = frame_number
        self.json = json.dumps(json_safe(stats))
        self.valid = True
        self.stale = False


class AdaptiveShadingFrame(bpy.types.PropertyGroup):
    """One frame of the latest animation run, for the sidebar's table."""

    frame: IntProperty(name="Frame")
    sampled_fraction: FloatProperty(name="Sampled", subtype="FACTOR")
    cost_ratio: FloatProperty(name="Cost Ratio")
    mean_error: FloatProperty(name="Mean Error")
    max_error: FloatProperty(name="Max Error")
    flicker_p99: FloatProperty(name="Flicker p99")
    has_flicker: BoolProperty()
    popping: BoolProperty(name="Popping")


class AdaptiveShadingSettings(bpy.types.PropertyGroup):
    """Named like the core's settings (SPEC 7)."""

    # The render settings (mode ... threads) are made from io/settings_table.py below the class.
    reference: BoolProperty(name="Reference and Error", default=True,
                            description="Also render per-pixel Phong, for the Reference and Error images")
    overlay_edge: BoolProperty(name="Edge", default=True, update=lambda self, context: self.overlay_changed(),
                               description="Colour the edge samples in the Samples image")
    overlay_regular: BoolProperty(name="Regular", default=True, update=lambda self, context: self.overlay_changed(),
                                  description="Colour the regular samples in the Samples image")
    overlay_adaptive: BoolProperty(name="Adaptive", default=True, update=lambda self, context: self.overlay_changed(),
                                   description="Colour the adaptive samples in the Samples image")
    overlay_interpolated: BoolProperty(name="Interpolated", default=True,
                                       update=lambda self, context: self.overlay_changed(),
                                       description="Darken the interpolated pixels in the Samples image")
    auto_refresh: BoolProperty(name="Auto Refresh", default=False,
                               description="Render the inspection images again whenever the scene changes "
                                           "(once the changes pause for 0.3 s)")
    image_editor_shows: EnumProperty(name="Shows", default="SAMPLES",
                                     items=[("RESULT", "Result", "Adaptive Shading Result"),
                                            ("SAMPLES", "Samples", "Adaptive Shading Samples: the overlay"),
                                            ("REFERENCE", "Reference", "Adaptive Shading Reference: per-pixel Phong"),
                                            ("ERROR", "Error", "Adaptive Shading Error: the heat map")],
                                     update=lambda self, context: self.show_chosen_image(context),
                                     description="Which inspection image the unpinned Image Editors show")
    viewport_shows: EnumProperty(name="Viewport Shows", default="RESULT",
                                 items=[("RESULT", "Result", "The adaptive frame"),
                                        ("SAMPLES", "Samples", "The sample-class overlay over the result"),
                                        ("ERROR", "Error", "The error against per-pixel Phong, full scale at the "
                                                           "threshold"),
                                        ("REFERENCE", "Reference", "Per-pixel Phong")],
                                 update=lambda self, context: self.display_changed(),
                                 description="What the Rendered viewport draws")
    overlay_opacity: FloatProperty(name="Overlay Opacity", default=1.0, min=0.0, max=1.0, subtype="FACTOR",
                                   update=lambda self, context: self.overlay_changed(),
                                   description="How strongly the sample classes cover the result in the Samples image")
    stats: PointerProperty(type=AdaptiveShadingStats)
    animation_output: StringProperty(name="Animation Output", subtype="DIR_PATH", default="//adaptive_shading/",
                                     options=BLEND_RELATIVE,
                                     description="Folder for render_animation and jitter_check: frames, stats.json, "
                                                 "stats.csv and stats.png (as the batch tool writes them)")
    jitter_tolerance: FloatProperty(name="Jitter Tolerance", default=2.0 / 255.0, min=0.0, max=1.0, precision=4,
                                    description="The jitter check fails where a frame's 99th-percentile flicker "
                                                "exceeds this (0..1)")
    # The same tolerance in display levels (/255), as every verdict and table speaks.
    jitter_tolerance_levels: FloatProperty(
        name="Jitter Tolerance (/255)", min=0.0, max=255.0, precision=2,
        get=lambda self: self.jitter_tolerance * 255.0,
        set=lambda self, value: setattr(self, "jitter_tolerance", value / 255.0),
        description="The jitter check fails where a frame's 99th-percentile flicker exceeds this many levels of 255")
    frames: CollectionProperty(type=AdaptiveShadingFrame)
    # Choosing a row of the per-frame table moves the timeline to that frame.
    frames_index: IntProperty(update=lambda self, context: self.jump_to_row())
    jitter_verdict: StringProperty(name="Jitter Verdict", description="The latest jitter check's outcome")
    jitter_passed: BoolProperty(name="Jitter Check Passed")

    # The Image Editor's legend: swatches of the overlay's class colours (SPEC 6) and of the error map
    # at 0, half the threshold and the threshold (its full scale). Their setters ignore an edit:
    # a property without one would be drawn greyed out, in colours the images do not have.
    legend_edge: FloatVectorProperty(name="Edge", subtype="COLOR", size=3, get=lambda self: self.legend('edge'),
                                     set=lambda self, value: None, description="Edge samples in the Samples image")
    legend_regular: FloatVectorProperty(name="Regular", subtype="COLOR", size=3,
                                        get=lambda self: self.legend('regular'), set=lambda self, value: None,
                                        description="Regular samples in the Samples image")
    legend_adaptive: FloatVectorProperty(name="Adaptive", subtype="COLOR", size=3,
                                         get=lambda self: self.legend('adaptive'), set=lambda self, value: None,
                                         description="Adaptive samples in the Samples image")
    legend_interpolated: FloatVectorProperty(name="Interpolated", subtype="COLOR", size=3,
                                             get=lambda self: self.legend('interpolated'),
                                             set=lambda self, value: None,
                                             description="Interpolated pixels: the result darkened to this "
                                                         "(white shown)")
    error_scale_zero: FloatVectorProperty(name="0", subtype="COLOR", size=3, get=lambda self: self.error_swatch(0.0),
                                          set=lambda self, value: None, description="The Error image at no error")
    error_scale_half: FloatVectorProperty(name="Half", subtype="COLOR", size=3, get=lambda self: self.error_swatch(0.5),
                                          set=lambda self, value: None,
                                          description="The Error image at half the threshold")
    error_scale_full: FloatVectorProperty(name="Threshold", subtype="COLOR", size=3,
                                          get=lambda self: self.error_swatch(1.0), set=lambda self, value: None,
                                          description="The Error image at the threshold and above")

    # Getters name the class by string: Blender evaluates these annotations without this module's
    # names, and an array getter that raises takes Blender down.
    def legend(self, class_name: str) -> tuple:
        """A class's overlay colour (interpolated pixels: white darkened as the overlay darkens the result)."""
        code = {name: code for code, name in overlay.CLASS_NAMES.items()}[class_name]
        if code == overlay.INTERPOLATED:
            return (overlay.INTERPOLATED_BRIGHTNESS,) * 3
        return tuple(overlay.CLASS_COLOURS[code])

    def error_swatch(self, fraction: float) -> tuple:
        """The error map's colour at this fraction of its full scale (the threshold)."""
        return tuple(float(c) for c in overlay.error_heatmap(np.array([[fraction]]), 1.0)[0, 0])

    def show_chosen_image(self, context) -> None:
        """Flips the unpinned Image Editors to the chosen inspection image, if it has been rendered."""
        from . import images

        self.display_changed()
        name = {"RESULT": images.RESULT, "SAMPLES": images.SAMPLES, "REFERENCE": images.REFERENCE,
                "ERROR": images.ERROR}[self.image_editor_shows]
        if name in bpy.data.images:
            images.show_in_image_editors(context, bpy.data.images[name])

    def shown_classes(self) -> tuple:
        """The class codes the Samples overlay colours (the others show the result)."""
        return tuple(code for code, name in ((1, "edge"), (2, "regular"), (3, "adaptive"), (4, "interpolated"))
                     if getattr(self, f"overlay_{name}"))

    def display_changed(self) -> None:
        """Says that only a display option changed, so the frame stays up to date."""
        from . import images

        images.display_changed_scenes.add(self.id_data.name)

    def overlay_changed(self) -> None:
        """The Samples image blended again at once, from the last frame rendered (no new render)."""
        from . import images

        self.display_changed()
        images.reblend_samples(self.id_data.name, self.overlay_opacity, self.shown_classes())

    def jump_to_row(self) -> None:
        """The timeline to the frame of the chosen table row (of the scene that owns these settings).
        A method, since Blender evaluates the annotations without this module's names."""
        if 0 <= self.frames_index < len(self.frames):
            frame = self.frames[self.frames_index].frame
            if self.id_data.frame_current != frame:
                self.id_data.frame_set(frame)

    def core_settings(self) -> dict:
        """The settings dict of SPEC 7."""
        return settings_table.core_settings({s.name: getattr(self, s.name) for s in settings_table.SETTINGS})


def setting_property(setting: settings_table.Setting):
    """The bpy property of one row of the settings table."""
    common = {"name": setting.label, "description": setting.help, "default": setting.default}
    if setting.kind == "enum":
        return EnumProperty(items=list(setting.items), **common)
    if setting.kind == "bool":
        return BoolProperty(**common)
    limits = {key: value for key, value in (("min", setting.minimum), ("max", setting.maximum),
                                            ("precision", setting.precision), ("step", setting.step))
              if value is not None}
    if setting.kind == "int":
        return IntProperty(**common, **limits)
    return FloatProperty(**common, **limits)


AdaptiveShadingSettings.__annotations__.update({s.name: setting_property(s) for s in settings_table.SETTINGS})


class AdaptiveShadingMaterial(bpy.types.PropertyGroup):
    use_override: BoolProperty(name="Override", default=False,
                               description="Use these OpenGL terms instead of the ones mapped from the Principled BSDF")
    ambient: FloatVectorProperty(name="Ambient", subtype="COLOR", size=3, min=0.0, default=(0.2, 0.2, 0.2))
    diffuse: FloatVectorProperty(name="Diffuse", subtype="COLOR", size=3, min=0.0, default=(0.8, 0.8, 0.8))
    specular: FloatVectorProperty(name="Specular", subtype="COLOR", size=3, min=0.0, default=(0.5, 0.5, 0.5))
    emission: FloatVectorProperty(name="Emission", subtype="COLOR", size=3, min=0.0, default=(0.0, 0.0, 0.0))
    shininess: FloatProperty(name="Shininess", default=32.0, min=0.0, max=10000.0)


class AdaptiveShadingLight(bpy.types.PropertyGroup):
    attenuation: FloatVectorProperty(name="Attenuation", size=3, min=0.0, default=material_mapping.DEFAULT_ATTENUATION,
                                     description="k0, k1, k2: intensity falls as 1 / (k0 + k1 d + k2 d^2)")


CLASSES = (AdaptiveShadingStats, AdaptiveShadingFrame, AdaptiveShadingSettings, AdaptiveShadingMaterial, AdaptiveShadingLight)


def register():
    for cls in CLASSES:
        bpy.utils.register_class(cls)
    bpy.types.Scene.adaptive_shading = PointerProperty(type=AdaptiveShadingSettings)
    bpy.types.Material.adaptive_shading = PointerProperty(type=AdaptiveShadingMaterial)
    bpy.types.Light.adaptive_shading = PointerProperty(type=AdaptiveShadingLight)


def unregister():
    del bpy.types.Light.adaptive_shading
    del bpy.types.Material.adaptive_shading
    del bpy.types.Scene.adaptive_shading
    for cls in reversed(CLASSES):
        bpy.utils.unregister_class(cls)
