"""Every case of the Rust hostile-input corpus (tests/suite/hostile_inputs.rs, exported with
every generated input) raises the matching Python exception, with the Rust test's checks:
the class of the expected variant, the element/key and attribute exactly, the file label and
every named element/field in the message. A crash (a panic through the extension) would end
the interpreter or raise pyo3's PanicException, which is not a PneumaticTeleopError.
"""

import pytest

import pneumatic_teleop as pt

#: The Rust test's `Variant` -> the exception classes it may arrive as (Key: a refused value,
#: or the circuit after the overrides, reported under the key `parameters`).
CLASSES = {
    "Xml": (pt.RigXmlError,),
    "TooDeep": (pt.RigTooDeepError,),
    "Invalid": (pt.RigInvalidError,),
    "Toml": (pt.ScenarioTomlError,),
    "Key": (pt.ScenarioKeyError, pt.ScenarioCircuitError),
}


def load(case):
    if case["kind"] == "rig":
        return pt.rig_from_str(case["text"], case["label"])
    return pt.scenario_from_str(case["text"], case["label"], ".")


def test_corpus_is_complete(hostile_corpus):
    # The Rust test asserts at least 40 cases; the export must carry them all, names unique.
    names = [c["name"] for c in hostile_corpus]
    assert len(names) >= 40 and len(set(names)) == len(names)


def test_every_hostile_case_raises_its_exception(hostile_corpus):
    failures = []
    for case in hostile_corpus:
        try:
            load(case)
        except pt.PneumaticTeleopError as e:
            problems = check(case, e)
        except BaseException as e:  # a panic, or anything not of the hierarchy
            problems = [f"raised {type(e).__name__}: {e}"]
        else:
            problems = ["ACCEPTED"]
        if problems:
            failures.append(f"{case['kind']} {case['name']}: {'; '.join(problems)}")
    assert not failures, "\n".join(failures)


def check(case, e):
    problems = []
    shown = str(e)
    if not isinstance(e, CLASSES[case["expect"]]):
        problems.append(f"{type(e).__name__}, expected {case['expect']}")
    if e.file != case["label"] or case["label"] not in shown:
        problems.append(f"file {e.file!r}, expected {case['label']!r}")
    if case["expect"] == "Invalid":
        if e.element != case["element"] or e.attribute != case["field"] or e.field != case["field"]:
            problems.append(f"element/attribute {e.element!r}/{e.attribute!r}")
    elif case["expect"] == "TooDeep":
        if e.element != case["element"] or e.line is None:
            problems.append(f"element {e.element!r} line {e.line!r}")
    elif case["expect"] == "Key":
        if e.key != case["element"] or e.field != case["element"]:
            problems.append(f"key {e.key!r}")
    elif case["expect"] == "Xml":
        if not (isinstance(e.line, int) and isinstance(e.column, int)):
            problems.append(f"line/column {e.line!r}/{e.column!r}")
    for needle in (case["element"], case["field"]):
        if needle and needle not in shown:
            problems.append(f"message does not contain {needle!r}")
    return problems


def test_toml_errors_carry_the_line():
    # `duration = ` on the default scenario's 5th line or so: the parser names line and column.
    text = "rig = \"builtin:teleop_5m\"\nduration = \n"
    with pytest.raises(pt.ScenarioTomlError) as ei:
        pt.scenario_from_str(text, "t.toml")
    assert ei.value.line == 2 and ei.value.column is not None and ei.value.file == "t.toml"


def test_missing_files_raise_io_errors(tmp_path):
    with pytest.raises(pt.ScenarioIoError) as ei:
        pt.load_scenario(tmp_path / "none.toml")
    assert ei.value.file == str(tmp_path / "none.toml")
    with pytest.raises(pt.RigIoError) as ei:
        pt.load_rig(tmp_path / "none.urdf")
    assert ei.value.file == str(tmp_path / "none.urdf")


def test_overrides_are_checked():
    sc = pt.Scenario.default_wall()
    with pytest.raises(pt.ParameterError) as ei:
        sc.set_parameter("line.*.lenght", 3.0)
    assert ei.value.field == "line.*.lenght"
    with pytest.raises(pt.ScenarioCircuitError) as ei:
        sc.set_parameter("line.*.length", 1e6)
    assert ei.value.key == "parameters" and "length" in str(ei.value)
    # A refused override leaves the scenario as it was; an accepted one sets both lines.
    assert sc.set_parameter("line.*.length", 3.0) == 2
    lengths = {p["name"]: p["value"] for p in pt.params(sc) if p["name"].endswith(".length")}
    assert set(lengths.values()) == {3.0}, lengths
