"""A robot named on the command line: a file's path first, then a robot of the workspace,
then one of the shipped library (app.cli.robots), from any folder."""

import json
import shutil
from pathlib import Path

import pytest
from PIL import Image

from app.cli.main import main
from app.cli.robots import library_names, robot_path
from app.engine.errors import ModelError
from app.engine.resources import ROBOTS_DIR


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture
def elsewhere(tmp_path, monkeypatch):
    """A folder outside the checkout as the working directory, an empty workspace."""
    monkeypatch.chdir(tmp_path)
    workspace = tmp_path / "workspace"
    monkeypatch.setenv("ROBOT_BUILDER_WORKSPACE", str(workspace))
    return tmp_path


def test_render_a_library_robot_by_its_name(capsys, elsewhere):
    code, _out, err = run(capsys, "render", "puma", "-o", "p.png")
    assert (code, err) == (0, "")
    assert Image.open(elsewhere / "p.png").size == (800, 600)


@pytest.mark.parametrize("name, file", [("puma", "puma.json"), ("puma.json", "puma.json"),
                                        ("panda.chain", "panda.chain.json"),
                                        ("panda", "panda.chain.json"), ("pandas", None)])
def test_a_name_finds_the_assembly_or_the_chain(elsewhere, name, file):
    if file is None:
        with pytest.raises(ModelError, match="pandas: no such file, nor a robot of that name"):
            robot_path(name)
    else:
        assert robot_path(name) == ROBOTS_DIR / file


def test_the_workspace_comes_before_the_library_and_a_file_before_both(capsys, elsewhere):
    mine = elsewhere / "workspace" / "robots"
    mine.mkdir(parents=True)
    data = json.loads((ROBOTS_DIR / "scara.json").read_text())
    data["name"] = "my own puma"
    (mine / "puma.json").write_text(json.dumps(data))
    assert robot_path("puma") == mine / "puma.json"
    code, out, _ = run(capsys, "check", "puma")
    assert code == 0 and "'my own puma'" in out
    shutil.copy(ROBOTS_DIR / "gantry.json", elsewhere / "puma")  # a file of that name here
    assert robot_path("puma") == Path("puma")


def test_an_unknown_name_is_one_sentence_naming_the_library(capsys, elsewhere):
    code, out, err = run(capsys, "fk", "no_such_robot", "--q", "0")
    assert code == 1 and out == ""
    assert err.startswith("error: no_such_robot: no such file, nor a robot of that name in ")
    assert f"library ({', '.join(library_names())})" in err
    assert "Traceback" not in err
    assert "puma" in library_names() and "panda.chain" in library_names()


def test_a_path_is_never_looked_up_by_name(capsys, elsewhere):
    code, _, err = run(capsys, "export", "robots/puma.json", "--out", "p.urdf")
    assert code == 1 and "robots/puma.json: no such file" in err
