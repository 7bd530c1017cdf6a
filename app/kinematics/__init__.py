"""Kinematics (book 9.3, 9.4): chains and D-H, Jacobians, IK, workspace, configurations.

On the engine and the views; see docs/architecture.md. Public names imported
when first used (app.engine.lazy), so that naming one does not load numba.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from app.engine.lazy import exports

if TYPE_CHECKING:
    from app.kinematics.chain import Chain, chain_from_dict, chain_to_assembly, load_chain
    from app.kinematics.configurations import configuration_labels
    from app.kinematics.ik import (
        Aim,
        IKResult,
        all_solutions,
        keep_joint,
        solve_ik,
        solve_ik_batch,
        stay_near,
    )
    from app.kinematics.jacobian import Kinematics, Tool, kinematics, parse_tool
    from app.kinematics.workspace import Workspace, workspace_points

__all__ = [
    "Aim",
    "Chain",
    "IKResult",
    "Kinematics",
    "Tool",
    "Workspace",
    "all_solutions",
    "chain_from_dict",
    "chain_to_assembly",
    "configuration_labels",
    "keep_joint",
    "kinematics",
    "load_chain",
    "parse_tool",
    "solve_ik",
    "solve_ik_batch",
    "stay_near",
    "workspace_points",
]
__getattr__, __dir__ = exports(__name__, {
    "app.kinematics.chain": ["Chain", "chain_from_dict", "chain_to_assembly", "load_chain"],
    "app.kinematics.configurations": ["configuration_labels"],
    "app.kinematics.ik": [
        "Aim",
        "IKResult",
        "all_solutions",
        "keep_joint",
        "solve_ik",
        "solve_ik_batch",
        "stay_near",
    ],
    "app.kinematics.jacobian": ["Kinematics", "Tool", "kinematics", "parse_tool"],
    "app.kinematics.workspace": ["Workspace", "workspace_points"],
})
