"""One source of settings: addon/io/settings_table.py makes the PropertyGroup, the batch tool's options
and the panels' rows; its defaults are the core's (adaptive_shading.default_settings()) but where it says
why not."""

import bpy
import numpy as np

import adaptive_shading
from addon import batch
from addon.io import settings_table


def test_the_tables_defaults_are_the_cores_but_where_it_says_why():
    core = adaptive_shading.default_settings()
    assert set(core) == {s.name for s in settings_table.SETTINGS}
    differ = []
    for setting in settings_table.SETTINGS:
        ours = setting.to_core(setting.core_default_value)
        if isinstance(ours, float):
            assert np.float32(ours) == np.float32(core[setting.name]), setting.name  # the core holds float32
        else:
            assert ours == core[setting.name], setting.name
        if setting.default != setting.core_default_value:
            assert setting.why, setting.name
            differ.append(setting.name)
    assert differ == ["certify"]  # on in the add-on, the paper's rule in the core
    # The add-on's defaults as the core takes them: a settings dict it renders.
    defaults = settings_table.core_settings({s.name: s.default for s in settings_table.SETTINGS})
    assert defaults["certify"] is True and defaults["max_subdivisions"] is None and defaults["budget"] is None


def test_the_property_group_is_the_table(scene):
    props = scene.adaptive_shading
    rna = props.bl_rna.properties
    for setting in settings_table.SETTINGS:
        prop = rna[setting.name]
        assert prop.name == setting.label and prop.description == setting.help, setting.name
        if setting.kind == "enum":
            assert [item.identifier for item in prop.enum_items] == setting.choices
        elif setting.kind != "bool":
            for bound, limit in ((prop.hard_min, setting.minimum), (prop.hard_max, setting.maximum)):
                assert limit is None or np.float32(bound) == np.float32(limit), setting.name
        default = getattr(props, setting.name)
        if isinstance(default, float):
            assert np.float32(default) == np.float32(setting.default), setting.name
        else:
            assert default == setting.default, setting.name
    core = props.core_settings()
    assert set(core) == {s.name for s in settings_table.SETTINGS}


def test_the_batch_tool_has_an_option_per_setting_that_defaults_to_the_file():
    parser = batch.build_parser(with_scene=True)
    args = parser.parse_args(["scene.blend", "--out", "x"])
    assert all(getattr(args, s.name) is None for s in settings_table.SETTINGS)
    flags = {option for action in parser._actions for option in action.option_strings}
    for setting in settings_table.SETTINGS:
        assert f"--{setting.flag}" in flags, setting.name
        if setting.kind == "bool":
            assert f"--no-{setting.flag}" in flags, setting.name
    file_values = {s.name: s.default for s in settings_table.SETTINGS} | {"threshold": 0.2, "certify": False}
    args = parser.parse_args(["scene.blend", "--out", "x", "--distance", "8", "--certify"])
    values, sources = batch.setting_values(args, file_values)
    assert values["sample_distance"] == 8 and values["threshold"] == 0.2 and values["certify"] is True
    assert sources["sample_distance"] == sources["certify"] == "flag" and sources["threshold"] == "file"
