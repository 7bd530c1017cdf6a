"""Every script of examples/ runs as a user runs it: in a subprocess, from a folder
of its own, writing into an output folder it is given; each test checks the
script's key outputs (files written, figures it prints). A script of examples/
without a case here fails the coverage test, and so does one that reaches for a
private name (the examples use the public API only)."""

from __future__ import annotations

import ast
import os
import re
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
EXAMPLES = REPO / "examples"
NUMBER = r"[-+]?\d+(?:\.\d*)?(?:e[-+]?\d+)?"


def numbers(pattern: str, text: str) -> list[float]:
    """The numbers of the first match of ``pattern`` (its groups) in ``text``."""
    found = re.search(pattern, text)
    assert found, f"{pattern!r} not in the output:\n{text}"
    return [float(g) for g in found.groups()]


def build_and_render(out: Path, text: str) -> None:
    assert (out / "arm.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "<svg" in (out / "arm_top.svg").read_text(encoding="utf-8")
    assert (out / "arm.json").stat().st_size > 0
    x, y, _z, cx, cy = numbers(rf"tip at \[({NUMBER}), ({NUMBER}), ({NUMBER})\] m "
                               rf"\(closed form x, y \[({NUMBER}), ({NUMBER})\]", text)
    assert (x, y) == pytest.approx((cx, cy), abs=1e-4)
    assert x == pytest.approx(0.35 * np.cos(0.4) + 0.25 * np.cos(1.5), abs=1e-4)


def urdf_ik(out: Path, text: str) -> None:
    assert "IK success True" in text
    error, angle = numbers(rf"checked by FK: position error ({NUMBER}) m, orientation error "
                           rf"({NUMBER}) rad", text)
    assert 0 <= error < 1e-6 and 0 <= angle < 1e-6
    assert (out / "imported.json").stat().st_size > 0


def size_a_motor(out: Path, text: str) -> None:
    rows = np.loadtxt(out / "move.csv", delimiter=",", skiprows=1)
    header = (out / "move.csv").read_text(encoding="utf-8").splitlines()[0]
    assert header.startswith("time [s],waist [rad],")
    assert len(rows) > 10 and np.all(np.diff(rows[:, 0]) > 0)
    (duration,) = numbers(rf"takes ({NUMBER}) s", text)
    assert rows[-1, 0] == pytest.approx(duration, abs=1e-3)
    peak, motor = numbers(rf"\n  waist +({NUMBER}) +({NUMBER})", text)
    assert peak > 1 and 0 < motor < peak  # a 150:1 gear: far less at the motor
    assert "no joint is overloaded" in text
    assert len(re.findall(r"ratio +\d+\.\d: move", text)) == 3


def mujoco_steps(out: Path, text: str) -> None:
    assert "<mujoco" in (out / "scara.xml").read_text(encoding="utf-8")
    sag, expected = numbers(rf"the lift sags ({NUMBER}) m; g / omega² = ({NUMBER}) m", text)
    assert sag == pytest.approx(expected, rel=0.05)
    assert "Nan" not in text and "unstable" not in text


def reach_map(out: Path, text: str) -> None:
    with np.load(out / "scara_reach.npz") as data:
        index = data["index"]
    within, reached = numbers(r"(\d+) voxels of 10 cm within reach, (\d+) reached", text)
    assert len(index) == within and int((index > 0).sum()) == reached > 100
    (volume,) = numbers(rf"reachable volume ({NUMBER}) m³", text)
    assert volume == pytest.approx(reached * 0.1**3, rel=1e-3)
    (miss,) = numbers(rf"centres within ({NUMBER}) m", text)
    assert miss < 1e-6


def collision_and_gravity(out: Path, text: str) -> None:
    assert re.search(r"home +: colliding pairs none", text)
    assert re.search(r"down +: colliding pairs \[\('pedestal', 'forearm'\)", text)
    gaps = [float(g) for g in re.findall(rf"largest difference from dV/dq ({NUMBER})", text)]
    assert len(gaps) == 3 and max(gaps) < 1e-6
    g = np.loadtxt(out / "gravity.csv", delimiter=",", skiprows=1)
    assert g.shape == (3, 6) and np.abs(g).max() > 1
    header = (out / "gravity.csv").read_text(encoding="utf-8").splitlines()[0].split(",")
    assert all(h.endswith(" [N m]") for h in header)  # every joint of the Puma turns


#: (script, extra arguments, the check of its outputs and printed text)
CASES: list[tuple[str, tuple[str, ...], Callable[[Path, str], None]]] = [
    ("01_build_and_render.py", (), build_and_render),
    ("02_urdf_ik.py", (), urdf_ik),
    ("02_urdf_ik.py", ("--urdf", str(REPO / "tests/data/urdf/twisted.urdf")), urdf_ik),
    ("03_size_a_motor.py", (), size_a_motor),
    ("04_mujoco.py", (), mujoco_steps),
    ("05_reach_map.py", (), reach_map),
    ("06_collision_and_gravity.py", (), collision_and_gravity),
]


def run(script: str, args: tuple[str, ...], cwd: Path, out: Path | None,
        env_out: Path | None = None) -> str:
    """Run one example from ``cwd`` with ``out`` as its output folder (the first
    argument; ``env_out``: $ROBOT_BUILDER_EXAMPLES_OUT); its stdout. The numba cache
    ($NUMBA_CACHE_DIR, else beside app/) is the caller's, shared with the suite."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(REPO), *filter(None, [os.environ.get("PYTHONPATH")])])}
    env.pop("ROBOT_BUILDER_EXAMPLES_OUT", None)
    if env_out is not None:
        env["ROBOT_BUILDER_EXAMPLES_OUT"] = str(env_out)
    first = [] if out is None else [str(out)]
    done = subprocess.run([sys.executable, str(EXAMPLES / script), *first, *args], cwd=cwd,
                          env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, f"{script} exited {done.returncode}:\n{done.stderr}"
    return done.stdout


@pytest.mark.parametrize(("script", "args", "expect"), CASES,
                         ids=[f"{s}{'+args' if a else ''}" for s, a, _ in CASES])
def test_example_runs(tmp_path, script, args, expect):
    cwd, out = tmp_path / "cwd", tmp_path / "out"
    cwd.mkdir()
    text = run(script, args, cwd, out)
    expect(out, text)
    assert not any(cwd.iterdir()), "an example wrote into its working folder"


def test_the_output_folder_can_come_from_the_environment(tmp_path):
    cwd, out = tmp_path / "cwd", tmp_path / "from-env"
    cwd.mkdir()
    build_and_render(out, run("01_build_and_render.py", (), cwd, None, env_out=out))
    assert not any(cwd.iterdir())


def test_every_example_is_run_here():
    scripts = {p.name for p in EXAMPLES.glob("*.py")}
    assert scripts, "examples/ has no scripts"
    assert scripts == {case[0] for case in CASES}


def private_names(tree: ast.AST) -> list[str]:
    """Names with a leading underscore an example takes from ``app``: imported, or
    read as an attribute of an imported module or object of app."""
    bad = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("app"):
            bad += [a.name for a in node.names if a.name.startswith("_")]
            bad += [p for p in (node.module or "").split(".") if p.startswith("_")]
        elif isinstance(node, ast.Import):
            bad += [p for a in node.names if a.name.startswith("app")
                    for p in a.name.split(".") if p.startswith("_")]
        elif isinstance(node, ast.Attribute) and node.attr.startswith("_") \
                and not node.attr.startswith("__"):
            bad.append(node.attr)
    return bad


@pytest.mark.parametrize("script", sorted(p.name for p in EXAMPLES.glob("*.py")))
def test_examples_use_the_public_api_and_say_how_to_run(script):
    text = (EXAMPLES / script).read_text(encoding="utf-8")
    tree = ast.parse(text)
    assert private_names(tree) == []
    doc = ast.get_docstring(tree)
    assert doc and f"python examples/{script}" in doc  # what it shows, and how to run it


def test_the_private_name_check_can_fail():
    tree = ast.parse("from app.kinematics.ik import _goal\nimport app.x._y\nk._paths\n")
    assert private_names(tree) == ["_goal", "_y", "_paths"]
