"""``robot-builder imports``: the workspace's import folders as a user leaves them (one
import saved as a robot, one saved as a part, one never saved, one named by a broken
file), which saved files use each, and ``--remove-unused`` removing only the unused."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from fastapi.testclient import TestClient

from app.cli.main import main
from app.engine.files import load_shape
from app.formats import load_assembly
from app.formats.imports import import_folders
from app.server.main import create_app
from app.server.state import EditSession
from tests.formats.packages import package_zip

ARM = Path(__file__).parents[1] / "data" / "arm.json"


def imported_workspace(tmp_path: Path) -> Path:
    """Four imports through the page's API: pkg saved as a robot, pkg-2's mesh used by a
    part, pkg-3 never saved, pkg-4 named only by a robot file gone bad."""
    robots, parts = tmp_path / "robots", tmp_path / "parts"
    robots.mkdir()
    parts.mkdir()
    shutil.copy(ARM, robots / "arm.json")
    workspace = tmp_path / "workspace"
    session = EditSession(load_assembly(robots / "arm.json"), file="library/arm")
    app = create_app(session, robots=robots, parts=parts, workspace=workspace)
    with TestClient(app, base_url="http://127.0.0.1") as api:
        def imported() -> str:
            r = api.post("/api/import/files", files=[("files", ("pkg.zip", package_zip()))])
            assert r.status_code == 200, r.text
            return r.json()["folder"]

        assert imported() == "imports/pkg"
        assert api.put("/api/robots/mine").status_code == 200
        assert imported() == "imports/pkg-2"
        assert imported() == "imports/pkg-3"
        assert imported() == "imports/pkg-4"
        assert api.put("/api/robots/broken").status_code == 200
    # a part written by hand from an imported mesh (the API keeps a part's meshes in
    # parts/; a file may name any)
    (workspace / "parts").mkdir()
    (workspace / "parts" / "base.json").write_text(json.dumps({
        "points": [[0, 0, 0], [0.1, 0, 0]], "lines": [[0, 1]],
        "mesh": {"file": "../imports/pkg-2/pkg/meshes/base.stl", "scale": [0.001] * 3}}))
    broken = workspace / "robots" / "broken.json"
    broken.write_text(broken.read_text()[:-40])  # cut short: not JSON any more
    return workspace


def test_imports_lists_each_folder_with_the_saved_files_using_it(tmp_path, capsys):
    workspace = imported_workspace(tmp_path)
    used = {f.name: f.used_by for f in import_folders(workspace)}
    assert used == {"pkg": ("robots/mine.json",), "pkg-2": ("parts/base.json",), "pkg-3": (),
                    "pkg-4": ("robots/broken.json",)}
    assert main(["imports", "--workspace", str(workspace)]) == 0
    out = capsys.readouterr().out
    assert "imports/pkg-3" in out and "nothing saved (--remove-unused removes it)" in out
    assert "robots/mine.json" in out and "parts/base.json" in out


def test_remove_unused_keeps_every_folder_a_saved_file_uses(tmp_path, capsys):
    workspace = imported_workspace(tmp_path)
    saved = {p: p.read_bytes() for p in workspace.rglob("*.json")}
    assert main(["imports", "--workspace", str(workspace), "--remove-unused"]) == 0
    out = capsys.readouterr().out
    assert "removed imports/pkg-3 (" in out and "1 removed" in out and "3 in use kept" in out
    assert sorted(p.name for p in (workspace / "imports").iterdir()) == ["pkg", "pkg-2", "pkg-4"]
    assert {p: p.read_bytes() for p in workspace.rglob("*.json")} == saved
    mine = load_assembly(workspace / "robots" / "mine.json")  # its meshes still found
    assert all(mine.shapes[s].mesh for s in ("base", "arm"))
    assert load_shape(workspace / "parts" / "base.json").mesh  # found too
    assert main(["imports", "--workspace", str(workspace), "--remove-unused"]) == 0
    assert "0 removed" in capsys.readouterr().out


def test_a_workspace_without_imports_says_so(tmp_path, capsys):
    assert main(["imports", "--workspace", str(tmp_path / "none")]) == 0
    assert "no import folders in" in capsys.readouterr().out
