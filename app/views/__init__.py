"""Pictures of a posed robot: projections (front, side, top, perspective) and headless renders.

On the engine only; see docs/architecture.md.
"""
