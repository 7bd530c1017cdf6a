"""``robot-builder dynamics``: the three forms of samples, --out, --gravity, and bad
samples refused with a sentence and exit 1."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.cli.main import main
from app.dynamics.torques import joint_torques
from app.engine.files import assembly_to_dict
from tests.dynamics.robots import walker
from tests.helpers import assert_close


@pytest.fixture
def robot(tmp_path):
    path = tmp_path / "walker.json"
    path.write_text(json.dumps(assembly_to_dict(walker())))
    return path


def run(capsys, *args):
    code = main(["dynamics", *map(str, args)])
    out, err = capsys.readouterr()
    return code, out, err


def test_a_list_of_samples(robot, capsys):
    samples = [{"q": {"hip_l": 0.2, "mast": 0.05}, "qd": {"wrist": 1.0}, "qdd": {"knee_r": 2}},
               {}]
    code, out, err = run(capsys, robot, "--samples", json.dumps(samples))
    assert code == 0 and err == ""
    rows = json.loads(out)["torques"]
    a = walker()
    q = np.tile(a.joint_values(), (2, 1))
    qd, qdd = np.zeros_like(q), np.zeros_like(q)
    names = a.joint_names
    q[0, names.index("hip_l")], q[0, names.index("mast")] = 0.2, 0.05
    qd[0, names.index("wrist")], qdd[0, names.index("knee_r")] = 1.0, 2.0
    want = joint_torques(a, q, qd, qdd)
    assert list(rows[0]) == list(names)
    assert_close([[r[n] for n in names] for r in rows], want, atol=1e-12)


def test_arrays_a_file_and_an_npz_give_the_same(robot, tmp_path, capsys):
    a = walker()
    rng = np.random.default_rng(0)
    names = list(a.joint_names)
    q = a.joint_values() + rng.uniform(-0.05, 0.05, (3, len(names)))
    qd, qdd = rng.normal(size=q.shape), rng.normal(size=q.shape)
    data = {"names": names, "q": q.tolist(), "qd": qd.tolist(), "qdd": qdd.tolist()}
    (tmp_path / "s.json").write_text(json.dumps(data))
    code, out, _ = run(capsys, robot, "--samples", tmp_path / "s.json")
    assert code == 0
    got = np.array([[r[n] for n in names] for r in json.loads(out)["torques"]])
    assert_close(got, joint_torques(a, q, qd, qdd), atol=1e-12)
    np.savez(tmp_path / "s.npz", names=np.array(names), q=q, qd=qd, qdd=qdd)
    code, out, _ = run(capsys, robot, "--samples", tmp_path / "s.npz", "--out",
                       tmp_path / "t.npz")
    assert code == 0 and "3 samples" in out
    with np.load(tmp_path / "t.npz") as f:
        assert list(f["names"]) == names
        assert_close(f["torques"], got, atol=1e-12)


def test_gravity_and_joint_names(robot, capsys):
    code, out, _ = run(capsys, robot, "--samples", '[{"q": {"hip_l": 0.3}}]', "--gravity",
                       "0,0,0")
    assert code == 0
    assert all(abs(v) < 1e-12 for v in json.loads(out)["torques"][0].values())
    code, out, _ = run(capsys, robot, "--samples", '[{}]', "--gravity", "0,0,-1.62")
    moon = json.loads(out)["torques"][0]["hip_l"]
    code, out, _ = run(capsys, robot, "--samples", '[{}]')
    earth = json.loads(out)["torques"][0]["hip_l"]
    assert moon == pytest.approx(earth * 1.62 / 9.81, rel=1e-12)


@pytest.mark.parametrize(("samples", "message"), [
    ('[{"q": {"elbow": 1}}]', "there is no limb 'elbow'"),
    ('[{"q": {"finger_b": 0.01}}]', "limb 'finger_b' follows limb 'finger_a' (mimic)"),
    ('[{"q": {"tool": 0.01}}]', "limb 'tool' has no joint that moves"),
    ('[{"q": {"hip_l": "a"}}]', "sample 0 q 'hip_l' must be a number"),
    ('[{"speed": {}}]', "sample 0: unknown field 'speed'"),
    ('{"names": ["hip_l"], "q": [[1, 2]]}', "q must have shape (samples, 1)"),
    ('{"names": ["hip_l"], "q": [[1]], "qd": [[1], [2]]}', "qd has 2 samples and q has 1"),
    ('{"names": ["hip_l", "hip_l"], "q": [[1, 1]]}', "names lists a joint twice"),
    ('{"names": ["hip_l"], "q": [[Infinity]]}', "q row 0 'hip_l' is not a finite number"),
    ('{"q": [[1]]}', "the samples need 'names' and 'q'"),
    ("[1", "--samples is neither a file nor JSON"),
    ("7", "the samples must be a list"),
])
def test_bad_samples_get_a_sentence_and_exit_1(robot, capsys, samples, message):
    code, out, err = run(capsys, robot, "--samples", samples)
    assert code == 1 and out == ""
    assert message in err and "Traceback" not in err


def test_bad_options_and_files(robot, tmp_path, capsys):
    assert "must be written GX,GY,GZ" in run(capsys, robot, "--samples", "[{}]",
                                             "--gravity", "1,2")[2]
    assert "must end in .npz" in run(capsys, robot, "--samples", "[{}]", "--out", "t.csv")[2]
    code, _, err = run(capsys, robot, "--samples", tmp_path / "none.npz")
    assert code == 1 and "no such file" in err
    (tmp_path / "junk.npz").write_bytes(b"junk")
    assert "is not a readable .npz" in run(capsys, robot, "--samples", tmp_path / "junk.npz")[2]


def test_massless_limbs_are_named(tmp_path, capsys):
    data = assembly_to_dict(walker())
    del data["shapes"]["finger"]["inertial"]
    (tmp_path / "r.json").write_text(json.dumps(data))
    code, _, err = run(capsys, tmp_path / "r.json", "--samples", "[{}]")
    assert code == 0
    assert "note: limbs 'finger_a', 'finger_b', 'tool' have no mass" in err
