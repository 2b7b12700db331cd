"""Every label of this add-on's panels fits at the default widths, at UI scale 1.0, in a real Blender
window (Debian's 3.4 under Xvfb, 1600 x 900), as tests/gui/labels_driver.py measures them: the
Properties editor's Render, Light and Material tabs, and the 3D view's and Image Editor's sidebars;
and the legend's swatches show the overlay's colours on screen."""

import pytest

from .blender_window import run_driver

WINDOW = (1600, 900)
PLACES = ("render_properties", "light_properties", "material_properties", "view3d_sidebar", "image_sidebar",
          "frame_table")


@pytest.fixture(scope="module")
def labels_run(tmp_path_factory):
    return run_driver(tmp_path_factory.mktemp("labels"), "labels_driver.py", *WINDOW)


def test_the_panels_are_measured_at_ui_scale_1_and_default_widths(labels_run):
    report, out = labels_run
    assert report["ui_scale"] == 1.0 and report["unit"] >= 20
    assert set(report["places"]) == set(PLACES)
    for place in PLACES:
        measured = report["places"][place]
        # Blender's default layout at this window: Properties about 250 px, a sidebar about 230; the
        # Frame Table popup asks for 520 at UI scale 1.
        widest = 600 if place == "frame_table" else 320
        assert all(200 <= width <= widest for width in measured["region_widths"]), (place, measured["region_widths"])
        assert len(measured["labels"]) > 0, place
        assert (out / f"{place}.png").stat().st_size > 0
    panels = {e["panel"] for place in PLACES for e in report["places"][place]["labels"]}
    for expected in ("RENDER_PT_adaptive_shading", "RENDER_PT_adaptive_shading_scene_check",
                     "DATA_PT_adaptive_shading_light", "DATA_PT_adaptive_shading_spot", "MATERIAL_PT_adaptive_shading",
                     "VIEW3D_PT_adaptive_shading", "IMAGE_PT_adaptive_shading", "IMAGE_PT_adaptive_shading_settings",
                     "IMAGE_PT_adaptive_shading_legend", "IMAGE_PT_adaptive_shading_stats",
                     "IMAGE_PT_adaptive_shading_animation", "ADAPTIVE_SHADING_UL_frames"):
        assert expected in panels, expected
    # The settings table's rows are among them, with their short labels.
    render = [e["text"] for e in report["places"]["render_properties"]["labels"]]
    assert {"Distance", "Threshold", "Levels", "Local Lights", "Budget", "Reference, Error"} <= set(render), render


def test_the_material_panel_shows_the_inputs_read_and_names_the_ignored(labels_run):
    report, _ = labels_run
    surface = [e["text"] for e in report["places"]["material_properties"]["labels"]
               if e["panel"] == "MATERIAL_PT_adaptive_shading_surface"]
    assert {"Base Color", "Metallic", "Roughness", "Specular", "Emission"} <= set(surface), surface
    assert not {"Subsurface", "IOR", "Alpha", "Normal", "Transmission", "Clearcoat"} & set(surface), surface
    ignored = " ".join(t for t in surface if t.startswith("Ignored:") or t.startswith("  "))
    assert ignored.startswith("Ignored: ") and "Subsurface" in ignored and "IOR" in ignored, surface


def test_no_label_is_cut(labels_run):
    report, _ = labels_run
    cut = [(place, e["panel"], e["text"], e["needs"], e["room"]) for place in PLACES
           for e in report["places"][place]["labels"] if not e["fits"]]
    assert cut == [], "cut labels (place, panel, text, pixels needed, pixels there): " + repr(cut)


def test_a_frames_row_and_the_frame_table_button_are_in_the_sidebar(labels_run):
    report, out = labels_run
    assert report["frame_table_invoked"] == ["RUNNING_MODAL"]  # the popup stays open
    table = [e["text"] for e in report["places"]["frame_table"]["labels"]]
    assert table[:6] == ["Frame", "Sampled", "Cost", "Err /255", "Flicker p99", "Popping"], table
    assert len(table) == 6 * 4  # the header and the three frames rendered
    log = (out / "blender.log").read_text()
    assert "Traceback" not in log, log[-3000:]
    texts = {e["panel"]: e["text"] for e in report["places"]["image_sidebar"]["labels"]
             if e["panel"] == "ADAPTIVE_SHADING_UL_frames"}
    assert texts["ADAPTIVE_SHADING_UL_frames"].count("%") == 1
    assert "Frame Table" in [e["text"] for e in report["places"]["image_sidebar"]["labels"]]


def test_the_legend_swatches_show_the_overlays_colours_undimmed(labels_run):
    report, _ = labels_run
    legend = report["legend"]
    assert set(legend) == {"edge", "regular", "adaptive", "interpolated"}
    assert legend["edge"]["display"] == [255, 237, 0]
    for name, swatch in legend.items():
        assert swatch["legend_linear"] == pytest.approx(swatch["palette_linear"]), name
        # A swatch is over 1000 pixels of exactly the overlay's display colour in the sidebar's screenshot.
        assert swatch["pixels"] > 1000, (name, swatch)
    for name in ("edge", "regular", "adaptive"):  # (a dimmed grey is also the UI's own grey)
        assert legend[name]["dimmed_pixels"] < 50, (name, legend[name])
