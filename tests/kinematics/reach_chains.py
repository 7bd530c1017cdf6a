"""Chains for the reach-map tests, written once as elementary transforms and
built both as the project's chains and as the Robotics Toolbox's robots (the
independent reference)."""

from __future__ import annotations

import numpy as np

from app.kinematics.chain import FORMAT, Chain, chain_from_dict

#: A 3-axis spatial arm: a turn about z, a shoulder and an elbow about y.
ARM3 = [{"rz": "q1"}, {"tz": 0.3}, {"ry": "q2"}, {"tx": 0.4}, {"ry": "q3"}, {"tx": 0.3}]
ARM3_LIMITS = {"q1": [-2.5, 2.5], "q2": [-1.2, 1.6], "q3": [-2.4, 2.4]}
#: A 6-axis arm with a spherical wrist.
ARM6 = [
    {"rz": "q1"}, {"tz": 0.3}, {"ry": "q2"}, {"tx": 0.35}, {"ry": "q3"}, {"tx": 0.3},
    {"rx": "q4"}, {"ry": "q5"}, {"rx": "q6"}, {"tx": 0.08},
]
ARM6_LIMITS = {"q1": [-2.8, 2.8], "q2": [-1.5, 1.5], "q3": [-2.5, 2.5], "q4": [-3, 3],
               "q5": [-2, 2], "q6": [-3, 3]}


def chain(steps: list[dict], limits: dict | None = None) -> Chain:
    data = {"format": FORMAT, "convention": "ets", "transforms": steps}
    if limits:
        data["limits"] = limits
    return chain_from_dict(data)


def toolbox_robot(steps: list[dict], limits: dict | None = None):
    """The same chain as a roboticstoolbox Robot (joint limits as given, else +-pi)."""
    import roboticstoolbox as rtb

    ets = None
    names = []
    for step in steps:
        (kind, value), = step.items()
        make = {"r": {"x": rtb.ET.Rx, "y": rtb.ET.Ry, "z": rtb.ET.Rz},
                "t": {"x": rtb.ET.tx, "y": rtb.ET.ty, "z": rtb.ET.tz}}[kind[0]][kind[1]]
        if isinstance(value, str):
            names.append(value)
            lim = (limits or {}).get(value, [-np.pi, np.pi])
            et = make(qlim=np.array(lim, dtype=float))
        else:
            et = make(float(value))
        ets = et if ets is None else ets * et
    return rtb.Robot(ets)
