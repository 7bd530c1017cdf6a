"""Edits of an assembly the builder offers: shapes and limbs added, changed, removed.

Pure functions ``(Assembly, ...) -> Assembly``; each returns a new, validated
assembly (through :meth:`Assembly.create`) or raises ModelError with one
sentence, leaving the old one untouched. Renaming a limb renames it in its
children's ``parent``, in the mimics that follow it and in the keyframes;
removing a limb removes the limbs hung on it too. Keyframes are kept through every edit.
"""

from __future__ import annotations

from dataclasses import fields, replace
from typing import TypedDict

from app.engine.drive import Drive
from app.engine.errors import ModelError
from app.engine.inertia import Payload
from app.engine.model import Assembly, Limb, Mimic, Shape

LIMB_FIELDS = tuple(f.name for f in fields(Limb))


class LimbChanges(TypedDict, total=False):
    """Some fields of a :class:`Limb` (see it for units), as :func:`update_limb` takes them."""

    name: str
    shape: str
    parent: str | None
    parent_points: tuple[int, int] | None
    points: tuple[int, int] | None
    joint: str
    value: float
    datum: float
    limits: tuple[float, float] | None
    transform: tuple[tuple[float, ...], ...] | None
    drive: Drive | None
    twist: float
    mimic: Mimic | None
    joint_name: str | None
    effort: float | None
    velocity: float | None
    payload: Payload | None


def put_shape(assembly: Assembly, name: str, shape: Shape) -> Assembly:
    """Add shape ``name`` or replace it (every limb using it follows)."""
    if not name.strip():
        raise ModelError("a shape needs a non-empty name")
    return assembly.with_shapes({**assembly.shapes, name: shape})


def remove_shape(assembly: Assembly, name: str) -> Assembly:
    """Remove an unused shape."""
    if name not in assembly.shapes:
        raise ModelError(f"there is no shape '{name}'")
    users = [lb.name for lb in assembly.limbs if lb.shape == name]
    if users:
        raise ModelError(f"shape '{name}' is used by limb '{users[0]}'; remove or change it first")
    return assembly.with_shapes({k: v for k, v in assembly.shapes.items() if k != name})


def add_limb(assembly: Assembly, limb: Limb, shape: Shape | None = None) -> Assembly:
    """Append ``limb``; ``shape`` (optional) is added under ``limb.shape`` first."""
    if limb.name in assembly.index:
        raise ModelError(f"limb '{limb.name}' already exists; choose another name")
    shapes = dict(assembly.shapes)
    if shape is not None:
        shapes[limb.shape] = shape
    return Assembly.create(
        assembly.name, shapes, (*assembly.limbs, limb), assembly.meta, assembly.keyframes,
        gravity=assembly.gravity, allowed_collisions=assembly.allowed_collisions,
    )


def update_limb(assembly: Assembly, name: str, changes: LimbChanges) -> Assembly:
    """Change some fields of limb ``name`` (a new ``name`` renames it everywhere).

    Re-parenting that would close a chain is refused by the model's cycle check.
    """
    limb = assembly.limb(name)
    unknown = sorted(set(changes) - set(LIMB_FIELDS))
    if unknown:
        raise ModelError(f"limb '{name}': unknown field '{unknown[0]}'")
    new = replace(limb, **changes)
    if new.parent is None:
        new = replace(new, parent_points=None, points=None)
    limbs = []
    for lb in assembly.limbs:
        if lb.name == name:
            limbs.append(new)
        else:
            if lb.parent == name and new.name != name:
                lb = replace(lb, parent=new.name)
            if lb.mimic is not None and lb.mimic.limb == name and new.name != name:
                lb = replace(lb, mimic=replace(lb.mimic, limb=new.name))
            limbs.append(lb)
    if new.name != name and new.name in assembly.index:
        raise ModelError(f"limb '{new.name}' already exists; choose another name")
    # keyframes follow a renamed joint; with_limbs drops joints that stop moving
    renamed = {
        key: {new.name if j == name else j: v for j, v in pose.items()}
        for key, pose in assembly.keyframes.items()
    }
    pairs = [[new.name if n == name else n for n in p] for p in assembly.allowed_collisions]
    return assembly.with_limbs(limbs, renamed, allowed_collisions=pairs)


def subtree(assembly: Assembly, name: str) -> list[str]:
    """``name`` and every limb hung on it, directly or not, in file order."""
    assembly.limb(name)
    inside = {name}
    for i in assembly.order:
        lb = assembly.limbs[i]
        if lb.parent in inside:
            inside.add(lb.name)
    return [lb.name for lb in assembly.limbs if lb.name in inside]


def remove_limb(assembly: Assembly, name: str) -> Assembly:
    """Remove limb ``name`` and the limbs hung on it."""
    gone = set(subtree(assembly, name))
    rest = [lb for lb in assembly.limbs if lb.name not in gone]
    if not rest:
        raise ModelError(f"limb '{name}' holds the whole robot; an assembly needs a limb")
    return assembly.with_limbs(rest)
