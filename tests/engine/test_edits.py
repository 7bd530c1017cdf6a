"""Builder edits keep what the user saved: keyframes survive adding and renaming limbs."""

import pytest

from app.engine.edits import LIMB_FIELDS, LimbChanges, add_limb, update_limb
from app.engine.errors import ModelError
from app.engine.files import ROBOTS_DIR
from app.engine.model import Limb
from app.formats import load_assembly


@pytest.fixture
def scara():
    a = load_assembly(ROBOTS_DIR / "scara.json")
    assert a.keyframes, "the library's SCARA has keyframes"
    return a


def test_adding_a_limb_keeps_the_keyframes(scara):
    last = scara.limbs[-1]
    b = add_limb(scara, Limb("extra", last.shape, last.name, (0, 1), (0, 1)))
    assert b.keyframes == scara.keyframes


def test_renaming_a_joint_renames_it_in_the_keyframes(scara):
    joint = scara.joint_names[0]
    b = update_limb(scara, joint, {"name": "renamed"})
    for key, pose in scara.keyframes.items():
        if joint in pose:
            assert b.keyframes[key]["renamed"] == pose[joint]
            assert joint not in b.keyframes[key]


def test_making_a_joint_fixed_drops_it_from_the_keyframes(scara):
    joint = scara.joint_names[0]
    b = update_limb(scara, joint, {"joint": "fixed", "drive": None})
    assert all(joint not in pose for pose in b.keyframes.values())
    with pytest.raises(ModelError, match="already exists"):
        update_limb(scara, joint, {"name": scara.joint_names[1]})


def test_limb_changes_name_every_limb_field():
    assert set(LimbChanges.__annotations__) == set(LIMB_FIELDS)
