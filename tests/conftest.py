"""Shared fixtures: the solver tables are built (or loaded from the cache) once per test session."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def solver_tables():
    from rubikbot.solver import tables

    return tables.load()
