"""`rubikbot plan` through click's CliRunner."""

from __future__ import annotations

import json

from click.testing import CliRunner

from rubikbot.cli import main
from rubikbot.cube import Cube
from rubikbot.motion.model import load_model
from rubikbot.motion.plan import Plan
from rubikbot.motion.validate import validate


def run(*args):
    return CliRunner().invoke(main, ["plan", *args])


def test_plan_with_given_turns_json_round_trips(tmp_path):
    out = tmp_path / "plan.json"
    result = run("R U", "--turns", "U' R'", "--json", "--output", str(out))
    assert result.exit_code == 0, result.output
    doc = json.loads(result.output)
    assert doc["planner"] == "fsm" and doc["robot"] == "pr2" and doc["turns"] == ["U'", "R'"]
    assert doc["scramble"] == "R U" and doc["facelets"] == Cube.from_scramble("R U").facelets
    assert set(doc["summary"]) == {"turns", "motions", "primitive_moves", "estimated_time_s", "by_kind"}
    plan = Plan.load(out)
    assert plan.to_dict() == doc
    validate(plan, load_model())


def test_plan_table_output_and_yaml(tmp_path):
    out = tmp_path / "plan.yaml"
    result = run("F", "--turns", "F'", "--no-pretouch", "-o", str(out))
    assert result.exit_code == 0, result.output
    assert "Task plan" in result.output and "turn F' (-90°)" in result.output
    assert "pretouch" not in result.output
    assert Plan.load(out).turns == ("F'",)


def test_plan_calls_the_solver(solver_tables):
    result = run("R U R' U'", "--json")
    assert result.exit_code == 0, result.output
    doc = json.loads(result.output)
    assert Cube.from_scramble("R U R' U'").apply(doc["turns"]).is_solved()
    assert doc["summary"]["turns"] == len(doc["turns"]) <= 20


def test_plan_bad_input_is_one_line_exit_2(tmp_path):
    cases = [("R Q",), ("R", "--turns", "U"), ("R", "--turns", "X"), ("R", "--planner", "nope"),
             ("R", "--robot", str(tmp_path / "missing.yaml")), ("UUUU",)]
    for args in cases:
        result = run(*args, "--turns", "R'") if "--turns" not in args else run(*args)
        assert result.exit_code == 2, (args, result.output)
        assert "Traceback" not in result.output
        assert len(result.output.strip().splitlines()) == 1, result.output


def test_plan_with_example_profile(tmp_path):
    from pathlib import Path

    example = Path(__file__).resolve().parent.parent / "examples" / "fast_arms.yaml"
    slow = json.loads(run("R U", "--turns", "U' R'", "--json").output)
    fast = run("R U", "--turns", "U' R'", "--json", "--robot", str(example))
    assert fast.exit_code == 0, fast.output
    doc = json.loads(fast.output)
    assert doc["robot"] != "pr2"
    assert doc["summary"]["estimated_time_s"] < slow["summary"]["estimated_time_s"]


def test_example_profile_runs_every_face_turn():
    from pathlib import Path

    from rubikbot.cube import ALL_MOVES, invert_moves
    from rubikbot.motion import planners

    model = load_model(Path(__file__).resolve().parent.parent / "examples" / "fast_arms.yaml")
    moves = list(ALL_MOVES) + list(reversed(ALL_MOVES))
    cube = Cube.solved().apply(invert_moves(moves))
    plan = planners.get("fsm")(model, cube, moves)
    validate(plan, model)
    assert model.table.n_configs > load_model().table.n_configs  # more reach, more states
