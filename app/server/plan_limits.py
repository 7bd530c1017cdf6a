"""The speed and acceleration limits a motion is planned with, from the page.

A joint with a ``drive`` keeps its drive's limits; a joint without one takes the limits
the page's Motion panel gives for it (``{"joint": {"speed", "acceleration"}}``, rad/s
and rad/s² for a revolute joint, m/s and m/s² for a prismatic one), jerk
:func:`~app.engine.drive.default_jerk`. A joint with neither is refused in the page's
words (the CLI's flags are its own: app.cli.motion).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from pydantic import Field

from app.engine.drive import default_jerk
from app.engine.errors import ModelError
from app.engine.model import Assembly
from app.engine.transforms import Array
from app.server.schemas import Strict


class AxisLimit(Strict):
    """One joint's limits for planning (SI: rad/s, rad/s²; m/s, m/s²)."""

    speed: float = Field(gt=0, le=1e6, allow_inf_nan=False)
    acceleration: float = Field(gt=0, le=1e9, allow_inf_nan=False)


def plan_limits(assembly: Assembly, given: Mapping[str, AxisLimit] | None) -> Array:
    """(J, 3) speed, acceleration and jerk of every joint (``assembly.joint_names``
    order): its drive's, else ``given``'s; ModelError naming the joints with neither,
    or a given joint that is not a movable joint of the robot."""
    given = given or {}
    joints = set(assembly.joint_names)
    unknown = sorted(set(given) - joints)
    if unknown:
        raise ModelError(f"limits were given for {', '.join(repr(n) for n in unknown)}, "
                         "which is not a moving joint of this robot")
    out = np.empty((len(assembly.joint_names), 3))
    missing = []
    for k, name in enumerate(assembly.joint_names):
        drive = assembly.limb(name).drive
        if drive is not None:
            out[k] = drive.speed_limit, drive.acceleration_limit, drive.jerk_limit
        elif name in given:
            v, a = given[name].speed, given[name].acceleration
            out[k] = v, a, float(default_jerk(v, a))
        else:
            missing.append(name)
    if missing:
        which = ", ".join(f"'{n}'" for n in missing)
        raise ModelError(
            f"joint{'s' if len(missing) > 1 else ''} {which} "
            f"{'have' if len(missing) > 1 else 'has'} no motor: give "
            f"{'their' if len(missing) > 1 else 'its'} speed and acceleration in the "
            "Motion panel's joint limits (or a drive in the Motor panel)")
    return out
