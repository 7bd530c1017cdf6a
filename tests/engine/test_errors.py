"""Every kind of bad input (docs/format.md, "Common rules"): one sentence naming what is wrong,
from the CLI as a user sees it, and nothing written or changed."""

import copy
import json

import numpy as np
import pytest

from app.cli import main
from app.engine.errors import ModelError
from app.engine.files import save_assembly, write_json_atomic
from app.formats import assembly_from_dict
from tests.engine.examples import FORMAT_EXAMPLE


def broken(edit):
    data = copy.deepcopy(FORMAT_EXAMPLE)
    edit(data)
    return data


def arm(data):
    return data["limbs"][1]


CASES = {
    "unknown parent": (
        lambda d: arm(d).update(parent="torso"), "limb 'arm': unknown parent 'torso'"),
    "cycle": (
        lambda d: d["limbs"][0].update(parent="arm", parent_points=[0, 1], points=[0, 1]),
        "closed chain"),
    "point index out of range": (
        lambda d: arm(d).update(parent_points=[1, 7]),
        "limb 'arm': parent_points secondary point 7 is out of range for shape 'bar' (3 points)"),
    "primary and secondary the same": (
        lambda d: arm(d).update(points=[1, 1]),
        "limb 'arm': points has primary and secondary the same point 1"),
    "zero-length hinge": (
        lambda d: d["shapes"]["bar"]["points"].append([0, 0, 1]) or arm(d).update(
            parent_points=[1, 3]),
        "limb 'arm': parent_points [1, 3] is a zero-length hinge"),
    "non-finite number": (
        lambda d: arm(d).update(value=float("inf")), "limb 'arm': value is not a finite number"),
    "non-finite point": (
        lambda d: d["shapes"]["bar"]["points"][2].__setitem__(0, float("nan")),
        "shape 'bar': point 2 has a non-finite coordinate"),
    "value outside its limits": (
        lambda d: arm(d).update(value=4.0),
        "limb 'arm': value 4 rad (229.2°) is outside its limits [-3.14, 3.14] rad"),
    "unknown joint type": (
        lambda d: arm(d).update(joint="spherical"), "limb 'arm': unknown joint type 'spherical'"),
    "unknown shape": (
        lambda d: arm(d).update(shape="nope"), "limb 'arm': unknown shape 'nope'"),
    "duplicate limb": (
        lambda d: arm(d).update(name="base"), "limb 'base' appears twice"),
    "line out of range": (
        lambda d: d["shapes"]["bar"]["lines"].append([0, 9]),
        "shape 'bar': line 2 joins point 9, which is out of range"),
    "misspelt field": (
        lambda d: arm(d).update(parnet="base"), "limb 'arm': unknown field 'parnet'"),
    "missing hinge": (
        lambda d: arm(d).pop("points"), "limb 'arm': points is missing"),
    "limits upside down": (
        lambda d: arm(d).update(limits=[1, -1]), "lower above the upper"),
    "bad root transform": (
        lambda d: d["limbs"][0].update(transform=[[2, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0],
                                                  [0, 0, 0, 1]]),
        "limb 'base': transform must have a rotation block"),
    "string value": (
        lambda d: arm(d).update(value="0.5"), "limb 'arm': value must be a number"),
}


def _write(path, data):
    # json.dumps writes inf/nan as Infinity/NaN, which Python's reader accepts
    path.write_text(json.dumps(data))


@pytest.mark.parametrize("case", sorted(CASES))
def test_cli_check_names_what_is_wrong(case, tmp_path, capsys):
    edit, sentence = CASES[case]
    bad = tmp_path / "bad.json"
    _write(bad, broken(edit))
    assert main(["check", str(bad)]) == 1
    err = capsys.readouterr().err
    assert sentence in err, err
    assert str(bad) in err  # names the file
    assert "Traceback" not in err and err.count("\n") == 1  # one sentence, one line


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_writes_nothing(case, tmp_path, capsys):
    edit, _ = CASES[case]
    bad, out = tmp_path / "bad.json", tmp_path / "out.json"
    _write(bad, broken(edit))
    out.write_text("old contents")
    assert main(["export", str(bad), "--out", str(out)]) == 1
    assert main(["render", str(bad), "--out", str(tmp_path / "x.png")]) == 1
    assert out.read_text() == "old contents"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.json", "out.json"]


def test_refused_edit_leaves_the_assembly_as_it_was():
    a = assembly_from_dict(FORMAT_EXAMPLE)
    with pytest.raises(ModelError, match="outside its limits"):
        a.with_values({"arm": 9.0})
    with pytest.raises(ModelError, match="no limb 'leg'"):
        a.with_values({"leg": 0.0})
    with pytest.raises(ModelError, match="is a root"):
        a.with_values({"base": 0.1})
    assert a.limb("arm").value == 0.5


def test_file_level_errors(tmp_path, capsys):
    (tmp_path / "junk.json").write_text("{not json")
    assert main(["check", str(tmp_path / "junk.json")]) == 1
    assert "is not valid JSON" in capsys.readouterr().err
    assert main(["check", str(tmp_path / "missing.json")]) == 1
    assert "no such file" in capsys.readouterr().err
    (tmp_path / "fmt.json").write_text(json.dumps({**FORMAT_EXAMPLE, "format": "other"}))
    assert main(["check", str(tmp_path / "fmt.json")]) == 1
    assert "format must be 'robot-builder.assembly'" in capsys.readouterr().err


def test_cli_option_errors(tmp_path, capsys):
    good = tmp_path / "good.json"
    _write(good, FORMAT_EXAMPLE)
    assert main(["pose", str(good), "--set", "arm"]) == 1
    assert "must be written LIMB=VALUE" in capsys.readouterr().err
    assert main(["pose", str(good), "--set", "arm=abc"]) == 1
    assert "'abc' is not a number" in capsys.readouterr().err
    assert main(["render", str(good), "--size", "big", "--out", str(tmp_path / "a.png")]) == 1
    assert "WIDTHxHEIGHT" in capsys.readouterr().err
    assert main(["render", str(good), "--out", str(tmp_path / "a.gif")]) == 1
    assert "must end in .png or .svg" in capsys.readouterr().err
    assert main(["render", str(good), "--distance", "-1", "--out", str(tmp_path / "a.png")]) == 1
    assert "distance must be positive" in capsys.readouterr().err


def test_save_is_atomic_when_the_write_fails(tmp_path, monkeypatch):
    target = tmp_path / "robot.json"
    target.write_text("the old robot")
    a = assembly_from_dict(FORMAT_EXAMPLE)

    def crash(*args, **kwargs):
        raise OSError("disk pulled out")

    monkeypatch.setattr("app.engine.files.os.replace", crash)
    with pytest.raises(OSError):
        save_assembly(a, target)
    assert target.read_text() == "the old robot"
    assert [p.name for p in tmp_path.iterdir()] == ["robot.json"]  # no temporary left


def test_save_refuses_what_json_cannot_hold(tmp_path):
    target = tmp_path / "x.json"
    target.write_text("old")
    with pytest.raises(TypeError):
        write_json_atomic(target, {"bad": np.float32(1)})
    assert target.read_text() == "old"


@pytest.mark.parametrize(("joint", "limits", "value", "words"), [
    ("revolute", [-0.5236, 0.5], 1.2,
     "keyframe 'home': limb 'arm' value 1.2 rad (68.75°) is outside its limits "
     "[-0.5236, 0.5] rad ([-30°, 28.65°])"),
    ("prismatic", [0, 0.2], 0.3,
     "keyframe 'home': limb 'arm' value 0.3 m is outside its limits [0, 0.2] m"),
])
def test_a_value_outside_the_limits_is_said_in_the_page_s_units_too(joint, limits, value,
                                                                     words):
    """Revolute values and limits in degrees beside the file's radians (the page speaks
    degrees), prismatic ones in metres; a keyframe's as a limb's."""
    data = copy.deepcopy(FORMAT_EXAMPLE)
    arm(data).update(joint=joint, limits=limits, value=0.0)
    data["keyframes"] = {"home": {"arm": value}}
    with pytest.raises(ModelError) as refused:
        assembly_from_dict(data)
    assert str(refused.value) == words
