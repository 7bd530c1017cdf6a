"""A second reference: pybullet's closest points on our URDF export of the robot with
every kind (its collision meshes are convex hulls too), at random poses. pybullet's
getClosestPoints reports pairs within ``distance``; its contact distance is signed.
MuJoCo is the tight reference (tests/collision/test_check.py); this one is looser."""

from __future__ import annotations

import pybullet as pb

from app.collision import check, collision_model
from app.formats.urdf_export import urdf_joint_names, write_urdf
from tests.collision.robots import every_kind
from tests.formats.references import sample_values

REACH = 0.5  # metres: pairs farther apart than this are not compared
#: pybullet keeps a collision margin on boxes, cylinders and hulls (about 1 mm each,
#: seen here): distances agree within 2.5 mm, verdicts away from that.
MARGIN = 2.5e-3


def test_distances_match_pybullet_closest_points(tmp_path):
    a = every_kind(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    write_urdf(a, out / "r.urdf")
    client = pb.connect(pb.DIRECT)
    try:
        robot = pb.loadURDF(str(out / "r.urdf"), useFixedBase=True, physicsClientId=client)
        info = [pb.getJointInfo(robot, j, physicsClientId=client)
                for j in range(pb.getNumJoints(robot, physicsClientId=client))]
        link = {i[12].decode(): i[0] for i in info}
        link[pb.getBodyInfo(robot, physicsClientId=client)[0].decode()] = -1
        joint = {i[1].decode(): i[0] for i in info}
        names = urdf_joint_names(a)
        q = sample_values(a, 40, 21)
        ours = check(a, q, exact=True)
        compared = 0
        for n, qn in enumerate(q):
            for name, x in zip(a.joint_names, qn, strict=True):
                pb.resetJointState(robot, joint[names[name]], x, physicsClientId=client)
            for k, (la, lb) in enumerate(collision_model(a).pair_names):
                points = pb.getClosestPoints(robot, robot, REACH, link[la], link[lb],
                                             physicsClientId=client)
                d = ours.distance[n, k]
                if not points:
                    assert d > REACH - 1e-6
                    continue
                theirs = min(p[8] for p in points)
                if abs(d) < MARGIN:
                    continue  # grazing, within pybullet's margins
                assert abs(d - theirs) < MARGIN
                assert (d <= 0) == (theirs <= 0)
                compared += 1
        assert compared > 100
    finally:
        pb.disconnect(client)
