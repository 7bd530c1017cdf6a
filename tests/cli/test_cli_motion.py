"""The ``motor`` and ``move`` commands, as a user runs them."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from app.cli.main import main
from app.engine.files import ROBOTS_DIR, save_assembly
from tests.helpers import assert_close
from tests.motion_robots import planar_arm

MOTOR = ["motor", "--voltage", "24", "--stall-torque", "0.5", "--no-load-rpm", "6000",
         "--resistance", "2"]


def test_motor_json_holds_the_datasheet_constants_and_the_match(capsys):
    assert main([*MOTOR, "--rotor-inertia", "1e-5", "--load-mass", "5", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    w0 = 6000 * 2 * math.pi / 60
    assert out["k_v"] == pytest.approx(24 / w0)
    assert out["k_t"] == pytest.approx(0.5 * 2 / 24)
    assert out["stall_current"] == pytest.approx(12)
    assert out["no_load_speed"] == pytest.approx(w0)
    assert out["max_power"] == pytest.approx(0.5 * w0 / 4)
    assert out["speed_at_max_power"] == pytest.approx(w0 / 2)
    assert out["time_constant"] == pytest.approx(1e-5 * 2 / (out["k_v"] * out["k_t"]))
    r = math.sqrt(1e-5 / 5)
    assert out["matched_pulley"] == pytest.approx(r)
    assert out["max_acceleration"] == pytest.approx(r * 0.5 / (1e-5 + 5 * r * r))
    assert out["top_speed"] == pytest.approx(r * w0)
    rows = {round(row["factor"], 2): row for row in out["ratio_table"]}
    assert rows[2.0]["relative_acceleration"] == pytest.approx(0.8)
    assert rows[3.73]["relative_acceleration"] == pytest.approx(0.5)
    assert out["warnings"] == []


def test_motor_table_is_readable_and_pulley_can_be_given(capsys):
    assert main([*MOTOR, "--rotor-inertia", "1e-5", "--load-mass", "5", "--pulley", "0.002",
                 "--standing-force", "20"]) == 0
    text = capsys.readouterr().out
    assert "k_V = 0.0382 V s/rad" in text and "k_T = 0.04167 N m/A" in text
    assert "given pulley r = 2 mm/rad" in text
    assert "ratio x" in text and "100%" in text and "standing force 20 N" in text
    # the holding torque at the given pulley: 20 N x 2 mm/rad
    assert main([*MOTOR, "--load-mass", "5", "--pulley", "0.002", "--standing-force", "20",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["standing_torque"] == pytest.approx(0.04)


def test_motor_warns_of_a_suspect_datasheet_and_refuses_nonsense(capsys):
    assert main(["motor", "--voltage", "24", "--stall-torque", "1", "--no-load-rpm", "6000",
                 "--resistance", "2", "--json"]) == 0
    assert "differ by" in json.loads(capsys.readouterr().out)["warnings"][0]
    assert main(["motor", "--voltage", "-24", "--stall-torque", "1", "--no-load-rpm", "6000",
                 "--resistance", "2"]) == 1
    assert "voltage must be more than zero" in capsys.readouterr().err


def test_move_writes_csv_with_every_joint(tmp_path, capsys):
    path = tmp_path / "arm.json"
    save_assembly(planar_arm(), path)
    out = tmp_path / "move.csv"
    assert main(["move", str(path), "--from", "a", "--to", "b", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "trapezoid motion of" in printed and "limited by:" in printed
    rows = list(csv.DictReader(out.open()))
    assert float(rows[0]["time [s]"]) == 0
    assert float(rows[-1]["shoulder_position [rad]"]) == pytest.approx(1.2)
    assert float(rows[-1]["elbow_position [rad]"]) == pytest.approx(0.4)
    assert float(rows[-1]["elbow_velocity [rad/s]"]) == pytest.approx(0, abs=1e-12)


def test_move_json_through_keyframes_and_straight_lines(tmp_path, capsys):
    out = tmp_path / "move.json"
    assert main(["move", str(ROBOTS_DIR / "puma.json"), "--from", "home", "--to", "home",
                 "--via", "work", "--linear", "--profile", "scurve", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    assert [(s["start"], s["goal"], s["kind"]) for s in data["segments"]] == [
        ("home", "work", "linear"), ("work", "home", "linear")]
    assert len(data["tool"]) == len(data["times"])
    assert_close(data["positions"][0], data["positions"][-1], atol=1e-9)
    assert data["profile"] == "scurve"
    assert np.all(np.diff(data["times"]) > 0)


def test_move_runs_as_a_program(tmp_path):
    out = tmp_path / "m.csv"
    done = subprocess.run(
        [sys.executable, "-m", "app.cli", "move", str(ROBOTS_DIR / "scara.json"), "--from",
         "pick", "--to", "pick", "--via", "linear:place", "--out", str(out)],
        capture_output=True, text=True, timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert out.read_text().startswith(
        "time [s],arm1_position [rad],arm2_position [rad],lift_position [m],")


@pytest.mark.parametrize(
    "args, words",
    [
        (["--from", "a", "--to", "zz"], "no keyframe 'zz'"),
        (["--from", "a", "--to", "b", "--out", "x.txt"], "must end in .csv or .json"),
        (["--from", "a", "--to", "b", "--via", "fly:b"], "unknown kind 'fly'"),
        (["--from", "a", "--to", "b", "--dt", "-1"], "dt must be above zero"),
    ],
)
def test_bad_moves_say_what_is_wrong_and_write_nothing(tmp_path, capsys, args, words):
    path = tmp_path / "arm.json"
    save_assembly(planar_arm(), path)
    if "--out" not in args:
        args = [*args, "--out", str(tmp_path / "m.csv")]
    assert main(["move", str(path), *args]) == 1
    assert words in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["arm.json"]


def test_move_says_a_one_sample_run_at_its_time(tmp_path, capsys):
    """A limit holding for one sample is said "at t s", as the page says it (it printed
    "0.147-  0.147 s")."""
    out = tmp_path / "m.csv"
    assert main(["move", str(ROBOTS_DIR / "puma.json"), "--from", "home", "--to", "work",
                 "--profile", "scurve", "--dt", "0.05", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    runs = printed.split("limited by:\n")[1].split("peak use")[0].splitlines()
    assert any(line.strip().startswith("at ") for line in runs), printed
    for line in runs:
        if "-" in line.split(" s ")[0]:
            t0, t1 = (float(x) for x in line.split(" s ")[0].split("-"))
            assert t1 > t0, line
