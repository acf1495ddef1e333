"""`rubikbot plan` through click's CliRunner."""

from __future__ import annotations

import json

import pytest
from click.testing import CliRunner

from rubikbot.cli import main
from rubikbot.cube import Cube
from rubikbot.motion.model import load_model
from rubikbot.motion.plan import Plan
from rubikbot.motion.profile import DEFAULT_PROFILE
from rubikbot.motion.validate import validate


def run(*args):
    return CliRunner().invoke(main, ["plan", *args])


def test_plan_with_given_turns_json_round_trips(tmp_path):
    out = tmp_path / "plan.json"
    result = run("R U", "--turns", "U' R'", "--json", "--output", str(out))
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["planner"] == "fsm" and doc["robot"] == "pr2" and doc["turns"] == ["U'", "R'"]
    assert doc["scramble"] == "R U" and doc["facelets"] == Cube.from_scramble("R U").facelets
    assert set(doc["summary"]) == {"turns", "motions", "primitive_moves", "estimated_time_s", "by_kind"}
    plan = Plan.load(out)
    assert plan.to_dict() == doc
    from rubikbot.kinematics.table import load_cached
    from rubikbot.motion.model import RobotModel

    profile = load_model().profile       # the PR2's default table is the validated one
    assert any(a.trajectory is not None for a in plan.actions)
    validate(plan, RobotModel.with_table(profile, "validated", load_cached(profile)))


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
    doc = json.loads(result.stdout)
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
    slow = json.loads(run("R U", "--turns", "U' R'", "--json").stdout)
    fast = run("R U", "--turns", "U' R'", "--json", "--robot", str(example))
    assert fast.exit_code == 0, fast.output
    doc = json.loads(fast.stdout)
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


# -- broken robot profiles: one line naming the file and the key, exit 2 ------------------------------

PR2_TEXT = DEFAULT_PROFILE.read_text(encoding="utf-8")

# (old text, new text, message): each edit of the PR2 profile and the error it must give
PROFILE_EDITS = {
    "missing key": ("  close_s: 1.1\n", "", "r.yaml: durations.close_s: expected a number of seconds > 0"),
    "wrong type": ("close_s: 1.1", "close_s: fast", "r.yaml: durations.close_s: expected a number of seconds > 0"),
    "unknown top-level key": ("\npretouch:", "\ncolour: red\npretouch:", "r.yaml: colour: unknown key"),
    "misspelt rules key": ("  reorient_angles:", "  reorient_angle:", "r.yaml: rules.reorient_angle: unknown key"),
    "unknown turner key": ("    span: C", "    span: C\n    width: 3", "r.yaml: rules.turner.width: unknown key"),
    "unknown start key": ("  right: away", "  right: away\n  both: true", "r.yaml: start.both: unknown key"),
    "unknown arm key": ('    headings: ["+x", "-x", "+y", "+z", "-z"]',
                        '    headings: ["+x", "-x", "+y", "+z", "-z"]\n    reach_mm: 900',
                        "r.yaml: arms.right.reach_mm: unknown key"),
    "unknown fsm key": ("    faces: UDL", "    faces: UDL\n    face: U", "r.yaml: fsm.right.face: unknown key"),
    "bad grasp id": ('left: "-y/r0/d2/C"', 'left: "-y/r9/d2/C"', "r.yaml: start.left: "),
    "YAML syntax": ("  turner:", "  turner: [", "r.yaml: not valid YAML at line"),
    "bad error model": ("layer_mm: 3.5", "layer_mm: -1", "r.yaml: error_model.tolerance.layer_mm: expected"),
    "misspelt pretouch key": ("  samples: 8", "  sample: 8", "r.yaml: pretouch.samples: missing"),
}


@pytest.mark.parametrize("edit", sorted(PROFILE_EDITS))
@pytest.mark.parametrize("command", [["grasps"], ["plan", "R", "--turns", "R'"]], ids=["grasps", "plan"])
def test_broken_profile_names_file_and_key(tmp_path, command, edit):
    old, new, message = PROFILE_EDITS[edit]
    assert old in PR2_TEXT, old
    path = tmp_path / "r.yaml"
    path.write_text(PR2_TEXT.replace(old, new, 1), encoding="utf-8")
    result = CliRunner().invoke(main, [*command, "--robot", str(path)])
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert "Traceback" not in result.output and len(result.output.strip().splitlines()) == 1


def test_yaml_error_says_what_is_wrong(tmp_path):
    path = tmp_path / "r.yaml"
    path.write_text(PR2_TEXT.replace("  turner:", "  turner: [", 1), encoding="utf-8")
    result = CliRunner().invoke(main, ["grasps", "--robot", str(path)])
    assert result.exit_code == 2
    assert "r.yaml: not valid YAML at line 20" in result.output
    assert "expected" in result.output.split("line 20", 1)[1]   # the parser's reason, not only a place


@pytest.mark.parametrize("command", [["grasps"], ["plan", "R", "--turns", "R'"]], ids=["grasps", "plan"])
def test_binary_or_unreadable_profile(tmp_path, command):
    path = tmp_path / "r.yaml"
    path.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe")
    result = CliRunner().invoke(main, [*command, "--robot", str(path)])
    assert result.exit_code == 2, result.output
    assert "r.yaml: cannot read the robot profile (not UTF-8 text" in result.output
    assert "Traceback" not in result.output and len(result.output.strip().splitlines()) == 1
    result = CliRunner().invoke(main, [*command, "--robot", str(tmp_path)])
    assert result.exit_code == 2 and "cannot read the robot profile" in result.output


# -- --output and --compare: nothing silently ignored, no lost or half-written work --------------------


@pytest.mark.parametrize("args, message", [
    (["--compare", "-o", "cmp.json"], "--output saves one plan"),
    (["--compare", "--planner", "joint"], "--compare plans with fsm, sequential-optimal and joint"),
    (["--compare", "--joint"], "--compare plans with fsm, sequential-optimal and joint"),
    (["-o", ""], "--output: empty file name"),
    (["-o", "no/such/dir/p.json"], "--output: no directory no/such/dir"),
    (["-o", "."], "--output: . is a directory"),
])
def test_output_and_compare_conflicts_are_refused_before_planning(tmp_path, monkeypatch, args, message):
    import rubikbot.motion.planners.fsm as fsm

    def must_not_plan(*a, **k):
        raise AssertionError("planned before the options were checked")

    monkeypatch.setattr(fsm, "plan", must_not_plan)
    monkeypatch.chdir(tmp_path)
    result = run("R", "--turns", "R'", *args)
    assert result.exit_code == 2, result.output
    assert message in result.output
    assert "Traceback" not in result.output and len(result.output.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_output_overwrites_an_existing_plan(tmp_path):
    out = tmp_path / "p.json"
    out.write_text("old")
    assert run("R", "--turns", "R'", "-o", str(out)).exit_code == 0
    assert Plan.load(out).turns == ("R'",)
    assert [p.name for p in tmp_path.iterdir()] == ["p.json"]   # no temporary file left behind


def test_one_face_turn_is_singular():
    result = run("F", "--turns", "F'")
    assert result.exit_code == 0, result.output
    assert "Task plan (1 face turn):" in result.output


@pytest.mark.parametrize("command", [["plan", "R", "--turns", "R'"], ["plan", "R", "--turns", "R'", "--joint"],
                                     ["simulate", "R", "--trials", "1"]], ids=["plan", "joint", "simulate"])
def test_profile_whose_start_cannot_hold_the_cube(tmp_path, command):
    """A start grasp the rules do not let hold the cube alone is a bad profile (exit 2), found when the
    transition table is compiled."""
    path = tmp_path / "r.yaml"
    path.write_text(PR2_TEXT.replace('left: "-y/r0/d2/C"', 'left: "-y/r0/d1/C"', 1), encoding="utf-8")
    result = CliRunner().invoke(main, [*command, "--robot", str(path)])
    assert result.exit_code == 2, result.output
    assert "r.yaml: start: the start grasps are not a valid holding state" in result.output
    assert "Traceback" not in result.output and len(result.output.strip().splitlines()) == 1


def test_planning_shows_progress(progress_calls):
    assert run("R", "--turns", "R'", "--json").exit_code == 0
    assert run("R", "--turns", "R'", "--compare", "--json").exit_code == 0
    assert [c[:2] for c in progress_calls] == [["planning fsm", None], ["planning fsm", None],
                                               ["planning sequential-optimal", None], ["planning joint", None]]


def test_long_work_off_a_terminal_says_once_a_minute_how_far_it_is(capsys, monkeypatch):
    """A study or a batch in a CI log: no bar, but a line on stderr each minute (none for short work)."""
    from rubikbot import console

    monkeypatch.setattr(console, "is_interactive", lambda: False)
    now = [100.0]
    with console.progress("study s: 1,000 trials", 1000) as step:
        step.clock = lambda: now[0]
        step.start = step.last = now[0]
        for k in range(1000):
            now[0] += 0.25            # 250 s in all: a line at 60, 120, 180 and 240 s
            step()
    with console.progress("quick", 10) as quick:
        for _ in range(10):
            quick()
    lines = capsys.readouterr().err.splitlines()
    assert lines == [f"study s: 1,000 trials: {n}/1,000 ({n // 10} %), {m}:00 so far"
                     for n, m in ((240, 1), (480, 2), (720, 3), (960, 4))]


def test_an_indeterminate_bar_shows_no_none_count(monkeypatch):
    """progress(..., total=None) on a terminal: no '0/None' where the count would be."""
    import io
    import time

    from rich.console import Console

    import rubikbot.console as console

    screen = io.StringIO()
    monkeypatch.setattr(console, "stderr_console",
                        lambda: Console(file=screen, force_terminal=True, width=100))
    with console.progress("planning joint", None, enabled=True):
        time.sleep(0.3)
    assert "planning joint" in screen.getvalue() and "None" not in screen.getvalue()
