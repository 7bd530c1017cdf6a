"""``robot-builder serve``: one process, one printed address serving page, API and viser."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import httpx

ARM = Path(__file__).parents[1] / "data" / "arm.json"


def test_serve_prints_the_address_that_answers(tmp_path):
    code = "from app.cli import main; raise SystemExit(main())"
    proc = subprocess.Popen(
        [sys.executable, "-c", code, "serve", str(ARM), "--port", "0"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        cwd=Path(__file__).resolve().parents[2],
    )
    try:
        line = proc.stdout.readline()
        match = re.search(r"open (http://127\.0\.0\.1:(\d+)/)", line)
        assert match, line
        url = match.group(1)
        assert int(match.group(2)) > 0
        assert "two-link arm" in line
        with httpx.Client(base_url=url, timeout=10) as client:
            assert "Robot Builder" in client.get("/").text
            assert client.get("/api/assembly").json()["assembly"]["name"] == "two-link arm"
            assert client.get("/viser/").status_code == 200
    finally:
        proc.terminate()
        proc.wait(10)


def test_serve_refuses_a_bad_file_with_a_sentence(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"limbs": []}')
    code = "from app.cli import main; raise SystemExit(main())"
    done = subprocess.run([sys.executable, "-c", code, "serve", str(bad), "--port", "0"],
                          capture_output=True, text=True, timeout=60,
                          cwd=Path(__file__).resolve().parents[2])
    assert done.returncode == 1
    assert done.stderr.strip() == f"error: {bad}: assembly 'untitled' has no limbs"


def test_serve_saves_into_the_workspace_it_is_given(tmp_path):
    workspace = tmp_path / "my robots"
    code = "from app.cli import main; raise SystemExit(main())"
    proc = subprocess.Popen(
        [sys.executable, "-c", code, "serve", "--port", "0", "--workspace", str(workspace)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
        cwd=Path(__file__).resolve().parents[2],
    )
    try:
        line = proc.stdout.readline()
        url = re.search(r"open (http://127\.0\.0\.1:\d+/)", line).group(1)
        assert str(workspace) in line  # it says where the user's files go
        with httpx.Client(base_url=url, timeout=10) as client:
            state = client.get("/api/assembly").json()
            assert state["file"] == "library/puma"  # the default robot, from the library
            assert client.put("/api/robots/puma").json()["file"] == "workspace/puma"
            listing = client.get("/api/robots").json()
            assert listing["workspace"] == ["puma"] and listing["workspace_dir"] == str(workspace)
            refused = client.put("/api/robots/puma?where=library&overwrite=true")
            assert refused.status_code == 403
        assert (workspace / "robots" / "puma.json").is_file()
    finally:
        proc.terminate()
        proc.wait(10)
