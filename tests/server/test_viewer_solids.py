"""Solids in viser: batched tubes, spheres and part meshes follow the joints, and the Draw
toggle shows lines, solids or both. Expected poses come from app.engine.pose.pose: a
sphere sits on its world point, a tube's centre is its segment's midpoint and its axis
(the template's z) runs along the segment; a part mesh's instance is at T_limb."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import viser.transforms as vtf

from app.engine.errors import ModelError
from app.engine.pose import pose as pose_of
from app.engine.resources import ROBOTS_DIR
from app.formats import load_assembly
from app.server.scene import global_lines
from app.server.state import EditSession
from app.server.viewer import Viewer
from bench.pose import robot
from tests.formats.robots import meshed


def handles(viewer: Viewer) -> dict:
    return viewer.server.scene._handle_from_node_name


@pytest.fixture
def puma():
    session = EditSession(load_assembly(ROBOTS_DIR / "puma.json"))
    viewer = Viewer(session, port=0)
    yield session, viewer
    viewer.close()


def check_skeleton_solids(viewer: Viewer, assembly) -> None:
    pose = pose_of(assembly)
    h = handles(viewer)
    spheres = h["/solids/spheres"]
    assert np.abs(spheres.batched_positions - pose.points).max() < 1e-5
    lines = global_lines(assembly)
    a, b = pose.points[lines[:, 0]], pose.points[lines[:, 1]]
    tubes = h["/solids/tubes"]
    assert np.abs(tubes.batched_positions - (a + b) / 2).max() < 1e-5
    axis = vtf.SO3(tubes.batched_wxyzs.astype(np.float64)).as_matrix()[:, :, 2]
    along = (b - a) / np.linalg.norm(b - a, axis=1)[:, None]
    assert np.abs(axis - along).max() < 1e-5
    assert np.abs(tubes.batched_scales[:, 2] - np.linalg.norm(b - a, axis=1)).max() < 1e-5


def test_the_toggle_switches_lines_and_solids(puma):
    _, viewer = puma
    h = handles(viewer)
    line_nodes = [n for n in h if n.endswith("/lines") or n.endswith("/points")]
    assert viewer.draw == "lines" and line_nodes
    assert not any(n.startswith("/solids") for n in h)  # built only when first shown
    viewer.set_draw("solids")
    assert h["/solids/tubes"].visible and h["/solids/spheres"].visible
    assert not any(h[n].visible for n in line_nodes)
    viewer.set_draw("both")
    assert h["/solids/tubes"].visible and all(h[n].visible for n in line_nodes)
    viewer.set_draw("lines")
    assert not h["/solids/tubes"].visible and all(h[n].visible for n in line_nodes)
    with pytest.raises(ModelError, match="draw must be one of"):
        viewer.set_draw("wireframe")
    assert viewer.draw == "lines"


def test_solids_follow_a_joint_move_and_catch_up_when_shown_again(puma):
    session, viewer = puma
    viewer.set_draw("solids")
    session.set_values({"upper_arm": 0.5, "forearm": -0.5})
    check_skeleton_solids(viewer, session.assembly)
    viewer.set_draw("lines")  # hidden solids are not posed ...
    session.set_values({"upper_arm": -0.3})
    viewer.set_draw("both")  # ... until they are shown
    check_skeleton_solids(viewer, session.assembly)


def test_a_thousand_limb_robot_is_three_batched_meshes(tmp_path: Path):
    a = robot(1000, "tree")
    session = EditSession(a)
    viewer = Viewer(session, port=0)
    try:
        viewer.set_draw("solids")
        session.set_values({a.joint_names[0]: 0.7, a.joint_names[5]: -0.2})
        check_skeleton_solids(viewer, session.assembly)
        assert [n for n in handles(viewer) if n.startswith("/solids/")] == [
            "/solids/tubes", "/solids/spheres"]
    finally:
        viewer.close()


def test_part_meshes_are_instances_at_their_limbs(tmp_path: Path):
    a = meshed(tmp_path)
    session = EditSession(a)
    viewer = Viewer(session, port=0)
    try:
        assert viewer.draw == "both"  # a robot with meshes opens with its solids shown
        session.set_values({"upper": 1.1, "hand": 0.07})
        T = pose_of(session.assembly).transforms
        h = handles(viewer)
        meshes = sorted(n for n in h if n.startswith("/solids/mesh"))
        assert len(meshes) == 3  # three shapes with bodies: ringed (twice), boxed, pipe
        placed = np.concatenate([h[n].batched_positions for n in meshes]).astype(np.float64)
        expected = T[[a.index[n] for n in ("base", "ring2", "upper", "fore")], :3, 3]
        d = np.linalg.norm(placed[:, None] - expected[None], axis=2)
        assert d.min(axis=0).max() < 1e-6 and d.min(axis=1).max() < 1e-6
        # the one part without a mesh ("hand") is drawn by tubes and spheres
        bar = a.shapes["bar"]
        assert len(h["/solids/spheres"].batched_positions) == len(bar.points)
        assert len(h["/solids/tubes"].batched_positions) == len(bar.lines)
    finally:
        viewer.close()
