"""The one config format (myoscale.config): units, the schema's checks, every config error of issue #13's
Bad-input list (unknown keys, wrong units, ...), the resolved round trip and --describe."""
import json
import pathlib
import tomllib

import pytest

from myoscale import InputError
from myoscale.config import SECTIONS, ConfigError, convert, describe, dumps_toml, load_config, parse_config

EXAMPLE = pathlib.Path(__file__).resolve().parents[2] / "examples" / "voxel_mechanics.toml"

BASE = """
[study]
kind = "voxel_mechanics"
[model]
source = "box"
shape = [2, 2, 3]
spacing = 0.1
[materials]
muscle = "blemker_muscle"
[[boundary]]
set = "bottom"
type = "fixed"
"""


def _parse(extra: str = "", base: str = BASE):
    return parse_config(base + extra)


def _problems(text: str):
    with pytest.raises(ConfigError) as info:
        parse_config(text)
    return info.value.problems, str(info.value)


# ------------------------------------------------------------------------------------ units
@pytest.mark.parametrize("value, unit, expected", [
    ("2 mm", "cm", 0.2), ("2mm", "cm", 0.2), ("1.5e1 um", "cm", 1.5e-3), ("3 µm", "cm", 3e-4), ("0.01 m", "cm", 1.0),
    ("5 ms", "ms", 5.0), ("0.2 s", "ms", 200.0), ("30 kPa", "N/cm^2", 3.0), ("1 MPa", "N/cm^2", 100.0),
    ("2 N/cm2", "N/cm^2", 2.0), ("4 N/mm^2", "N/cm^2", 400.0), ("10 mV", "mV", 10.0), ("0.1 V", "mV", 100.0),
    ("50 %", "1", 0.5), (7, "cm", 7.0), (2.5, "N/cm^2", 2.5), ("3 N/cm^2", "N/cm^2", 3.0),
])
def test_quantities_are_converted_to_the_keys_unit(value, unit, expected):
    assert convert("k", value, unit) == pytest.approx(expected, rel=1e-15)


@pytest.mark.parametrize("value, unit, message", [
    ("5 ms", "cm", r"k = '5 ms': ms is a time unit, but k is a length \(in cm"),
    ("30 kPa", "ms", "kPa is a stress unit, but k is a time"),
    ("2 mmm", "cm", r"unknown unit 'mmm' \(did you mean 'mm'\?\); length units: cm, mm"),
    ("5", "cm", "a string needs a unit"),
    ("five mm", "cm", "expected a number with a unit"),
    (True, "cm", "expected a number in cm"),
    ([1], "cm", "expected a number in cm"),
    ("1e999 mm", "cm", "not a finite number"),
])
def test_wrong_units_and_values_are_refused_naming_key_value_and_unit(value, unit, message):
    with pytest.raises(InputError, match=message):
        convert("k", value, unit)


def test_a_config_quantity_with_a_unit_is_converted_and_lists_broadcast():
    cfg = _parse().values
    assert cfg["model"]["spacing"] == [0.1, 0.1, 0.1]
    cfg = load_config(EXAMPLE)
    assert cfg["model"]["spacing"] == pytest.approx([0.1, 0.1, 0.2], rel=1e-15)  # "1 mm", "1 mm", "2 mm"


def test_material_overrides_take_units_of_the_parameter_table():
    cfg = _parse("[materials.tendon]\nset = \"tendon\"\nC10 = \"30 kPa\"\n".replace("tendon]", "muscle]"),
                 BASE.replace('muscle = "blemker_muscle"\n', ""))
    m = cfg["materials"]["muscle"]
    assert m["set"] == "tendon" and m["C10"] == pytest.approx(3.0, rel=1e-15)
    assert set(m) > {"C20", "C30", "K"}  # the resolved entry holds every value of the set


# ------------------------------------------------------------------------ every config error
@pytest.mark.parametrize("text, message", [
    (BASE.replace("spacing = 0.1", 'spacing = "5 ms"'), r"model.spacing = '5 ms': ms is a time unit.*length \(in cm"),
    (BASE.replace("spacing = 0.1", 'spacing = ["1 mm", "2 mm"]'), "model.spacing.*expected 3 values, got 2"),
    (BASE.replace("spacing = 0.1", "spacng = 0.1"), "unknown key model.spacng; did you mean 'spacing'"),
    (BASE + "[solvr]\nload_steps = 2\n", "unknown section solvr; did you mean 'solver'"),
    (BASE + "[solver]\nload_step = 2\n", "unknown key solver.load_step; did you mean 'load_steps'"),
    (BASE + "[solver]\nload_steps = 0\n", "solver.load_steps = 0 must be >= 1"),
    (BASE + "[solver]\nload_steps = 2.5\n", "solver.load_steps = 2.5: expected an integer"),
    (BASE + "[solver]\nload_steps = \"8\"\n", "solver.load_steps = '8': expected an integer"),
    (BASE + "[solver]\nlinear_solver = \"umfpak\"\n", "solver.linear_solver = 'umfpak' is not one of.*did you mean 'umfpack'"),
    (BASE + "[solver]\npenalty = \"1 kPa\"\n", "solver.penalty = '1 kPa': kPa is a stress unit.*N/cm\\^3"),
    (BASE + "[activation]\nalpha = 1.5\n", "activation.alpha = 1.5 must be <= 1"),
    (BASE + "[activation]\nalpha = \"50 %\"\ntissues = [\"musle\"]\n", "activation.tissues: 'musle' is not a node tissue"),
    (BASE + "[output]\nvtk = \"yes\"\n", "output.vtk = 'yes': expected true or false"),
    (BASE.replace('source = "box"', 'source = "boxx"'), "model.source = 'boxx' is not one of.*did you mean 'box'"),
    (BASE.replace("shape = [2, 2, 3]", ""), r"model.shape is required with source = 'box'"),
    (BASE + "[model.x]\n", "unknown key model.x"),
    (BASE.replace('source = "box"', 'source = "box"\nlabels = "x.nii"'),
     "model.labels does not apply with source = 'box'"),
    (BASE.replace("spacing = 0.1", "spacing = -0.1"), r"model.spacing = -0.1 cm must be > 0 cm"),
    (BASE.replace('muscle = "blemker_muscle"', 'muscle = "blemker_muscel"'),
     "materials.muscle.set = 'blemker_muscel' is not a material set or law \\(did you mean 'blemker_muscle'"),
    (BASE.replace('muscle = "blemker_muscle"', 'muscle = {set = "tendon", C1O = 3}'),
     "unknown parameter of reduced_polynomial: materials.muscle.C1O; did you mean 'C10'"),
    (BASE.replace('muscle = "blemker_muscle"', 'muscle = {set = "tendon", K = "5 ms"}'),
     "materials.muscle.K = '5 ms': ms is a time unit, but materials.muscle.K is a stress"),
    (BASE.replace('muscle = "blemker_muscle"', 'muscle = {set = "tendon", K = -1}'),
     r"materials.muscle: .*K = -1 N/cm\^2 is outside"),
    (BASE.replace('muscle = "blemker_muscle"', 'muscle = {K = 1}'), "materials.muscle.set is required"),
    (BASE.replace('muscle = "blemker_muscle"', 'muscle = 3'), "materials.muscle = 3: expected a material set name"),
    (BASE.replace('muscle = "blemker_muscle"', 'musle = "tendon"'), "materials.musle: .*not 'musle'; did you mean 'muscle'"),
    (BASE.replace('muscle = "blemker_muscle"', 'bone = "tendon"'), "materials.bone: materials are given per node tissue.*not 'bone'$"),
    (BASE.replace('muscle = "blemker_muscle"', 'fat = "ct_soft"'), "materials.muscle is missing: the model has muscle"),
    (BASE + '[tissues]\none = "muscle"\n', "tissues.one: tissue labels are non-negative integers"),
    (BASE + '[tissues]\n1 = "mucsle"\n', "tissues.1 = 'mucsle' is not a tissue \\(did you mean 'muscle'"),
    (BASE.replace('set = "bottom"', 'set = "botom"'), "boundary\\[0\\].set = 'botom' is not a node set of a box"),
    (BASE.replace('type = "fixed"', 'type = "held"'), "boundary\\[0\\].components is required with type = 'held'"),
    (BASE.replace('type = "fixed"', 'type = "held"\ncomponents = "xx"'), "components = 'xx' must be distinct"),
    (BASE.replace('type = "fixed"', 'type = "displacement"\ncomponents = "z"'),
     "boundary\\[0\\].value is required with type = 'displacement'"),
    (BASE.replace('type = "fixed"', 'type = "fixed"\nvalue = [0, 0, 1]'), "components/value do not apply"),
    (BASE.replace('type = "fixed"', 'type = "displacement"\ncomponents = "z"\nvalue = [0, 0, "1 s"]'),
     r"boundary\[0\].value\[2\] = '1 s': s is a time unit"),
    (BASE + '[[boundary]]\nset = "bottom"\ntype = "fixed"\n', "two conditions are named 'bottom'"),
    (BASE.replace('[[boundary]]\nset = "bottom"\ntype = "fixed"\n', ""), r"\[\[boundary\]\] is required"),
    (BASE.replace('kind = "voxel_mechanics"', 'kind = "voxel_mechanic"'),
     "study.kind = 'voxel_mechanic' is not a study kind \\(did you mean 'voxel_mechanics'"),
    (BASE.replace('kind = "voxel_mechanics"', ''), "study.kind is required"),
    (BASE.replace("[materials]\nmuscle = \"blemker_muscle\"\n", ""), r"section \[materials\] is required"),
    (BASE.replace('muscle = "blemker_muscle"', 'muscle = "tendon"') + "[activation]\nalpha = 0.5\n",
     "the muscle material 'tendon' has no activation term"),
    (BASE.replace('source = "box"', 'source = "box"\ntissue = "fat"').replace('muscle = "blemker_muscle"',
                                                                            'fat = "ct_soft"')
     + "[activation]\nalpha = 0.5\n", "activates \\['muscle'\\], but every node of the box is fat"),
    ("[study\nkind = 1", "not valid TOML"),
    (BASE.replace("shape = [2, 2, 3]", "shape = [2000, 2000, 2000]"), "memory budget"),
], ids=lambda x: x if len(x) < 80 else None)
def test_every_config_error_is_refused_before_any_work_naming_the_key(text, message):
    problems, full = _problems(text)
    assert any(__import__("re").search(message, p) for p in problems), f"{message!r} not in {problems}"


def test_all_problems_are_reported_together():
    text = BASE.replace("spacing = 0.1", 'spacing = "5 ms"') + "[solver]\nload_steps = 0\nfoo = 1\n"
    problems, full = _problems(text)
    assert len(problems) == 3 and full.startswith("config: 3 problems:")
    assert "model.spacing" in full and "solver.load_steps" in full and "solver.foo" in full


def test_a_mapping_from_python_may_use_integer_labels():
    doc = tomllib.loads(BASE)
    doc["tissues"] = {1: "muscle", 3: "bone"}
    cfg = parse_config(doc)
    assert cfg["tissues"] == {"1": "muscle", "3": "bone"}
    assert tomllib.loads(cfg.to_toml())["tissues"] == {"1": "muscle", "3": "bone"}


def test_image_source_needs_existing_files_relative_to_the_config(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text(BASE.replace('source = "box"\nshape = [2, 2, 3]\nspacing = 0.1',
                                'source = "image"\nlabels = "labels.npy"') + '[tissues]\n1 = "muscle"\n')
    with pytest.raises(ConfigError, match=r"model.labels = 'labels.npy': no such file or folder \(" + str(tmp_path)):
        load_config(cfg)


def test_image_source_without_the_imaging_package_says_so(monkeypatch, tmp_path):
    import myoscale.studies.voxel_mechanics as vm

    monkeypatch.setattr(vm, "_has_module", lambda name: False)
    (tmp_path / "labels.npy").write_bytes(b"")
    cfg = tmp_path / "c.toml"
    cfg.write_text(BASE.replace('source = "box"\nshape = [2, 2, 3]\nspacing = 0.1',
                                'source = "image"\nlabels = "labels.npy"'))
    with pytest.raises(ConfigError) as info:
        load_config(cfg)
    assert any("needs myoscale.imaging and myoscale.model" in p for p in info.value.problems)
    assert any("[tissues] is required with model.source = 'image'" in p for p in info.value.problems)


@pytest.mark.parametrize("make, message", [
    (lambda p: p, "does not exist"),
    (lambda p: (p.mkdir(), p)[1], "is not a file"),
    (lambda p: (p.write_bytes(b"\xff\xfe\x00bad"), p)[1], "not a UTF-8 text file"),
    (lambda p: (p.write_text("x = [1,"), p)[1], "not valid TOML"),
])
def test_missing_truncated_or_non_text_config_files(tmp_path, make, message):
    with pytest.raises(InputError, match=message):
        load_config(make(tmp_path / "c.toml"))


# ------------------------------------------------------------------------------- round trip
def test_resolved_config_round_trips_through_toml_and_json(tmp_path):
    cfg = load_config(EXAMPLE)
    text = cfg.to_toml()
    (tmp_path / "again.toml").write_text(text)
    again = load_config(tmp_path / "again.toml")
    assert again.values == cfg.values
    assert again.to_toml() == text
    assert json.loads(cfg.to_json()) == cfg.values
    # every key of every section the kind uses is in the resolved config, defaults filled in
    for name in ("solver", "output", "activation"):
        assert set(cfg[name]) == {k.name for k in SECTIONS[name].keys if k.default is not None}


def test_dumps_toml_quotes_keys_and_writes_arrays_of_tables():
    doc = {"a": 1, "b": {"x y": [1.5, 2.0], "c": {"d": "q\"uote"}}, "t": [{"k": True}, {"k": False}],
           "n": None, "f": 1e-8}
    assert tomllib.loads(dumps_toml(doc)) == {k: v for k, v in doc.items() if v is not None}


@pytest.mark.parametrize("bad", [float("nan"), object()])
def test_dumps_toml_refuses_what_toml_cannot_hold(bad):
    with pytest.raises(InputError, match="TOML"):
        dumps_toml({"x": bad})


def test_describe_lists_every_key_with_unit_and_default():
    text = describe("voxel_mechanics")
    for name in ("model", "materials", "boundary", "activation", "solver", "output"):
        assert ("[[%s]]" if SECTIONS[name].kind == "array" else "[%s]") % name in text
        for key in SECTIONS[name].keys:
            assert f"  {key.name} " in text
    assert "spacing          number[3]              cm" in text
    assert "length: cm, mm" in text and "stress: N/cm^2, Pa, kPa" in text
    assert "voxel_mechanics" in describe()
