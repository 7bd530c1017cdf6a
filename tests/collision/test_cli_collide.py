"""``robot-builder collide FILE --samples S.json`` and ``--find-pairs``, run through main
as a user runs them: the output of the issue, joint names, defaults, and the errors."""

from __future__ import annotations

import json

import pytest

from app.cli.main import main
from app.collision import check
from app.engine.files import assembly_to_dict, load_assembly, save_assembly
from tests.collision.robots import every_kind


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def robot(tmp_path):
    a = every_kind(tmp_path)
    data = assembly_to_dict(a)
    data["limbs"][3]["joint_name"] = "elbow_joint"  # 'cap' is also set by this name
    path = tmp_path / "r.json"
    path.write_text(json.dumps(data))
    return path


def test_samples_give_verdicts_closest_pairs_and_accept_joint_names(capsys, tmp_path, robot):
    a = load_assembly(robot)
    samples = [{"q": {}}, {"q": {"elbow_joint": 2.6, "blob": 2.6}},
               {"q": {"cap": 2.6, "blob": 2.6}}]
    (tmp_path / "s.json").write_text(json.dumps(samples))
    code, out, err = run(capsys, "collide", robot, "--samples", tmp_path / "s.json")
    assert code == 0 and err == ""
    results = json.loads(out)["results"]
    assert len(results) == 3
    assert results[1] == results[2]  # a joint_name is its limb
    v = {"cap": 2.6, "blob": 2.6}
    for got, values in zip(results, [{}, v, v], strict=True):
        want = check(a.with_values(values)).summary(0)  # the others at the robot's own values
        assert got == json.loads(json.dumps(want))
        assert set(got) == {"colliding", "pairs", "closest"}
        assert got["colliding"] == bool(got["pairs"])
        assert set(got["closest"]) == {"pair", "distance"}
    assert results[1]["pairs"] == [["base", "blob"]]


def test_without_samples_the_robot_at_its_values(capsys, robot):
    code, out, _ = run(capsys, "collide", robot)
    assert code == 0
    assert json.loads(out)["results"] == [
        json.loads(json.dumps(check(load_assembly(robot)).summary(0)))]


@pytest.mark.parametrize(("samples", "words"), [
    ({"q": {}}, "must hold a list of samples"),
    ([{"q": {"nope": 1}}], "sample 0: there is no limb 'nope'"),
    ([{}, {"q": {"cap": 9}}], "sample 1: limb 'cap': value 9 rad (515.7°) is outside its limits"),
    ([{"q": {"cap": "1"}}], "sample 0: the value of 'cap' must be a number"),
    ([{"q": {"cap": True}}], "sample 0: the value of 'cap' must be a number"),
    ([{"q": [1, 2]}], "sample 0: q must be an object"),
    ([{"x": {}}], "sample 0 must be an object"),
    ([{"q": {"base": 0.1}}], "sample 0: limb 'base' is a root and has no value to set"),
    ("[1, 2", "is not valid JSON"),
])
def test_bad_samples_are_a_sentence_and_exit_1(capsys, tmp_path, robot, samples, words):
    path = tmp_path / "s.json"
    path.write_text(samples if isinstance(samples, str) else json.dumps(samples))
    code, out, err = run(capsys, "collide", robot, "--samples", path)
    assert code == 1 and out == ""
    assert err.startswith(f"error: {path}: ") and words in err and "Traceback" not in err
    assert err.count("\n") == 1


def test_other_bad_input(capsys, tmp_path, robot):
    code, _, err = run(capsys, "collide", tmp_path / "none.json")
    assert code == 1 and "no such file" in err
    code, _, err = run(capsys, "collide", robot, "--samples", tmp_path / "none.json")
    assert code == 1 and "none.json: no such file" in err
    code, _, err = run(capsys, "collide", robot, "--out", tmp_path / "x.json")
    assert code == 1 and "--out is only for --find-pairs" in err
    code, _, err = run(capsys, "collide", robot, "--find-pairs", "--poses", "0")
    assert code == 1 and "samples must be a whole number from 1" in err
    code, _, err = run(capsys, "collide", robot, "--find-pairs", "--out", tmp_path / "x.urdf")
    assert code == 1 and "(.json)" in err and not (tmp_path / "x.urdf").exists()


def test_find_pairs_prints_proposals_and_writes_them_allowed(capsys, tmp_path, robot):
    a = load_assembly(robot)
    stuck = a.with_values({"cap": 2.6, "blob": 2.6})  # a pair that collides at its values
    save_assembly(stuck, tmp_path / "stuck.json")
    code, out, _ = run(capsys, "collide", tmp_path / "stuck.json", "--find-pairs",
                       "--poses", "100", "--out", tmp_path / "ok.json")
    assert code == 0
    found = json.loads(out)
    assert found["written"] == str(tmp_path / "ok.json")
    proposals = found["proposals"]
    assert proposals and all(set(p) == {"pair", "reason", "fraction"} for p in proposals)
    assert any(p["reason"] == "default" for p in proposals)
    done = load_assembly(tmp_path / "ok.json")
    assert {tuple(p["pair"]) for p in proposals} == set(done.allowed_collisions)
    was = {frozenset(p) for p in check(stuck).colliding_pairs()}
    assert was and not was & {frozenset(p) for p in check(done.with_values({})).pairs}
