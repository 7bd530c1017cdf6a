"""The builder's API through FastAPI's TestClient: every route, its errors, and that a
refused request leaves the state (and the files) as they were.

Expected poses are derived by hand for tests/data/arm.json: the shoulder hinge runs
through (0, 0, 0.5) along +y, and a bar point (x, 0, 0) turned by t about it
(right-hand rule about +y) lands at (x cos t, 0, 0.5 - x sin t); the elbow hangs on the
bar's far end (0.6 m) about +y too, so a straight arm reaches 1.2 m.
"""

from __future__ import annotations

import base64
import json
import math
import os
import struct
import time
from urllib.parse import quote

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.engine.errors import ModelError
from app.formats import load_assembly
from app.server.main import MAX_BODY, create_app
from app.server.state import MAX_LIMBS, EditSession
from tests.helpers import assert_close
from tests.server.calls import ARM, LIVE, refused, snapshot


def points_of(message: dict) -> np.ndarray:
    """A live message's world points: base64 little-endian float32, (P, 3)."""
    return np.frombuffer(base64.b64decode(message["points"]), "<f4").reshape(-1, 3)


def tip(t: float) -> list[float]:
    return [0.6 * math.cos(t), 0.0, 0.5 - 0.6 * math.sin(t)]


def library_files(folders) -> list[str]:
    return sorted(str(p.relative_to(folders.robots.parent))
                  for p in folders.robots.parent.rglob("*") if "workspace" not in p.parts)


@pytest.fixture
def api(folders):
    session = EditSession(load_assembly(folders.robots / "arm.json"), file="library/arm")
    app = create_app(session, robots=folders.robots, parts=folders.parts,
                     workspace=folders.workspace)
    with TestClient(app, base_url="http://127.0.0.1") as client:
        client.session = session
        yield client


def shoulder(state: dict) -> float:
    return next(lb for lb in state["assembly"]["limbs"] if lb["name"] == "shoulder")["value"]


# -- reading, values, undo -----------------------------------------------------
def test_read_the_assembly(api):
    state = snapshot(api)
    assert state["file"] == "library/arm" and not state["dirty"]
    assert [lb["name"] for lb in state["assembly"]["limbs"]] == ["base", "shoulder", "elbow"]
    assert set(state["assembly"]["shapes"]) == {"post", "bar"}
    assert not state["can_undo"] and not state["can_redo"]


def test_set_values_moves_the_joint_and_marks_unsaved(api):
    state = api.put("/api/values", json={"values": {"shoulder": 0.5}}).json()
    assert shoulder(state) == 0.5 and state["dirty"] and state["can_undo"]


@pytest.mark.parametrize(
    ("values", "status", "sentence"),
    [
        ({"shoulder": 9}, 400, "limb 'shoulder': value 9 rad (515.7°) is outside its limits "
                             "[-3, 3] rad ([-171.9°, 171.9°])"),
        ({"nope": 0.1}, 400, "there is no limb 'nope'"),
        ({"base": 0.1}, 400, "limb 'base' is a root and has no value to set"),
        ({}, 422, "values: Dictionary should have at least 1 item after validation, not 0"),
        (
            {"shoulder": "x"},
            422,
            "values.shoulder: Input should be a valid number, unable to parse string as a number",
        ),
    ],
)
def test_bad_values_are_refused_and_change_nothing(api, values, status, sentence):
    before = snapshot(api)
    refused(api.put("/api/values", json={"values": values}), status, sentence)
    assert snapshot(api) == before


def test_undo_and_redo(api):
    api.put("/api/values", json={"values": {"shoulder": 0.5}})
    api.put("/api/values", json={"values": {"elbow": -1.0}})
    state = api.post("/api/undo").json()
    assert shoulder(state) == 0.5 and state["can_redo"]
    state = api.post("/api/undo").json()
    assert shoulder(state) == 0.3 and not state["can_undo"] and not state["dirty"]
    refused(api.post("/api/undo"), 400, "there is nothing to undo")
    assert shoulder(api.post("/api/redo").json()) == 0.5
    api.post("/api/redo")
    refused(api.post("/api/redo"), 400, "there is nothing to redo")


def test_one_slider_gesture_is_one_undo_step(api):
    for v in (0.4, 0.6, 0.8):
        api.put("/api/values", json={"values": {"shoulder": v}, "gesture": "drag-1"})
    api.put("/api/values", json={"values": {"shoulder": 1.0}, "gesture": "drag-2"})
    assert shoulder(api.post("/api/undo").json()) == 0.8
    assert shoulder(api.post("/api/undo").json()) == 0.3


def test_rename_and_new(api):
    state = api.patch("/api/assembly", json={"name": "my arm"}).json()
    assert state["assembly"]["name"] == "my arm"
    refused(api.patch("/api/assembly", json={"name": ""}), 422,
            "name: String should have at least 1 character")
    state = api.post("/api/new", json={"name": "fresh"}).json()
    assert state["file"] is None and state["dirty"]
    assert [lb["name"] for lb in state["assembly"]["limbs"]] == ["base"]
    state = api.post("/api/undo").json()
    assert state["assembly"]["name"] == "my arm" and state["file"] == "library/arm"
    assert api.post("/api/redo").json()["file"] is None


def test_replace_the_assembly(api):
    data = json.loads(ARM.read_text())
    data["name"] = "replaced"
    assert api.put("/api/assembly", json=data).json()["assembly"]["name"] == "replaced"
    before = snapshot(api)
    data["limbs"][1]["parent"] = "ghost"
    refused(api.put("/api/assembly", json=data), 400, "limb 'shoulder': unknown parent 'ghost'")
    assert snapshot(api) == before


# -- shapes and limbs --------------------------------------------------------------
TRI = {"points": [[0, 0, 0], [0, 0.1, 0], [0.3, 0, 0]], "lines": [[0, 1], [0, 2]],
       "color": "#50a860"}


def test_put_and_delete_a_shape(api):
    state = api.put("/api/shapes/tri", json=TRI).json()
    assert state["assembly"]["shapes"]["tri"] == {**TRI, "points": [[0.0, 0.0, 0.0],
                                                                     [0.0, 0.1, 0.0],
                                                                     [0.3, 0.0, 0.0]]}
    assert "tri" not in api.delete("/api/shapes/tri").json()["assembly"]["shapes"]


@pytest.mark.parametrize(
    ("method", "url", "body", "status", "sentence"),
    [
        ("put", "/api/shapes/tri", {**TRI, "lines": [[0, 5]]}, 400,
         "shape 'tri': line 0 joins point 5, which is out of range (the shape has 3 points)"),
        ("put", "/api/shapes/tri", {**TRI, "color": "green"}, 400,
         "shape 'tri': color must be written #rrggbb, not 'green'"),
        ("put", "/api/shapes/tri", {"points": [[0, 0]]}, 422,
         "points.0: List should have at least 3 items after validation, not 2"),
        ("delete", "/api/shapes/bar", None, 400,
         "shape 'bar' is used by limb 'shoulder'; remove or change it first"),
        ("delete", "/api/shapes/ghost", None, 400, "there is no shape 'ghost'"),
    ],
)
def test_bad_shape_edits_are_refused(api, method, url, body, status, sentence):
    before = snapshot(api)
    kwargs = {"json": body} if body is not None else {}
    refused(api.request(method.upper(), url, **kwargs), status, sentence)
    assert snapshot(api) == before


def hand(**extra) -> dict:
    return {"name": "hand", "shape": "tri", "parent": "elbow", "parent_points": [2, 3],
            "points": [0, 1], "joint": "revolute", "new_shape": TRI, **extra}


def test_add_a_limb_with_its_shape_then_pose_it(api):
    state = api.post("/api/limbs", json=hand()).json()
    names = [lb["name"] for lb in state["assembly"]["limbs"]]
    assert names[-1] == "hand" and "tri" in state["assembly"]["shapes"]
    # Straight arm at shoulder 0.3: the hand's own tip lies 0.6 + 0.6 + 0.3 m out along the bar.
    with api.websocket_connect(LIVE) as ws:
        msg = json.loads(ws.receive_text())
    pts = points_of(msg)
    offsets = msg["geometry"]["offsets"]
    t = 0.3
    assert_close(pts[offsets[3] + 2], [1.5 * math.cos(t), 0, 0.5 - 1.5 * math.sin(t)], atol=1e-6)


@pytest.mark.parametrize(
    ("body", "status", "sentence"),
    [
        (hand(name="elbow"), 400, "limb 'elbow' already exists; choose another name"),
        (hand(parent="ghost"), 400, "limb 'hand': unknown parent 'ghost'"),
        (hand(points=[0, 7]), 400,
         "limb 'hand': points secondary point 7 is out of range for shape 'tri' (3 points)"),
        (hand(parent_points=[1, 1]), 400,
         "limb 'hand': parent_points has primary and secondary the same point 1"),
        (hand(joint="ball"), 400,
         "limb 'hand': unknown joint type 'ball' (use revolute, prismatic or fixed)"),
        (hand(colour="red"), 422, "colour: Extra inputs are not permitted"),
    ],
)
def test_bad_limbs_are_refused(api, body, status, sentence):
    before = snapshot(api)
    refused(api.post("/api/limbs", json=body), status, sentence)
    assert snapshot(api) == before


def test_rename_reparent_and_delete_limbs(api):
    state = api.patch("/api/limbs/shoulder", json={"name": "upper"}).json()
    limbs = {lb["name"]: lb for lb in state["assembly"]["limbs"]}
    assert "shoulder" not in limbs and limbs["elbow"]["parent"] == "upper"
    state = api.patch("/api/limbs/elbow", json={"joint": "prismatic", "limits": None}).json()
    assert next(lb for lb in state["assembly"]["limbs"] if lb["name"] == "elbow")["joint"] == \
        "prismatic"
    state = api.patch("/api/limbs/elbow", json={"parent": None}).json()
    elbow = next(lb for lb in state["assembly"]["limbs"] if lb["name"] == "elbow")
    assert "parent" not in elbow
    api.post("/api/undo")
    state = api.delete("/api/limbs/upper").json()
    assert [lb["name"] for lb in state["assembly"]["limbs"]] == ["base"]


def test_a_cycle_is_refused_with_the_models_sentence(api):
    before = snapshot(api)
    refused(
        api.patch("/api/limbs/shoulder", json={"parent": "elbow", "parent_points": [2, 0]}),
        400,
        "limb 'shoulder' is in a closed chain (shoulder -> elbow -> shoulder); "
        "an assembly must be a tree",
    )
    assert snapshot(api) == before


def test_limb_edit_errors(api):
    refused(api.patch("/api/limbs/ghost", json={"name": "x"}), 400, "there is no limb 'ghost'")
    refused(api.patch("/api/limbs/elbow", json={"name": "shoulder"}), 400,
            "limb 'shoulder' already exists; choose another name")
    refused(api.delete("/api/limbs/base"), 400,
            "limb 'base' holds the whole robot; an assembly needs a limb")


# -- the libraries, export, import ------------------------------------------------
def test_list_read_open_and_save_robots(api, folders):
    listing = api.get("/api/robots").json()
    assert listing["names"] == listing["library"] == ["arm", "puma560.chain"]
    assert listing["workspace"] == [] and not listing["edit_library"]
    assert api.get("/api/robots/arm").json()["name"] == "two-link arm"
    api.put("/api/values", json={"values": {"shoulder": 1.0}})
    state = api.put("/api/robots/arm2").json()
    assert state["file"] == "workspace/arm2" and not state["dirty"]
    saved = load_assembly(folders.ws_robots / "arm2.json")  # into the workspace
    assert saved.limb("shoulder").value == 1.0
    assert not (folders.robots / "arm2.json").exists()
    assert api.get("/api/robots").json()["workspace"] == ["arm2"]
    state = api.post("/api/robots/arm/open").json()
    assert shoulder(state) == 0.3 and state["file"] == "library/arm" and not state["can_undo"]


def test_the_shipped_library_is_read_only_from_the_page(api, folders):
    before = library_files(folders)
    original = (folders.robots / "arm.json").read_text()
    for response in (api.put("/api/robots/arm?where=library"),
                     api.put("/api/parts/tri?where=library", json=TRI),
                     api.delete("/api/robots/arm?where=library"),
                     api.delete("/api/parts/tri?where=library"),
                     api.post("/api/robots/arm/rename?where=library", json={"name": "b"})):
        refused(response, 403, "the shipped " + ("robots" if "robots" in response.url.path
                                                  else "parts")
                + "/ are read-only here: save into your workspace, or start the server "
                "with --edit-library")
    assert library_files(folders) == before
    assert (folders.robots / "arm.json").read_text() == original
    # Save on a robot opened from the library writes its copy into the workspace.
    api.put("/api/values", json={"values": {"shoulder": 1.0}})
    assert api.put("/api/robots/arm").json()["file"] == "workspace/arm"
    assert (folders.robots / "arm.json").read_text() == original
    listing = api.get("/api/robots").json()
    assert listing["names"] == ["arm", "puma560.chain"] and listing["workspace"] == ["arm"]
    # Both stay reachable: the workspace's first, the library's by asking for it.
    assert api.get("/api/robots/arm").json()["limbs"][1]["value"] == 1.0
    assert api.get("/api/robots/arm?where=library").json()["limbs"][1]["value"] == 0.3


def test_saving_over_a_file_needs_overwrite(api, folders):
    assert api.put("/api/robots/mine").status_code == 200
    api.put("/api/values", json={"values": {"shoulder": 1.0}})
    refused(api.put("/api/robots/mine"), 409,
            "there is already a robot 'mine' in the workspace's robots/; replace it "
            "(overwrite) or choose another name")
    assert load_assembly(folders.ws_robots / "mine.json").limb("shoulder").value == 0.3
    state = api.put("/api/robots/mine?overwrite=true").json()
    assert state["file"] == "workspace/mine" and not state["dirty"]
    assert load_assembly(folders.ws_robots / "mine.json").limb("shoulder").value == 1.0
    assert api.put("/api/parts/p", json=TRI).status_code == 200
    refused(api.put("/api/parts/p", json=TRI), 409,
            "there is already a part 'p' in the workspace's parts/; replace it (overwrite) "
            "or choose another name")
    assert api.put("/api/parts/p?overwrite=true", json=TRI).status_code == 200


def test_delete_and_rename_in_the_workspace(api, folders):
    api.put("/api/robots/first")
    listing = api.post("/api/robots/first/rename", json={"name": "second"}).json()
    assert listing["workspace"] == ["second"]
    assert snapshot(api)["file"] == "workspace/second"  # the open robot follows its file
    api.put("/api/robots/third")
    refused(api.post("/api/robots/third/rename", json={"name": "second"}), 409,
            "there is already a robot 'second' in the workspace's robots/; replace it "
            "(overwrite) or choose another name")
    refused(api.post("/api/robots/ghost/rename", json={"name": "x"}), 404,
            "there is no robot 'ghost' in the workspace's robots/")
    refused(api.post("/api/robots/third/rename", json={"name": "a/b"}), 400,
            "file name 'a/b' is not allowed: use letters, digits, spaces, '_', '-' and '.', "
            "at most 100 characters, no folders")
    assert api.delete("/api/robots/third").json()["workspace"] == ["second"]
    state = snapshot(api)
    assert state["file"] is None and state["dirty"]  # deleted under it: not saved anywhere
    api.put("/api/parts/p", json=TRI)
    assert api.post("/api/parts/p/rename", json={"name": "q"}).json()["workspace"] == ["q"]
    assert api.get("/api/parts/q").json()["lines"] == [[0, 1], [0, 2]]
    assert api.delete("/api/parts/q").json()["workspace"] == []
    assert sorted(p.name for p in folders.ws_robots.iterdir()) == ["second.json"]


def test_edit_library_lets_the_page_write_the_shipped_folders(folders):
    session = EditSession(load_assembly(folders.robots / "arm.json"), file="library/arm")
    app = create_app(session, robots=folders.robots, parts=folders.parts,
                     workspace=folders.workspace, edit_library=True)
    with TestClient(app, base_url="http://127.0.0.1") as api:
        assert api.get("/api/robots").json()["edit_library"]
        state = api.put("/api/robots/arm?where=library&overwrite=true").json()
        assert state["file"] == "library/arm"
        assert api.put("/api/parts/wedge?where=library", json=TRI).status_code == 200
        assert (folders.parts / "wedge.json").exists()
        api.delete("/api/parts/wedge?where=library")
        assert not (folders.parts / "wedge.json").exists()


def test_a_chain_file_opens_and_is_never_overwritten(api, folders):
    original = (folders.robots / "puma560.chain.json").read_text()
    state = api.post("/api/robots/puma560.chain/open").json()
    assert state["file"] is None and len(state["assembly"]["limbs"]) == 7
    refused(api.put("/api/robots/puma560.chain"), 400,
            "'puma560.chain' names a chain file; save the assembly under another name")
    assert (folders.robots / "puma560.chain.json").read_text() == original


@pytest.mark.parametrize("name", ["..", ".hidden", "a..b", "x" * 101, "a/b", "a\\b"])
def test_file_names_never_leave_their_folder(api, folders, name):
    before = sorted(p.name for p in folders.robots.parent.rglob("*"))
    response = api.put(f"/api/robots/{quote(name, safe='')}")
    # ("..": the client itself folds /api/robots/.. into /api/, which has no PUT)
    assert response.status_code in ((400, 404, 422, 405) if name == ".." else (400, 422))
    assert "detail" in response.json()
    assert sorted(p.name for p in folders.robots.parent.rglob("*")) == before


def test_a_name_with_a_slash_gets_a_sentence_not_method_not_allowed(api):
    for response in (api.put("/api/robots/a%2Fb"), api.post("/api/robots/a%2Fb/open"),
                     api.put("/api/parts/x%2Fy", json=TRI)):
        assert response.status_code == 400, response.text
        assert response.json()["detail"].startswith("file name 'a/b' is not allowed") or \
            response.json()["detail"].startswith("file name 'x/y' is not allowed")


def test_traversal_through_an_encoded_slash_is_refused(api, folders):
    response = api.put("/api/robots/..%2F..%2Fevil")
    assert response.status_code == 400
    assert not list(folders.robots.parent.parent.glob("evil*"))
    refused(api.put("/api/parts/.x", json=TRI), 400,
            "file name '.x' is not allowed: use letters, digits, spaces, '_', '-' and '.', "
            "at most 100 characters, no folders")


def test_missing_files_are_404(api):
    refused(api.get("/api/robots/ghost"), 404, "there is no robot 'ghost' in robots/")
    refused(api.post("/api/robots/ghost/open"), 404, "there is no robot 'ghost' in robots/")
    refused(api.get("/api/parts/ghost"), 404, "there is no part 'ghost' in parts/")


def test_a_failed_save_keeps_the_old_file_and_the_edit(api, folders, monkeypatch):
    api.put("/api/robots/arm")  # the workspace's copy
    path = folders.ws_robots / "arm.json"
    original = path.read_text()
    api.put("/api/values", json={"values": {"shoulder": 1.0}})

    def crash(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", crash)
    response = api.put("/api/robots/arm?overwrite=true")
    assert response.status_code == 507  # Insufficient Storage, naming the user's file
    assert response.json()["detail"] == ("'arm.json' could not be written: the disk is full; "
                                         "free some space and try again (the old file, if "
                                         "any, is whole)")
    monkeypatch.undo()
    assert path.read_text() == original
    assert sorted(p.name for p in folders.ws_robots.iterdir()) == ["arm.json"]
    state = snapshot(api)
    assert shoulder(state) == 1.0 and state["dirty"]


def test_parts_library(api, folders):
    assert api.get("/api/parts").json()["names"] == ["tri"]
    assert api.get("/api/parts/tri").json()["lines"] == [[0, 1], [0, 2]]
    assert api.put("/api/parts/wedge", json=TRI).json()["color"] == "#50a860"
    assert json.loads((folders.ws_parts / "wedge.json").read_text())["points"][2] == [0.3, 0, 0]
    refused(api.put("/api/parts/wedge?overwrite=true", json={**TRI, "lines": [[1, 1]]}), 400,
            "shape 'wedge': line 0 joins point 1 to itself")
    assert json.loads((folders.ws_parts / "wedge.json").read_text())["lines"] == [[0, 1], [0, 2]]
    assert api.get("/api/parts").json()["names"] == ["tri", "wedge"]


def test_a_part_without_points_is_refused(api, folders):
    refused(api.put("/api/parts/empty", json={"points": [], "lines": []}), 422,
            "points: List should have at least 1 item after validation, not 0")
    refused(api.put("/api/shapes/empty", json={"points": [], "lines": []}), 422,
            "points: List should have at least 1 item after validation, not 0")
    assert not folders.ws_parts.exists() or not list(folders.ws_parts.iterdir())


def test_the_export_is_named_after_the_file(api):
    api.put("/api/robots/my arm")
    assert 'filename="my arm.json"' in api.get("/api/export").headers["content-disposition"]
    api.post("/api/new", json={"name": "Puma-like arm (book 9.3.1)"})
    assert 'filename="Puma-like arm -book 9-3-1-.json"' in \
        api.get("/api/export").headers["content-disposition"]


def test_a_limb_from_the_parts_library_without_new_shape(api):
    body = hand()
    del body["new_shape"]
    state = api.post("/api/limbs", json=body)
    refused(state, 400, "limb 'hand': unknown shape 'tri'")


def test_export_then_import_round_trips(api):
    api.put("/api/shapes/unused", json=TRI)
    response = api.get("/api/export")
    # named after the file it came from (library/arm), not the robot's name
    assert response.headers["content-disposition"] == (
        'attachment; filename="arm.json"; filename*=UTF-8\'\'arm.json')
    exported = response.json()
    assert set(exported["shapes"]) == {"post", "bar"}  # self-contained: the shapes it uses
    api.post("/api/new", json={})
    state = api.post("/api/import", json=exported).json()
    assert state["file"] is None
    assert api.get("/api/export").json() == exported


def test_a_bad_import_changes_nothing(api):
    before = snapshot(api)
    refused(api.post("/api/import", json={"format": "other", "limbs": []}), 400,
            "format must be 'robot-builder.assembly', not 'other'")
    refused(api.post("/api/import", content=b"[1, 2", headers={"content-type": "application/json"}),
            422, "the request body is not valid JSON")
    assert snapshot(api) == before


# -- render ------------------------------------------------------------------------------
def png_size(data: bytes) -> tuple[int, int]:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", data[16:24])


def test_render_png_and_svg(api):
    r = api.get("/api/render.png", params={"view": "front", "size": "320x200"})
    assert r.headers["content-type"] == "image/png" and png_size(r.content) == (320, 200)
    r = api.get("/api/render.svg", params={"azimuth": 30, "elevation": 20, "distance": 4})
    assert r.headers["content-type"].startswith("image/svg+xml")
    assert "<svg" in r.text and 'width="800"' in r.text


def test_render_follows_the_edit(api):
    before = api.get("/api/render.svg").text
    api.put("/api/values", json={"values": {"shoulder": -1.0}})
    assert api.get("/api/render.svg").text != before


@pytest.mark.parametrize(
    ("params", "status", "sentence"),
    [
        ({"view": "iso"}, 422, "view: Input should be 'front', 'side', 'top' or 'perspective'"),
        ({"size": "big"}, 422, "size: String should match pattern '^\\d{1,5}x\\d{1,5}$'"),
        ({"size": "8x8"}, 400, "picture size must be from 16x16 to 4096x4096, not 8x8"),
        ({"distance": -1}, 400, "view distance must be positive, not -1"),
    ],
)
def test_bad_render_options(api, params, status, sentence):
    refused(api.get("/api/render.png", params=params), status, sentence)


# -- limits ------------------------------------------------------------------------------
def test_request_body_limit(api):
    before = snapshot(api)
    big = b'{"values": {"shoulder": 0.1}, "pad": "' + b"x" * MAX_BODY + b'"}'
    response = api.put("/api/values", content=big, headers={"content-type": "application/json"})
    refused(response, 413, f"the request body is over the {MAX_BODY}-byte limit")
    assert snapshot(api) == before


def test_model_size_limit(api):
    before = snapshot(api)
    data = {"name": "huge", "shapes": {"s": {"points": [[0, 0, 0], [0, 0, 1]]}},
            "limbs": [{"name": "l0", "shape": "s"}]
            + [{"name": f"l{i}", "shape": "s", "parent": f"l{i - 1}", "parent_points": [0, 1],
                "points": [0, 1]} for i in range(1, MAX_LIMBS + 1)]}
    refused(api.put("/api/assembly", json=data), 400,
            f"the assembly has {MAX_LIMBS + 1} limbs, over the limit of {MAX_LIMBS}")
    assert snapshot(api) == before


# -- the live websocket ------------------------------------------------------------------
def test_live_messages_follow_every_edit_in_every_page(api):
    with api.websocket_connect(LIVE) as a, api.websocket_connect(LIVE) as b:
        first = [json.loads(a.receive_text()), json.loads(b.receive_text())]
        assert all("assembly" in m and "geometry" in m for m in first)
        pts = points_of(first[0])
        assert_close(pts[first[0]["geometry"]["offsets"][1] + 2], tip(0.3), atol=1e-6)
        api.put("/api/values", json={"values": {"shoulder": 0.5}})
        for ws in (a, b):
            msg = json.loads(ws.receive_text())
            assert msg["values"]["shoulder"] == 0.5 and "assembly" not in msg
            pts = points_of(msg)
            assert_close(pts[4 + 1], tip(0.5), atol=1e-6)
        a.send_text(json.dumps({"type": "values", "values": {"shoulder": -0.5}, "gesture": "g"}))
        for ws in (a, b):
            assert json.loads(ws.receive_text())["values"]["shoulder"] == -0.5
        a.send_text(json.dumps({"type": "values", "values": {"shoulder": 50}, "id": 7}))
        assert json.loads(a.receive_text()) == {
            "type": "error", "id": 7,
            "message": "limb 'shoulder': value 50 rad (2865°) is outside its limits [-3, 3] rad "
                       "([-171.9°, 171.9°])"}
        a.send_text("not json")
        assert json.loads(a.receive_text())["type"] == "error"
        api.put("/api/shapes/tri", json=TRI)
        assert "tri" in json.loads(b.receive_text())["assembly"]["shapes"]
    assert shoulder(snapshot(api)) == -0.5


def test_a_change_is_written_once_for_every_page_and_not_while_it_is_committed(
        api, monkeypatch):
    import threading

    import app.server.routers.live as live

    written, writers = [], []
    real = live.message
    monkeypatch.setattr(live, "message", lambda c, **kw: writers.append(
        threading.get_ident()) or written.append(c.revision) or real(c, **kw))
    with api.websocket_connect(LIVE) as a, api.websocket_connect(LIVE) as b, \
            api.websocket_connect(LIVE) as c:
        for ws in (a, b, c):
            ws.receive_text()
        written.clear()  # (each page's first message is its own)
        writers.clear()
        hub = api.app.state.hub
        with api.session.lock:  # a commit only hands the change on to the pages' senders
            change = api.session.set_values({"shoulder": 0.5})
            # (a sender may already be writing it on its own thread: not within the commit)
            assert threading.get_ident() not in writers
        texts = [ws.receive_text() for ws in (a, b, c)]
        assert written == [change.revision]  # once, for the three pages
        assert threading.get_ident() not in writers  # by a page's sender, not the commit
        assert texts[0] == texts[1] == texts[2]
        assert json.loads(texts[0])["values"]["shoulder"] == 0.5
        assert len(hub._pages) == 1  # one event loop serves the three pages


def test_a_workspace_cloud_sampled_in_one_page_reaches_every_page(api):
    with api.websocket_connect(LIVE) as a, api.websocket_connect(LIVE) as b:
        structure = json.loads(a.receive_text())["structure"]
        b.receive_text()
        answer = api.post("/api/kinematics/workspace", json={"samples": 50}).json()
        for ws in (a, b):
            msg = json.loads(ws.receive_text())
            assert msg["type"] == "workspace" and msg["samples"] == 50
            assert msg["structure"] == structure
            assert_close(points_of(msg), answer["points"], atol=1e-6)  # float32 of the same
            rgb = np.frombuffer(base64.b64decode(msg["colors"]), np.uint8).reshape(-1, 3)
            assert rgb.tolist() == answer["colors"]


def test_geometry_lists_lines_by_global_point_index(api):
    with api.websocket_connect(LIVE) as ws:
        g = json.loads(ws.receive_text())["geometry"]
    assert g["offsets"] == [0, 3, 7, 11]
    assert g["lines"] == [[0, 1], [1, 2], [3, 4], [3, 5], [5, 6], [7, 8], [7, 9], [9, 10]]
    assert g["colors"] == ["#4a90d9", "#e07b39", "#e07b39"]
    assert [(j["name"], j["min"], j["max"]) for j in g["joints"]] == [
        ("shoulder", -3.0, 3.0), ("elbow", -2.5, 2.5)]


def test_the_page_and_the_docs_are_served(api):
    assert "Robot Builder" in api.get("/").text
    assert api.get("/app.js").status_code == 200
    assert api.get("/docs").status_code == 200
    paths = api.get("/openapi.json").json()["paths"]
    for route in ("/api/assembly", "/api/values", "/api/limbs", "/api/limbs/{name}",
                  "/api/shapes/{name}", "/api/robots", "/api/robots/{name}", "/api/parts",
                  "/api/export", "/api/import", "/api/render.svg", "/api/render.png",
                  "/api/undo", "/api/redo"):
        assert route in paths


def test_a_websocket_from_another_site_is_refused(api):
    from starlette.websockets import WebSocketDisconnect

    with pytest.raises(WebSocketDisconnect) as refusal, api.websocket_connect(
        LIVE, headers={"origin": "http://evil.example"}
    ) as ws:
        ws.receive_text()
    assert refusal.value.code == 1008
    with api.websocket_connect(LIVE, headers={"origin": "http://127.0.0.1"}) as ws:
        assert json.loads(ws.receive_text())["type"] == "state"


def test_a_page_that_falls_behind_gets_only_what_supersedes_its_backlog():
    from app.server.routers.live import CLOUD, ERROR, FULL, PLAYBACK, POSE, supersede

    assert supersede([(POSE, "p1"), (POSE, "p2"), (POSE, "p3")]) == ["p3"]
    assert supersede([(POSE, "p1"), (FULL, "f2"), (POSE, "p3"), (POSE, "p4")]) == ["f2", "p4"]
    assert supersede([(FULL, "f1"), (ERROR, "e"), (FULL, "f2")]) == ["e", "f2"]
    assert supersede([(ERROR, "e1"), (POSE, "p1"), (ERROR, "e2")]) == ["e1", "p1", "e2"]
    assert supersede([(FULL, "f1")]) == ["f1"]
    # of the playheads only the newest, in its place among the states
    assert supersede([(PLAYBACK, "h1"), (POSE, "p1"), (PLAYBACK, "h2"), (POSE, "p2")]) == [
        "h2", "p2"]
    # and of the workspace clouds
    assert supersede([(CLOUD, "c1"), (POSE, "p1"), (CLOUD, "c2"), (ERROR, "e")]) == [
        "p1", "c2", "e"]


def values_now(session) -> tuple[float, float]:
    a = session.assembly
    return (a.limb("shoulder").value, a.limb("elbow").value)


def undo_all(session) -> list[tuple[float, float]]:
    """Undo until there is nothing left: the (shoulder, elbow) after each step."""
    out = []
    while session.current().can_undo:
        session.undo()
        out.append(values_now(session))
    return out


def test_two_pages_drags_are_two_undo_steps_even_when_merged_into_one_commit():
    session = EditSession(load_assembly(ARM), file="arm")  # shoulder 0.3, elbow 0
    seen = []
    session.subscribe(lambda c: seen.append(c.revision))
    # Both drags begin in one commit, and go on together: one change each time, two steps.
    session.set_moves([({"shoulder": 0.4}, "A-1"), ({"elbow": 0.2}, "B-1")])
    session.set_moves([({"shoulder": 0.5}, "A-1"), ({"elbow": 0.3}, "B-1")])
    session.set_moves([({"elbow": 0.4}, "B-1")])
    assert len(seen) == 3 and values_now(session) == (0.5, 0.4)
    # B's step began after A's first move (it also takes back what A did since then).
    assert undo_all(session) == [(0.4, 0.0), (0.3, 0.0)]
    # One after the other: each drag its own exact step, whatever commits carried them.
    for v in (0.4, 0.6):
        session.set_moves([({"shoulder": v}, "A-2")])
    session.set_moves([({"shoulder": 0.7}, "A-2"), ({"elbow": 0.1}, "B-2")])
    session.set_moves([({"elbow": 0.2}, "B-2")])
    assert undo_all(session) == [(0.7, 0.0), (0.3, 0.0)]
    # A move of no drag closes the open ones: a drag going on after it is a new step.
    session.set_values({"shoulder": 0.4}, gesture="A-3")
    session.set_values({"elbow": 0.5})
    session.set_moves([({"shoulder": 0.6}, "A-3")])
    assert undo_all(session) == [(0.4, 0.5), (0.4, 0.0), (0.3, 0.0)]
    # Refused: nothing changes, no step.
    before = session.current().revision
    with pytest.raises(ModelError, match="outside its limits"):
        session.set_moves([({"shoulder": 0.4}, "A-4"), ({"elbow": 9.0}, "B-4")])
    assert session.current().revision == before and not session.current().can_undo


def test_pages_dragging_at_once_keep_one_undo_step_each_and_stay_merged(api):
    """Two pages drag their own joint over /api/live while commits are slow (a 20 ms
    listener): their moves are merged into fewer commits, some carrying both pages'
    moves, yet undo takes back B's drag, then A's, and nothing else is left."""
    session = api.session
    commits: list[tuple[float, float]] = []

    def slow(change) -> None:
        if change.origin == "page":
            commits.append(values_now(session))
            time.sleep(0.02)

    session.subscribe(slow)
    a_values = [0.31 + 0.01 * k for k in range(20)]
    b_values = [0.01 * (k + 1) for k in range(20)]
    with api.websocket_connect(LIVE) as a, api.websocket_connect(LIVE) as b:
        for ws in (a, b):
            ws.receive_text()  # the full state
        a.send_text(json.dumps({"type": "values", "values": {"shoulder": a_values[0]},
                                "gesture": "A-drag"}))
        assert json.loads(a.receive_text())["values"]["shoulder"] == a_values[0]
        for va, vb in zip(a_values[1:], b_values, strict=False):
            a.send_text(json.dumps({"type": "values", "values": {"shoulder": va},
                                    "gesture": "A-drag"}))
            b.send_text(json.dumps({"type": "values", "values": {"elbow": vb},
                                    "gesture": "B-drag"}))
        b.send_text(json.dumps({"type": "values", "values": {"elbow": b_values[-1]},
                                "gesture": "B-drag"}))
        deadline = time.monotonic() + 10
        while values_now(session) != (a_values[-1], b_values[-1]):
            assert time.monotonic() < deadline, "timed out waiting for the last moves"
            time.sleep(0.01)
    moves = len(a_values) + len(b_values)
    assert len(commits) < moves  # merged under load
    both = [k for k in range(1, len(commits))
            if commits[k][0] != commits[k - 1][0] and commits[k][1] != commits[k - 1][1]]
    assert both, "no commit carried both pages' moves"
    steps = undo_all(session)
    assert len(steps) == 2
    assert steps[0][1] == 0.0 and steps[0][0] in a_values  # B's drag undone
    assert steps[1] == (0.3, 0.0)  # then A's: the file's pose


def test_a_gesture_window_splits_slow_moves_into_steps():
    session = EditSession(load_assembly(ARM), file="arm")
    for v in (0.4, 0.5):
        session.set_values({"shoulder": v}, gesture="viser:shoulder", gesture_window=0.0)
    session.undo()
    assert session.assembly.limb("shoulder").value == 0.4
    for v in (0.6, 0.7):
        session.set_values({"shoulder": v}, gesture="viser:shoulder", gesture_window=60.0)
    session.undo()
    assert session.assembly.limb("shoulder").value == 0.4


# -- a part's mass (docs/format.md, "A part's physics") --------------------------------
def test_a_shape_put_keeps_its_inertial_and_a_bad_one_is_refused(api):
    inertial = {"mass": 1.5, "com": [0.1, 0.0, 0.0], "inertia": [0.01, 0.02, 0.02, 0, 0, 0]}
    state = api.put("/api/shapes/tri", json={**TRI, "inertial": inertial}).json()
    assert state["assembly"]["shapes"]["tri"]["inertial"] == {
        "mass": 1.5, "com": [0.1, 0.0, 0.0], "inertia": [0.01, 0.02, 0.02, 0.0, 0.0, 0.0]}
    before = snapshot(api)
    refused(api.put("/api/shapes/tri", json={**TRI, "inertial": {"mass": -1}}), 400,
            "shape 'tri': inertial mass must be more than zero, not -1")
    assert snapshot(api) == before
