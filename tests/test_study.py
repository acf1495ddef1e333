"""`rubikbot study`: the study file's checks, resumable results (CSV and Parquet), the summary, and the
error scale of the error model."""

from __future__ import annotations

import csv
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, strategies as st

from rubikbot import stats
from rubikbot.motion.model import load_model
from rubikbot.sensing.errors import error_model_of
from rubikbot.study import ResultsError, ResultsFile, StudyError, load_study, run_study, summarize

PR2 = Path(__file__).resolve().parents[1] / "rubikbot" / "motion" / "profiles" / "pr2.yaml"


def cli(*args, timeout=300, env=None):
    return subprocess.run([sys.executable, "-m", "rubikbot.cli", *args], capture_output=True, text=True,
                          timeout=timeout, env=env)


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def rows_of(path: Path) -> list[dict]:
    """The rows of a CSV result without the wall-clock column (the only one that is not reproducible)."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        r.pop("planning_wall_s")
    return rows


SMALL = """
name: small
seed: 11
planners: [fsm]
error_scales: [1, 2.5]
pretouch: [true, false]
cubes:
  - {protocol: 16-20}
  - {protocol: 6-15, seed: 4}
trials: 2
"""


# -- the error scale ----------------------------------------------------------------------------------

def test_error_scale_multiplies_every_motion_sigma_and_nothing_else():
    base = error_model_of(load_model().profile)
    double = base.scaled(2.0)
    assert base.scaled(1.0) is base
    assert double.transit_mm == 2 * base.transit_mm and double.approach_mm == 2 * base.approach_mm
    assert double.roll_deg == 2 * base.roll_deg and double.initial_position_mm == 2 * base.initial_position_mm
    for event in base.slip:
        assert double.slip[event].position_mm == tuple(2 * v for v in base.slip[event].position_mm)
        assert double.drift[event].rotation_deg == tuple(2 * v for v in base.drift[event].rotation_deg)
    assert double.tolerance == base.tolerance and double.sensor == base.sensor
    assert double.cubie_mm == base.cubie_mm
    for bad in (-1.0, math.nan, math.inf, True, "2"):
        with pytest.raises(ValueError):
            base.scaled(bad)


def test_error_scale_drives_the_dry_run_failure_rate():
    from rubikbot import backends, montecarlo
    from rubikbot.cube import Cube, format_moves, invert_moves
    from rubikbot.motion import planners

    model = load_model()
    turns = montecarlo.random_turns(40, 3)
    start = Cube.from_scramble(format_moves(invert_moves(turns)))
    plan = planners.get("fsm")(model, None, turns, pretouch=False)
    rates = {}
    for scale in (0.0, 1.0, 3.0):
        with backends.get("dryrun")(model, errors=True, error_scale=scale) as backend:
            rates[scale] = np.mean([backend.run(plan, start, seed=s).success for s in range(40)])
    assert rates[0.0] == 1.0  # no error, no failure
    assert rates[3.0] < rates[1.0] < 1.0  # without pre-touch 40 turns mostly fail at 1x, all at 3x


# -- Wilson interval ----------------------------------------------------------------------------------

def test_wilson_interval_known_values():
    lo, hi = stats.wilson_interval(0, 10)
    assert lo == 0.0 and hi == pytest.approx(0.2775, abs=1e-4)
    lo, hi = stats.wilson_interval(5, 10)
    assert (lo, hi) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    with pytest.raises(ValueError):
        stats.wilson_interval(3, 0)


@given(st.integers(1, 5000).flatmap(lambda n: st.tuples(st.integers(0, n), st.just(n))))
def test_wilson_interval_holds_the_rate_inside_zero_one(case):
    k, n = case
    lo, hi = stats.wilson_interval(k, n)
    assert 0.0 <= lo <= k / n + 1e-12 and k / n - 1e-12 <= hi <= 1.0


# -- the study file -----------------------------------------------------------------------------------

@pytest.mark.parametrize("text, needle", [
    ("planners: [fsm]\ncubes: [{random: 1}]\nplaners: [joint]\n", "unknown key 'planers'"),
    ("planners: []\ncubes: [{random: 1}]\n", "planners: empty list"),
    ("planners: [fsm]\ncubes: []\n", "cubes: empty list"),
    ("planners: [fsm]\n", "cubes: missing"),
    ("planners: [nope]\ncubes: [{random: 1}]\n", "unknown planner 'nope'"),
    ("cubes: [{random: 1}]\nerror_scales: [1, -2]\n", "error_scales"),
    ("cubes: [{random: 1}]\nerrors: false\nerror_scales: [2]\n", "error_scales"),
    ("cubes: [{random: 0}]\n", "random"),
    ("cubes: [{protocol: 10-x}]\n", "protocol"),
    ("cubes: [{random: 2, seed: 1}, {random: 2, seed: 1}]\n", "appears twice"),
    ("cubes: [{random: 1}]\nbackends: [nowhere]\n", "unknown backend 'nowhere'"),
    ("cubes: [{random: 1}]\nplanner_options: {fsm: {budget: 2}}\n", "unknown option 'budget'"),
    ("cubes: [{random: 1}]\nplanner_options: {joint: {time_budget: 2}}\n", "not one of the study's planners"),
    ("cubes: [{file: missing.txt}]\n", "missing.txt"),
    ("cubes: [{random: 1}]\nrobots: [nope.yaml]\n", "no profile file nope.yaml"),
    ("cubes: [{random: 1}]\ntrials: 0\n", "trials"),
    ("[1, 2]\n", "expected a mapping"),
])
def test_bad_study_files_are_refused_naming_the_key(tmp_path, text, needle):
    path = write(tmp_path / "s.yaml", text)
    with pytest.raises(StudyError, match=None) as info:
        load_study(path)
    assert needle in str(info.value) and str(path) in str(info.value)


def test_a_bad_line_of_a_scramble_file_is_named(tmp_path):
    write(tmp_path / "cubes.txt", "R U F\n# a comment\n\nR U X2\n")
    path = write(tmp_path / "s.yaml", "cubes: [{file: cubes.txt}]\n")
    with pytest.raises(StudyError, match=r"cubes.txt:4"):
        load_study(path)


def test_a_cell_that_cannot_run_is_refused_before_any_work(tmp_path):
    text = PR2.read_text()
    start, end = text.index("\nfsm:"), text.index("\nerror_model:")
    write(tmp_path / "nofsm.yaml", text[:start] + "\n" + text[end:])  # a profile without the fsm section
    study = write(tmp_path / "s.yaml", "planners: [sequential-optimal, fsm]\nrobots: [pr2, nofsm.yaml]\n"
                                       "cubes: [{random: 2}]\n")
    out = tmp_path / "r.csv"
    result = cli("study", str(study), "-o", str(out))
    assert result.returncode == 2, result.stderr
    line = result.stderr.strip()
    assert "\n" not in line and "Traceback" not in line
    assert "cell planner=fsm robot=nofsm.yaml" in line and "cannot run" in line
    assert not out.exists()


def test_a_scramble_file_gives_one_cube_per_line(tmp_path):
    write(tmp_path / "cubes.txt", "\ufeffR U F  # first\nD2 L'\tignored\nUUUUUUUUURRRRRRRRRFFFFFFFFFDDDDDDDDDLLLLLLLLLBBBBBBBBB\n")
    study = load_study(write(tmp_path / "s.yaml", "cubes: [{file: cubes.txt}]\ntrials: 2\n"))
    (cell,) = study.cells
    assert [c.scramble for c in cell.cubes.cubes] == ["R U F", "D2 L'", None]
    assert study.size == 6


# -- running, resuming, refusing --------------------------------------------------------------------

def test_a_study_writes_one_row_per_trial_and_a_rerun_does_nothing(tmp_path):
    study = write(tmp_path / "s.yaml", SMALL)
    out = tmp_path / "r.csv"
    result = cli("study", str(study), "-o", str(out), "--json")
    assert result.returncode == 0, result.stderr
    rows = rows_of(out)
    spec = load_study(study)
    assert len(rows) == spec.size == 4 * (16 + 6)  # 2 scales x 2 pre-touch, two sets
    keys = {(r["cell"], r["cube"], r["trial"]) for r in rows}
    assert len(keys) == len(rows)
    # common random numbers: a trial's seed depends on its cube and index, not on the cell
    seeds = {}
    for r in rows:
        seeds.setdefault((r["cubes"], r["cube"], r["trial"]), set()).add(r["seed"])
    assert all(len(s) == 1 for s in seeds.values())
    import json

    doc = json.loads(result.stdout)
    assert doc["trials"] == len(rows) and doc["ran"] == len(rows) and doc["resumed"] == 0
    assert set(doc["swept"]) == {"error_scale", "pretouch", "cubes"}
    by = {(c["error_scale"], c["pretouch"], c["cubes"]): c for c in doc["cells"]}
    protocol = [k for k in by if k[2].startswith("Rubiks")][0][2]
    assert by[(1.0, True, protocol)]["success_rate"] > by[(1.0, False, protocol)]["success_rate"]
    before = out.read_bytes()
    again = cli("study", str(study), "-o", str(out), "--json")
    assert again.returncode == 0 and json.loads(again.stdout)["ran"] == 0
    assert out.read_bytes() == before


def test_resume_after_a_crash_mid_write_gives_the_same_file(tmp_path):
    study = write(tmp_path / "s.yaml", SMALL)
    spec = load_study(study)
    whole = ResultsFile(tmp_path / "whole.csv")
    reference = run_study(spec, whole)
    # a run that died after some batches, in the middle of writing a line
    cut = tmp_path / "cut.csv"
    lines = (tmp_path / "whole.csv").read_text().splitlines(keepends=True)
    kept = len(lines) * 3 // 5
    order = [lines[0]] + lines[1:][::-1][:kept]  # rows arrive in any order
    cut.write_text("".join(order) + lines[-kept - 1][:40])
    resumed = run_study(spec, ResultsFile(cut))
    assert rows_of(cut) == rows_of(tmp_path / "whole.csv")
    assert [r["seed"] for r in resumed] == [r["seed"] for r in reference]


def test_ctrl_c_loses_only_the_trials_in_flight_and_a_rerun_completes_the_same_file(tmp_path):
    study = write(tmp_path / "s.yaml", "name: long\nseed: 2\npretouch: [true, false]\n"
                                       "cubes: [{protocol: 300-20}]\n")
    whole, part = tmp_path / "whole.csv", tmp_path / "part.csv"
    run_study(load_study(study), ResultsFile(whole))
    proc = subprocess.Popen([sys.executable, "-m", "rubikbot.cli", "study", str(study), "-o", str(part),
                             "--workers", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and (not part.exists() or len(part.read_text().splitlines()) < 6):
        time.sleep(0.2)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 1, err
    assert "Traceback" not in err and "interrupted:" in err and "run the same command again" in err
    held = len(part.read_text().splitlines()) - 1
    assert 5 <= held < 600
    result = cli("study", str(study), "-o", str(part), "--workers", "2")
    assert result.returncode == 0, result.stderr
    assert f"holds {held} of the 600 trials" in result.stderr
    assert rows_of(part) == rows_of(whole)


def test_a_changed_study_is_refused_and_a_grown_one_resumed(tmp_path):
    study = write(tmp_path / "s.yaml", "seed: 4\ncubes: [{protocol: 20-10}]\n")
    out = tmp_path / "r.csv"
    assert cli("study", str(study), "-o", str(out)).returncode == 0
    before = out.read_bytes()
    write(study, "seed: 5\ncubes: [{protocol: 20-10}]\n")
    result = cli("study", str(study), "-o", str(out))
    assert result.returncode == 2
    assert "holds rows this study would not write" in result.stderr and result.stderr.count("\n") == 1
    assert out.read_bytes() == before
    write(study, "seed: 4\ncubes: [{protocol: 20-10}]\nerror_scales: [1, 2]\n")  # one more cell: comparable
    result = cli("study", str(study), "-o", str(out), "--json")
    assert result.returncode == 0, result.stderr
    assert '"resumed": 20' in result.stdout and '"ran": 20' in result.stdout


def test_parquet_results_match_csv_and_resume_through_the_journal(tmp_path):
    import pyarrow.parquet as pq

    spec = load_study(write(tmp_path / "s.yaml", SMALL))
    csv_rows = run_study(spec, ResultsFile(tmp_path / "r.csv"))
    target = ResultsFile(tmp_path / "r.parquet")
    # an interrupted Parquet run leaves its rows in the journal
    target.open_append()
    target.append(csv_rows[:50])
    target.close()
    assert target.journal.exists() and not target.path.exists()
    assert len(target.read()) == 50
    rows = run_study(spec, target)
    assert not target.journal.exists()
    table = pq.read_table(tmp_path / "r.parquet").to_pylist()
    strip = lambda rs: [{k: v for k, v in r.items() if k != "planning_wall_s"} for r in rs]  # noqa: E731
    assert strip(table) == strip(csv_rows) == strip(rows)


def test_summary_statistics_and_plot(tmp_path):
    spec = load_study(write(tmp_path / "s.yaml", SMALL))
    rows = run_study(spec, ResultsFile(tmp_path / "r.csv"))
    cells = summarize(rows)
    assert len(cells) == len(spec.cells)
    for c in cells:
        members = [r for r in rows if r["planner"] == c.parameters["planner"] and r["cubes"] == c.parameters["cubes"]
                   and r["error_scale"] == c.parameters["error_scale"] and r["pretouch"] == c.parameters["pretouch"]]
        assert c.trials == len(members) and c.successes == sum(r["success"] for r in members)
        assert c.interval == stats.wilson_interval(c.successes, c.trials)
        failed = [r["turns_completed"] for r in members if not r["success"]]
        assert c.mean_turns_before_failure == (round(sum(failed) / len(failed), 2) if failed else None)
    result = cli("study", "--summary", str(tmp_path / "r.csv"), "--plot", str(tmp_path / "p.png"))
    assert result.returncode == 0, result.stderr
    assert "95 % CI" in result.stdout and (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("args, needle", [
    (["-o", "r.txt"], "must end in .csv or .parquet"),
    ([], "-o RESULTS"),
    (["-o", "nodir/r.csv"], "no directory"),
    (["-o", "r.csv", "--workers", "0"], "--workers"),
    (["-o", "r.csv", "--cluster", "nowhere"], "--cluster"),
    (["-o", "r.csv", "--cluster", "tcp://127.0.0.1:1", "--workers", "2"], "--workers sizes a local cluster"),
])
def test_bad_options_are_one_line_errors(tmp_path, args, needle):
    study = write(tmp_path / "s.yaml", "cubes: [{random: 1}]\n")
    result = subprocess.run([sys.executable, "-m", "rubikbot.cli", "study", str(study), *args],
                            capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert result.returncode == 2 and needle in result.stderr and result.stderr.count("\n") == 1, result.stderr


def test_a_foreign_csv_is_refused(tmp_path):
    out = write(tmp_path / "r.csv", "a,b\n1,2\n")
    study = write(tmp_path / "s.yaml", "cubes: [{random: 1}]\n")
    result = cli("study", str(study), "-o", str(out))
    assert result.returncode == 2 and "its columns differ" in result.stderr
    with pytest.raises(ResultsError):
        ResultsFile(out).read()


def test_sigterm_stops_simulate_workers_without_tracebacks():
    """SIGTERM to `simulate --workers 2`: no BrokenPipeError per worker, no leaked semaphores, no
    process left behind, exit 143."""
    import psutil

    proc = subprocess.Popen([sys.executable, "-m", "rubikbot.cli", "simulate", "--protocol", "100000-40",
                             "--workers", "2", "--json"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    parent = psutil.Process(proc.pid)
    deadline = time.time() + 120
    children: list = []
    while time.time() < deadline and len(children) < 2:
        children = [c for c in parent.children(recursive=True) if "resource_tracker" not in " ".join(c.cmdline())]
        time.sleep(0.3)
    time.sleep(4)  # the workers are running trials
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143
    assert "Traceback" not in err and "BrokenPipeError" not in err and "leaked" not in err, err
    time.sleep(1)
    assert not [c for c in children if c.is_running() and c.status() != psutil.STATUS_ZOMBIE]


def test_results_row_columns_are_documented():
    from rubikbot.study import COLUMNS

    doc = (Path(__file__).resolve().parents[1] / "docs" / "study.md").read_text()
    for column in COLUMNS:
        if not column.name.startswith("time_") or column.name == "time_s":
            assert f"`{column.name}`" in doc, column.name
    assert os.path.exists(Path(__file__).resolve().parents[1] / "examples" / "studies" / "noise_sweep.yaml")


@pytest.mark.parametrize("name, cells, trials", [("noise_sweep.yaml", 24, 2400), ("planners.yaml", 3, 3000)])
def test_the_example_studies_load(name, cells, trials):
    study = load_study(Path(__file__).resolve().parents[1] / "examples" / "studies" / name)
    assert len(study.cells) == cells and study.size == trials
