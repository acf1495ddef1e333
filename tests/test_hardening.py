"""Hostile and careless input: every number of a profile or plan finite and bounded, YAML alias bombs
refused at once, outputs that never replace a device, a FIFO or a link, finite float options,
one-line usage errors, strict plan files, and cube input from files, pipes and other commands."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from rubikbot.cli import main
from rubikbot.motion.profile import DEFAULT_PROFILE, ProfileError, load_profile

PR2_TEXT = DEFAULT_PROFILE.read_text(encoding="utf-8")
BOMB = ("a: &a [x, x, x, x, x, x, x, x, x, x]\nb: &b [*a, *a, *a, *a, *a, *a, *a, *a, *a, *a]\n"
        "c: &c [*b, *b, *b, *b, *b, *b, *b, *b, *b, *b]\nd: &d [*c, *c, *c, *c, *c, *c, *c, *c, *c, *c]\n"
        "e: &e [*d, *d, *d, *d, *d, *d, *d, *d, *d, *d]\nf: &f [*e, *e, *e, *e, *e, *e, *e, *e, *e, *e]\n"
        "g: &g [*f, *f, *f, *f, *f, *f, *f, *f, *f, *f]\nh: &h [*g, *g, *g, *g, *g, *g, *g, *g, *g, *g]\n"
        "i: &i [*h, *h, *h, *h, *h, *h, *h, *h, *h, *h]\n")


def one_line_error(result, code: int = 2) -> str:
    assert result.exit_code == code, result.output
    assert "Traceback" not in result.output
    lines = result.output.strip().splitlines()
    assert len(lines) == 1, result.output
    return lines[0]


def profile_with(tmp_path, old: str, new: str) -> Path:
    assert old in PR2_TEXT, old
    path = tmp_path / "r.yaml"
    path.write_text(PR2_TEXT.replace(old, new, 1), encoding="utf-8")
    return path


# -- profile numbers ---------------------------------------------------------------------------------

@pytest.mark.parametrize("old, new, message", ids=lambda v: v[:24] if isinstance(v, str) else None, argvalues=[
    ("transit_s: 2.3", "transit_s: .nan", "durations.transit_s: expected a finite number of seconds > 0 and <= 600, got nan"),
    ("transit_s: 2.3", "transit_s: .inf", "durations.transit_s: expected a finite number"),
    ("transit_s: 2.3", "transit_s: 1e308", "got the string '1e308' (YAML reads exponent notation as a number only "
                                            "with a dot and a signed exponent"),
    ("transit_s: 2.3", "transit_s: 1.0e+308", "durations.transit_s: expected a number of seconds > 0 and <= 600, got 1e+308"),
    ("samples: 8", "samples: 1000000000", "pretouch.samples: expected an integer >= 1 and <= 1000, got 1000000000"),
    ("cubie_mm: 19.0", "cubie_mm: .nan", "error_model.cubie_mm: expected a finite number"),
    ("noise_mm: 1.0", "noise_mm: 1.0e+300", "error_model.sensor.noise_mm: expected a number >= 0 and <= 1000"),
    ("capture_mm: 15.0", "capture_mm: .inf", "pretouch.capture_mm: expected a finite number"),
    ("min_returns: 6", "min_returns: " + "9" * 30, "pretouch.min_returns: expected an integer >= 1 and <= "
                                                    "64000, got an integer of about 30 digits"),
    ("min_returns: 6", "min_returns: " + "9" * 5000, "not usable YAML: Exceeds the limit (4300 digits)"),
    ("range_mm: [2.0, 60.0]", "range_mm: [2.0, .inf]", "error_model.sensor.range_mm: expected a non-negative number"),
])
def test_profile_numbers_are_finite_and_bounded(tmp_path, old, new, message):
    path = profile_with(tmp_path, old, new)
    started = time.perf_counter()
    line = one_line_error(CliRunner().invoke(main, ["simulate", "R", "--trials", "1", "--robot", str(path)]))
    assert message in line
    assert time.perf_counter() - started < 10


@pytest.mark.parametrize("where", ["durations", "plan"])
def test_yaml_alias_bomb_is_refused_at_once(tmp_path, where):
    started = time.perf_counter()
    if where == "durations":
        path = profile_with(tmp_path, "transit_s: 2.3", "transit_s: *i")
        path.write_text(BOMB.replace("a:", "x-a:") + path.read_text())  # anchors first, keys refused later
        result = CliRunner().invoke(main, ["plan", "R", "--turns", "R'", "--robot", str(path)])
    else:
        path = tmp_path / "p.yaml"
        path.write_text(BOMB + "planner: *i\nrobot: pr2\nturns: []\nactions: *i\n")
        result = CliRunner().invoke(main, ["simulate", "--plan", str(path)])
    line = one_line_error(result)
    assert "aliases expand to more than 1,000,000 values" in line and len(line) < 300
    assert time.perf_counter() - started < 5


def test_recursive_alias_and_deep_nesting_are_refused(tmp_path):
    path = tmp_path / "p.yaml"
    for text, message in (("planner: &x [*x]\n", "an alias refers to a value that contains it"),
                          ("planner: " + "[" * 3000 + "]" * 3000 + "\n", "nested deeper than 64 levels"),
                          ("planner: 2001-13-45\n", "not usable YAML: month must be in 1..12")):
        path.write_text(text)
        assert message in one_line_error(CliRunner().invoke(main, ["simulate", "--plan", str(path)]))
    path = tmp_path / "p.json"
    path.write_text('{"planner": ' + "[" * 100000 + "]" * 100000 + "}")
    assert "nested deeper than" in one_line_error(CliRunner().invoke(main, ["simulate", "--plan", str(path)]))


def test_profile_read_is_capped(tmp_path):
    with pytest.raises(ProfileError, match="it is a device, not a file"):
        load_profile("/dev/zero")
    big = tmp_path / "big.yaml"
    big.write_bytes(b"#" * (17 * 1024 * 1024))
    with pytest.raises(ProfileError, match="larger than 16 MB"):
        load_profile(big)
    fifo = tmp_path / "fifo.yaml"
    os.mkfifo(fifo)
    with pytest.raises(ProfileError, match="expected a mapping"):  # no writer: empty, no wait
        load_profile(fifo)


# -- outputs -----------------------------------------------------------------------------------------

def _special_targets(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    real = tmp_path / "real.json"
    real.write_text("keep me")
    link = tmp_path / "link.json"
    link.symlink_to(real)
    dangling = tmp_path / "dangling.json"
    dangling.symlink_to(tmp_path / "nowhere.json")
    return {"FIFO": fifo, "symbolic link": link, "dangling link": dangling, "device": Path("/dev/null")}


@pytest.mark.parametrize("option", [["plan", "R", "--turns", "R'", "-o"],
                                    ["simulate", "R", "--trials", "1", "--plot"]], ids=["plan -o", "--plot"])
def test_outputs_never_replace_devices_fifos_or_links(tmp_path, option):
    for name, target in _special_targets(tmp_path).items():
        line = one_line_error(CliRunner().invoke(main, [*option, str(target)]))
        kind = "a symbolic link" if "link" in name else ("a device" if name == "device" else "a FIFO")
        assert f"{target} is {kind}" in line, (name, line)
    assert Path("/dev/null").is_char_device()
    assert (tmp_path / "real.json").read_text() == "keep me"
    assert (tmp_path / "link.json").is_symlink() and (tmp_path / "fifo").is_fifo()


def test_every_writer_goes_through_the_guard(tmp_path):
    """The library's writers refuse too, at the moment they write (after the CLI's early check)."""
    from rubikbot.files import OutputPathError, atomic_path, write_atomic
    from rubikbot.sensing.vision import save_png
    import numpy as np

    targets = _special_targets(tmp_path)
    for target in targets.values():
        with pytest.raises(OutputPathError):
            write_atomic(target, "x")
        with pytest.raises(OutputPathError):
            save_png(target, np.zeros((2, 2, 3), np.uint8))
        with pytest.raises(OutputPathError):
            with atomic_path(target):
                pass
    late = tmp_path / "late.png"
    with pytest.raises(OutputPathError, match="is a FIFO"):  # the node appeared while writing
        with atomic_path(late) as tmp:
            tmp.write_text("data")
            os.mkfifo(late)
    assert sorted(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []
    new = tmp_path / "new.txt"
    write_atomic(new, "fine")
    write_atomic(new, b"again")
    assert new.read_bytes() == b"again"


# -- plan files --------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def plan_doc():
    from rubikbot.motion import planners
    from rubikbot.motion.model import load_model
    from rubikbot.cube import Cube

    cube = Cube.from_scramble("R")
    return planners.get("fsm")(load_model(), cube, ("R'",), scramble="R").to_dict()


@pytest.mark.parametrize("edit, message", [
    (lambda d: d.update(colour="red"), "unknown key 'colour' (known: planner, robot"),
    (lambda d: d["summary"].update(speed=3), "unknown summary key 'speed'"),
    (lambda d: d.update(scramble="U"), "the scramble and the facelets describe different cubes"),
    (lambda d: d.update(planner="my-planner"), "'planner' must name the planner that made the plan, one of fsm"),
    (lambda d: d["actions"][0].update(duration_s=float("nan")), "action 0: duration_s: expected a finite number"),
    (lambda d: d["actions"][0].update(duration_s=1e9), "action 0: duration_s: expected a number of seconds >= 0 "
                                                       "and <= 600"),
])
def test_plan_files_are_as_strict_as_profiles(tmp_path, plan_doc, edit, message):
    import copy
    import json

    doc = copy.deepcopy(plan_doc)
    edit(doc)
    path = tmp_path / "p.json"
    path.write_text(json.dumps(doc))
    line = one_line_error(CliRunner().invoke(main, ["simulate", "--plan", str(path), "--trials", "1"]))
    assert f"{path}: " in line and message in line


def test_plan_json_output_still_loads(tmp_path, plan_doc):
    import json

    path = tmp_path / "p.json"
    path.write_text(json.dumps({**plan_doc, "planner_stats": {"candidates": 3}}))
    result = CliRunner().invoke(main, ["simulate", "--plan", str(path), "--trials", "1"])
    assert result.exit_code == 0, result.output


# -- options -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("args", [
    ["solve", "R", "--timeout", "nan"], ["solve", "R", "-t", "inf"], ["solve", "R", "--improve", "nan"],
    ["plan", "R", "--timeout", "nan"], ["plan", "R", "--joint", "--time-budget", "inf"],
    ["plan", "R", "--joint", "--time-budget", "nan"], ["plan", "R", "--time-budget", "-inf"],
])
def test_float_options_refuse_nan_and_inf(args):
    started = time.perf_counter()
    line = one_line_error(CliRunner().invoke(main, args))
    assert "is not a finite number" in line and f"see 'main {args[0]} --help'" in line
    assert time.perf_counter() - started < 2


def test_every_float_option_is_finite():
    """No float option anywhere keeps click's FloatRange or float, which let nan through."""
    import click

    from rubikbot.cli import COMMANDS
    from rubikbot.params import FiniteFloat

    def options(command):
        if isinstance(command, click.Group):
            for sub in command.commands.values():
                yield from options(sub)
        yield from ((command.name, p) for p in command.params)

    for name in COMMANDS:
        for command, param in options(main.get_command(None, name)):
            if isinstance(param.type, (click.types.FloatParamType, click.FloatRange)):
                assert isinstance(param.type, FiniteFloat), (command, param.name)


@pytest.mark.parametrize("args, message", [
    (["solve", "--bogus"], "Error: No such option '--bogus' (see 'main solve --help')"),
    (["solve", "R", "--max-length", "x"], "Error: Invalid value for '--max-length' / '-n': 'x' is not a valid "
                                          "integer"),
    (["plan"], "Error: Missing argument 'CUBE' (see 'main plan --help')"),
    (["simulate", "R", "--planner", "nope"], "'nope' is not one of 'fsm', 'joint', 'sequential-optimal'"),
    (["simulate", "R", "--backend", "nope"], "'nope' is not one of 'dryrun', 'pybullet'"),
    (["tables", "nope"], "Error: No such command 'nope' (see 'main tables --help')"),
    (["nope"], "Error: No such command 'nope' (see 'main --help')"),
    (["--nope"], "Error: No such option '--nope'"),
])
def test_usage_errors_are_one_line(args, message):
    assert message in one_line_error(CliRunner().invoke(main, args))


def test_help_lists_planners_and_backends():
    plan_help = CliRunner().invoke(main, ["plan", "--help"]).output
    assert "--planner [fsm|joint|sequential-optimal]" in plan_help
    simulate_help = CliRunner().invoke(main, ["simulate", "--help"]).output
    assert "[dryrun|pybullet]" in simulate_help and "[fsm|joint|sequential-optimal]" in simulate_help
    bare = CliRunner().invoke(main, [])
    assert "Commands:" in bare.output  # `rubikbot` alone still shows its help


def test_help_imports_no_planner_or_backend():
    import subprocess
    import sys

    code = ("import sys; from rubikbot.cli import main; sys.argv = ['rubikbot', 'simulate', '--help']\n"
            "try:\n    main()\nexcept SystemExit:\n    pass\n"
            "heavy = [m for m in sys.modules if m.startswith(('rubikbot.motion.planners.', 'rubikbot.backends.',"
            " 'numpy', 'pybullet', 'matplotlib'))]\nprint('HEAVY', heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60).stdout
    assert "HEAVY []" in out, out


def test_a_broken_command_module_says_what_is_missing(monkeypatch):
    import importlib

    real = importlib.import_module

    def broken(name, *args):
        if name == "rubikbot.commands.inspect":
            raise ModuleNotFoundError("No module named 'rubikbot.sensing.vision'", name="rubikbot.sensing.vision")
        return real(name, *args)

    monkeypatch.setattr(importlib, "import_module", broken)
    line = one_line_error(CliRunner().invoke(main, ["inspect", "a.png"]), code=1)
    assert "the inspect command cannot start: module 'rubikbot.sensing.vision' is missing" in line
    assert "No such command" not in line


# -- cube input --------------------------------------------------------------------------------------

ROWS_OF_THREE = " ".join(face * 3 for face in "URFDLB" for _ in range(3))


def test_solve_file_with_a_byte_order_mark(tmp_path, solver_tables):
    path = tmp_path / "cubes.txt"
    path.write_bytes("\ufeffR U\n".encode("utf-8"))
    result = CliRunner().invoke(main, ["solve", "-f", str(path)])
    assert result.exit_code == 0 and result.output.strip() == "U' R'", result.output


def test_binary_stdin_is_not_utf8():
    result = CliRunner().invoke(main, ["solve", "-"], input=b"\xff\xfe\x00R\n")
    assert "cannot read stdin: line 1 is not UTF-8 text (invalid byte 0xff)" in one_line_error(result)


def test_endless_line_is_refused():
    import subprocess
    import sys

    started = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "rubikbot.cli", "solve", "-f", "/dev/zero"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and proc.stderr.strip() == \
        "Error: cannot read /dev/zero: line 1 is longer than 4096 characters"
    assert time.perf_counter() - started < 30


@pytest.mark.parametrize("args", [["solve", ""], ["solve", "R", "  "], ["plan", ""], ["simulate", ""]])
def test_empty_cube_is_refused(args):
    line = one_line_error(CliRunner().invoke(main, args))
    assert "empty CUBE" in line or "give exactly one of CUBE" in line


def test_scramble_output_pipes_into_solve(solver_tables):
    from rubikbot.cube import Cube

    runner = CliRunner()
    for extra in ([], ["--json"]):
        lines = runner.invoke(main, ["scramble", "--seed", "5", "-k", "3", *extra]).output
        result = runner.invoke(main, ["solve", "-", "--json"], input=lines)
        assert result.exit_code == 0, result.output
        import json

        docs = [json.loads(line) for line in result.stdout.splitlines()]
        sources = lines.splitlines()
        assert len(docs) == 3
        for doc, source in zip(docs, sources):
            facelets = json.loads(source)["facelets"] if extra else source.split("\t")[1]
            assert doc["facelets"] == facelets
            assert Cube.from_facelets(facelets).apply(doc["solution"]).is_solved()


@pytest.mark.parametrize("line, message", [
    ("R U\tUUUUUUUUURRRRRRRRRFFFFFFFFFDDDDDDDDDLLLLLLLLLBBBBBBBBB", "its 2 fields describe different cubes"),
    ('{"scramble": "R", "facelets": "UUUUUUUUURRRRRRRRRFFFFFFFFFDDDDDDDDDLLLLLLLLLBBBBBBBBB"}',
     "its 2 fields describe different cubes"),
    ('{"index": 3}', "a JSON line needs 'facelets' or 'scramble' as a string, got keys ['index']"),
    ('{"scramble": ', "a line starting with '{' must be a JSON object"),
    ('{"a": ' + "[" * 2000 + "]" * 2000 + "}", "nested deeper than 64 levels"),
])
def test_bad_composite_lines(line, message):
    result = CliRunner().invoke(main, ["solve", "-"], input=line + "\n")
    assert result.exit_code == 2 and message in result.output and "Traceback" not in result.output


def test_facelets_in_rows_of_three(solver_tables):
    from rubikbot.cube import Cube, looks_like_moves

    scrambled = Cube.from_scramble("R U F").facelets
    rows = " ".join(scrambled[i:i + 3] for i in range(0, 54, 3))
    assert not looks_like_moves(rows) and not looks_like_moves(ROWS_OF_THREE)
    assert Cube.parse(rows).facelets == scrambled
    result = CliRunner().invoke(main, ["solve", rows])
    assert result.exit_code == 0 and Cube.parse(rows).apply(result.output.strip()).is_solved()
    # 54 non-space symbols that are all moves stay moves; a facelet typo says what is wrong
    moves = " ".join(["R2'"] * 18)
    assert looks_like_moves(moves) and Cube.parse(moves) == Cube.from_scramble("R2 " * 18)
    with pytest.raises(ValueError, match=r"54 symbols \(spaces do not count\), got 53"):
        Cube.parse(rows[:-1])


def test_simulate_keeps_the_scramble_of_a_long_move_sequence():
    import json

    moves = " ".join(["R2'", "U2'"] * 9)  # 54 non-space characters, and a move sequence
    assert len(moves.replace(" ", "")) == 54
    for cube, scramble in ((moves, moves), ("R U", "R U"), (ROWS_OF_THREE, None)):
        result = CliRunner().invoke(main, ["simulate", cube, "--trials", "1", "--no-errors", "--json"])
        assert result.exit_code == 0, result.output
        assert json.loads(result.stdout)["plan"]["scramble"] == scramble


# -- library arguments -------------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, message", [
    ({"max_length": -1}, "max_length must be a non-negative integer"),
    ({"max_length": True}, "max_length must be a non-negative integer"),
    ({"timeout": float("nan")}, "timeout must be a finite number of seconds"),
    ({"timeout": 0}, "timeout must be positive"),
])
def test_solutions_check_arguments_when_called(kwargs, message):
    from rubikbot.solver import alternatives, solutions, solve

    for fn in (solutions, alternatives):
        with pytest.raises(ValueError, match=message):
            fn("R U", **kwargs)  # no next(): the call itself refuses
    with pytest.raises(ValueError, match=message):
        solve("R U", **kwargs)
    with pytest.raises(ValueError, match="improve must be a finite number"):
        solve("R U", improve=float("nan"))
    with pytest.raises(ValueError, match="unknown move"):
        solutions("R Q")


@pytest.mark.parametrize("state, error", [
    (((1, 0, 2, 3, 4, 5, 6, 7), (0,) * 8, tuple(range(12)), (0,) * 12), "ParityError"),
    ((tuple(range(8)), (1,) + (0,) * 7, tuple(range(12)), (0,) * 12), "CornerTwistError"),
    ((tuple(range(8)), (0,) * 8, tuple(range(12)), (1,) + (0,) * 11), "EdgeFlipError"),
    (((0,) * 8, (0,) * 8, tuple(range(12)), (0,) * 12), "DuplicatePieceError"),
    ((tuple(range(7)), (0,) * 7, tuple(range(12)), (0,) * 12), "InvalidCubeError"),
    ((tuple(range(8)), (0.0,) * 8, tuple(range(12)), (0,) * 12), "InvalidCubeError"),
])
def test_cube_constructor_refuses_impossible_states(state, error):
    from rubikbot.cube import Cube, InvalidCubeError

    with pytest.raises(InvalidCubeError) as info:
        Cube(*state)
    assert type(info.value).__name__ == error
    assert Cube(*Cube.from_scramble("R U").cubies) == Cube.from_scramble("R U")


def test_moves_sort_by_index():
    from rubikbot.cube import ALL_MOVES, Move

    shuffled = sorted(ALL_MOVES, key=str)
    assert sorted(shuffled) == list(ALL_MOVES)
    assert Move.parse("U'") < Move.parse("R") < Move.parse("B")
    assert max(ALL_MOVES) == Move.parse("B'")


# -- simulate --plot ---------------------------------------------------------------------------------

def test_plot_lower_panel_shows_what_there_is(tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    from rubikbot import plots

    titles = []
    real = plots.draw_outcomes

    def recording(ax, *args):
        titles.append(real(ax, *args))
        assert ax.patches, "an empty panel"
        return titles[-1]

    monkeypatch.setattr(plots, "draw_outcomes", recording)
    for args in (["R U", "--trials", "20"], ["R U", "--trials", "1"], ["--protocol", "6-30", "--no-pretouch"]):
        result = CliRunner().invoke(main, ["simulate", *args, "--plot", str(tmp_path / "run.png"), "--json"])
        assert result.exit_code == 0, result.output
        assert (tmp_path / "run.png").stat().st_size > 1000
    assert titles[0].startswith("time by action kind (all 20 trials succeeded, each in")
    assert titles[1].startswith("time by action kind (trial 0 succeeded in")
    assert titles[2].startswith("turns completed before failure (")
    # trials that took different times (a physical backend): their distribution
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    title = real(ax, [], [30.0, 31.5, 29.0, 30.2], [])
    plt.close(fig)
    assert title.startswith("execution time over 4 trials, none failed (mean 30.2 s, min 29.0 s, max 31.5 s)")


def test_inputs_of_every_reader_are_capped(tmp_path):
    """Images are read like documents: a device is refused at once, not read forever."""
    from rubikbot.sensing import vision

    with pytest.raises(vision.ImageError, match="/dev/zero: cannot read \\(it is a device, not a file\\)"):
        vision.load_image("/dev/zero")
    path = profile_with(tmp_path, '    grasps: ["-y/r0/d2/LC", "-y/r0/d2/C", "-y/r0/d2/CR"]',
                        '    grasps: [' + ", ".join(['"-y/r0/d2/C"'] * 121) + ']')
    with pytest.raises(ProfileError, match="fsm.left.grasps: expected a list of 1 to 120 grasp ids"):
        load_profile(path)


@pytest.mark.parametrize("where", ["plan", "profile", "study"])
def test_an_integer_beyond_the_float_range_is_bad_input_not_a_traceback(tmp_path, where):
    """YAML reads 1e400 written as digits as an int too large for a float: math.isfinite raised
    OverflowError (the fuzz test found it in a plan's trajectory); every reader says what is wrong."""
    import json

    import yaml

    from rubikbot.cli import main
    from rubikbot.motion.profile import DEFAULT_PROFILE

    huge = "1" + "0" * 400
    runner = CliRunner()
    if where == "plan":
        r = runner.invoke(main, ["plan", "R", "--json"])
        doc = json.loads(r.stdout)
        action = next(a for a in doc["actions"] if a.get("trajectory"))
        action["trajectory"]["positions"][0][0] = 0.5
        text = json.dumps(doc).replace(json.dumps(action["trajectory"]["positions"][0][0]), huge, 1)
        path = tmp_path / "p.json"
        path.write_text(text)
        r = runner.invoke(main, ["simulate", "--plan", str(path), "--trials", "1", "--no-errors"])
    elif where == "profile":
        data = yaml.safe_load(DEFAULT_PROFILE.read_text())
        text = yaml.safe_dump(data).replace("transit_s: 2.3", f"transit_s: {huge}", 1)
        assert huge in text
        path = tmp_path / "robot.yaml"
        path.write_text(text)
        r = runner.invoke(main, ["plan", "R", "--robot", str(path)])
    else:
        path = tmp_path / "study.yaml"
        path.write_text(f"planners: [fsm]\nerror_scales: [{huge}]\ncubes: [{{random: 1, seed: 1}}]\n")
        r = runner.invoke(main, ["study", str(path), "-o", str(tmp_path / "rows.csv")])
    assert r.exit_code == 2, r.output
    assert "Traceback" not in r.output and len(r.output.strip().splitlines()) == 1, r.output
