"""Size and generation time of the replay page (`rubikbot view`, `rubikbot plan --html`).

For N uniformly random states (default 20), each solved by the two-phase solver in at most 20 moves
and planned by the FSM planner with pre-touch, build the scene and render the page, and print the
median and maximum generation time (scene and page, without planning) and the page size, split into
the inline three.js module and the rest (the plan's data, the viewer script and its style), and what
drawing the PR2 from its URDF adds to a page.

    python benchmarks/view_page.py [--states 20] [--planner fsm] [--json]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time

import numpy as np


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--states", type=int, default=20, help="number of random states (default 20)")
    ap.add_argument("--seed", type=int, default=0, help="first seed of Cube.random (default 0)")
    ap.add_argument("--planner", default="fsm", help="motion planner (default fsm)")
    ap.add_argument("--json", action="store_true", help="print one JSON document")
    args = ap.parse_args(argv)

    from importlib import resources

    from rubikbot.cube import Cube
    from rubikbot.motion import planners
    from rubikbot.motion.model import load_model
    from rubikbot.solver import solve
    from rubikbot.view.page import render_page
    from rubikbot.view.scene import build_scene

    model = load_model()
    model.table
    plan_fn = planners.get(args.planner)
    three = len(resources.files("rubikbot.view").joinpath("assets", "three.module.min.js").read_bytes())
    seconds, sizes, steps, turns = [], [], [], []
    for i in range(args.states):
        cube = Cube.random(seed=args.seed + i)
        moves = solve(cube, max_length=20, timeout=30).moves
        plan = plan_fn(model, cube, moves, pretouch=True)
        t0 = time.perf_counter()
        page = render_page(build_scene(plan, model.profile, cube))
        seconds.append(time.perf_counter() - t0)
        sizes.append(len(page.encode("utf-8")))
        steps.append(len(plan.actions))
        turns.append(len(plan.turns))
    # what drawing the robot adds: the PR2's tree and meshes from the profile's kinematics section
    from rubikbot.view.robot import Body, read_urdf, robot_data

    kin = model.profile.kinematics
    t0 = time.perf_counter()
    robot = robot_data([Body(read_urdf(kin.urdf), kin.fixed_joints, np.eye(3), np.zeros(3), 1.0)], {}, {})
    robot_s = time.perf_counter() - t0
    robot_bytes = len(json.dumps(robot, separators=(",", ":")))
    doc = {
        "machine": f"{platform.machine()}, Python {platform.python_version()}",
        "states": args.states, "planner": args.planner,
        "turns_median": statistics.median(turns), "steps_median": statistics.median(steps),
        "generation_s_median": round(statistics.median(seconds), 4), "generation_s_max": round(max(seconds), 4),
        "page_bytes_median": int(statistics.median(sizes)), "page_bytes_max": max(sizes),
        "three_js_bytes": three, "plan_part_bytes_median": int(statistics.median(sizes)) - three,
        "pr2_robot_bytes": robot_bytes, "pr2_robot_s": round(robot_s, 4),
    }
    if args.json:
        print(json.dumps(doc))
        return 0
    print(f"{args.states} random states, {args.planner} planner with pre-touch ({doc['machine']})")
    print(f"  face turns, median           {doc['turns_median']}")
    print(f"  plan steps, median           {doc['steps_median']}")
    print(f"  generation time, median/max  {doc['generation_s_median'] * 1000:.1f} ms / "
          f"{doc['generation_s_max'] * 1000:.1f} ms (scene + page, planning excluded)")
    print(f"  page size, median/max        {doc['page_bytes_median'] / 1e6:.3f} MB / {doc['page_bytes_max'] / 1e6:.3f} MB")
    print(f"    of which three.js          {three / 1e6:.3f} MB; the plan, viewer and style "
          f"{doc['plan_part_bytes_median'] / 1e3:.0f} kB")
    print(f"  the PR2 drawn from its URDF  +{robot_bytes / 1e6:.3f} MB (tree and 26 meshes), "
          f"{robot_s * 1000:.0f} ms to read and pack; trajectories add 8 numbers per sample")
    return 0


if __name__ == "__main__":
    sys.exit(main())
