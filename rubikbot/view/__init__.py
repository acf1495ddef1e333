"""A plan replay as one self-contained web page (`rubikbot view`, `rubikbot plan --html`).

`scene.build_scene` replays a plan in Python (cubie poses after every turn or reorientation, gripper
poses at every step); `page.render_page` writes them into an HTML page with the viewer script and
three.js inline. See `docs/view.md`.
"""

from __future__ import annotations

from pathlib import Path

from rubikbot.cube import Cube, invert_moves
from rubikbot.motion.plan import Plan
from rubikbot.motion.profile import Profile


def start_cube(plan: Plan) -> Cube:
    """The cube a plan starts from: its facelets, else its scramble, else the cube its turns solve."""
    if plan.facelets:
        return Cube.from_facelets(plan.facelets)
    if plan.scramble:
        return Cube.from_scramble(plan.scramble)
    return Cube.from_scramble(invert_moves(plan.turns))


def plan_page(plan: Plan, profile: Profile, start: Cube | None = None) -> str:
    """The replay page of a plan (validate it first: the replay assumes every step is possible)."""
    from rubikbot.view.page import render_page
    from rubikbot.view.robot import plan_robot
    from rubikbot.view.scene import build_scene

    scene = build_scene(plan, profile, start_cube(plan) if start is None else start)
    return render_page(scene, plan_robot(plan, profile, [s.start_s for s in scene.steps]))


def write_plan_page(plan: Plan, profile: Profile, path: str | Path, start: Cube | None = None) -> Path:
    """Write the replay page atomically (a failure or Ctrl-C leaves no half-written file)."""
    from rubikbot.files import write_atomic

    return write_atomic(path, plan_page(plan, profile, start))
