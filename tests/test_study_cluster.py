"""Trials on dask.distributed (`--cluster`): a LocalCluster on 127.0.0.1 (2 worker processes x 1 thread)
gives the rows of `--workers 1`, a worker killed mid-study loses no trial and duplicates none, and
Ctrl-C leaves no process behind."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time

import psutil
import pytest

import distributed  # in the test extra (rubikbot[cluster])

from rubikbot.study import ResultsFile, load_study, run_study

STUDY = """
name: cluster
seed: 21
planners: [fsm]
error_scales: [1, 2]
pretouch: [true, false]
cubes:
  - {protocol: 60-20}
  - {protocol: 8-12, seed: 5}
trials: 2
"""


def strip(rows):
    return [{k: v for k, v in r.items() if k != "planning_wall_s"} for r in rows]


@pytest.fixture(scope="module")
def cluster():
    """A scheduler and two worker processes (one thread each) on 127.0.0.1, no dashboard."""
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, memory_limit=0) as local:
        with distributed.Client(local, set_as_default=False) as client:
            yield local.scheduler_address, client


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    base = tmp_path_factory.mktemp("ref")
    (base / "s.yaml").write_text(STUDY)
    spec = load_study(base / "s.yaml")
    return spec, run_study(spec, ResultsFile(base / "ref.csv"), workers=1)


def test_a_local_cluster_gives_the_rows_of_one_process(cluster, reference, tmp_path):
    address, _ = cluster
    spec, rows = reference
    got = run_study(spec, ResultsFile(tmp_path / "c.csv"), cluster=address)
    assert strip(got) == strip(rows)
    assert len({(r["cell"], r["cube"], r["trial"]) for r in got}) == spec.size


def test_a_killed_worker_loses_no_trial_and_duplicates_none(cluster, reference, tmp_path):
    address, client = cluster
    spec, rows = reference
    pids = list(client.run(os.getpid).values())
    killed = []

    def advance(n):
        if not killed:  # the first batch is in: kill a worker in the middle of the study
            os.kill(pids[0], signal.SIGKILL)
            killed.append(pids[0])

    target = ResultsFile(tmp_path / "k.csv")
    got = run_study(spec, target, cluster=address, advance=advance)
    assert killed
    assert strip(got) == strip(rows)
    with open(target.path, newline="") as f:
        written = list(csv.DictReader(f))
    keys = [(r["cell"], r["cube"], r["trial"]) for r in written]
    assert len(keys) == len(set(keys)) == spec.size
    client.wait_for_workers(2, timeout=60)  # the nanny restarted it


def test_simulate_on_a_cluster_prints_what_one_process_prints(cluster):
    address, _ = cluster
    args = [sys.executable, "-m", "rubikbot.cli", "simulate", "--protocol", "60-20", "--json"]
    one = subprocess.run(args, capture_output=True, text=True, timeout=300)
    many = subprocess.run([*args, "--cluster", address], capture_output=True, text=True, timeout=300)
    assert one.returncode == many.returncode == 0, many.stderr
    assert json.loads(one.stdout) == json.loads(many.stdout)


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 1), (signal.SIGTERM, 143)])
def test_cluster_local_study_cli_and_ctrl_c_or_sigterm_leave_no_process(tmp_path, signum, code):
    study = tmp_path / "s.yaml"
    study.write_text("name: long\nseed: 3\ncubes: [{protocol: 100000-40}]\n")
    proc = subprocess.Popen([sys.executable, "-m", "rubikbot.cli", "study", str(study), "-o",
                             str(tmp_path / "r.csv"), "--cluster", "local", "--workers", "2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    parent = psutil.Process(proc.pid)
    out = tmp_path / "r.csv"
    deadline = time.time() + 180
    while time.time() < deadline and (not out.exists() or len(out.read_text().splitlines()) < 20):
        time.sleep(0.3)
    children = parent.children(recursive=True)
    assert len(children) >= 2  # the workers (and their nannies)
    proc.send_signal(signum)
    try:
        _, err = proc.communicate(timeout=90)
    except subprocess.TimeoutExpired:   # never leave the study and its workers running
        for p in [parent, *children]:
            if p.is_running():
                p.kill()
        proc.communicate()
        raise
    assert proc.returncode == code and "Traceback" not in err and "interrupted:" in err, err
    assert "leaked" not in err and "BrokenPipeError" not in err
    time.sleep(2)
    alive = [c for c in children if c.is_running() and c.status() != psutil.STATUS_ZOMBIE]
    assert not alive, [c.cmdline() for c in alive]


def test_an_unreachable_scheduler_is_one_line(tmp_path):
    study = tmp_path / "s.yaml"
    study.write_text("cubes: [{random: 1}]\n")
    result = subprocess.run([sys.executable, "-m", "rubikbot.cli", "simulate", "R U", "--trials", "3",
                             "--cluster", "tcp://127.0.0.1:9"], capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and "cannot reach the dask scheduler" in result.stderr
    assert result.stderr.count("\n") == 1, result.stderr
