"""Timing helpers and the result record shared by the benchmark cases."""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import jax


@dataclass
class Timing:
    """Compile time and warm run time (min over repeats after one warm-up call) [s]."""

    compile_s: float  # tracing, lowering and XLA compile
    run_s: float
    runs: list = field(default_factory=list)
    lower_s: float | None = None  # tracing and lowering alone


def compile_and_time(fn, *args, repeat: int = 3, min_total_s: float = 0.0) -> tuple:
    """Compile `jax.jit(fn)` ahead of time, warm up once, time `repeat` calls.

    **Returns:** `(Timing, output of the last call)`.
    """
    t0 = time.perf_counter()
    lowered = jax.jit(fn).lower(*args)
    lower_s = time.perf_counter() - t0
    compiled = lowered.compile()
    compile_s = time.perf_counter() - t0
    out = jax.block_until_ready(compiled(*args))  # first call: warm-up
    runs = []
    while len(runs) < repeat or sum(runs) < min_total_s:
        t = time.perf_counter()
        out = jax.block_until_ready(compiled(*args))
        runs.append(time.perf_counter() - t)
        if len(runs) >= 50:
            break
    return Timing(compile_s, min(runs), runs, lower_s), out


def time_host(fn, *args, repeat: int = 1):
    """Time a host (NumPy/scipy) function: min over `repeat` calls after a warm-up call
    when `repeat` > 1 (long calls are timed once)."""
    if repeat > 1:
        fn(*args)
    runs = []
    out = None
    for _ in range(max(1, repeat)):
        t = time.perf_counter()
        out = fn(*args)
        runs.append(time.perf_counter() - t)
    return min(runs), out


@dataclass
class Case:
    """One row of the table: `ratio` compared with `target` by `sense` (">=" or "<="); a row
    with a target takes `target`, `sense`, `unit` and `target_key` from `benchmarks/targets.py`
    (`**TARGETS[key].fields()`)."""

    group: str
    name: str
    size: str
    ours: str
    baseline: str
    ratio: float | None
    target: float | None = None
    sense: str = ">="
    unit: str = "x"
    target_key: str | None = None  # the target's key in benchmarks/targets.py
    note: str = ""
    extra: dict = field(default_factory=dict)
    bound: str = ""  # what bounds the target, from this run's figures (`_bounds.annotate`)
    tried: str = ""  # what was tried against it

    @property
    def passed(self):
        if self.target is None or self.ratio is None:
            return None
        return self.ratio >= self.target if self.sense == ">=" else self.ratio <= self.target

    def to_dict(self):
        d = asdict(self)
        d["passed"] = self.passed
        return d


def fmt_s(t: float) -> str:
    if t >= 1:
        return f"{t:.2f} s"
    if t >= 1e-3:
        return f"{t * 1e3:.2f} ms"
    return f"{t * 1e6:.1f} us"


class Prepared:
    """A compiled function with its arguments: `compile_s`, and `run()` (blocking)."""

    def __init__(self, fn, *args):
        t0 = time.perf_counter()
        lowered = jax.jit(fn).lower(*args)
        self.lower_s = time.perf_counter() - t0
        self.compiled = lowered.compile()
        self.compile_s = time.perf_counter() - t0
        self.args = args
        self.out = None

    def run(self) -> float:
        t = time.perf_counter()
        self.out = jax.block_until_ready(self.compiled(*self.args))
        return time.perf_counter() - t


def interleave(preps, rounds: int = 5, min_total_s: float = 0.5, max_rounds: int = 50):
    """Warm up each prepared function once, then time them in alternation (A B A B ...) so
    that the two sides of a ratio see the same machine load; min over the rounds.

    **Returns:** list of `Timing` (one per prepared function).
    """
    for p in preps:
        p.run()  # warm-up call
    runs = [[] for _ in preps]
    k = 0
    while k < rounds or (min(sum(r) for r in runs) < min_total_s and k < max_rounds):
        for p, r in zip(preps, runs):
            r.append(p.run())
        k += 1
    return [Timing(p.compile_s, min(r), r, p.lower_s) for p, r in zip(preps, runs)]
