"""Motion (book 9.1, end of 9.5): motor sizing, profiles, plans, straight lines, keyframes.

On the engine and kinematics; see docs/architecture.md.
"""
