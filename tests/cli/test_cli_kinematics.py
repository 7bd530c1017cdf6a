"""The fk, ik and workspace commands, run as a user runs them (through main)."""

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from app.cli.main import main
from app.engine.files import ROBOTS_DIR
from app.engine.pose import limb_transforms
from app.engine.tolerances import TOL
from app.formats import load_assembly
from tests.helpers import assert_close

_REFERENCE_FILE = Path(__file__).parents[1] / "data" / "kinematics_reference.json"
REFERENCE = json.loads(_REFERENCE_FILE.read_text())[
    "robots"
]
PUMA560 = str(ROBOTS_DIR / "puma560.chain.json")
PUMA = str(ROBOTS_DIR / "puma.json")
HEXAPOD = str(ROBOTS_DIR / "hexapod.json")


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def values(q):
    return ",".join(repr(float(x)) for x in q)


def test_fk_of_a_chain_matches_the_toolbox(capsys):
    ref = REFERENCE["puma560.chain.json"]
    for q, T in list(zip(ref["q"], ref["transform"], strict=True))[:3]:
        code, out, _ = run(capsys, "fk", PUMA560, "--q=" + values(q))
        assert code == 0
        assert_close(json.loads(out)["transform"], T, atol=1e-12)


def test_fk_accepts_degrees_and_a_tool_point(capsys):
    code, out, _ = run(capsys, "fk", PUMA, "--q", "30deg,0,0,0,0,0", "--tool", "gripper:0")
    assert code == 0
    puma = load_assembly(PUMA)
    T = limb_transforms(puma, [np.radians(30), 0, 0, 0, 0, 0])[puma.index["gripper"]]
    expect = T.copy()
    expect[:3, 3] = T[:3, :3] @ puma.shapes[puma.limb("gripper").shape].points[0] + T[:3, 3]
    assert_close(json.loads(out)["transform"], expect, atol=1e-12)


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["fk", PUMA560, "--q", "0,0"], "--q has 2 values but the robot has 6 joints"),
        (["fk", PUMA560, "--q", "0,a,0,0,0,0"], "--q: 'a' is not a number"),
        (["fk", PUMA560, "--q", "0,,0"], "--q must be comma-separated values"),
        (["fk", PUMA, "--q", "0,0,0,0,0,0", "--tool", "elbow"], "tool: there is no limb 'elbow'"),
        (["fk", "missing.json", "--q", "0"], "missing.json: no such file"),
        (["ik", PUMA560], "give either --target-pose or --target-position"),
        (["ik", PUMA560, "--target-pose", "[[1,0],[0,1]]"], "--target-pose must be 4x4"),
        (["ik", PUMA560, "--target-pose", "nope"], "--target-pose must be a 4x4 JSON list"),
        (["ik", PUMA560, "--target-position", "1,2"], "--target-position must be three values"),
        (
            ["ik", PUMA560, "--target-position", "0.5,0,0.5", "--seed", "0,0"],
            "--seed has 2 values but the robot has 6 joints",
        ),
        (
            ["ik", PUMA560, "--target-position", "0.5,0,0.5", "--all", "--keep", "q3"],
            "--all finds every solution with lm",
        ),
        (
            ["workspace", PUMA560, "--samples", "0", "--out", "x.png"],
            "samples must be a whole number",
        ),
        (["workspace", PUMA560, "--samples", "10", "--out", "x.gif"], "must end in .png or .json"),
    ],
)
def test_bad_input_exits_1_with_a_sentence(capsys, argv, message):
    code, out, err = run(capsys, *argv)
    assert code == 1 and out == ""
    assert err.startswith("error: ") and message in err and "Traceback" not in err


def test_ik_pose_target_reached_and_checked(capsys):
    q = np.array([0.3, 0.4, -0.6, 0.2, 0.7, -0.1])
    code, out, _ = run(capsys, "fk", PUMA560, "--q=" + values(q))
    target = json.loads(out)["transform"]
    code, out, err = run(capsys, "ik", PUMA560, "--target-pose", json.dumps(target))
    assert code == 0, err
    result = json.loads(out)
    assert result["success"] and result["solutions"] == [result["q"]]
    assert result["position_error"] <= TOL.ik_position
    assert result["orientation_error"] <= TOL.ik_orientation
    code, out, _ = run(capsys, "fk", PUMA560, "--q=" + values(result["q"]))
    assert_close(json.loads(out)["transform"], target, atol=1e-6)


def test_ik_position_with_a_seed_stays_near_it(capsys):
    seed = [0.1, -0.9, 1.0, 0.0, 0.4, 0.0]
    code, out, _ = run(capsys, "fk", PUMA, "--q=" + values(seed))
    p = np.array(json.loads(out)["transform"])[:3, 3] + [0.02, 0.0, -0.01]
    code, out, _ = run(
        capsys, "ik", PUMA, "--target-position=" + values(p), "--seed=" + values(seed)
    )
    result = json.loads(out)
    assert code == 0 and result["success"] and result["orientation_error"] is None
    assert np.abs(np.array(result["q"]) - seed).max() < 0.2


def test_ik_unreachable_exits_2_and_still_prints_the_closest_pose(capsys):
    code, out, err = run(capsys, "ik", PUMA560, "--target-position", "3,0,0.5")
    assert code == 2
    result = json.loads(out)
    assert not result["success"] and result["solutions"] == []
    assert result["position_error"] > 2.0 and len(result["q"]) == 6
    assert "not reached" in err and "m off the target" in err


def test_ik_all_lists_distinct_checked_solutions(capsys):
    q = [0.3, 0.4, -0.6, 0.2, 0.7, -0.1]
    code, out, _ = run(capsys, "fk", PUMA560, "--q=" + values(q))
    target = json.loads(out)["transform"]
    code, out, _ = run(capsys, "ik", PUMA560, "--target-pose", json.dumps(target), "--all")
    result = json.loads(out)
    assert code == 0 and len(result["solutions"]) >= 2
    assert result["q"] == result["solutions"][0]
    for sol in result["solutions"]:
        code, out, _ = run(capsys, "fk", PUMA560, "--q=" + values(sol))
        assert_close(json.loads(out)["transform"], target, atol=1e-6)


def test_ik_places_several_feet(capsys):
    hexapod = load_assembly(HEXAPOD)
    feet = ["front_left_tibia", "rear_right_tibia"]
    q = hexapod.joint_values() + 0.1
    args = []
    for foot in feet:
        code, out, _ = run(capsys, "fk", HEXAPOD, "--q=" + values(q), "--tool", foot)
        p = np.array(json.loads(out)["transform"])[:3, 3]
        args += ["--tool", foot, "--target-position=" + values(p)]
    code, out, err = run(capsys, "ik", HEXAPOD, *args)
    assert code == 0, err
    assert json.loads(out)["success"]
    code, _, err = run(capsys, "ik", HEXAPOD, *args[:3], "--tool", feet[1])
    assert code == 1 and "one target for each of the 2 tools" in err


def test_ik_keep_a_joint_on_a_redundant_arm(capsys):
    panda = str(ROBOTS_DIR / "panda.chain.json")
    q = [0.2, 0.3, 1.0, -1.5, 0.3, 1.8, 0.4]
    code, out, _ = run(capsys, "fk", panda, "--q=" + values(q))
    target = json.loads(out)["transform"]
    code, out, _ = run(
        capsys,
        "ik",
        panda,
        "--target-pose",
        json.dumps(target),
        "--seed=" + values(q),
        "--keep",
        "q3=0",
    )
    result = json.loads(out)
    assert code == 0 and result["success"] and abs(result["q"][2]) < 0.7


def test_workspace_png_with_a_progress_bar(capsys, tmp_path):
    out_file = tmp_path / "cloud.png"
    code, out, err = run(
        capsys, "workspace", PUMA560, "--samples", 5000, "--out", out_file, "--size", "320x240"
    )
    assert code == 0 and "5000 tool points" in out
    assert "workspace [" in err and "5000/5000" in err
    image = Image.open(out_file)
    assert image.size == (320, 240)
    pixels = np.asarray(image.convert("RGB"))
    assert (pixels != 255).any(axis=-1).mean() > 0.05  # a cloud, not a blank picture


def test_workspace_json_points_are_reachable_tool_points(capsys, tmp_path):
    out_file = tmp_path / "cloud.json"
    code, _, _ = run(capsys, "workspace", PUMA, "--samples", 300, "--out", out_file)
    assert code == 0
    data = json.loads(out_file.read_text())
    points, manip = np.array(data["points"]), np.array(data["manipulability"])
    assert points.shape == (300, 3) and manip.shape == (300,) and np.all(manip >= 0)
    # the wrist centre is at most hypot(shoulder offset, upper arm + forearm) from the
    # shoulder's foot, and the gripper's tip 0.12 m from the wrist centre
    shoulder = np.array([0.0, 0.0, 0.66])
    reach = np.hypot(0.15, 0.432 * 2) + 0.12
    assert np.linalg.norm(points - shoulder, axis=1).max() <= reach + 1e-12


def test_ik_keep_reports_the_aim(capsys):
    """The answer carries how the aim went; an aim that cannot be met says so on stderr."""
    panda = str(ROBOTS_DIR / "panda.chain.json")
    q = [0.2, 0.3, 1.0, -1.5, 0.3, 1.8, 0.4]
    code, out, _ = run(capsys, "fk", panda, "--q=" + values(q))
    target = json.dumps(json.loads(out)["transform"])
    code, out, err = run(capsys, "ik", panda, "--target-pose", target, "--seed=" + values(q),
                         "--keep", "q4=1")  # q4 lies within [-3.07, -0.07]
    aim = json.loads(out)["aim"]
    assert code == 0 and aim["joint"] == "q4" and aim["wanted"] == 1.0
    assert not aim["met"] and aim["got"] <= -0.0698 + 1e-9
    assert "aim not met" in err and aim["note"] in err
    code, out, err = run(capsys, "ik", panda, "--target-pose", target, "--seed=" + values(q),
                         "--keep", "q3=0.5")
    aim = json.loads(out)["aim"]
    assert code == 0 and aim["met"] and abs(aim["got"] - 0.5) <= 1e-6 and not err
