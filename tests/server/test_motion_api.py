"""The motion routes through FastAPI's TestClient: drives, the motor panel's analysis,
keyframes, planned motions and their export, and playback on the server, with their
errors (a refused request changes nothing); and viser's timeline.

Expected figures are derived here from the robots' datasheets (book 9.1), not from
app.engine.drive: for a gear of ratio n the load turns r = 1/n rad per motor radian, the
standing torque at the motor is τ_L = F r / η, the top speed r ω0 (1 − τ_L/τ_s),
and the acceleration left at a speed v is r (τ_s (1 − v/(r ω0)) − τ_L) / (I + M r²/η).
"""

from __future__ import annotations

import csv
import io
import json
import math
import shutil
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from fastapi.testclient import TestClient
from hypothesis import given, settings
from hypothesis import strategies as st

from app.formats import load_assembly
from app.motion.coordinated import plan_move
from app.server.main import create_app
from app.server.playback import values_at
from app.server.routers.motion import player_of
from app.server.state import EditSession
from app.server.timeline import LABEL, PATH, Timeline
from app.server.viewer import Viewer
from tests.helpers import assert_close

REPO = Path(__file__).resolve().parents[2]
RPM = 2 * math.pi / 60
PUMA_PLAN = plan_move(load_assembly(REPO / "robots" / "puma.json"), "home", "work", dt=0.05)


def client_for(tmp_path, robot: str) -> TestClient:
    robots = tmp_path / "robots"
    robots.mkdir(exist_ok=True)
    shutil.copy(REPO / "robots" / f"{robot}.json", robots / f"{robot}.json")
    session = EditSession(load_assembly(robots / f"{robot}.json"), file=f"library/{robot}")
    client = TestClient(create_app(session, robots=robots, parts=REPO / "parts",
                                   workspace=tmp_path / "workspace"),
                        base_url="http://127.0.0.1")
    client.session = session
    client.robots = robots
    client.saved = tmp_path / "workspace" / "robots"
    return client


@pytest.fixture
def puma(tmp_path):
    with client_for(tmp_path, "puma") as c:
        yield c
        player_of(c.app).close()


@pytest.fixture
def scara(tmp_path):
    with client_for(tmp_path, "scara") as c:
        yield c
        player_of(c.app).close()


def refused(response, status: int, sentence: str | None = None) -> None:
    assert response.status_code == status, response.text
    if sentence is not None:
        assert response.json()["detail"] == sentence


def unchanged(api, before) -> None:
    assert api.session.assembly is before


def file_drive(robot: str, joint: str) -> dict:
    data = json.loads((REPO / "robots" / f"{robot}.json").read_text())
    return next(lb for lb in data["limbs"] if lb["name"] == joint)["drive"]


def hand_limits(d: dict) -> tuple[float, float]:
    """(speed, acceleration) limits of a gear drive from its file entry (see the module text)."""
    m = d["motor"]
    r, eta = 1 / d.get("ratio", 1), d.get("efficiency", 1.0)
    w0 = m["no_load_rpm"] * RPM
    tau_l = d.get("standing", 0.0) * r / eta
    top = r * w0 * (1 - tau_l / m["stall_torque"])
    v = d.get("speed_fraction", 0.5) * top
    inertia = m.get("rotor_inertia", 0.0) + d.get("load", 0.0) * r**2 / eta
    a = r * (m["stall_torque"] * (1 - v / (r * w0)) - tau_l) / inertia
    return v, a


# -- drives --------------------------------------------------------------------
def test_drives_read_set_and_remove(puma):
    drives = puma.get("/api/drives").json()
    assert set(drives["drives"]) == set(puma.session.assembly.joint_names)
    assert drives["drives"]["waist"]["ratio"] == 150
    new = {**file_drive("puma", "waist"), "ratio": 90}
    state = puma.put("/api/drives/waist", json=new).json()
    waist = next(lb for lb in state["assembly"]["limbs"] if lb["name"] == "waist")
    assert waist["drive"]["ratio"] == 90
    assert puma.session.assembly.limb("waist").drive.ratio == 90
    puma.post("/api/undo")
    assert puma.session.assembly.limb("waist").drive.ratio == 150  # one undoable edit
    puma.delete("/api/drives/waist")
    assert puma.get("/api/drives").json()["drives"]["waist"] is None
    before = puma.session.assembly
    refused(puma.delete("/api/drives/waist"), 400, "limb 'waist' has no drive")
    unchanged(puma, before)


def test_a_refused_drive_changes_nothing(puma):
    before = puma.session.assembly
    good = file_drive("puma", "waist")
    bad_voltage = {**good, "motor": {**good["motor"], "voltage": -24}}
    refused(puma.put("/api/drives/waist", json=bad_voltage), 400,
            "limb 'waist': drive: motor: voltage must be more than zero, not -24")
    refused(puma.put("/api/drives/pedestal", json=good), 400,
            "limb 'pedestal' is a fixed joint, which has no drive")
    refused(puma.put("/api/drives/nobody", json=good), 400, "there is no limb 'nobody'")
    screw = {**good, "mechanism": "screw", "lead": 0.01}
    r = puma.put("/api/drives/waist", json=screw)
    refused(r, 400)
    assert "screw" in r.json()["detail"]
    refused(puma.put("/api/drives/waist", json=[1, 2]), 422)
    unchanged(puma, before)


# -- the motor panel -----------------------------------------------------------
def test_motor_analysis_of_a_joint(scara):
    a = scara.post("/api/motor", json={"joint": "lift"}).json()
    m = file_drive("scara", "lift")["motor"]
    w0, ts = m["no_load_rpm"] * RPM, m["stall_torque"]
    w = np.array(a["curves"]["speed"])
    assert w[0] == 0 and w[-1] == pytest.approx(w0)
    assert_close(a["curves"]["torque"], ts * (1 - w / w0), atol=1e-12)
    assert_close(a["curves"]["power"], ts * (1 - w / w0) * w, atol=1e-9)
    i = (m["voltage"] - m["voltage"] / w0 * w) / m["resistance"]
    assert_close(a["curves"]["heat"], i**2 * m["resistance"], atol=1e-9)
    assert a["motor"]["max_power"] == pytest.approx(ts * w0 / 4)
    k = int(np.argmax(a["curves"]["power"]))
    assert w[k] == pytest.approx(w0 / 2)
    # The lift: a screw of 10 mm lead, 2 kg, 19.62 N standing, 50% efficient.
    r = 0.01 / (2 * math.pi)
    assert a["pulley"] == pytest.approx(r)
    assert a["figures"]["standing_torque"] == pytest.approx(19.62 * r / 0.5)
    design = a["operating_points"][0]
    assert design["label"] == "design limit" and design["within"]
    assert design["torque"] == pytest.approx(ts * (1 - design["speed"] / w0))  # on the line
    table = a["ratio_table"]
    assert len(table) == 9 and [row["factor"] for row in table][2] == 1.0
    for row in table:  # each row's ratio and r go together: r = lead / (2 pi ratio)
        assert row["pulley"] == pytest.approx(0.01 / (2 * math.pi * row["ratio"]))


def test_motor_analysis_of_a_datasheet_gives_the_book_factors(puma):
    sheet = {"motor": {"voltage": 24, "stall_torque": 0.5, "no_load_rpm": 6000,
                       "resistance": 2, "rotor_inertia": 1e-5}, "mechanism": "gear",
             "ratio": 50, "load": 0.1}
    a = puma.post("/api/motor", json={"drive": sheet}).json()
    rel = {row["factor"]: row["relative_acceleration"] for row in a["ratio_table"]}
    assert rel[2.0] == pytest.approx(0.8)  # doubling the ratio costs 20%
    assert rel[2 + math.sqrt(3)] == pytest.approx(0.5)  # 3.7 times halves it
    assert a["matched_ratio"] == pytest.approx(math.sqrt(0.1 / 1e-5))  # M r² = I, r = 1/n
    assert len(a["operating_points"]) == 1  # no joint, so no plan
    assert len(a["ratio_table"]) == 9  # ratio 50 is the 0.5 row (matched 100)
    mine = puma.post("/api/motor", json={"drive": {**sheet, "ratio": 70}}).json()["ratio_table"]
    assert len(mine) == 10 and [row["ratio"] for row in mine][2] == pytest.approx(70)


def test_motor_refusals(puma):
    refused(puma.post("/api/motor", json={}), 400,
            "give either a drive (a datasheet and its load) or a joint, not both")
    refused(puma.post("/api/motor", json={"joint": "pedestal"}), 400,
            "limb 'pedestal' is a fixed joint, which has no drive")
    puma.delete("/api/drives/gripper")
    refused(puma.post("/api/motor", json={"joint": "gripper"}), 400,
            "limb 'gripper' has no drive; give it one first")
    refused(puma.post("/api/motor", json={"drive": {"motor": {"voltage": 24}}}), 400,
            "drive: motor has no stall_torque")
    refused(puma.post("/api/motor", json={"joint": "waist", "extra": 1}), 422)


def test_operating_points_follow_the_planned_motion(puma):
    plan = puma.post("/api/motion/plan", json={"keyframes": ["home", "work"]}).json()
    a = puma.post("/api/motor", json={"joint": "waist"}).json()
    peak = next(p for p in a["operating_points"] if p["label"] == "planned peak speed")
    v = np.abs(np.array(plan["velocities"])[:, 0])
    assert peak["time"] == plan["times"][int(np.argmax(v))]
    assert peak["speed"] == pytest.approx(v.max() * 150)  # r = 1/150 rad per motor rad
    assert all(p["within"] for p in a["operating_points"])


# -- keyframes -----------------------------------------------------------------
def test_keyframes_save_update_rename_delete_and_go(puma):
    s = puma.session
    assert list(puma.get("/api/keyframes").json()["keyframes"]) == ["home", "work"]
    puma.put("/api/values", json={"values": {"waist": 0.3, "forearm": 0.5}})
    puma.post("/api/keyframes", json={"name": "reach"})
    assert s.assembly.keyframes["reach"]["waist"] == 0.3
    assert set(s.assembly.keyframes["reach"]) == set(s.assembly.joint_names)
    puma.post("/api/keyframes/home/go")
    assert_close(s.assembly.joint_values(), [0, -0.6, 1.2, 0, 0.8, 0])
    puma.post("/api/undo")  # going is one undoable edit
    assert s.assembly.limb("waist").value == 0.3
    puma.put("/api/values", json={"values": {"waist": -0.2}})
    puma.put("/api/keyframes/reach")
    assert s.assembly.keyframes["reach"]["waist"] == -0.2
    puma.patch("/api/keyframes/reach", json={"name": "far"})
    assert list(s.assembly.keyframes) == ["home", "work", "far"]
    puma.delete("/api/keyframes/home")
    assert list(puma.get("/api/keyframes").json()["keyframes"]) == ["work", "far"]
    for _ in range(3):
        puma.post("/api/undo")
    assert list(s.assembly.keyframes) == ["home", "work", "reach"]
    assert s.assembly.keyframes["reach"]["waist"] == 0.3
    # saved with the assembly
    puma.put("/api/robots/puma")
    saved = json.loads((puma.saved / "puma.json").read_text())
    assert saved["keyframes"]["reach"]["waist"] == 0.3


def test_keyframe_refusals(puma):
    before = puma.session.assembly
    refused(puma.post("/api/keyframes", json={"name": "home"}), 400,
            "keyframe 'home' already exists; update, rename or delete it")
    refused(puma.post("/api/keyframes", json={"name": "  "}), 400,
            "a keyframe needs a non-empty name")
    refused(puma.post("/api/keyframes", json={"name": ""}), 422)
    missing = "there is no keyframe 'nope' (keyframes: home, work)"
    refused(puma.put("/api/keyframes/nope"), 400, missing)
    refused(puma.delete("/api/keyframes/nope"), 400, missing)
    refused(puma.post("/api/keyframes/nope/go"), 400, missing)
    refused(puma.patch("/api/keyframes/nope", json={"name": "x"}), 400, missing)
    refused(puma.patch("/api/keyframes/home", json={"name": "work"}), 400,
            "keyframe 'work' already exists; choose another name")
    unchanged(puma, before)


# -- planned motions -------------------------------------------------------------
@pytest.mark.parametrize("profile", ["trapezoid", "scurve"])
def test_a_planned_motion_keeps_within_the_drives(puma, profile):
    plan = puma.post("/api/motion/plan", json={
        "keyframes": ["home", "work", "home"], "profile": profile}).json()
    a = puma.session.assembly
    q = np.array(plan["positions"])
    assert_close(q[0], a.keyframe("home"), atol=1e-12)
    assert_close(q[-1], a.keyframe("home"), atol=1e-12)
    t = np.array(plan["times"])
    k = int(np.argmin(np.abs(t - plan["segments"][0]["t1"])))
    assert_close(q[k], a.keyframe("work"), atol=1e-9)
    v, acc = np.abs(plan["velocities"]), np.abs(plan["accelerations"])
    for j, name in enumerate(a.joint_names):
        v_lim, a_lim = hand_limits(file_drive("puma", name))
        assert v[:, j].max() <= v_lim * (1 + 1e-9), name
        assert acc[:, j].max() <= a_lim * (1 + 1e-9), name
    assert np.abs(v[[0, -1]]).max() < 1e-12  # at rest at both ends
    runs = plan["runs"]
    assert runs[0]["t0"] == 0 and runs[-1]["t1"] == plan["duration"]
    assert {r["joint"] for r in runs} <= set(a.joint_names) | {None}


def test_a_linear_plan_keeps_the_tool_on_its_line(puma):
    plan = puma.post("/api/motion/plan", json={"keyframes": ["home", "work"],
                                               "linear": True}).json()
    tool = np.array(plan["tool"])
    a, b = tool[0], tool[-1]
    u = (b - a) / np.linalg.norm(b - a)
    off = (tool - a) - np.outer((tool - a) @ u, u)
    assert np.abs(off).max() < 1e-6
    assert plan["segments"][0]["kind"] == "linear"


def test_plan_refusals_keep_the_last_plan(puma):
    puma.post("/api/motion/plan", json={"keyframes": ["home", "work"]})
    first = player_of(puma.app).plan
    refused(puma.post("/api/motion/plan", json={"keyframes": ["home", "gone"]}), 400,
            "there is no keyframe 'gone' (keyframes: home, work)")
    refused(puma.post("/api/motion/plan", json={"keyframes": ["home"]}), 422)
    refused(puma.post("/api/motion/plan", json={"keyframes": ["home", "work"],
                                                "profile": "bang"}), 422)
    refused(puma.post("/api/motion/plan", json={"keyframes": ["home", "work"], "dt": 0}), 422)
    refused(puma.post("/api/motion/plan", json={"keyframes": ["home", "work"],
                                                "dt": 0.001, "extra": True}), 422)
    assert player_of(puma.app).plan is first


def test_export_csv_and_json(puma):
    for route in ("/api/motion/plan", "/api/motion/export.csv", "/api/motion/export.json"):
        refused(puma.get(route), 400, "there is no planned motion yet; plan one first")
    plan = puma.post("/api/motion/plan", json={"keyframes": ["home", "work"]}).json()
    r = puma.get("/api/motion/export.csv")
    assert r.headers["content-type"].startswith("text/csv")
    assert 'filename="puma-motion.csv"' in r.headers["content-disposition"]
    rows = list(csv.reader(io.StringIO(r.text)))
    joints = list(puma.session.assembly.joint_names)
    assert rows[0] == (["time [s]"] + [f"{j}_position [rad]" for j in joints]  # all revolute
                       + [f"{j}_velocity [rad/s]" for j in joints] + ["limiting", "limit"])
    assert len(rows) == len(plan["times"]) + 1
    assert_close([float(x) for x in rows[-1][1:7]], plan["positions"][-1])
    j = puma.get("/api/motion/export.json")
    assert 'filename="puma-motion.json"' in j.headers["content-disposition"]
    data = j.json()
    assert data["format"] == "robot-builder.motion" and data["times"] == plan["times"]
    assert puma.get("/api/motion/plan").json()["duration"] == plan["duration"]


# -- playback ------------------------------------------------------------------
def wait_for(condition, what: str, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.01)


def test_every_page_hears_of_a_plan_and_its_playing_at_once(puma):
    """The playhead is pushed over /api/live to every page: the first message carries it,
    a plan made by one page reaches the others with no change to the robot, every frame
    and the end are sent, and opening another robot says the plan is gone."""
    live = "ws://127.0.0.1/api/live"
    with puma.websocket_connect(live) as a, puma.websocket_connect(live) as b:
        for ws in (a, b):
            first = json.loads(ws.receive_text())
            assert first["type"] == "state" and first["playback"]["plan"] == 0
        revision = puma.session.current().revision
        plan = puma.post("/api/motion/plan", json={"keyframes": ["home", "work"]}).json()
        for ws in (a, b):
            msg = json.loads(ws.receive_text())
            assert msg["type"] == "playback" and msg["playback"]["plan"] == plan["playback"]["plan"]
            assert msg["playback"]["duration"] == plan["duration"]
        assert puma.session.current().revision == revision  # nothing else was needed
        puma.post("/api/playback/speed", json={"speed": 10.0})
        puma.post("/api/playback/play")
        for ws in (a, b):
            heads, states, versions = [], 0, []
            while not heads or heads[-1]["playing"] or heads[-1]["t"] < plan["duration"]:
                msg = json.loads(ws.receive_text())
                if msg["type"] == "state":
                    states += 1
                else:
                    heads.append(msg["playback"])
                    versions.append(msg["playback"]["version"])
            assert states >= 1 and versions == sorted(versions)
            assert heads[-1]["t"] == plan["duration"] and not heads[-1]["playing"]
        puma.post("/api/robots/puma/open?where=library")
        for ws in (a, b):
            msgs = [json.loads(ws.receive_text()) for _ in range(2)]
            assert [m["type"] for m in msgs] == ["state", "playback"]
            assert msgs[0]["origin"] == "open" and msgs[1]["playback"]["plan"] == 0


def test_playback_moves_the_session_along_the_plan(puma):
    s = puma.session
    puma.post("/api/motion/plan", json={"keyframes": ["home", "work"]})
    plan = player_of(puma.app).plan
    q0, q1 = plan.positions[0], plan.positions[-1]
    seen: list[tuple[str, np.ndarray]] = []
    s.subscribe(lambda c: seen.append((c.origin, c.assembly.joint_values())))
    before = s.assembly.joint_values()
    assert puma.post("/api/playback/speed", json={"speed": 0.5}).json()["speed"] == 0.5
    assert puma.post("/api/playback/play").json()["playing"]
    wait_for(lambda: not puma.get("/api/playback").json()["playing"], "the end of the motion")
    status = puma.get("/api/playback").json()
    assert status["t"] == plan.duration
    frames = [q for origin, q in seen if origin == "playback"]
    assert len(frames) >= 10  # 0.8 s at 40 frames a second
    # A joint-space move: every frame on the segment q0 + s (q1 - q0), s never going back.
    d = q1 - q0
    s_of = [(q - q0) @ d / (d @ d) for q in frames]
    for q, si in zip(frames, s_of, strict=True):
        assert_close(q, q0 + si * d, atol=1e-9)
    assert np.all(np.diff(s_of) >= -1e-12) and s_of[-1] == pytest.approx(1.0)
    assert_close(s.assembly.joint_values(), q1, atol=1e-12)
    puma.post("/api/undo")  # the whole play is one undoable step
    assert_close(s.assembly.joint_values(), before, atol=0)


def test_seek_lands_on_the_plans_sample(puma):
    puma.post("/api/motion/plan", json={"keyframes": ["home", "work"], "linear": True})
    plan = player_of(puma.app).plan
    for k in (0, len(plan.times) // 3, len(plan.times) - 1):
        st = puma.post("/api/playback/seek", json={"t": float(plan.times[k])}).json()
        assert st["t"] == plan.times[k] and not st["playing"]
        assert_close(puma.session.assembly.joint_values(), plan.positions[k], atol=1e-12)
        assert st["limiting"] == plan.limiting_names()[k]
    t = 0.5 * (plan.times[3] + plan.times[4])  # between samples: halfway
    puma.post("/api/playback/seek", json={"t": t})
    assert_close(puma.session.assembly.joint_values(),
                 0.5 * (plan.positions[3] + plan.positions[4]), atol=1e-12)
    assert_close(values_at(plan, t), 0.5 * (plan.positions[3] + plan.positions[4]))
    st = puma.post("/api/playback/seek", json={"t": 1e6}).json()  # clamped to the end
    assert st["t"] == plan.duration


def test_a_users_edit_stops_the_playback(puma):
    puma.post("/api/motion/plan", json={"keyframes": ["home", "work"]})
    puma.post("/api/playback/speed", json={"speed": 0.05})
    puma.post("/api/playback/play")
    wait_for(lambda: puma.get("/api/playback").json()["t"] > 0, "playing")
    said: list[dict] = []  # the player's statuses from here on
    unsubscribe = player_of(puma.app).subscribe(said.append)
    puma.put("/api/values", json={"values": {"waist": -1.0}})
    assert not puma.get("/api/playback").json()["playing"]
    # the playing thread's last word (it says it stopped after its last frame) ...
    wait_for(lambda: any(not s["playing"] for s in said), "the playing thread to stop")
    unsubscribe()
    assert puma.session.assembly.limb("waist").value == -1.0  # ... and no frame landed after


def test_playback_refusals(puma):
    before = puma.session.assembly
    none = "there is no planned motion yet; plan one first"
    refused(puma.post("/api/playback/play"), 400, none)
    refused(puma.post("/api/playback/seek", json={"t": 0}), 400, none)
    refused(puma.post("/api/playback/speed", json={"speed": 0}), 400,
            "the playback speed must be between 0.05 and 10, not 0")
    refused(puma.post("/api/playback/seek", json={"t": "soon"}), 422)
    unchanged(puma, before)
    puma.post("/api/motion/plan", json={"keyframes": ["home", "work"]})
    puma.delete("/api/limbs/gripper")
    before = puma.session.assembly
    # the plan no longer fits the joints: it is dropped, so no view keeps showing it
    assert puma.get("/api/playback").json()["plan"] == 0
    refused(puma.post("/api/playback/play"), 400, none)
    unchanged(puma, before)


# -- viser's timeline ------------------------------------------------------------
@pytest.fixture
def timeline(tmp_path):
    with client_for(tmp_path, "scara") as c:
        viewer = Viewer(c.session, port=0)
        tl = Timeline(viewer, player_of(c.app))
        yield SimpleNamespace(api=c, viewer=viewer, timeline=tl)
        tl.close()
        player_of(c.app).close()
        viewer.close()


def test_viser_timeline_follows_and_seeks(timeline):
    api, tl = timeline.api, timeline.timeline
    plan_json = api.post("/api/motion/plan", json={"keyframes": ["pick", "place"],
                                                   "linear": True}).json()
    plan = player_of(api.app).plan
    names = timeline.viewer.server.scene._handle_from_node_name
    assert PATH in names and LABEL in names
    assert tl._time.max == pytest.approx(plan.duration)
    path = names[PATH].points  # (N - 1, 2, 3): the tool path, piece by piece
    assert_close(path[:, 0], np.array(plan_json["tool"])[:-1], atol=1e-6)
    t = float(plan.times[10])
    drag = SimpleNamespace(client=SimpleNamespace(client_id=1), target=SimpleNamespace(value=t))
    tl._scrubbed(drag)
    assert_close(api.session.assembly.joint_values(), plan.positions[10], atol=1e-12)
    assert tl._time.value == pytest.approx(t, abs=1e-3)
    assert plan.limiting_names()[10] in tl._info.content
    tl._clicked(SimpleNamespace(client=None))
    assert player_of(api.app).status()["playing"]
    assert tl._button.label == "Pause"
    tl._clicked(SimpleNamespace(client=None))
    assert not player_of(api.app).status()["playing"]


# -- the playhead between samples (property) -------------------------------------
@settings(max_examples=60, deadline=None)
@given(st.floats(min_value=-1.0, max_value=2.0, allow_nan=False))
def test_values_at_interpolates_between_the_neighbouring_samples(u):
    plan = PUMA_PLAN
    t = u * plan.duration
    q = values_at(plan, t)
    if t <= 0:
        assert_close(q, plan.positions[0], atol=0)
    elif t >= plan.duration:
        assert_close(q, plan.positions[-1], atol=0)
    else:
        k = int(np.searchsorted(plan.times, t, side="right")) - 1
        a, b = plan.positions[k], plan.positions[k + 1]
        w = (t - plan.times[k]) / (plan.times[k + 1] - plan.times[k])  # by hand
        assert_close(q, a + w * (b - a), atol=1e-12)
        assert np.all(q >= np.minimum(a, b) - 1e-12) and np.all(q <= np.maximum(a, b) + 1e-12)


def test_a_new_plan_or_a_seek_is_one_status_to_the_pages(puma):
    """Loading a plan and seeking pause first, but tell each listener once, with the
    new status (a page never sees the pause's status between: plan 0, then the plan)."""
    player = player_of(puma.app)
    heard: list[dict] = []
    player.subscribe(heard.append)
    plan = puma.post("/api/motion/plan", json={"keyframes": ["home", "work"]}).json()
    assert [h["plan"] for h in heard] == [plan["playback"]["plan"]]
    heard.clear()
    puma.post("/api/playback/seek", json={"t": plan["duration"] / 2})
    assert len(heard) == 1 and heard[0]["t"] == pytest.approx(plan["duration"] / 2)
