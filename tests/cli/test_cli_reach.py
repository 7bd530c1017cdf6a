"""robot-builder reach, compare and sweep, run as a user runs them (through main)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from PIL import Image

from app.cli.main import main
from app.engine.files import assembly_to_dict
from app.kinematics import reach_run
from app.kinematics.chain import chain_to_assembly
from app.kinematics.reach_run import load_map
from tests.kinematics.reach_chains import ARM3, ARM3_LIMITS, chain

SHORT = dict(ARM3_LIMITS, q2=[-0.5, 0.5])


def write(path, data):
    path.write_text(json.dumps(data))
    return path


def chain_file(tmp_path, name="arm.json", limits=ARM3_LIMITS, steps=ARM3):
    data = {"format": "robot-builder.chain", "convention": "ets", "transforms": steps,
            "limits": limits}
    return write(tmp_path / name, data)


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_reach_writes_a_map_with_progress(tmp_path, capsys):
    out = tmp_path / "m.npz"
    code, text, err = run(capsys, "reach", chain_file(tmp_path), "--voxel", "0.2", "--out", out,
                          "--chunk", "100")
    assert code == 0, err
    assert "voxels within reach" in text and "reached" in text
    assert "reach [" in err and "voxels" in err and err.rstrip().endswith("voxels")
    m = load_map(out)
    assert m.settings["position_only"] and m.settings["voxel"] == 0.2
    assert set(np.unique(m.index)) <= {0.0, 1.0} and 0 < m.reached.mean() < 1
    assert not (tmp_path / ".m.npz.chunks").exists()
    with np.load(out) as z:
        assert {"centers", "index", "manipulability", "q", "settings"} <= set(z.files)


def test_reach_with_orientations_and_bounds(tmp_path, capsys):
    out = tmp_path / "m.npz"
    code, _, err = run(capsys, "reach", chain_file(tmp_path), "--voxel", "0.2",
                       "--orientations", "4", "--bounds=-0.8,-0.8,0,0.8,0.8,0.8", "--out", out)
    assert code == 0, err
    m = load_map(out)
    assert m.settings["orientations"] == 4 and not m.settings["position_only"]
    assert m.centers.min() >= -0.8 - 1e-9 and m.centers[:, 2].min() >= 0
    assert set(np.round(np.unique(m.index) * 4, 9)) <= {0, 1, 2, 3, 4}


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--voxel", "0"], "--voxel '0' must be a voxel edge in metres above 0"),
        (["--voxel", "abc"], "--voxel 'abc' must be a voxel edge"),
        (["--voxel", "0.1", "--bounds", "1,2,3"], "must be six numbers"),
        (["--voxel", "0.1", "--bounds", "1,0,0,0,1,1"], "each of X0, Y0, Z0 must be below"),
        (["--voxel", "0.1", "--bounds", "5,5,5,6,6,6"], "no voxel centre of the bounds is within"),
        (["--voxel", "0.000001"], "over the 20,000,000 limit"),
        (["--voxel", "0.1", "--tool", "nope"], "tool: there is no limb 'nope'"),
        (["--voxel", "0.1", "--orientations", "0"], "number of orientations"),
        (["--voxel", "0.1", "--chunk", "0"], "the chunk must be a whole number"),
    ],
)
def test_reach_errors_are_sentences(tmp_path, capsys, args, message):
    out = tmp_path / "m.npz"
    code, _, err = run(capsys, "reach", chain_file(tmp_path), *args, "--out", out)
    assert code == 1
    assert message in err and "Traceback" not in err
    assert not out.exists() and not (tmp_path / ".m.npz.chunks").exists()


def test_a_tool_no_joint_moves_is_refused(tmp_path, capsys):
    a = chain_to_assembly(chain(ARM3, ARM3_LIMITS))
    path = write(tmp_path / "a.json", assembly_to_dict(a))
    code, _, err = run(capsys, "reach", path, "--voxel", "0.1", "--tool", a.limbs[0].name,
                       "--out", tmp_path / "m.npz")
    assert code == 1 and "has no movable joint between it and its root" in err


def test_reach_out_must_be_npz_and_the_scheduler_reachable(tmp_path, capsys, monkeypatch):
    code, _, err = run(capsys, "reach", chain_file(tmp_path), "--voxel", "0.2", "--out",
                       tmp_path / "m.png")
    assert code == 1 and "must end in .npz" in err
    monkeypatch.setattr(reach_run, "CONNECT_TIMEOUT", 1)
    code, _, err = run(capsys, "reach", chain_file(tmp_path), "--voxel", "0.2", "--out",
                       tmp_path / "m.npz", "--scheduler", "tcp://127.0.0.1:8169")
    assert code == 1 and "could not reach the Dask scheduler at tcp://127.0.0.1:8169" in err
    assert not (tmp_path / ".m.npz.chunks").exists()


def test_reach_interrupted_then_resumed(tmp_path, capsys, monkeypatch):
    real = reach_run.solve_chunk
    calls = []

    def flaky(job, i):
        calls.append(i)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(job, i)

    monkeypatch.setattr(reach_run, "solve_chunk", flaky)
    args = ["reach", chain_file(tmp_path), "--voxel", "0.2", "--chunk", "150",
            "--out", tmp_path / "m.npz"]
    code, _, err = run(capsys, *args)
    assert code == 130 and "run the same command again to resume" in err
    assert len(list((tmp_path / ".m.npz.chunks").rglob("chunk-*.npz"))) == 2
    calls.clear()
    code, _, err = run(capsys, *args)
    assert code == 0 and calls and 0 not in calls and 1 not in calls
    monkeypatch.setattr(reach_run, "solve_chunk", real)
    code, _, _ = run(capsys, *args[:-1], tmp_path / "whole.npz")
    assert (tmp_path / "m.npz").read_bytes() == (tmp_path / "whole.npz").read_bytes()


def test_compare_two_designs(tmp_path, capsys):
    a = chain_file(tmp_path, "a.json")
    b = chain_file(tmp_path, "b.json", SHORT)
    code, out, err = run(capsys, "compare", a, b, "--voxel", "0.2", "--maps", tmp_path / "maps")
    assert code == 0, err
    res = json.loads(out)
    assert res["a"]["reached"] > res["b"]["reached"] > 0  # B's shoulder moves less
    assert res["only_b"]["voxels"] <= 2 and res["only_a"]["voxels"] > 10
    assert res["a"]["reached"] == res["both"] + res["only_a"]["voxels"]
    assert res["a"]["volume"] == pytest.approx(res["a"]["reached"] * 0.2**3)
    ma, mb = load_map(tmp_path / "maps" / "a.npz"), load_map(tmp_path / "maps" / "b.npz")
    assert np.array_equal(ma.centers, mb.centers)  # one grid


def test_sweep_a_joint_limit_writes_a_table_and_a_plot(tmp_path, capsys):
    table = tmp_path / "s.csv"
    code, out, err = run(capsys, "sweep", chain_file(tmp_path), "--vary", "q2.upper=0:1.6:3",
                         "--voxel", "0.25", "--out", table)
    assert code == 0, err
    assert "3 designs" in out
    rows = list(csv.DictReader(table.open()))
    assert list(rows[0]) == ["q2.upper [rad]", "voxels", "reached", "volume [m^3]",
                             "mean_index", "best_manipulability"]
    assert [float(r["q2.upper [rad]"]) for r in rows] == [0.0, 0.8, 1.6]
    volumes = [float(r["volume [m^3]"]) for r in rows]
    assert volumes[0] < volumes[1] < volumes[2]  # a wider limit reaches more
    with Image.open(tmp_path / "s.png") as im:
        assert im.size == (640, 480)
        pixels = np.asarray(im.convert("RGB")).reshape(-1, 3)
        assert len(np.unique(pixels, axis=0)) > 3


def test_sweep_a_scale_and_a_hinge(tmp_path, capsys):
    path = chain_file(tmp_path)
    code, _, err = run(capsys, "sweep", path, "--vary", "q3.scale=0.5:1:2", "--voxel", "0.25",
                       "--out", tmp_path / "s.csv")
    assert code == 0, err
    rows = list(csv.DictReader((tmp_path / "s.csv").open()))
    assert "q3.scale" in rows[0]  # a ratio: no unit
    assert float(rows[0]["volume [m^3]"]) < float(rows[1]["volume [m^3]"])
    code, _, err = run(capsys, "sweep", path, "--vary", "q3.hinge.x=0.2:0.4:2", "--voxel", "0.25",
                       "--out", tmp_path / "h.csv")
    assert code == 0, err
    assert next(csv.reader((tmp_path / "h.csv").open()))[0] == "q3.hinge.x [m]"


def test_a_sweeps_table_gives_a_limit_in_its_joints_unit(tmp_path, capsys):
    """A prismatic joint's limit in metres, a revolute one's in radians (the header)."""
    path = chain_file(tmp_path, limits={"q1": [-2.5, 2.5], "d": [0.0, 0.5]},
                      steps=[{"rz": "q1"}, {"tz": "d"}, {"tx": 0.4}])
    for vary, column in (("d.upper=0.2:0.5:2", "d.upper [m]"),
                         ("q1.lower=-2:-1:2", "q1.lower [rad]")):
        code, _, err = run(capsys, "sweep", path, "--vary", vary, "--voxel", "0.25",
                           "--out", tmp_path / "s.csv")
        assert code == 0, err
        assert next(csv.reader((tmp_path / "s.csv").open()))[0] == column


@pytest.mark.parametrize(
    ("vary", "message"),
    [
        ("q2.colour=0:1:2", "must be LIMB.FIELD=START:STOP:COUNT"),
        ("q2.upper=0:1:x", "COUNT a whole number"),
        ("q2.upper=0:1:0", "COUNT must be 1 to 200"),
        ("nope.upper=0:1:2", "there is no limb 'nope'"),
        ("q2.lower=3:4:2", "puts the lower limit above the upper"),
        ("q3.scale=-1:1:2", "must stay above 0"),
    ],
)
def test_sweep_errors(tmp_path, capsys, vary, message):
    code, _, err = run(capsys, "sweep", chain_file(tmp_path), "--vary", vary, "--voxel", "0.25",
                       "--out", tmp_path / "s.csv")
    assert code == 1 and message in err and "Traceback" not in err
    assert not (tmp_path / "s.csv").exists()


def test_compare_draws_the_voxels_only_one_reaches(tmp_path, capsys):
    a = chain_file(tmp_path, "a.json")
    b = chain_file(tmp_path, "b.json", SHORT)
    png = tmp_path / "c.png"
    code, out, err = run(capsys, "compare", a, b, "--voxel", "0.2", "--png", png, "--view", "top")
    assert code == 0, err
    assert json.loads(out)["picture"] == str(png)
    with Image.open(png) as im:
        pixels = np.asarray(im.convert("RGB")).reshape(-1, 3)
    colours = {tuple(p) for p in np.unique(pixels, axis=0).tolist()}
    assert {(200, 200, 200), (33, 102, 172)} <= colours  # both, and only A (B reaches less)
    code, _, err = run(capsys, "compare", a, b, "--voxel", "0.2", "--png", tmp_path / "c.jpg")
    assert code == 1 and "must end in .png" in err
