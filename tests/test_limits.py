"""The time budget shared by the solver and the planners."""

import math
import time

import pytest

from rubikbot.limits import Budget, check_seconds


def test_budget_counts_down_and_expires():
    budget = Budget(0.05)
    assert 0 < budget.remaining() <= 0.05
    assert not budget.expired()
    time.sleep(0.06)
    assert budget.expired()
    assert budget.remaining() == 0.0


def test_shorten_never_extends_restart_may():
    budget = Budget(10.0)
    budget.shorten(100.0)
    assert budget.remaining() <= 10.0
    budget.shorten(0.0)
    assert budget.remaining() == 0.0
    budget.restart(5.0)
    assert 4.0 < budget.remaining() <= 5.0


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, -1.0, "soon", None, 10 ** 400])
def test_seconds_must_be_finite_and_not_negative(bad):
    with pytest.raises(ValueError, match="seconds"):
        Budget(bad)
    with pytest.raises(ValueError, match="timeout"):
        check_seconds(bad, "timeout")
