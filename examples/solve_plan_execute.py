"""The whole pipeline from Python: cube -> task plan -> motion plan -> validated -> executed.

    python examples/solve_plan_execute.py "R U R' U' F2"
"""

from __future__ import annotations

import sys

from rubikbot import backends
from rubikbot.cube import Cube
from rubikbot.motion import planners
from rubikbot.motion.model import load_model
from rubikbot.motion.validate import validate
from rubikbot.solver import solve


def main(scramble: str) -> None:
    cube = Cube.from_scramble(scramble)
    solution = solve(cube)                       # task plan: face turns, verified by replay
    print(f"task plan ({len(solution)} turns): {solution}")

    model = load_model()                         # the PR2 profile and its compiled table
    plan = planners.get("fsm")(model, cube, solution.moves, scramble=scramble)
    validate(plan, model, cube)                  # every step in the table, cube always held, solved
    print(f"FSM plan: {plan.summary.motions} motions, {plan.summary.primitive_moves} primitive moves, "
          f"{plan.summary.estimated_time_s / 60:.1f} min estimated")

    with backends.get("dryrun")(model, errors=True) as backend:
        report = backend.run(plan, cube=cube, seed=1)
    outcome = "solved" if report.success else f"failed: {report.failure_cause}"
    print(f"dry run with the error model and pre-touch: {outcome} after "
          f"{report.turns_completed}/{report.turns_planned} turns, {report.total_time_s:.0f} s")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "R U R' U' F2")
