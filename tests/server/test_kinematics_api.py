"""The builder's kinematics routes (/api/kinematics) and the viser drag handle.

Every IK answer is checked by posing the session's assembly with app.engine.pose.pose (the
tool is point 19 of the Puma's gripper: its world position is the gripper's world
transform applied to that shape point), not by the solver's own check. Refused
requests must leave the state as it was.
"""

from __future__ import annotations

import threading

import msgspec
import numpy as np
import pytest
import viser
from fastapi.testclient import TestClient
from scipy.spatial.transform import Rotation
from viser import _messages as messages
from websockets.sync.client import connect

from app.engine.files import ROBOTS_DIR
from app.engine.model import Assembly, Limb
from app.engine.pose import pose as pose_of
from app.formats import load_assembly
from app.server import ik_service
from app.server.ik_handle import HANDLE, IKHandle, pose_matrix
from app.server.ik_service import KinematicsService
from app.server.main import create_app
from app.server.state import EditSession
from app.server.viewer import Viewer
from app.server.viser_gate import HEADER
from tests.helpers import assert_close
from tests.server.browser import wait_until
from tests.server.calls import PUMA, Q_GENERAL, Q_WRIST_ALIGNED, refused, tool_pose


def fd_manipulability(assembly, q, h=1e-6) -> float:
    """sqrt(det(J J^T)) of a central-difference Jacobian of the posed tool (scipy's
    rotation vectors for the angular rows)."""
    cols = []
    for j in range(len(q)):
        lo, hi = np.array(q, float), np.array(q, float)
        lo[j] -= h
        hi[j] += h
        A, B = tool_pose(assembly, lo), tool_pose(assembly, hi)
        w = Rotation.from_matrix(B[:3, :3] @ A[:3, :3].T).as_rotvec()
        cols.append(np.concatenate([(B[:3, 3] - A[:3, 3]) / (2 * h), w / (2 * h)]))
    J = np.array(cols).T
    return float(np.sqrt(max(np.linalg.det(J @ J.T), 0.0)))


@pytest.fixture
def api(tmp_path):
    session = EditSession(load_assembly(PUMA), file="puma")
    app = create_app(session, robots=tmp_path, parts=tmp_path)
    with TestClient(app, base_url="http://127.0.0.1") as client:
        client.session = session
        yield client


def values(api) -> np.ndarray:
    return api.session.assembly.joint_values()


def move(api, q) -> None:
    api.session.set_values(dict(zip(api.session.assembly.joint_names, q, strict=True)))


def unchanged(api, before: int, q: np.ndarray) -> None:
    assert api.session.current().revision == before
    assert np.array_equal(values(api), q)


# -- the tool -------------------------------------------------------------------------------
def test_the_default_tool_is_the_last_point_of_the_last_limb(api):
    r = api.get("/api/kinematics/tool").json()
    assert r["tool"] == "gripper:19"
    assert r["default"] is True and r["why"] == "the tip of the longest chain"
    assert [lb["name"] for lb in r["limbs"]][-1] == "gripper"
    assert {"name": "forearm", "points": 15} in r["limbs"]


def test_choosing_a_tool(api):
    move(api, Q_GENERAL)
    r = api.put("/api/kinematics/tool", json={"tool": "forearm:3"})
    assert r.status_code == 200, r.text
    assert r.json()["tool"] == "forearm:3"
    assert_close(r.json()["position"], tool_pose(api.session.assembly, limb="forearm",
                                                  point=3)[:3, 3], atol=1e-12)
    assert api.get("/api/kinematics/tool").json()["tool"] == "forearm:3"
    assert api.get("/api/kinematics/tool").json()["default"] is False
    assert api.put("/api/kinematics/tool", json={"tool": None}).json()["tool"] == "gripper:19"


@pytest.mark.parametrize(("tool", "sentence"), [
    ("nope", "tool: there is no limb 'nope'"),
    ("gripper:99", "tool: point 99 is out of range for limb 'gripper' (20 points)"),
])
def test_a_bad_tool_is_refused_and_nothing_changes(api, tool, sentence):
    api.put("/api/kinematics/tool", json={"tool": "forearm"})
    before, q = api.session.current().revision, values(api)
    refused(api.put("/api/kinematics/tool", json={"tool": tool}), 400, sentence)
    assert api.get("/api/kinematics/tool").json()["tool"] == "forearm:14"
    unchanged(api, before, q)


# -- IK requests -------------------------------------------------------------------------------
def test_a_reachable_position_is_reached_and_applied(api):
    target = tool_pose(api.session.assembly, Q_GENERAL)[:3, 3]
    start = values(api)
    r = api.post("/api/kinematics/ik", json={"position": target.tolist()})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["success"] is True and body["position_error"] < 1e-6
    assert_close(values(api), body["q"], atol=0)
    assert_close(tool_pose(api.session.assembly)[:3, 3], target, atol=1e-6)
    assert api.post("/api/undo").status_code == 200  # one undo step back to the start
    assert np.array_equal(values(api), start)


def test_an_aim_comes_back_in_the_answer(api):
    """A position target leaves the six-axis Puma three spare axes: keeping its
    wrist joint at a value is pursued and the answer says how it went; an unknown
    joint is refused with a sentence."""
    joint = api.session.assembly.joint_names[4]
    target = tool_pose(api.session.assembly, Q_GENERAL)[:3, 3]
    body = api.post("/api/kinematics/ik", json={"position": target.tolist(),
                                                "keep_joint": joint, "keep_value": 0.3}).json()
    assert body["success"] is True
    aim = body["aim"]
    assert aim["joint"] == joint and aim["wanted"] == 0.3 and aim["met"] is True
    assert abs(body["values"][joint] - 0.3) <= 1e-6 and isinstance(aim["note"], str)
    r = api.post("/api/kinematics/ik", json={"position": target.tolist(), "keep_joint": "nope"})
    assert r.status_code == 400 and "there is no joint 'nope'" in r.json()["detail"]


def test_a_full_pose_is_reached_position_and_orientation(api):
    move(api, [0.2, -0.6, 0.7, 0.1, 0.5, 0.0])  # a nearby seed
    target = tool_pose(api.session.assembly, Q_GENERAL)
    body = api.post("/api/kinematics/ik", json={"pose": target.tolist()}).json()
    assert body["success"] is True
    got = tool_pose(api.session.assembly)
    assert_close(got[:3, 3], target[:3, 3], atol=1e-6)
    angle = np.linalg.norm(Rotation.from_matrix(got[:3, :3] @ target[:3, :3].T).as_rotvec())
    assert angle < 1e-6
    assert body["reading"]["revision"] == api.session.current().revision


def test_the_book_method_is_offered_too(api):
    move(api, [0.25, -0.75, 0.85, 0.2, 0.7, 0.1])
    target = tool_pose(api.session.assembly, Q_GENERAL)[:3, 3]
    body = api.post("/api/kinematics/ik", json={"position": target.tolist(),
                                                "method": "approx"}).json()
    assert_close(tool_pose(api.session.assembly)[:3, 3], target, atol=max(
        1e-6, body["position_error"] * 1.0001))
    assert body["success"] == (body["position_error"] <= 1e-6)


def test_an_unreachable_target_applies_the_closest_pose_and_says_how_far(api):
    target = np.array([3.0, 0.0, 0.66])  # the Puma reaches about 1 m
    body = api.post("/api/kinematics/ik", json={"position": target.tolist(),
                                                "drag": True}).json()
    assert body["success"] is False
    reached = tool_pose(api.session.assembly)[:3, 3]
    assert_close(body["position_error"], np.linalg.norm(reached - target), atol=1e-9)
    assert body["position_error"] > 1.9
    assert_close(body["reading"]["position"], reached, atol=1e-12)


def test_moves_of_one_gesture_make_one_undo_step(api):
    start = values(api)
    line = np.linspace(tool_pose(api.session.assembly, Q_GENERAL)[:3, 3],
                       tool_pose(api.session.assembly, [0.4, -0.7, 0.8, 0.2, 0.7, 0.1])[:3, 3], 4)
    move(api, Q_GENERAL)
    after_seed = values(api)
    for p in line:
        r = api.post("/api/kinematics/ik", json={"position": p.tolist(), "drag": True,
                                                 "gesture": "drag-1"})
        assert r.json()["success"] is True
    api.post("/api/undo")
    assert np.array_equal(values(api), after_seed)
    api.post("/api/undo")
    assert np.array_equal(values(api), start)


@pytest.mark.parametrize(("body", "status", "sentence"), [
    ({}, 400, "give exactly one of 'position' and 'pose'"),
    ({"position": [0.5, 0, 0.5], "pose": np.eye(4).tolist()}, 400,
     "give exactly one of 'position' and 'pose'"),
    ({"pose": (2 * np.eye(4)).tolist()}, 400, None),
    ({"position": [0.5, 0, 0.5], "method": "newton"}, 422, None),
    ({"position": [0.5, 0]}, 422, None),
    ({"position": [0.5, 0, 0.5], "speed": 3}, 422, None),
])
def test_bad_ik_requests_are_refused_and_nothing_changes(api, body, status, sentence):
    move(api, Q_GENERAL)
    before, q = api.session.current().revision, values(api)
    r = api.post("/api/kinematics/ik", json=body)
    assert r.status_code == status, r.text
    assert isinstance(r.json()["detail"], str) and r.json()["detail"]
    if sentence is not None:
        assert r.json()["detail"] == sentence
    unchanged(api, before, q)


def test_an_answer_for_a_robot_that_changed_meanwhile_is_not_applied(api, monkeypatch):
    real = ik_service.solve_ik

    def solve_then_edit(*args, **kwargs):  # someone edits the robot while IK runs
        result = real(*args, **kwargs)
        api.session.commit(lambda a: a.renamed("puma 2"))
        return result

    monkeypatch.setattr(ik_service, "solve_ik", solve_then_edit)
    q = values(api)
    target = tool_pose(api.session.assembly, Q_GENERAL)[:3, 3]
    refused(api.post("/api/kinematics/ik", json={"position": target.tolist()}), 400,
            "the robot changed while this was being solved; nothing was applied")
    assert np.array_equal(values(api), q)


# -- readings ----------------------------------------------------------------------------------
def test_status_gives_manipulability_and_warns_when_the_wrist_lines_up(api):
    move(api, Q_GENERAL)
    r = api.get("/api/kinematics/status").json()
    assert r["near_singular"] is False and r["singular"] is False
    assert_close(r["manipulability"], fd_manipulability(api.session.assembly, Q_GENERAL),
                 rtol=1e-5)
    assert 0 < r["manipulability"] < r["reference"]
    assert_close(r["position"], tool_pose(api.session.assembly)[:3, 3], atol=1e-12)
    move(api, Q_WRIST_ALIGNED)  # axes 4 and 6 in one line: the Jacobian loses a rank
    r = api.get("/api/kinematics/status").json()
    assert r["singular"] is True and r["near_singular"] is True
    assert r["manipulability"] < 1e-9
    assert fd_manipulability(api.session.assembly, Q_WRIST_ALIGNED) < 1e-4
    # said for people: which axes line up (4 and 6: wrist_roll and gripper), no numbers
    assert r["singularity"].startswith("the axes of wrist_roll and gripper line up")
    move(api, [0.0, 0.0, 0.0, 0.0, 0.8, 0.0])  # the arm stretched straight out
    words = api.get("/api/kinematics/status").json()["singularity"]
    assert words.startswith("upper_arm, forearm, wrist_pitch together cannot move the tool")
    move(api, Q_GENERAL)
    assert api.get("/api/kinematics/status").json()["singularity"] == ""


@pytest.mark.parametrize("name", sorted(p.stem for p in ROBOTS_DIR.glob("*.json")))
def test_every_shipped_robot_opens_away_from_a_singularity(name, tmp_path):
    """What a newcomer sees first: no singularity warning on opening any shipped robot,
    assemblies and chain files alike (a chain opens at its file's ``home``), by the
    reading the page warns with (the hexapod's other legs do not move its tool: they
    are no singularity)."""
    session = EditSession(load_assembly(ROBOTS_DIR / "gantry.json"), file="library/gantry")
    app = create_app(session, robots=ROBOTS_DIR, parts=ROBOTS_DIR.parent / "parts",
                     workspace=tmp_path)
    with TestClient(app, base_url="http://127.0.0.1") as client:
        r = client.post(f"/api/robots/{name}/open?where=library")
        assert r.status_code == 200, r.text
        file = load_assembly(ROBOTS_DIR / f"{name}.json")
        assert session.assembly.name == file.name  # opened (a chain keeps no file name)
        assert np.array_equal(session.assembly.joint_values(), file.joint_values())
        reading = client.get("/api/kinematics/status").json()
    assert reading["near_singular"] is False, (name, reading["condition"],
                                               reading["singularity"])
    assert reading["singularity"] == ""
    assert reading["condition"] < ik_service.NEAR_SINGULAR


# -- solutions ---------------------------------------------------------------------------------
def test_solutions_are_distinct_all_reach_the_pose_and_one_can_be_applied(api):
    move(api, Q_GENERAL)
    here = tool_pose(api.session.assembly)
    sols = api.get("/api/kinematics/solutions").json()["solutions"]
    assert len(sols) >= 4
    Q = np.array([s["q"] for s in sols])
    gaps = np.abs((Q[:, None] - Q[None] + np.pi) % (2 * np.pi) - np.pi).max(axis=2)
    assert np.all(gaps[~np.eye(len(Q), dtype=bool)] > 1e-4)  # no duplicates
    for s in sols:
        assert_close(tool_pose(api.session.assembly, s["q"])[:3, 3], here[:3, 3], atol=1e-6)
        assert s["position_error"] < 1e-6 and s["orientation_error"] < 1e-6
    assert [s["current"] for s in sols].count(True) == 1 and sols[0]["current"]
    labels = {s["label"] for s in sols}
    assert any("elbow up" in x for x in labels) and any("elbow down" in x for x in labels)
    other = next(s for s in sols if "elbow down" in s["label"])
    before = values(api)
    r = api.post("/api/kinematics/solutions/apply", json={"index": other["index"]})
    assert r.status_code == 200, r.text
    assert_close(values(api), other["q"], atol=0)
    got = tool_pose(api.session.assembly)
    assert_close(got[:3, 3], here[:3, 3], atol=1e-6)  # the tool stays put
    assert_close(got[:3, :3], here[:3, :3], atol=1e-6)
    api.post("/api/undo")
    assert np.array_equal(values(api), before)


def test_elbow_up_and_down_are_told_apart_by_where_the_elbow_is(api):
    """Independent of the labels' code: the forearm limb's hinge side of the line from
    the upper arm's hinge to the wrist, from the posed limb origins."""
    move(api, Q_GENERAL)
    sols = api.get("/api/kinematics/solutions").json()["solutions"]
    for s in sols:
        a = api.session.assembly.with_values(s["values"])
        T = pose_of(a).transforms
        lb = {n: a.limb(n) for n in ("forearm", "upper_arm", "wrist_pitch")}
        hinge = {n: T[a.index[lb[n].parent]] @ np.append(
            a.shapes[a.limb(lb[n].parent).shape].points[lb[n].parent_points[0]], 1)
            for n in lb}
        s0, e, w = hinge["upper_arm"][:3], hinge["forearm"][:3], hinge["wrist_pitch"][:3]
        u = (w - s0) / np.linalg.norm(w - s0)
        off = (e - s0) - np.dot(e - s0, u) * u
        assert ("elbow up" in s["label"]) == (off[2] > 0), s


def test_applying_a_solution_is_refused_without_a_list_or_out_of_range(api):
    before, q = api.session.current().revision, values(api)
    refused(api.post("/api/kinematics/solutions/apply", json={"index": 0}), 400,
            "there is no list of solutions; ask for the solutions first")
    unchanged(api, before, q)
    move(api, Q_GENERAL)
    n = len(api.get("/api/kinematics/solutions").json()["solutions"])
    before, q = api.session.current().revision, values(api)
    refused(api.post("/api/kinematics/solutions/apply", json={"index": n}), 400,
            f"solution {n} is out of range ({n} listed)")
    assert api.post("/api/kinematics/solutions/apply", json={"index": -1}).status_code == 422
    unchanged(api, before, q)
    api.patch("/api/assembly", json={"name": "renamed"})  # a change of structure
    before = api.session.current().revision
    refused(api.post("/api/kinematics/solutions/apply", json={"index": 0}), 400,
            "the robot changed while this was being solved; nothing was applied")
    unchanged(api, before, q)


# -- workspace ---------------------------------------------------------------------------------
def test_workspace_points_are_tool_positions_coloured_by_manipulability(api):
    before, q = api.session.current().revision, values(api)
    r = api.post("/api/kinematics/workspace", json={"samples": 400})
    assert r.status_code == 200, r.text
    body = r.json()
    points, m, rgb = (np.array(body[k]) for k in ("points", "manipulability", "colors"))
    assert points.shape == (400, 3) and m.shape == (400,) and rgb.shape == (400, 3)
    # Every point is within the arm's reach of the shoulder (upper arm + forearm + wrist).
    a = api.session.assembly
    shoulder = tool_pose(a, limb="upper_arm", point=0)[:3, 3]
    reach = np.linalg.norm(tool_pose(a, [0, 0, 0, 0, 0, 0])[:3, 3] - shoulder)
    assert np.all(np.linalg.norm(points - shoulder, axis=1) <= reach + 0.2)
    assert rgb[np.argmax(m)].tolist() == [253, 231, 37]  # most manipulable: yellow
    assert rgb[np.argmin(m)].tolist() == [68, 1, 84]  # least: dark blue
    unchanged(api, before, q)  # sampling moves nothing


@pytest.mark.parametrize("samples", [0, 20_001, "many"])
def test_workspace_sample_counts_are_bounded(api, samples):
    before, q = api.session.current().revision, values(api)
    r = api.post("/api/kinematics/workspace", json={"samples": samples})
    assert r.status_code == 422 and isinstance(r.json()["detail"], str)
    unchanged(api, before, q)


# -- the viser handle ---------------------------------------------------------------------------
@pytest.fixture
def handle():
    session = EditSession(load_assembly(PUMA), file="puma")
    viewer = Viewer(session, port=0)
    h = IKHandle(KinematicsService(session), viewer)
    h.secret = viewer.secret  # what the proxy shows viser (app.server.viser_gate)
    yield h
    h.close()
    viewer.close()


def test_a_handle_let_go_out_of_reach_goes_back_onto_the_tool(handle):
    session = handle.service.session
    session.set_values(dict(zip(session.assembly.joint_names, Q_GENERAL, strict=True)))
    before = tool_pose(session.assembly)
    far = before.copy()
    far[:3, 3] += [5.0, 0.0, 0.0]  # far out of reach: the arm stretches towards it
    handle.control.position = far[:3, 3]  # where the hand left it (a client's drag)
    handle.drag(far, "start")
    handle.drag(far, "end")
    assert handle.worker.wait_idle(10)
    got = tool_pose(session.assembly)
    assert np.linalg.norm(got[:3, 3] - far[:3, 3]) > 1.0  # not reached
    assert_close(handle.control.position, got[:3, 3], atol=1e-9)  # back on the tool
    same = tool_pose(session.assembly)
    session.set_values({})  # a change that leaves the tool where it is
    assert_close(handle.control.position, same[:3, 3], atol=1e-9)


def test_dragging_the_handle_moves_the_arm_in_one_undo_step(handle):
    session = handle.service.session
    start = session.assembly.joint_values()
    session.set_values(dict(zip(session.assembly.joint_names, Q_GENERAL, strict=True)))
    a = session.assembly
    path = [tool_pose(a, [0.3 + 0.02 * k, -0.8, 0.9, 0.2, 0.7, 0.1]) for k in range(6)]
    handle.drag(path[0], "start")
    for T in path[1:-1]:
        handle.drag(T, "update")
    handle.drag(path[-1], "end")
    assert handle.worker.wait_idle(10)
    got = tool_pose(session.assembly)
    assert_close(got, path[-1], atol=1e-6)  # the newest pose won
    assert_close(handle.control.position, got[:3, 3], atol=1e-6)  # released: on the tool
    session.undo()
    assert_close(session.assembly.joint_values(), Q_GENERAL, atol=0)
    session.undo()
    assert np.array_equal(session.assembly.joint_values(), start)


def test_the_handle_follows_sliders_and_warns_at_the_wrist_singularity(handle):
    session = handle.service.session
    names = session.assembly.joint_names
    session.set_values(dict(zip(names, Q_GENERAL, strict=True)), origin="page")
    assert_close(handle.control.position, tool_pose(session.assembly)[:3, 3], atol=1e-9)
    assert handle.warning.visible is False
    assert "manipulability" in handle.readout.content
    session.set_values(dict(zip(names, Q_WRIST_ALIGNED, strict=True)), origin="page")
    assert handle.warning.visible is True
    assert_close(handle.control.position, tool_pose(session.assembly)[:3, 3], atol=1e-9)


def test_a_robot_without_joints_has_no_handle_and_says_so(handle, tmp_path):
    session = handle.service.session
    session.commit(lambda a: Assembly.create("post", {"pedestal": a.shapes["pedestal"]},
                                             [Limb(name="pedestal", shape="pedestal")]),
                   origin="new")
    assert handle.control.visible is False
    assert handle.readout.content == "the robot has no movable joint"
    app = create_app(session, robots=tmp_path, parts=tmp_path)
    with TestClient(app, base_url="http://127.0.0.1") as client:
        revision = session.current().revision
        refused(client.get("/api/kinematics/status"), 400, "the robot has no movable joint")
        refused(client.post("/api/kinematics/ik", json={"position": [0, 0, 1]}), 400,
                "the robot has no movable joint")
        assert session.current().revision == revision
    session.undo()  # the Puma again: the handle is back on its tool
    assert handle.control.visible is True
    assert_close(handle.control.position, tool_pose(session.assembly)[:3, 3], atol=1e-9)



def test_the_handle_solves_only_the_newest_pose_while_busy(handle, monkeypatch):
    """A solver held on an event: poses dragged meanwhile replace each other."""
    started, release = threading.Event(), threading.Event()
    solved: list[float] = []

    def slow_solve(target, **kwargs):
        solved.append(float(target[0, 3]))
        started.set()
        release.wait(5)
        return None, None, None

    monkeypatch.setattr(handle.service, "solve_avoiding", slow_solve)  # the handle's call
    poses = []
    for k in range(6):
        T = np.eye(4)
        T[0, 3] = 0.1 * k
        poses.append(T)
    handle.drag(poses[0], "start")
    assert started.wait(5)
    for T in poses[1:-1]:
        handle.drag(T, "update")
    handle.drag(poses[-1], "end")
    release.set()
    assert handle.worker.wait_idle(5)
    assert solved == [0.0, 0.5]
    assert handle.worker.dropped == 4


def test_viser_quaternions_become_rotation_matrices():
    R = Rotation.from_rotvec([0.3, -0.5, 0.8])
    x, y, z, w = R.as_quat()  # scipy orders them x y z w; viser w x y z
    T = pose_matrix(np.array([w, x, y, z]), np.array([0.1, 0.2, 0.3]))
    assert_close(T[:3, :3], R.as_matrix(), atol=1e-12)
    assert_close(T[:3, 3], [0.1, 0.2, 0.3], atol=0)
    assert_close(T[3], [0, 0, 0, 1], atol=0)


def test_the_gizmo_answers_viser_client_messages(handle):
    """Grab, move and release the gizmo the way viser's page does: its websocket messages."""
    session = handle.service.session
    names = session.assembly.joint_names
    session.set_values(dict(zip(names, Q_GENERAL, strict=True)))
    target = tool_pose(session.assembly, [0.35, -0.75, 0.9, 0.2, 0.7, 0.1])
    wxyz = tuple(Rotation.from_matrix(target[:3, :3]).as_quat()[[3, 0, 1, 2]])
    url = f"ws://127.0.0.1:{handle.server.get_port()}"
    with connect(url, subprotocols=[f"viser-v{viser.__version__}"], max_size=None,
                 additional_headers={HEADER: handle.secret}) as ws:
        ws.recv(timeout=10)  # the scene: the client is registered
        for message in (
            messages.TransformControlsDragStartMessage(name=HANDLE),
            messages.TransformControlsUpdateMessage(name=HANDLE, wxyz=wxyz,
                                                    position=tuple(target[:3, 3])),
            messages.TransformControlsDragEndMessage(name=HANDLE),
        ):
            ws.send(msgspec.msgpack.encode(message.as_serializable_dict()))
        wait_until(lambda: np.abs(tool_pose(session.assembly) - target).max() < 1e-6,
                   "the arm to reach the dragged pose", timeout=10)
    assert handle.worker.wait_idle(5) and not handle.dragging
    assert_close(handle.control.position, target[:3, 3], atol=1e-6)


def test_position_only_drags_leave_the_orientation_free(handle):
    session = handle.service.session
    session.set_values(dict(zip(session.assembly.joint_names, Q_GENERAL, strict=True)))
    before = tool_pose(session.assembly)
    handle.position_only.value = True
    target = np.eye(4)  # an orientation the arm need not (and does not) take
    target[:3, 3] = before[:3, 3] + [0.0, 0.0, -0.05]
    handle.drag(target, "start")
    handle.drag(target, "end")
    assert handle.worker.wait_idle(10)
    got = tool_pose(session.assembly)
    assert_close(got[:3, 3], target[:3, 3], atol=1e-6)
    assert np.abs(got[:3, :3] - np.eye(3)).max() > 0.1



def test_a_reading_on_one_leg_of_the_hexapod_is_the_numpy_engines():
    """The tool's path compiled (the other legs do not move it) gives the reading the
    numpy engine gives: the pose, and the dexterity of the joints that move the tool."""
    from app.kinematics import compiled
    from app.kinematics.jacobian import dexterity_of

    session = EditSession(load_assembly(ROBOTS_DIR / "hexapod.json"), file="library/hexapod")
    service = KinematicsService(session)
    compiled.warm()
    lo, hi = session.assembly.joint_limits().T
    q = np.random.default_rng(3).uniform(lo, hi)
    session.set_values(dict(zip(session.assembly.joint_names, q, strict=True)))
    reading = service.reading()
    kin = service.kinematics(session.current())
    assert not kin.every_joint_moves_the_tools and compiled.program(kin) is not None
    T, jac = kin.forward_jacobian(session.assembly.joint_values())
    moving = ik_service.tool_joints(jac[0, 0])
    assert 0 < len(moving) < kin.dof
    dex = dexterity_of(jac[0, 0][:, moving])
    assert_close(reading.pose, T[0, 0], atol=1e-12)
    assert abs(reading.manipulability - float(dex.manipulability)) <= 1e-12
    assert abs(reading.condition - float(dex.condition)) <= 1e-9 * float(dex.condition)


def test_an_undo_finds_the_kinematics_of_the_robot_it_returns_to(monkeypatch):
    """Each structure's Kinematics and sampled workspace reference are kept while an
    assembly of it lives: an undo of an edit (or a redo, a reopen) reuses them instead
    of sampling the workspace again (12 ms on the Puma, on every undo)."""
    session = EditSession(load_assembly(PUMA), file="puma")
    service = KinematicsService(session)
    before = service.reading()
    kin = service.kinematics(session.current())
    sampled: list[int] = []
    real = ik_service.workspace_points
    monkeypatch.setattr(ik_service, "workspace_points",
                        lambda *a, **k: sampled.append(1) or real(*a, **k))
    first, last = session.assembly.limbs[0].name, session.assembly.limbs[-1].name
    session.commit(lambda a: a.with_allowed_collisions([[first, last]]))  # a new structure
    service.reading()  # sampled: its own
    session.undo()
    assert service.kinematics(session.current()) is kin and len(sampled) == 1
    again = service.reading()
    assert again.reference == before.reference and again.manipulability == before.manipulability
