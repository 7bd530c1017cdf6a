"""Motion (book 9.1, end of 9.5): motor sizing, profiles, plans, straight lines, keyframes.

On the engine and kinematics; see docs/architecture.md. Public names imported
when first used (app.engine.lazy).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from app.engine.lazy import exports

if TYPE_CHECKING:
    from app.motion.cartesian import LinearOptions, plan_linear_move
    from app.motion.coordinated import plan_joint_move, plan_motion, plan_move
    from app.motion.keyframes import go_to_keyframe, save_keyframe
    from app.motion.plan import Plan, Segment
    from app.motion.sizing import drive_analysis, drive_table, motor_curves
    from app.motion.trajectory import Profile, rest_to_rest

__all__ = [
    "LinearOptions",
    "Plan",
    "Profile",
    "Segment",
    "drive_analysis",
    "drive_table",
    "go_to_keyframe",
    "motor_curves",
    "plan_joint_move",
    "plan_linear_move",
    "plan_motion",
    "plan_move",
    "rest_to_rest",
    "save_keyframe",
]
__getattr__, __dir__ = exports(__name__, {
    "app.motion.cartesian": ["LinearOptions", "plan_linear_move"],
    "app.motion.coordinated": ["plan_joint_move", "plan_motion", "plan_move"],
    "app.motion.keyframes": ["go_to_keyframe", "save_keyframe"],
    "app.motion.plan": ["Plan", "Segment"],
    "app.motion.sizing": ["drive_analysis", "drive_table", "motor_curves"],
    "app.motion.trajectory": ["Profile", "rest_to_rest"],
})
