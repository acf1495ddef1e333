"""The benchmark scripts the docs name: `--help` works, describes the script in full sentences and
lists the options the docs use (the benchmarks themselves are too long for the test suite)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"

# script -> options that README.md and docs/*.md pass to it
DOCUMENTED = {
    "solver_bench.py": ["--states", "--peer-states"],
    "fsm_calibration.py": ["--no-pretouch", "--table"],
    "joint_vs_fsm.py": ["--states", "--time-budget"],
    "joint_bounds.py": ["--joint"],
    "joint_pool.py": ["--states", "--time-budget"],
    "pretouch_calibration.py": ["--planners", "--workers"],
    "pybullet_backend.py": ["--trials", "--turns", "--workers", "{solve,inspect,errors}"],
    "view_page.py": ["--states"],
    "table_macro.py": ["--states"],
    "first_plan.py": ["--states"],
    "bulk_search.py": ["--states", "--ticks"],
    "pybullet_arms.py": ["--robot", "--states", "--trials", "--turns", "--workers", "{solve,errors,video}"],
}


@pytest.mark.parametrize("script", sorted(DOCUMENTED))
def test_benchmark_help(script):
    res = subprocess.run([sys.executable, str(BENCHMARKS / script), "--help"], capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 0, res.stderr
    for option in DOCUMENTED[script]:
        assert option in res.stdout, f"{script} --help does not list {option}"
    # the description: the paragraphs between the usage block and the first section heading
    paragraphs = res.stdout.split("\n\n")[1:]
    sections = [i for i, par in enumerate(paragraphs) if re.match(r"(positional arguments|options):", par)]
    text = " ".join(" ".join(paragraphs[:sections[0]]).split())
    assert text, f"{script} --help has no description"
    assert text.endswith((".", ":")), f"{script} --help description is cut off: ...{text[-40:]!r}"


def test_bulk_search_benchmark_counts_a_tick_budget():
    """A tiny run prints one JSON document whose figures add up; a budget of 0 ticks is a
    one-line usage error (exit 2)."""
    res = subprocess.run([sys.executable, str(BENCHMARKS / "bulk_search.py"), "--states", "2",
                          "--seed", "5", "--ticks", "300", "--json"], capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    doc = json.loads(res.stdout)
    assert [row["seed"] for row in doc["states"]] == [5, 6]
    assert doc["total"]["solutions"] == sum(row["solutions"] for row in doc["states"]) > 0
    assert doc["total"]["nodes_per_cpu_s"] > 0
    bad = subprocess.run([sys.executable, str(BENCHMARKS / "bulk_search.py"), "--ticks", "0"],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "--ticks" in bad.stderr and "Traceback" not in bad.stderr
