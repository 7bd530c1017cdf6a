"""Mass and inverse dynamics (docs/dynamics.md): a part's mass properties, the
rigid-body tree of a robot, the joint torques, mass matrix and gravity torques of
app.dynamics.reference (numpy, the reference) and app.dynamics.compiled (numba,
batched and parallel). Imports engine and views only; see docs/architecture.md.
"""
