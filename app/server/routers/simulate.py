"""The physics preview of the edited robot: ``POST /api/simulate`` (docs/simulation.md).

The robot as it is now (one consistent snapshot of the session) runs in MuJoCo
(app.formats.simulation), its servos holding the pose or tracking ``plan``; the
answer is the log the CLI writes (``robot-builder simulate``) with the revision it
was run on. The session is never changed. At most MAX_SECONDS simulated seconds
a request (the run blocks a worker thread; the bench gives the speed per robot).
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from pydantic import BaseModel, ConfigDict, Field

from app.formats.simulation import hold_targets, plan_targets, simulate
from app.server.deps import SessionDep

router = APIRouter(prefix="/api", tags=["simulate"])
#: Most simulated seconds one request may ask for.
MAX_SECONDS = 30.0


class SimulateBody(BaseModel):
    """What to simulate: ``seconds`` of it, the held pose or a ``plan`` (a
    ``robot-builder.motion`` JSON object), an optional ``payload`` in kg."""

    model_config = ConfigDict(extra="forbid")

    seconds: float = Field(gt=0, le=MAX_SECONDS, allow_inf_nan=False,
                           description="simulated time, s")
    plan: dict[str, Any] | None = Field(None, description="a motion (robot-builder.motion "
                                        "JSON) to track; none: hold the pose")
    payload: float | None = Field(None, gt=0, le=1000, allow_inf_nan=False,
                                  description="a point mass at the deepest limb, kg")


class SimulateAnswer(BaseModel):
    """The log (docs/simulation.md) and the session's revision it was run on."""

    revision: int
    time: list[float]
    q: dict[str, list[float]]
    torque: dict[str, list[float]]
    saturated: dict[str, bool]
    max_error: dict[str, float]


@router.post("/simulate", response_model=SimulateAnswer,
             summary="Simulate the robot in MuJoCo (the robot is not changed)")
def simulate_robot(session: SessionDep, body: SimulateBody) -> SimulateAnswer:
    """Refused with one sentence (400): a plan that is not a motion or names a joint
    the robot does not have, a robot without a joint to drive."""
    change = session.current()
    assembly = change.assembly
    targets = hold_targets(assembly) if body.plan is None else plan_targets(assembly, body.plan)
    log = simulate(assembly, targets, body.seconds, payload=body.payload or 0.0)
    return SimulateAnswer(revision=change.revision, **log.to_dict())
