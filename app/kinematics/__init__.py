"""Kinematics (book 9.3, 9.4): chains and D-H, Jacobians, IK, workspace, configurations.

On the engine and the views; see docs/architecture.md.
"""
