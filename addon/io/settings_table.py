"""The render settings of SPEC 7 in one table (plain Python, no bpy): the PropertyGroup
(blender/properties.py), the batch tool's options (batch.py) and the panels' rows (blender/panels.py)
are all made from it, and a test checks its defaults against the core's
(adaptive_shading.default_settings())."""

from __future__ import annotations

from dataclasses import dataclass

_SAME = object()


@dataclass(frozen=True)
class Setting:
    name: str              # the core's key, the PropertyGroup's attribute
    kind: str              # "enum", "int", "float" or "bool"
    default: object        # the add-on's default, as the property holds it
    label: str             # short, so it fits the default Properties and sidebar widths
    help: str              # the tooltip and the --help text
    flag: str              # the batch tool's option, without "--" (bools also get "--no-" + flag)
    minimum: float | None = None
    maximum: float | None = None
    items: tuple = ()      # enum: (id, label, help)
    precision: int | None = None
    step: float | None = None
    unset: object = _SAME  # the property's value that stands for the core's None, if it has one
    core_default: object = _SAME  # the core's default, where the add-on's differs
    why: str = ""          # ... and why

    def to_core(self, value):
        """The property's (or flag's) value as the core's settings dict takes it."""
        return None if self.unset is not _SAME and value == self.unset else value

    def from_core(self, value):
        """The core's value as the property holds it."""
        return self.unset if value is None and self.unset is not _SAME else value

    @property
    def core_default_value(self):
        """What the core uses when the key is left out, as the property would hold it."""
        return self.default if self.core_default is _SAME else self.core_default

    @property
    def choices(self) -> list:
        return [item[0] for item in self.items]


MODES = (("phong", "Per-Pixel Phong", "Light every pixel: the reference"),
         ("adaptive_1d", "Adaptive 1D", "Edge, regular and adaptive samples along each scanline span"),
         ("adaptive_2d", "Adaptive 2D", "A quadtree on the screen-aligned sample grid"))
THRESHOLD_ON = (("final", "Final Colour", "Compare the clamped final colours of neighbouring samples"),
                ("per_light", "Per Light", "Each light keeps its own samples where its contribution changes"))
SPANS = (("triangle", "Triangle", "A span ends at every triangle boundary (the paper's method)"),
         ("surface", "Surface", "A span runs on across smooth shared edges of one object and material"))

# In the panels' order.
SETTINGS = (
    Setting("mode", "enum", "adaptive_1d", "Mode", "How pixels are shaded", "mode", items=MODES),
    Setting("sample_distance", "int", 16, "Distance", "Sample distance D: pixels between regular samples. "
            "0 is Auto (certified): no regular samples, the certificate alone decides where to sample (needs "
            "Certify; 2D then starts from 64-pixel cells)", "distance", minimum=0, maximum=1024),
    Setting("threshold", "float", 0.085, "Threshold",
            "Threshold t: neighbouring samples differing by more than this get an adaptive one between them "
            "(0.085 is the paper's 8.5 %); with Certify also the most any pixel may be off per-pixel Phong "
            "(at Distance 0 the certificate alone splits)", "threshold", minimum=0.0, maximum=1.0, precision=3, step=0.5),
    Setting("certify", "bool", True, "Certify",
            "Interpolate only where a bound proves every pixel within the threshold of per-pixel Phong; off: the "
            "paper's threshold test alone, which can miss highlights and spot edges between two samples",
            "certify", core_default=False,
            why="artists inspect what they get: on, every pixel is provably within t (the core keeps the paper's "
                "rule)"),
    Setting("shadows", "bool", True, "Shadows",
            "Trace hard shadows for the lights with Cast Shadow on, from objects with shadow ray visibility; off: "
            "no shadow rays, faster", "shadows"),
    Setting("threshold_on", "enum", "final", "Test", "Threshold test on: what neighbouring samples compare",
            "threshold-on", items=THRESHOLD_ON),
    Setting("span", "enum", "triangle", "Span", "Where a span of samples ends", "span", items=SPANS),
    Setting("max_subdivisions", "int", -1, "Levels",
            "Max subdivisions: binary subdivision levels between two samples; -1 for log2 of the sample distance",
            "max-subdivisions", minimum=-1, maximum=30, unset=-1),
    Setting("local_lighting", "bool", True, "Local Lights",
            "Local light analysis: skip, per triangle, the lights and components that cannot matter",
            "local-lighting"),
    Setting("cull_tolerance", "float", 1.0 / 512.0, "Cull",
            "Cull tolerance: the most a culled light component may contribute, per channel", "cull-tolerance",
            minimum=0.0, maximum=0.999, precision=4),
    Setting("highlight_guard", "bool", False, "Guard",
            "Highlight guard: denser regular samples on triangles where a highlight may hide", "highlight-guard"),
    Setting("budget", "float", 0.0, "Budget",
            "Budget: a target cost ratio, the threshold chosen per frame to meet it; 0: off", "budget",
            minimum=0.0, unset=0.0),
    Setting("threads", "int", 0, "Threads", "Render threads; 0: all cores", "threads", minimum=0, maximum=1024),
)
BY_NAME = {s.name: s for s in SETTINGS}


def core_settings(values: dict) -> dict:
    """The core's settings dict from {name: property value}, for every setting of the table."""
    return {s.name: s.to_core(values[s.name]) for s in SETTINGS}
