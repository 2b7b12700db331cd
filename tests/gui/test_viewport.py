"""The Rendered viewport in a real Blender window: Debian's Blender 3.4 under Xvfb with Mesa's
llvmpipe, the add-on enabled as a user would, driven by tests/gui/viewport_driver.py."""

import pytest

from .blender_window import run_viewport_driver


@pytest.fixture(scope="module")
def viewport_run(tmp_path_factory):
    return run_viewport_driver(tmp_path_factory.mktemp("gui"))


def test_the_rendered_viewport_draws_the_cores_image(viewport_run):
    report, out = viewport_run
    width, height = report["region"]
    assert width >= 900 and height >= 480
    compare = report["compare"]
    assert compare["pixels"] == width * (height - report["stats_band"]) and compare["lit_fraction"] > 0.05
    # Half-float texture, display transform on the GPU, the region's 1-pixel outline drawn by Blender:
    # within 2 levels of 255 nearly everywhere.
    assert compare["within_2"] > 0.98 and compare["mean"] < 1.0, compare
    assert (out / "viewport.png").stat().st_size > 0 and (out / "sidebar.png").stat().st_size > 0


def test_the_overlay_lists_the_scenes_approximations_under_the_stats(viewport_run):
    report, _ = viewport_run
    lines = report["overlay_lines"]
    assert lines[0].startswith("Sampled ")
    # sphere_4lights' sun has Blender's default angle, which this renderer ignores.
    assert lines[1:] == ["Approximation: Light 'Sun': sun angle (0.53 degrees) ignored: rendered as a distant point"]
    assert report["stats_band"] == round(70 + report["overlay_line_height"])


def test_no_eevee_or_workbench_panel_shows_in_a_real_properties_editor(viewport_run):
    report, _ = viewport_run
    assert report["foreign_panels_polled"] >= 100 and report["foreign_panels_shown"] == []


def test_this_engines_panels_come_first_in_a_real_properties_editor(viewport_run):
    report, _ = viewport_run
    order = report["panel_order"]
    assert set(order) == {"RENDER", "MATERIAL", "WORLD", "DATA"}
    for tab, shown in order.items():
        ours = [i for i, name in enumerate(shown) if "adaptive_shading" in name]
        # Only the header panels (which datablock; a light's type) stay above ours.
        theirs = [i for i, name in enumerate(shown) if "adaptive_shading" not in name
                  and "_PT_context" not in name and name != "DATA_PT_light"]
        assert ours and theirs, (tab, shown)
        assert max(ours) < min(theirs), (tab, shown)
    assert "RENDER_PT_color_management" in order["RENDER"] and "DATA_PT_adaptive_shading_spot" in order["DATA"]
    assert "RENDER_PT_adaptive_shading_scene_check" in order["RENDER"]
    assert "RENDER_PT_adaptive_shading_passes" in order["RENDER"]
    assert "MATERIAL_PT_lineart" not in order["MATERIAL"]  # its poll ignores COMPAT_ENGINES: hidden


def test_render_frame_fills_an_image_editor_with_the_samples_image(viewport_run):
    report, out = viewport_run
    assert report["samples_image"] and report["image_editor_shows"] == "Adaptive Shading Samples"
    # Auto Refresh rendered the moved light's frame by itself, after the 0.3 s pause.
    assert report["auto_refresh_s"] is not None and 0.3 <= report["auto_refresh_s"] < 10
    assert (out / "image_editor.png").stat().st_size > 0


def test_after_render_animation_the_image_editor_scrubs_the_frames_with_the_timeline(viewport_run):
    report, _ = viewport_run
    assert report["animation"]["image"] == "Adaptive Shading Frames" and report["animation"]["source"] == "SEQUENCE"
    assert [s["frame"] for s in report["scrub"]] == [3, 1, 3]
    for shown in report["scrub"]:
        differences = shown["mean_difference"]
        own, other = differences[str(shown["frame"])], differences[str(4 - shown["frame"])]
        # Where the moving light changed the picture, the screen at 1:1 holds the timeline's frame
        # (within the display transform's rounding), and not the other one.
        assert differences["moved_pixels"] > 500 and own < 3.0 and other > 20.0, shown


def test_esc_stops_an_animation_and_reports_the_frames_kept(viewport_run):
    report, _ = viewport_run
    esc = report["esc"]
    assert "message" in esc, esc
    assert "kept" in esc["message"] and 2 <= esc["frames_merged"] < esc["frames_asked"], esc
    assert f"{esc['frames_merged']} frame(s)" in esc["message"]


def test_f12_renders_in_blenders_render_window(viewport_run):
    report, out = viewport_run
    assert report["f12"] is not None and report["f12"]["windows"] == 2  # the render window opened
    assert (out / "f12.png").stat().st_size > 0
    # After the render, the window's info line still carries the figures: "Frame:3 | Time:… |
    # Mem:… (Peak …)" alone is about 300 px at Blender's default UI scale, and with "| Sampled … % |
    # Cost ratio … | … ms | Mean error …/255" it is over 600.
    assert report["f12_line"]["text_extent"] > 550, report["f12_line"]


def test_a_moved_light_shows_within_a_bounded_time_and_the_ui_stays_responsive(viewport_run):
    report, _ = viewport_run
    moves = report["light_move_ms"]
    assert len(moves) == 5 and all(m > 0 for m in moves)
    assert max(moves) < 2000, moves  # a correctness bound; the goal (150 ms) is measured, not asserted
    assert report["longest_timer_gap_ms"] < 1000, report["longest_timer_gap_ms"]


def test_the_scene_check_panel_draws_without_errors(viewport_run):
    report, out = viewport_run
    assert "RENDER_PT_adaptive_shading_scene_check" in report["panel_order"]["RENDER"]
    log = (out / "blender.log").read_text()
    # At quit, Blender 3.4 may still be in the read-only state its bug #114455 leaves after F12
    # (blender/writes.py): then every add-on's unregister fails, Cycles' and the bundled ones alike.
    # Those tracebacks are the quit's, not a panel's draw.
    blocks = log.split("Traceback (most recent call last):")
    errors = [b for b in blocks[1:] if not ("addon_utils.py" in b and "in disable" in b and "readonly state" in b)]
    assert errors == [] and "scene_check.py" not in blocks[0], (errors or [log])[0][-3000:]


def test_the_overlay_text_sits_right_of_the_toolbar_and_below_blenders_own_text(viewport_run):
    report, out = viewport_run
    placement = report["overlay_placement"]
    ours, blenders = placement["ours"], placement["blenders"]
    assert ours is not None and blenders is not None, placement  # both texts were found on screen
    assert placement["toolbar_right"] > 0  # the toolbar is shown, over the view (region overlap)
    assert ours["left"] >= placement["toolbar_right"], placement
    assert ours["top"] > blenders["bottom"], placement  # under "User Perspective" and the object's name
    assert ours["top"] > placement["header_rows"], placement
    layout = report["overlay_layout"]
    assert layout["blender_lines"] == 2 and layout["line_height"] > 15
    assert (out / "overlay_ours_and_blenders.png").stat().st_size > 0


def test_the_error_view_has_its_own_figures_and_a_colour_scale(viewport_run):
    report, _ = viewport_run
    error_view = report["error_view"]
    assert error_view["lines"][0].startswith("Error vs per-pixel Phong: max "), error_view["lines"]
    assert "Sampled" not in error_view["lines"][0]
    # The scale runs from the heat map's black (no error) to its pale yellow (the threshold), through
    # the Standard view transform as the frame is shown: (255, 255, 218).
    assert max(error_view["scale_left"]) < 40, error_view  # (filtered with the next step of the ramp)
    assert min(abs(a - b) for a, b in zip(error_view["scale_right"], (255, 255, 218))) < 12, error_view
    assert error_view["scale_right"][2] < 240 and min(error_view["scale_right"][:2]) > 235, error_view
