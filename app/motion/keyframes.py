"""Keyframes (named poses saved in the assembly) as edits: save, update, rename, delete.

Pure functions ``(Assembly, ...) -> Assembly`` like :mod:`app.engine.edits`; each
returns a new, validated assembly or raises ModelError with one sentence.
A saved keyframe holds every movable joint's present value (radians or metres).
"""

from __future__ import annotations

from app.engine.errors import ModelError
from app.engine.model import Assembly


def current_pose(assembly: Assembly) -> dict[str, float]:
    """Every movable joint's present value, by limb name."""
    return dict(zip(assembly.joint_names, assembly.joint_values().tolist(), strict=True))


def _check_name(name: str) -> str:
    name = name.strip()
    if not name:
        raise ModelError("a keyframe needs a non-empty name")
    return name


def save_keyframe(assembly: Assembly, name: str) -> Assembly:
    """A new keyframe ``name`` holding the present pose (an existing name is refused)."""
    name = _check_name(name)
    if not assembly.joint_names:
        raise ModelError("the robot has no movable joints, so there is no pose to save")
    if name in assembly.keyframes:
        raise ModelError(f"keyframe '{name}' already exists; update, rename or delete it")
    return assembly.with_keyframes({**assembly.keyframes, name: current_pose(assembly)})


def update_keyframe(assembly: Assembly, name: str) -> Assembly:
    """Keyframe ``name`` (which must exist) set to the present pose."""
    assembly.keyframe(name)
    return assembly.with_keyframes({**assembly.keyframes, name: current_pose(assembly)})


def rename_keyframe(assembly: Assembly, name: str, new: str) -> Assembly:
    """Keyframe ``name`` renamed ``new``, keeping its place in the list."""
    assembly.keyframe(name)
    new = _check_name(new)
    if new != name and new in assembly.keyframes:
        raise ModelError(f"keyframe '{new}' already exists; choose another name")
    return assembly.with_keyframes(
        {new if k == name else k: v for k, v in assembly.keyframes.items()}
    )


def delete_keyframe(assembly: Assembly, name: str) -> Assembly:
    assembly.keyframe(name)
    return assembly.with_keyframes({k: v for k, v in assembly.keyframes.items() if k != name})


def go_to_keyframe(assembly: Assembly, name: str) -> Assembly:
    """The robot posed at keyframe ``name`` (joints it leaves out keep their values)."""
    return assembly.with_joint_vector(assembly.keyframe(name))
