"""Runs inside a real Blender window (Debian's 3.4 under Xvfb), driven by bpy.app.timers:
    blender --window-geometry 0 0 W H SCENE.blend --python labels_driver.py -- OUT_DIR

Does every label of this add-on's panels fit? The Properties editor (Render, Light and Material
tabs), the 3D view's sidebar and the Image Editor's sidebar are shown at their default widths, at
UI scale 1.0. Every panel's draw (and the frames UIList's draw_item) runs through a recording
layout: each label, button text and enum value it lays out is kept with the layout around it. The
widths then follow Blender's layout rules (ED_region_panels_layout_ex, uiItemFullR): the region's
width less the category tabs and the panel's margins, 40 % of a row for a property-split label,
a checkbox's square, proportional shares in a row, the text margins. Each text's width is
`blf.dimensions` in the UI font at the region's UI scale. OUT_DIR/result.json lists them all, and
a screenshot of each place is kept.

Blender's own layout runs too (the recorder passes every call on), so the screenshots show what is
measured."""

import subprocess
import sys
import time
from pathlib import Path

import addon_utils
import blf
import bpy

sys.path.insert(0, str(Path(__file__).resolve().parent))
from driver_steps import OUT, StepQueue, log, report  # noqa: E402

report["places"] = {}
PROP_SEP_DIVIDE = 0.4  # UI_ITEM_PROP_SEP_DIVIDE: a property-split row's label column
CONTAINERS = {"row", "column", "split", "box", "grid_flow", "column_flow"}
ITEMS = {"prop", "label", "operator", "prop_enum", "template_list", "template_ID", "template_node_view",
         "template_icon", "menu", "prop_search"}


class Recorder:
    """Stands in for a UILayout: passes every call on to Blender's, and keeps the tree of containers
    and items it was given."""

    def __init__(self, real, node):
        object.__setattr__(self, "_real", real)
        object.__setattr__(self, "_node", node)

    def __getattr__(self, name):
        attribute = getattr(self._real, name)
        if name in CONTAINERS:
            def container(*args, **kwargs):
                child = {"kind": name, "args": args, "kwargs": kwargs, "children": [],
                         "split": self._real.use_property_split}
                self._node["children"].append(child)
                made = attribute(*args, **kwargs)
                child["split"] = made.use_property_split
                return Recorder(made, child)
            return container
        if name in ITEMS:
            def item(*args, **kwargs):
                self._node["children"].append({"kind": name, "args": args, "kwargs": kwargs,
                                               "split": self._real.use_property_split})
                return attribute(*args, **kwargs)
            return item
        return attribute

    def __setattr__(self, name, value):
        setattr(self._real, name, value)


class PanelStandIn:
    """The panel as its draw sees it, with the recording layout."""

    def __init__(self, panel, layout):
        self._panel, self.layout = panel, layout

    def __getattr__(self, name):
        return getattr(self._panel, name)


drawn = {}  # (area type, panel or list name) -> {"tree", "width", "tabs"}


def region_has_tabs(region) -> bool:
    return region.type == "UI"  # the sidebars: Item, Tool, View... down the right edge


def recording_draw(cls, original):
    def draw(self, context):
        tree = {"kind": "column", "children": [], "split": False}
        drawn[(context.area.type, cls.__name__)] = {"tree": tree, "region_width": context.region.width,
                                                   "tabs": region_has_tabs(context.region),
                                                   "context": getattr(context.space_data, "context", "")}
        original(PanelStandIn(self, Recorder(self.layout, tree)), context)
    return draw


def recording_draw_item(cls, original):
    # Exactly UIList.draw_item's arguments: Blender 3.4 passes as many as the function names.
    def draw_item(self, context, layout, data, item, icon, active_data, active_property, index, flt_flag):
        tree = {"kind": "row", "children": [], "split": False}
        drawn[(context.area.type, cls.__name__)] = {"tree": tree, "region_width": context.region.width,
                                                   "tabs": region_has_tabs(context.region), "list": True,
                                                   "context": ""}
        original(self, context, Recorder(layout, tree), data, item, icon, active_data, active_property, index,
                 flt_flag)
    return draw_item


def own_classes(base) -> list:
    """This add-on's registered subclasses of a bpy type."""
    return [cls for cls in base.__subclasses__() if cls.__module__.startswith("adaptive_sample_shading")
            and getattr(cls, "is_registered", True)]


def recording_popup_draw(cls, original):
    """An operator's popup draw, recorded at the popup's width (its invoke asks for it)."""
    def draw(self, context):
        tree = {"kind": "column", "children": [], "split": False}
        drawn[("POPUP", cls.__name__)] = {"tree": tree, "region_width": int(520 * context.preferences.system.ui_scale),
                                          "tabs": False, "context": ""}
        original(PanelStandIn(self, Recorder(self.layout, tree)), context)
    return draw


class Metrics:
    """Blender's sizes at the window's UI scale (UI_UNIT_X, style margins, the UI font)."""

    def __init__(self):
        preferences = bpy.context.preferences
        self.ui_scale = preferences.view.ui_scale
        self.scale = preferences.system.ui_scale  # the UI scale times the display's DPI factor
        self.unit = int(20 * self.scale)  # U.widget_unit, UI_UNIT_X
        self.panel_space = 8 * self.scale  # uiStyle.panelspace
        self.text_margin = 0.8 * self.unit  # UI_TEXT_MARGIN_X each side (0.4 units)
        self.box_margin = 0.5 * self.unit
        self.points = preferences.ui_styles[0].widget.points

    def text_width(self, text: str) -> float:
        blf.size(0, self.points * self.scale)
        return blf.dimensions(0, text)[0]


def rna_property(data, name):
    return data.bl_rna.properties[name]


def operator_label(idname: str) -> str:
    module, name = idname.split(".")
    return getattr(getattr(bpy.ops, module), name).get_rna_type().name


def value_text(data, prop) -> str:
    value = getattr(data, prop.identifier)
    if prop.type == "FLOAT":
        return f"{value:.{max(prop.precision, 0)}f}"
    return str(value)


def natural_width(node, m: Metrics) -> float:
    """How wide an item or container asks to be (for the shares in a row)."""
    if node["kind"] in CONTAINERS:
        widths = [natural_width(c, m) for c in node["children"]] or [m.unit]
        return sum(widths) if node["kind"] == "row" else max(widths)
    texts = [t for t, _ in item_texts(node, 1000.0, m)]
    return max([m.text_width(t) for t in texts] + [0]) + 2 * m.text_margin + (m.unit if node["kwargs"].get("icon") else 0)


def item_texts(node, width: float, m: Metrics) -> list:
    """[(text, room)] for one layout item of this width: each text it draws and the pixels it has."""
    kind, args, kwargs, split = node["kind"], node["args"], node["kwargs"], node["split"]
    icon = m.unit if kwargs.get("icon") not in (None, "NONE", "BLANK1") or kwargs.get("icon_value") else 0
    if kind == "label":
        text = kwargs.get("text", args[0] if args else "")
        return [(text, width - icon - m.text_margin)] if text else []
    if kind == "operator":
        text = kwargs.get("text")
        text = operator_label(args[0] if args else kwargs["operator"]) if text is None else text
        return [(text, width - icon - m.text_margin)] if text else []
    return prop_texts(node, width, m, icon) if kind == "prop" else []


def prop_texts(node, width: float, m: Metrics, icon: float) -> list:
    """item_texts for a property: its label and value texts by the property's type and options."""
    args, kwargs, split = node["args"], node["kwargs"], node["split"]
    data, name = args[0], args[1] if len(args) > 1 else kwargs["property"]
    prop = rna_property(data, name)
    text = kwargs.get("text", prop.name)
    out = []
    if prop.type == "BOOLEAN" and not getattr(prop, "is_array", False) and getattr(prop, "array_length", 0) == 0:
        if kwargs.get("toggle") or kwargs.get("icon_only") or icon:
            return [(text, width - icon - m.text_margin)] if text else []
        column = width * (1 - PROP_SEP_DIVIDE) if split else width  # a checkbox sits in the value column
        return [(text, column - m.unit - m.text_margin)] if text else []
    if prop.type == "ENUM" and kwargs.get("expand"):
        items = [i.name for i in prop.enum_items]
        column = width * (1 - PROP_SEP_DIVIDE) if split else width
        out = [(t, column / len(items) - m.text_margin) for t in items]
        return out + ([(text, width * PROP_SEP_DIVIDE - m.text_margin)] if split and text else [])
    value = ""
    if prop.type == "ENUM":
        value = next((i.name for i in prop.enum_items if i.identifier == getattr(data, name)), "")
    if split:
        if text:
            out.append((text, width * PROP_SEP_DIVIDE - m.text_margin))
        if value:
            out.append((value, width * (1 - PROP_SEP_DIVIDE) - m.unit - m.text_margin))
        return out
    if prop.type == "ENUM":  # a dropdown without a split: its label beside it, sharing the width
        return [(f"{text}  {value}" if text else value, width - m.unit - m.text_margin)]
    if prop.type in ("INT", "FLOAT") and text and not getattr(prop, "array_length", 0):
        return [(f"{text}: {value_text(data, prop)}", width - m.text_margin)]  # "Label: value" in one field
    return [(text, width - m.text_margin)] if text else []


def measure(node, width: float, m: Metrics, out: list) -> None:
    kind, children = node["kind"], node.get("children", [])
    if kind not in CONTAINERS and kind != "column":
        for text, room in item_texts(node, width, m):
            out.append({"text": text, "needs": round(m.text_width(text), 1), "room": round(room, 1)})
        return
    if not children:
        return
    if kind == "box":
        width -= 2 * m.box_margin
    if kind in ("column", "box", "column_flow"):
        widths = [width] * len(children)
    elif kind == "split":
        factor = node["kwargs"].get("factor", node["args"][0] if node["args"] else 0.0) or 1.0 / len(children)
        rest = (width * (1 - factor)) / max(len(children) - 1, 1)
        widths = [width * factor] + [rest] * (len(children) - 1)
    elif kind == "grid_flow":
        columns = node["kwargs"].get("columns", 0) or 2
        widths = [width / columns] * len(children)
    else:  # a row shares its width in proportion to what the items ask (ui_item_fit)
        asks = [natural_width(c, m) for c in children]
        widths = [width * a / sum(asks) for a in asks]
    for child, child_width in zip(children, widths):
        measure(child, child_width, m, out)


def panel_width(entry, m: Metrics) -> float:
    width = entry["region_width"] - (m.unit if entry["tabs"] else 0) - 2 * m.panel_space
    if entry.get("list"):
        width -= m.unit  # the list's scroll bar and padding
    return width


def screenshot(name):
    subprocess.run(["import", "-window", "root", str(OUT / name)], check=True, timeout=30)


def properties_area(window):
    return next(a for a in window.screen.areas if a.type == "PROPERTIES")


class Steps(StepQueue):
    def __init__(self):
        super().__init__([self.enable, self.render_frame, self.animation, self.wait_animation, self.render_tab,
                          self.light_tab, self.material_tab, self.view3d_sidebar, self.image_sidebar])

    def enable(self):
        addon_utils.enable("adaptive_sample_shading", default_set=True)
        import adaptive_sample_shading  # noqa: F401
        from adaptive_sample_shading.blender import panels

        bpy.context.preferences.view.ui_scale = 1.0
        scene = bpy.context.scene
        scene.render.engine = "ADAPTIVE_SAMPLE_SHADING"
        scene.render.resolution_percentage = 25
        # Blender keeps a DEFAULT_CLOSED panel folded, and Python cannot open it: registered again
        # open, so its rows are laid out and measured too.
        for cls in panels.CLASSES:
            if "DEFAULT_CLOSED" in getattr(cls, "bl_options", set()):
                bpy.utils.unregister_class(cls)
                cls.bl_options = cls.bl_options - {"DEFAULT_CLOSED"}
                bpy.utils.register_class(cls)
        for cls in own_classes(bpy.types.Panel):
            cls.draw = recording_draw(cls, cls.draw)
        for cls in own_classes(bpy.types.UIList):
            cls.draw_item = recording_draw_item(cls, cls.draw_item)
        table = bpy.types.ADAPTIVE_SHADING_OT_frame_table
        table.draw = recording_popup_draw(table, table.draw)
        self.metrics = Metrics()
        report["ui_scale"], report["scale"], report["unit"] = self.metrics.ui_scale, self.metrics.scale, self.metrics.unit
        log("add-on enabled, drawing recorded")

    def render_frame(self):
        """The figures and the pipe's line exist once a frame is rendered, and the out-of-date line
        once the scene changes."""
        window = bpy.context.window_manager.windows[0]
        area = max(window.screen.areas, key=lambda a: a.width * a.height)
        area.type = "IMAGE_EDITOR"
        region = next(r for r in area.regions if r.type == "WINDOW")
        with bpy.context.temp_override(window=window, area=area, region=region):
            bpy.ops.adaptive_shading.render_frame()
        bpy.context.scene.adaptive_shading.stats.stale = True

    def animation(self):
        window = bpy.context.window_manager.windows[0]
        area = max(window.screen.areas, key=lambda a: a.width * a.height)
        scene = bpy.context.scene
        scene.adaptive_shading.animation_output = str(OUT / "animation")
        scene.frame_start, scene.frame_end = 1, 3
        region = next(r for r in area.regions if r.type == "WINDOW")
        with bpy.context.temp_override(window=window, area=area, region=region):
            bpy.ops.adaptive_shading.render_animation("INVOKE_DEFAULT")
        self.animation_started = time.perf_counter()

    def wait_animation(self):
        if not len(bpy.context.scene.adaptive_shading.frames):
            return False
        area = max(bpy.context.window_manager.windows[0].screen.areas, key=lambda a: a.width * a.height)
        area.type = "VIEW_3D"
        self.pause(0.5)

    def show_tab(self, context_name, active_type, place):
        window = bpy.context.window_manager.windows[0]
        scene = bpy.context.scene
        obj = next(o for o in scene.objects if o.type == active_type and (active_type != "LIGHT" or o.data.type == "SPOT"))
        bpy.context.view_layer.objects.active = obj
        area = properties_area(window)
        area.tag_redraw()

        def switch():  # once the editor has taken the new active object, which decides its tabs
            area.spaces.active.context = context_name
            drawn.clear()
            area.tag_redraw()
            self.pause(1.0)

        self.queue[1:1] = [switch, lambda: self.collect(place, "PROPERTIES")]
        self.pause(0.5)

    def render_tab(self):
        self.show_tab("RENDER", "MESH", "render_properties")

    def light_tab(self):
        self.show_tab("DATA", "LIGHT", "light_properties")

    def material_tab(self):
        self.show_tab("MATERIAL", "MESH", "material_properties")

    def collect(self, place, area_type):
        m, entries = self.metrics, []
        for (area, name), entry in sorted(drawn.items()):
            if area != area_type:
                continue
            texts = []
            measure(entry["tree"], panel_width(entry, m), m, texts)
            for text in texts:
                entries.append(dict(text, panel=name, fits=text["needs"] <= text["room"]))
        widths = sorted({e["region_width"] for (a, _), e in drawn.items() if a == area_type})
        if place == "render_properties":  # this engine's name, in Blender's own Render Engine menu
            name = next(e for e in bpy.types.RenderEngine.__subclasses__()
                        if e.bl_idname == "ADAPTIVE_SAMPLE_SHADING").bl_label
            room = (widths[0] - 2 * m.panel_space) * (1 - PROP_SEP_DIVIDE) - m.unit - m.text_margin
            needs = round(m.text_width(name), 1)
            entries.append({"text": name, "needs": needs, "room": round(room, 1), "panel": "RENDER_PT_context",
                            "fits": needs <= room})
        report["places"][place] = {"region_widths": widths, "labels": entries}
        screenshot(f"{place}.png")
        log(f"{place}: {len(entries)} texts at region widths {widths}, cut: "
            f"{[e['text'] for e in entries if not e['fits']]}")

    def sidebar(self, area_type, place):
        """Opens the largest area's sidebar as that editor, and clicks down its tabs (the tab strip at
        its right edge) until this add-on's panels draw."""
        window = bpy.context.window_manager.windows[0]
        area = max(window.screen.areas, key=lambda a: a.width * a.height)
        area.type = area_type
        area.spaces.active.show_region_ui = True
        if area_type == "IMAGE_EDITOR":
            area.spaces.active.image = bpy.data.images.get("Adaptive Shading Samples")
        self.tab_y = 30
        drawn.clear()
        self.pause(0.8)

        def click_next():
            if any(a == area_type for a, _ in drawn):
                self.pause(0.5)
                return None
            ui = next(r for r in area.regions if r.type == "UI")
            if self.tab_y > ui.height:
                raise RuntimeError(f"no tab of this add-on in the {area_type} sidebar")
            x, y = ui.x + ui.width - 8, window.height - (ui.y + ui.height) + self.tab_y
            subprocess.run(["xdotool", "mousemove", str(x), str(y), "click", "1"], check=True, timeout=10)
            self.tab_y += 15
            self.pause(0.4)
            return False

        def collect():
            drawn_now = {k: v for k, v in drawn.items()}
            drawn.clear()
            drawn.update(drawn_now)
            self.collect(place, area_type)

        self.queue[1:1] = [click_next, collect]

    def view3d_sidebar(self):
        self.sidebar("VIEW_3D", "view3d_sidebar")

    def image_sidebar(self):
        self.sidebar("IMAGE_EDITOR", "image_sidebar")
        self.queue[3:3] = [self.legend_pixels, self.frame_table, lambda: self.collect("frame_table", "POPUP")]

    def frame_table(self):
        """The Frame Table popup, opened as its button does, over the Image Editor."""
        window = bpy.context.window_manager.windows[0]
        area = next(a for a in window.screen.areas if a.type == "IMAGE_EDITOR")
        region = next(r for r in area.regions if r.type == "WINDOW")
        x, y = region.x + region.width // 2, window.height - (region.y + region.height // 2)
        subprocess.run(["xdotool", "mousemove", str(x), str(y)], check=True, timeout=10)
        with bpy.context.temp_override(window=window, area=area, region=region):
            report["frame_table_invoked"] = sorted(bpy.ops.adaptive_shading.frame_table("INVOKE_DEFAULT"))
        self.pause(1.0)

    def legend_pixels(self):
        """How many pixels of the Image Editor's sidebar, in the screenshot, have each legend swatch's
        colour as the overlay draws it (display-encoded, within one level), and its dimmed look."""
        import numpy as np
        import OpenImageIO as oiio
        from adaptive_sample_shading.io import overlay

        window = bpy.context.window_manager.windows[0]
        area = next(a for a in window.screen.areas if a.type == "IMAGE_EDITOR")
        ui = next(r for r in area.regions if r.type == "UI")
        shot = oiio.ImageBuf(str(OUT / "image_sidebar.png")).get_pixels(oiio.UINT8)[..., :3].astype(int)
        top = window.height - (ui.y + ui.height)
        sidebar = shot[top:top + ui.height, ui.x:ui.x + ui.width]
        props = bpy.context.scene.adaptive_shading
        found = {}
        for name in ("edge", "regular", "adaptive", "interpolated"):
            linear = np.array(getattr(props, f"legend_{name}"), np.float32)
            code = next(c for c, n in overlay.CLASS_NAMES.items() if n == name)
            palette = overlay._CLASS_RGBA[code, :3] if code != overlay.INTERPOLATED else \
                np.float32(overlay.INTERPOLATED_BRIGHTNESS) * np.ones(3, np.float32)
            display = overlay.to_display_uint8(linear[None, None])[0, 0].astype(int)
            dimmed = (display + sidebar[0, 0]) // 2  # about how Blender draws a disabled swatch
            found[name] = {"legend_linear": [float(v) for v in linear], "palette_linear": [float(v) for v in palette],
                           "display": display.tolist(),
                           "pixels": int((np.abs(sidebar - display).max(axis=-1) <= 1).sum()),
                           "dimmed_pixels": int((np.abs(sidebar - dimmed).max(axis=-1) <= 1).sum())}
        report["legend"] = found
        log(f"legend swatches on screen: {found}")


bpy.app.timers.register(Steps(), first_interval=1.0)
