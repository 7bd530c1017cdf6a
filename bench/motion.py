"""Planning speed of coordinated moves, side by side in one run.

    .venv/bin/python bench/motion.py

For the library's Puma and SCARA (drives and keyframes in the files), prints
the time to plan each kind of move (joint space or a straight line,
trapezoid or S-curve) between their two keyframes, the planned duration, the
number of samples at dt = 10 ms and of straight-line path steps, and each
time as a ratio to the joint-space trapezoid. Best of five runs.
"""

from __future__ import annotations

import time

from app.engine.files import ROBOTS_DIR
from app.formats import load_assembly
from app.kinematics.jacobian import kinematics
from app.motion.cartesian import solve_path
from app.motion.coordinated import plan_move

ROBOTS = (("puma.json", "home", "work"), ("scara.json", "pick", "place"))
KINDS = ((False, "trapezoid"), (False, "scurve"), (True, "trapezoid"), (True, "scurve"))


def best_of(n: int, *args, **kwargs) -> float:
    """Least wall time of n calls of plan_move(*args, **kwargs), seconds."""
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        plan_move(*args, **kwargs)
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    head = f"{'robot':8} {'move':16} {'plan ms':>9} {'x joint':>8} {'motion s':>9} "
    print(head + f"{'samples':>8} {'path steps':>11}")
    for file, a, b in ROBOTS:
        robot = load_assembly(ROBOTS_DIR / file)
        base = None
        for linear, profile in KINDS:
            seconds = best_of(5, robot, a, b, linear=linear, profile=profile)
            plan = plan_move(robot, a, b, linear=linear, profile=profile)
            base = base or seconds
            steps = ""
            if linear:
                q0, q1 = robot.keyframe(a), robot.keyframe(b)
                track = len(q0) >= 6
                steps = len(solve_path(kinematics(robot), q0, q1, orientation=track)[0]) - 1
            kind = f"{'linear' if linear else 'joint'} {profile}"
            print(f"{file.split('.')[0]:8} {kind:16} {1000 * seconds:9.2f} {seconds / base:8.1f} "
                  f"{plan.duration:9.3f} {len(plan.times):8d} {steps!s:>11}")


if __name__ == "__main__":
    main()
