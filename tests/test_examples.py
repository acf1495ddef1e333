"""The examples in examples/ run and say what they claim."""

from __future__ import annotations

import runpy
import sys
from pathlib import Path

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_solve_plan_execute_example(solver_tables, capsys, monkeypatch):
    monkeypatch.setattr(sys, "argv", ["solve_plan_execute.py", "R U R' U' F2"])
    runpy.run_path(str(EXAMPLES / "solve_plan_execute.py"), run_name="__main__")
    out = capsys.readouterr().out
    assert "task plan (5 turns)" in out
    assert "FSM plan:" in out
    assert "solved after 5/5 turns" in out
