"""Monte-Carlo execution of one plan: many seeded trials on a backend, optionally over processes.

Trial i runs with the seed `trial_seeds(seed, trials)[i]` (numpy `SeedSequence(seed).spawn`), whatever
process runs it, so `workers=K` gives exactly the reports of `workers=1`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np


@dataclass(frozen=True)
class TrialSpec:
    """Everything a worker process needs to run trials (plain values, picklable)."""

    backend: str
    plan: Mapping[str, Any]
    """The plan document (`Plan.to_dict()`)."""
    facelets: str
    """The cube the robot starts from."""
    robot: str | None = None
    """Profile file (None: the default PR2)."""
    options: Mapping[str, Any] = field(default_factory=dict)
    """Backend options (e.g. errors=True)."""
    plan_key: str = ""
    """A digest of the plan document, so worker processes parse each plan once."""

    @classmethod
    def make(cls, backend: str, plan: Any, facelets: str, robot: str | None = None,
             options: Mapping[str, Any] | None = None) -> "TrialSpec":
        import hashlib
        import json

        doc = plan.to_dict() if hasattr(plan, "to_dict") else dict(plan)
        key = hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]
        return cls(backend, doc, facelets, robot, dict(options or {}), key)


def trial_seeds(seed: int, trials: int) -> list[int]:
    """Independent 64-bit seeds for trials 0..trials-1, derived from (seed, trial index)."""
    children = np.random.SeedSequence(seed).spawn(trials)
    return [int(c.generate_state(1, np.uint64)[0]) for c in children]


def random_turns(n: int, seed: int) -> tuple[str, ...]:
    """N random face turns (faces and amounts uniform, never the same face twice in a row)."""
    from rubikbot.cube import FACES

    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x52554249]))  # own stream, not trials'
    out: list[str] = []
    prev = ""
    for _ in range(n):
        face = prev
        while face == prev:
            face = FACES[int(rng.integers(6))]
        out.append(face + ("", "2", "'")[int(rng.integers(3))])
        prev = face
    return tuple(out)


_CACHE: dict[Any, Any] = {}


def _backend_for(spec: TrialSpec):
    """One open backend and the plan per process and spec (workers run many chunks)."""
    key = (spec.backend, spec.robot, tuple(sorted(spec.options.items())))
    entry = _CACHE.get(key)
    if entry is None:
        from rubikbot import backends
        from rubikbot.motion.model import load_model

        model = load_model(spec.robot)
        backend = backends.get(spec.backend)(model, **dict(spec.options))
        backend.open()
        entry = _CACHE[key] = backend
    return entry


def run_chunk(spec: TrialSpec, items: Sequence[tuple[int, int]]) -> list[tuple[int, dict[str, Any]]]:
    """Run trials [(index, seed), ...]; returns [(index, report dict), ...]."""
    from rubikbot.cube import Cube
    from rubikbot.motion.plan import Plan

    backend = _backend_for(spec)
    key = ("plan", spec.plan_key or id(spec.plan))
    plan = _CACHE.get(key)
    if plan is None:
        plan = _CACHE[key] = Plan.from_dict(dict(spec.plan))
    cube = Cube.from_facelets(spec.facelets)
    return [(i, backend.run(plan, cube, seed=s).to_dict()) for i, s in items]


def close_all() -> None:
    for key, value in _CACHE.items():
        if key[0] != "plan":
            value.close()
    _CACHE.clear()


def run_trials(spec: TrialSpec, trials: int, seed: int, workers: int = 1,
               advance: Callable[[int], Any] | None = None) -> list[Any]:
    """Reports of `trials` executions, in trial order. `advance(n)` is called as trials finish."""
    from rubikbot.backends.base import Report

    seeds = trial_seeds(seed, trials)
    items = list(enumerate(seeds))
    step = advance or (lambda n: None)
    results: dict[int, dict[str, Any]] = {}
    if workers <= 1 or trials <= 1:
        try:
            for item in items:
                for i, rep in run_chunk(spec, [item]):
                    results[i] = rep
                step(1)
        finally:
            close_all()
    else:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor, as_completed

        size = max(1, min(50, trials // (workers * 8) or 1))
        chunks = [items[k:k + size] for k in range(0, len(items), size)]
        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
            futures = {pool.submit(run_chunk, spec, chunk): len(chunk) for chunk in chunks}
            for fut in as_completed(futures):
                for i, rep in fut.result():
                    results[i] = rep
                step(futures[fut])
    return [Report.from_dict(results[i]) for i in range(trials)]
