"""A part's ``collision`` and an assembly's ``allowed_collisions`` (docs/format.md):
checks with sentences naming the part or limb, the file round trip, edits keep them."""

from __future__ import annotations

import pytest

from app.engine import edits
from app.engine.errors import ModelError
from app.engine.files import assembly_from_dict, assembly_to_dict, load_assembly, save_assembly

BAR = {"points": [[0, 0, 0], [0, 0, 0.5], [0.1, 0, 0.5]], "lines": [[0, 1], [1, 2]]}


def robot(**extra) -> dict:
    shapes = {"bar": dict(BAR), **extra.pop("shapes", {})}
    return {"name": "r", "shapes": shapes, "limbs": [
        {"name": "a", "shape": extra.pop("shape_a", "bar")},
        {"name": "b", "shape": "bar", "parent": "a", "parent_points": [1, 2], "points": [0, 1]},
        {"name": "c", "shape": "bar", "parent": "b", "parent_points": [1, 2], "points": [0, 1]},
    ], **extra}


def test_collision_items_round_trip_and_default_is_none(tmp_path):
    items = [{"capsule": [0.02, 0.4], "transform": [[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.2],
                                                    [0, 0, 0, 1]]},
             {"box": [0.1, 0.2, 0.3]}, {"cylinder": [0.05, 0.1]}, {"sphere": 0.03},
             {"file": "m.stl", "scale": [2, 2, 2]}]
    a = assembly_from_dict(robot(shapes={"arm": {**BAR, "collision": items}}, shape_a="arm"),
                           library=None, base=tmp_path)
    assert a.shapes["bar"].collision is None
    got = a.shapes["arm"].collision
    assert [m.kind for m in got] == ["capsule", "box", "cylinder", "sphere", "file"]
    assert got[0].size == (0.02, 0.4) and got[0].transform[2, 3] == 0.2
    out = assembly_to_dict(a)
    assert "collision" not in out["shapes"]["bar"]
    again = assembly_from_dict(out, library=None, base=tmp_path)
    assert [m.to_dict() for m in again.shapes["arm"].collision] == \
        [m.to_dict() for m in got]
    sub = tmp_path / "sub"
    sub.mkdir()
    save_assembly(a, sub / "r.json")  # file paths rewritten relative to the new folder
    moved = load_assembly(sub / "r.json", library=None)
    assert moved.shapes["arm"].collision[4].file == "../m.stl"


def test_empty_collision_means_never_and_is_kept():
    a = assembly_from_dict(robot(shapes={"x": {**BAR, "collision": []}}, shape_a="x"),
                           library=None)
    assert a.shapes["x"].collision == ()
    assert assembly_to_dict(a)["shapes"]["x"]["collision"] == []


@pytest.mark.parametrize(("item", "words"), [
    ({"capsule": [0.1]}, "shape 'x': collision item 0: capsule must be 2 numbers"),
    ({"cone": [1, 2]}, "shape 'x': collision item 0: unknown field 'cone'"),
    ({"capsule": [0.1, -1]}, "shape 'x': collision item 0: capsule sizes must be positive"),
    ({"box": [1, 1, 1], "sphere": 1}, "exactly one of file, box, cylinder, sphere or capsule"),
    ("box", "shape 'x': collision item 0 must be an object"),
])
def test_bad_collision_items_are_refused_naming_the_part(item, words):
    with pytest.raises(ModelError) as e:
        assembly_from_dict(robot(shapes={"x": {**BAR, "collision": [item]}}, shape_a="x"),
                           library=None)
    assert words in str(e.value)


def test_a_capsule_is_not_a_mesh_item():
    with pytest.raises(ModelError, match="shape 'x': mesh item 0: unknown field 'capsule'"):
        assembly_from_dict(robot(shapes={"x": {**BAR, "mesh": {"capsule": [1, 1]}}},
                                 shape_a="x"), library=None)


def test_allowed_collisions_round_trip_and_allowed_pairs():
    a = assembly_from_dict(robot(allowed_collisions=[["a", "c"]]), library=None)
    assert a.allowed_collisions == (("a", "c"),)
    assert a.allowed_pairs == {frozenset("ab"), frozenset("bc"), frozenset("ac")}
    assert assembly_to_dict(a)["allowed_collisions"] == [["a", "c"]]
    moved = a.with_values({"b": 0.3})
    assert moved.allowed_collisions == (("a", "c"),) and moved.allowed_pairs == a.allowed_pairs
    assert "allowed_collisions" not in assembly_to_dict(assembly_from_dict(robot(),
                                                                           library=None))


@pytest.mark.parametrize(("pairs", "words"), [
    ([["a", "zz"]], "allowed_collisions pair 0 names unknown limb 'zz'"),
    ([["a", "a"]], "allowed_collisions pair 0 names limb 'a' twice"),
    ([["a", "c"], ["c", "a"]], "allowed_collisions pair 1: limbs 'c' and 'a' are listed twice"),
    ([["a"]], "allowed_collisions pair 0 must be two limb names"),
    ([["a", 3]], "allowed_collisions pair 0 must be two limb names"),
    ("ab", "allowed_collisions must be a list of limb pairs"),
])
def test_bad_allowed_collisions_are_refused(pairs, words):
    with pytest.raises(ModelError) as e:
        assembly_from_dict(robot(allowed_collisions=pairs), library=None)
    assert words in str(e.value)


def test_edits_keep_rename_and_drop_allowed_pairs():
    a = assembly_from_dict(robot(allowed_collisions=[["a", "c"]]), library=None)
    renamed = edits.update_limb(a, "c", {"name": "tip"})
    assert renamed.allowed_collisions == (("a", "tip"),)
    assert edits.remove_limb(a, "c").allowed_collisions == ()
    assert a.with_keyframes({}).allowed_collisions == (("a", "c"),)
    assert a.renamed("z").allowed_collisions == (("a", "c"),)
    assert a.with_shapes(dict(a.shapes)).allowed_collisions == (("a", "c"),)
    from app.engine.model import Limb
    grown = edits.add_limb(a, Limb("d", "bar", "c", (1, 2), (0, 1)))
    assert grown.allowed_collisions == (("a", "c"),)
    assert a.with_allowed_collisions([]).allowed_collisions == ()
