"""`rubikbot simulate` through click's CliRunner, the Monte-Carlo runner and the statistics."""

from __future__ import annotations

import json
import sys

import pytest
from click.testing import CliRunner

from rubikbot import montecarlo, stats
from rubikbot.backends.base import Report
from rubikbot.cli import main
from rubikbot.sensing.errors import FAILURE_CAUSES


def run(*args: str):
    return CliRunner().invoke(main, ["simulate", *args])


def run_json(*args: str) -> dict:
    result = run(*args, "--json")
    assert result.exit_code == 0, result.output
    return json.loads(result.stdout)


# -- statistics ---------------------------------------------------------------------------------------


def _report(success, turns, time, cause=None, planned=10, sensing=0.0):
    return Report(backend="dryrun", planner="fsm", robot="pr2", success=success, failure_cause=cause,
                  failure_step=None if success else 3, turns_planned=planned, turns_completed=turns,
                  total_time_s=time, time_by_kind={"transit": time / 2, "turn": time / 2 - sensing,
                                                   "pretouch": sensing},
                  motions=2 * turns, primitive_moves=10 * turns, sensing_time_s=sensing,
                  steps_executed=10 * turns)


def test_summarize_known_numbers():
    reps = [_report(True, 10, 100.0, sensing=10.0), _report(False, 2, 20.0, "jammed turn"),
            _report(False, 4, 40.0, "missed layer"), _report(False, 6, 60.0, "jammed turn")]
    s = stats.summarize(reps)
    assert s["trials"] == 4 and s["successes"] == 1 and s["success_rate"] == 0.25
    assert s["mean_turns_before_failure"] == 4.0
    assert s["turns_before_failure"]["min"] == 2 and s["turns_before_failure"]["censored"] == 1
    assert s["failure_causes"] == {"jammed turn": 2, "missed layer": 1}
    assert s["time_s"]["mean"] == 55.0 and s["time_s"]["median"] == 50.0
    assert s["time_s"]["p90"] == pytest.approx(88.0)
    assert s["by_kind"]["transit"] == pytest.approx(27.5)
    assert s["per_turn"]["motions"] == 2.0 and s["per_turn"]["primitive_moves"] == 10.0
    assert s["per_turn"]["time_s"] == pytest.approx(220.0 / 22)
    assert s["sensing_s"]["mean"] == 2.5
    assert sum(b["count"] for b in s["turns_before_failure"]["histogram"]) == 3


def test_protocol_figures():
    reps = [_report(True, 10, 100.0), _report(False, 5, 50.0, "dropped cube")]
    p = stats.protocol(reps, 2, 10)
    assert p["name"] == "Rubiks-2-10"
    assert p["accuracy"] == 0.75 and p["completed_all"] == 0.5
    assert p["seconds_per_turn"] == 10.0 and p["turns_per_minute"] == 6.0
    with pytest.raises(ValueError):
        stats.protocol(reps, 3, 10)
    assert stats.parse_protocol("Rubiks-5-20") == (5, 20)
    for bad in ("5", "5-", "a-b", "0-3", "5-20-1"):
        with pytest.raises(ValueError):
            stats.parse_protocol(bad)


def test_quantile_and_histogram():
    assert stats.quantile([1, 2, 3, 4], 0.5) == 2.5
    assert stats.quantile([5.0], 0.9) == 5.0
    h = stats.histogram([0, 0, 1, 9, 30], bins=3)
    assert [b["count"] for b in h] == [4, 0, 1] and h[0]["from"] == 0 and h[-1]["to"] >= 30
    with pytest.raises(ValueError):
        stats.summarize([])


# -- seeds and workers --------------------------------------------------------------------------------


def test_trial_seeds_depend_on_seed_and_index_only():
    a = montecarlo.trial_seeds(7, 10)
    assert a == montecarlo.trial_seeds(7, 10)
    assert montecarlo.trial_seeds(7, 4) == a[:4]     # a trial's seed does not depend on the count
    assert len(set(a)) == 10
    assert montecarlo.trial_seeds(8, 10) != a


def test_random_turns_are_fixed_by_the_seed():
    t = montecarlo.random_turns(50, 3)
    assert t == montecarlo.random_turns(50, 3) and t != montecarlo.random_turns(50, 4)
    assert all(a[0] != b[0] for a, b in zip(t, t[1:]))


def test_same_results_across_workers():
    one = run_json("--protocol", "6-40", "--no-pretouch", "--seed", "5")
    two = run_json("--protocol", "6-40", "--no-pretouch", "--seed", "5", "--workers", "2")
    assert one == two
    other = run_json("--protocol", "6-40", "--no-pretouch", "--seed", "6")
    assert other != one


# -- the command --------------------------------------------------------------------------------------


def test_json_keys_and_protocol():
    d = run_json("--protocol", "8-30", "--seed", "1")
    for key in ("trials", "successes", "success_rate", "mean_turns_before_failure", "time_s", "by_kind",
                "failure_causes", "per_turn", "sensing_s", "turns_before_failure", "protocol"):
        assert key in d
    assert set(d["time_s"]) >= {"mean", "median", "p90"}
    assert d["trials"] == 8 and d["pretouch"] is True and d["plan"]["turns"] == 30
    assert d["by_kind"]["pretouch"] > 0 and d["sensing_s"]["share"] > 0
    assert d["protocol"]["name"] == "Rubiks-8-30" and 0 <= d["protocol"]["accuracy"] <= 1
    # pre-touch on: 30 turns come through
    assert d["success_rate"] == 1.0


def test_pretouch_against_blind_execution():
    blind = run_json("--protocol", "40-60", "--no-pretouch", "--seed", "2")
    seeing = run_json("--protocol", "10-60", "--seed", "2")
    assert blind["success_rate"] < 0.2
    assert 3 <= blind["mean_turns_before_failure"] <= 15
    assert set(blind["failure_causes"]) <= set(FAILURE_CAUSES)
    assert sum(blind["failure_causes"].values()) == blind["trials"] - blind["successes"]
    # with pre-touch nearly every trial completes (this sequence's FSM plan fails 2 of 400 dry-run
    # trials with pre-touch: docs/motion.md, "Calibration against the paper")
    assert seeing["success_rate"] >= 0.9
    assert seeing["success_rate"] > blind["success_rate"] + 0.7
    # the scans cost time: the same 60 turns take longer with pre-touch
    assert seeing["plan"]["estimated_time_s"] > blind["plan"]["estimated_time_s"]
    assert seeing["time_s_successful"]["mean"] == pytest.approx(seeing["plan"]["estimated_time_s"], abs=0.01)


def test_no_errors_is_nominal_and_deterministic():
    d = run_json("--protocol", "3-20", "--no-errors")
    assert d["success_rate"] == 1.0 and d["time_s"]["min"] == d["time_s"]["max"]
    assert d["time_s"]["mean"] == pytest.approx(d["plan"]["estimated_time_s"], abs=0.01)


def test_table_output():
    result = run("--protocol", "5-20", "--no-pretouch", "--seed", "4")
    assert result.exit_code == 0, result.output
    assert "success rate" in result.output and "Failure causes" in result.output
    assert "Rubiks-5-20" in result.output


def test_saved_plan(tmp_path):
    from rubikbot.cube import Cube, format_moves, invert_moves
    from rubikbot.motion import planners
    from rubikbot.motion.model import load_model

    turns = montecarlo.random_turns(25, 9)
    cube = Cube.from_scramble(format_moves(invert_moves(turns)))
    plan = planners.get("fsm")(load_model(), cube, turns, scramble=format_moves(invert_moves(turns)))
    path = tmp_path / "plan.json"
    plan.save(path)
    d = run_json("--plan", str(path), "--trials", "4")
    assert d["trials"] == 4 and d["plan"]["turns"] == 25 and d["pretouch"] is True
    stripped = run_json("--plan", str(path), "--trials", "4", "--no-pretouch")
    assert stripped["pretouch"] is False and "pretouch" not in stripped["by_kind"]
    assert stripped["plan"]["estimated_time_s"] < d["plan"]["estimated_time_s"]
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    r = run("--plan", str(bad))
    assert r.exit_code == 2 and "bad.json" in r.output and "Traceback" not in r.output


def test_cube_argument_plans_with_the_solver():
    d = run_json("R U R' U'", "--trials", "3", "--seed", "1")
    assert d["trials"] == 3 and d["plan"]["turns"] >= 1


@pytest.mark.parametrize("args, message", [
    (("--protocol", "5-20", "--planner", "nope"), "'nope' is not one of 'fsm', 'joint', 'sequential-optimal'"),
    (("--protocol", "5-20", "--backend", "nope"), "'nope' is not one of 'dryrun', 'pybullet'"),
    (("--protocol", "5-x",), "protocol must be M-N"),
    (("--protocol", "5-20", "--trials", "7"), "contradicts --protocol"),
    ((), "give exactly one of CUBE, --plan FILE or --protocol M-N"),
    (("R U", "--protocol", "5-20"), "give exactly one of"),
    (("R Q",), "bad CUBE"),
    (("--protocol", "5-20", "--workers", "0"), "--workers must be at least 1"),
    (("--protocol", "5-20", "--robot", "/nonexistent.yaml"), "cannot read the robot profile"),
    (("--protocol", "99999999999-5",), "at most 100,000 trials"),
    (("--protocol", "5-100000000",), "at most 10,000 turns"),
    (("R U", "--trials", "100001"), "--trials must be at most 100,000"),
])
def test_bad_input_is_one_line_exit_2(args, message):
    r = run(*args)
    assert r.exit_code == 2, r.output
    assert message in r.output
    assert "Traceback" not in r.output and len(r.output.strip().splitlines()) == 1


def test_bad_error_model_in_profile(tmp_path):
    from rubikbot.motion.profile import DEFAULT_PROFILE

    text = DEFAULT_PROFILE.read_text().replace("layer_mm: 3.5", "layer_mm: -1")
    path = tmp_path / "robot.yaml"
    path.write_text(text)
    r = run("--protocol", "2-5", "--robot", str(path))
    assert r.exit_code == 2
    assert "robot.yaml: error_model.tolerance.layer_mm: expected a number > 0" in r.output


def test_plot(tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "run.png"
    r = run("--protocol", "6-30", "--no-pretouch", "--plot", str(out))
    assert r.exit_code == 0, r.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_plot_without_matplotlib(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    r = run("--protocol", "2-5", "--plot", str(tmp_path / "x.png"))
    assert r.exit_code == 2
    assert "--plot needs matplotlib" in r.output and "pip install" in r.output


# -- the pybullet backend: inspect, then plan from what the camera read --------------------------------


def test_pybullet_reads_the_cube_then_plans_and_executes(tmp_path):
    from rubikbot.cube import Cube

    rec = tmp_path / "frames"
    d = run_json("R", "--backend", "pybullet", "--trials", "1", "--seed", "3", "--record", str(rec))
    # the robot was not told the cube: what it read is the scrambled state
    assert d["inspected_facelets"] == Cube.from_scramble("R").facelets
    assert d["final_facelets"] == Cube.solved().facelets
    assert d["success_rate"] == 1.0 and d["plan"]["turns"] == 1 and d["planner"] == "fsm"
    # the inspection tour is costed: its robot time is a kind of its own and part of the total
    assert d["by_kind"]["inspection"] == pytest.approx(d["inspection_time_s"], abs=0.01)
    assert d["inspection_time_s"] > 10
    assert d["time_s"]["mean"] == pytest.approx(d["inspection_time_s"] + d["simulated_time_s"], abs=0.05)
    # physics against the dry-run estimate of the same plan
    assert d["estimated_time_s"] == pytest.approx(d["plan"]["estimated_time_s"], abs=0.001)  # rounded to ms
    assert abs(d["simulated_time_s"] - d["estimated_time_s"]) <= 0.1 * d["estimated_time_s"]
    assert d["wall_time_s"] > 0
    frames = sorted(rec.glob("frame_*.png"))
    assert len(frames) > 20 and (rec / "contact_sheet.png").read_bytes()[:4] == b"\x89PNG"
    assert d["contact_sheets"] == [str(rec / "contact_sheet.png")]


def test_pybullet_unreadable_facelet_is_an_error_naming_it(monkeypatch):
    from rubikbot.backends.pybullet.backend import PybulletBackend
    from rubikbot.sensing.vision import UnreadableFaceletError

    def blind(self):
        raise UnreadableFaceletError("cannot read facelet F7: too dark (hidden or shadowed)", ["F7"])

    monkeypatch.setattr(PybulletBackend, "inspect", blind)
    r = run("R U", "--backend", "pybullet", "--trials", "1")
    assert r.exit_code == 1, r.output
    assert "cannot read facelet F7" in r.output
    assert "Traceback" not in r.output and len(r.output.strip().splitlines()) == 1


@pytest.mark.parametrize("flag", [("--gui",), ("--record", "out")])
def test_viewing_options_need_a_simulator(flag, tmp_path):
    r = run("R U", *flag)
    assert r.exit_code == 2, r.output
    assert f"{flag[0]} needs a simulator backend (--backend pybullet)" in r.output
    assert len(r.output.strip().splitlines()) == 1


def test_gui_without_display_exits_2(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    r = run("R U", "--backend", "pybullet", "--gui")
    assert r.exit_code == 2, r.output
    assert "--gui needs a display" in r.output and len(r.output.strip().splitlines()) == 1


def test_pybullet_json_stdout_is_one_clean_document():
    """pybullet's C code prints `argv[0]=` / `pybullet build time` on fd 1; --json must stay parseable."""
    import subprocess

    code = "import sys; from rubikbot.cli import main; sys.exit(main())"
    out = subprocess.run([sys.executable, "-c", code, "simulate", "--protocol", "1-1", "--backend",
                          "pybullet", "--json"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "argv[0]" not in out.stdout and "build time" not in out.stdout
    d = json.loads(out.stdout)
    assert d["backend"] == "pybullet" and d["trials"] == 1 and d["final_facelets"]


def test_quiet_stdout_hides_c_level_writes(capfd):
    import ctypes

    from rubikbot.backends.pybullet.world import quiet_stdout

    libc = ctypes.CDLL(None)
    with quiet_stdout():
        libc.printf(b"from C\n")
        os_write = __import__("os").write
        os_write(1, b"from fd 1\n")
    print("after", flush=True)
    out = capfd.readouterr().out
    assert "from C" not in out and "from fd 1" not in out and "after" in out


def test_pybullet_failure_during_the_inspection_is_a_failed_trial(monkeypatch):
    from rubikbot.backends.pybullet.backend import PybulletBackend

    def drops(self):
        self.failures.append("dropped cube")
        self.inspection_progress = {"seconds": 12.5, "actions": 9}
        raise RuntimeError("inspection failed at a handoff: dropped cube")

    monkeypatch.setattr(PybulletBackend, "inspect", drops)
    d = run_json("R U", "--backend", "pybullet", "--trials", "2")
    assert d["success_rate"] == 0.0 and d["failure_causes"] == {"dropped cube": 2}
    assert d["by_kind"] == {"inspection": 12.5} and d["inspection_time_s"] == 12.5
    assert d["inspected_facelets"] is None and d["simulated_time_s"] is None
    assert d["plan"]["turns"] == 0
    table = run("R U", "--backend", "pybullet", "--trials", "1")
    assert table.exit_code == 0, table.output
    assert "inspection (robot time)" in table.output and "dropped cube" in table.output


def test_planner_internal_failure_is_one_line_exit_1(monkeypatch):
    import rubikbot.motion.planners.fsm as fsm

    def broken(*args, **kwargs):
        raise AssertionError("schedule replay: no edge")

    monkeypatch.setattr(fsm, "plan", broken)
    r = run("R U")
    assert r.exit_code == 1, r.output
    assert "planner fsm failed (internal check): schedule replay: no edge" in r.output
    assert len(r.output.strip().splitlines()) == 1


# -- a saved plan that was damaged or edited: one line naming the file and the defect, exit 2 ---------


def _saved_plan_doc() -> dict:
    from rubikbot.cube import Cube
    from rubikbot.motion import planners
    from rubikbot.motion.model import load_model

    cube = Cube.from_scramble("R U")
    return planners.get("fsm")(load_model(), cube, ["U'", "R'"], scramble="R U").to_dict()


def _turn_index(doc: dict) -> int:
    return next(i for i, a in enumerate(doc["actions"]) if a["kind"] == "turn")


def _edit(doc: dict, how: str) -> dict:
    d = json.loads(json.dumps(doc))
    t = _turn_index(d)
    if how == "facelets":
        d["facelets"] = "X" * 54
    elif how == "facelets-type":
        d["facelets"] = 5
    elif how == "scramble":
        d["facelets"], d["scramble"] = None, "R Q"
    elif how == "grasp-type":
        d["actions"][0]["grasp"] = 5
    elif how == "orientation":
        d["actions"][0]["orientation"] = "ZZ"
    elif how == "planner":
        d["planner"] = None
    elif how == "turn-edited":   # the turn and the turn list agree, but the cube is no longer solved
        d["actions"][t]["angle"] = 180
        d["turns"][0] = d["turns"][0][0] + "2"
        d.pop("summary")
    elif how == "action-dropped":
        del d["actions"][t - 1]
        d.pop("summary")
    elif how == "duration":
        d["actions"][0]["duration_s"] = 99.0
        d.pop("summary")
    elif how == "no-cube":
        d["facelets"] = d["scramble"] = None
    elif how == "nothing":
        d["actions"], d["turns"] = [], []
        d.pop("summary")
    return d


@pytest.mark.parametrize("how, message", [
    ("facelets", "p.json: facelets: a facelet string uses exactly 6 symbols"),
    ("facelets-type", "p.json: 'facelets' must be a string"),
    ("scramble", "p.json: scramble: unknown move 'Q'"),
    ("grasp-type", "p.json: action 0: action grasp must be a grasp id"),
    ("orientation", "p.json: action 0: only reorients name an orientation"),
    ("planner", "p.json: 'planner' must be a non-empty string"),
    ("turn-edited", "p.json: step "),
    ("action-dropped", "p.json: step "),
    ("duration", "p.json: step 0: transit takes 2.3s for this robot, the plan says 99s"),
    ("no-cube", "p.json: the plan names no cube"),
    ("nothing", "p.json: the plan's turns (0) do not solve the cube"),
])
def test_damaged_or_edited_plan_is_refused(tmp_path, how, message):
    path = tmp_path / "p.json"
    path.write_text(json.dumps(_edit(_saved_plan_doc(), how)))
    r = run("--plan", str(path), "--trials", "2")
    assert r.exit_code == 2, r.output
    assert message in r.output
    assert "Traceback" not in r.output and len(r.output.strip().splitlines()) == 1


@pytest.mark.parametrize("name", ["p.json", "p.yaml"])
def test_binary_plan_file(tmp_path, name):
    path = tmp_path / name
    path.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe\x00")
    r = run("--plan", str(path))
    assert r.exit_code == 2, r.output
    assert f"{name}: cannot read (not UTF-8 text)" in r.output and "Traceback" not in r.output


@pytest.mark.parametrize("planner", ["joint", "sequential-optimal"])
def test_protocol_executes_its_own_turns_with_every_planner(planner):
    """Rubiks-M-N is M trials of one fixed sequence of N turns: a planner that may choose its own face
    turns must still execute those N, or the accuracy and speed are of another task."""
    d = run_json("--protocol", "3-30", "--planner", planner, "--no-errors")
    assert d["turns_planned"] == d["plan"]["turns"] == 30
    assert d["success_rate"] == 1.0
    assert d["protocol"]["accuracy"] == d["protocol"]["completed_all"] == 1.0


# -- --plot: checked before the trials run, written to exactly the file named --------------------------


@pytest.mark.parametrize("name, message", [
    ("run.txt", "--plot: unsupported image format '.txt' (known: "),
    ("", "--plot: empty file name"),
    ("no/such/dir/run.png", "--plot: no directory no/such/dir"),
    (".", "--plot: . is a directory"),
])
def test_bad_plot_file_is_refused_before_the_trials(tmp_path, monkeypatch, name, message):
    pytest.importorskip("matplotlib")

    def must_not_run(*a, **k):
        raise AssertionError("trials ran before --plot was checked")

    monkeypatch.setattr(montecarlo, "run_trials", must_not_run)
    monkeypatch.chdir(tmp_path)
    r = run("--protocol", "2-5", "--plot", name)
    assert r.exit_code == 2, r.output
    assert message in r.output
    assert "Traceback" not in r.output and len(r.output.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == [] and not (tmp_path.parent / f"{tmp_path.name}.png").exists()


def test_plot_without_suffix_is_a_png_of_that_name(tmp_path):
    pytest.importorskip("matplotlib")
    out = tmp_path / "run"
    r = run("--protocol", "2-5", "--plot", str(out))
    assert r.exit_code == 0, r.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert [p.name for p in tmp_path.iterdir()] == ["run"]


def test_plot_without_matplotlib_is_refused_before_the_trials(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    monkeypatch.setattr(montecarlo, "run_trials", lambda *a, **k: pytest.fail("trials ran"))
    r = run("--protocol", "2-5", "--plot", str(tmp_path / "x.png"))
    assert r.exit_code == 2 and "--plot needs matplotlib" in r.output


def test_plot_write_failure_keeps_the_results(tmp_path, monkeypatch):
    pytest.importorskip("matplotlib")
    import os

    def full(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", full)
    out = tmp_path / "run.png"
    r = run("--protocol", "2-5", "--plot", str(out), "--json")
    assert r.exit_code == 2
    assert json.loads(r.stdout)["trials"] == 2            # the results were printed
    assert "cannot write" in r.stderr and "No space left" in r.stderr
    assert list(tmp_path.iterdir()) == []                  # and no half-written figure


@pytest.mark.skipif(sys.platform != "linux", reason="reads /proc to find the worker processes")
def test_ctrl_c_stops_every_worker_and_exits_cleanly(interrupt):
    """SIGINT to the whole process group (what Ctrl-C in a terminal does) while two workers run a
    long Monte-Carlo: the command stops within seconds with a short message, no traceback, and no
    worker is left."""
    from conftest import processes

    code, out, text, left = interrupt(
        [sys.executable, "-m", "rubikbot.cli", "simulate", "--protocol", "20000-200", "--workers", "2"],
        ready=lambda proc: processes(proc.pid, marker=b"spawn_main") >= 2, settle=1.0)
    assert code != 0 and "Traceback" not in text, text
    assert "Aborted" in text and len(text.strip().splitlines()) == 1, text
    assert out == b"" and left == 0


def test_histogram_draws_no_bar_for_an_empty_bin():
    import re

    r = run("--protocol", "20-30", "--no-pretouch", "--seed", "3")
    assert r.exit_code == 0, r.output
    rows = re.findall(r"│ (\d+(?:-\d+)?) +│ +(\d+)(?:  (#+))? *│", r.output)
    assert rows and any(count == "0" for _, count, _ in rows)   # this seed leaves one bin empty
    for _, count, bar in rows:
        assert (count == "0") == (bar == ""), (count, bar)


def test_record_directory_is_checked_first_and_made_last(tmp_path):
    a_file = tmp_path / "frames.txt"
    a_file.write_text("")
    r = run("R", "--backend", "pybullet", "--record", str(a_file))
    assert r.exit_code == 2 and "--record: " in r.output and "is not a directory" in r.output, r.output
    frames = tmp_path / "frames"
    r = run("R Q", "--backend", "pybullet", "--record", str(frames))
    assert r.exit_code == 2 and "bad CUBE" in r.output
    assert not frames.exists()   # bad input leaves nothing behind


def test_workers_beyond_the_cpus_are_capped_with_a_warning(monkeypatch):
    """--workers 1000 on a 2-core machine must not start 1000 Python processes (~80 MB each)."""
    import os

    seen = {}
    real = montecarlo.run_trials

    def recording(spec, trials, seed, workers=1, advance=None, cluster=None):
        seen["workers"] = workers
        return real(spec, trials, seed, 1, advance)

    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    monkeypatch.setattr(montecarlo, "run_trials", recording)
    r = run("--protocol", "3-5", "--workers", "1000", "--json")
    assert r.exit_code == 0, r.output
    assert seen["workers"] == 2
    assert "warning: --workers 1000 is more than the 2 CPUs; using 2" in r.stderr
    assert json.loads(r.stdout)["trials"] == 3


def test_planning_shows_progress(progress_calls):
    """Planning a long protocol sequence takes tens of seconds: it has its own (indeterminate) bar."""
    r = run("--protocol", "2-5", "--json")
    assert r.exit_code == 0, r.output
    assert [c[:2] for c in progress_calls] == [["planning fsm (5 turns)", None], ["dryrun: 2 trials", 2]]


def test_table_title_is_singular_for_one(monkeypatch):
    r = run("--protocol", "1-1")
    assert r.exit_code == 0, r.output
    assert "1 trial of 1 turn on dryrun" in r.output
    assert "2 trials of 3 turns on dryrun" in run("--protocol", "2-3").output


def test_the_table_shows_the_arm_tracking_error(capsys):
    """The arm-driven scene's tracking error is a row of the table (its value once replaced the
    table itself: an AttributeError instead of a report)."""
    import numpy as np

    from rubikbot.commands.simulate import _render

    doc = run_json("R U", "--trials", "2")
    doc.update(arm_tracking_error_mm={"max": 0.15, "mean": 0.011}, simulated_time_s=40.0,
               inspection_time_s=0.0, final_facelets="U" * 9 + "R" * 9 + "F" * 9 + "D" * 9 + "L" * 9 + "B" * 9, wall_time_s=1.0,
               robot_model="pr2", estimated_time_s=40.0)   # the keys a simulator's report adds
    _render(doc, np)
    out = capsys.readouterr().out
    assert "arm tracking error" in out and "0.15" in out
