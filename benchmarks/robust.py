"""Robust design: the cost of one robust optimiser step against nominal steps.

A robust step over S parts evaluates the flagship objective on S perturbed platforms and
takes the gradient through all of them (`RobustProblem`). The baseline is what a user would
do without batching: S nominal steps, one per part. The row's figure is the gain
S·t_nominal / t_robust on the same cores, against the target `robust_step`
(benchmarks/targets.py). Both sides are timed the same way: compiled once, one warm-up call,
min over repeats; compile times beside.
"""

from __future__ import annotations

import time

import jax
import jax.numpy as jnp

from ._common import Case
from .targets import TARGETS


def _flagship():
    import atlasjax as aj

    problem = aj.optimize.build_study(aj.optimize.FLAGSHIP)[0]
    mc = aj.montecarlo.default_config()
    return problem, mc.model.spreads


def _time_step(problem, X, coeffs, repeat):
    t0 = time.perf_counter()
    jax.block_until_ready(problem.value_and_grad(X, coeffs))  # compile + first call
    first = time.perf_counter() - t0
    runs = []
    for _ in range(repeat):
        t = time.perf_counter()
        jax.block_until_ready(problem.value_and_grad(X, coeffs))
        runs.append(time.perf_counter() - t)
    return first, min(runs)


def run(quick: bool) -> list[Case]:
    import atlasjax as aj

    problem, spreads = _flagship()
    X = jnp.atleast_2d(problem.space.initial_vector())
    c = problem.unit_coefficients()
    rep = 3 if quick else 5
    first_n, t_nom = _time_step(problem, X, c, rep)
    cases = [
        Case(
            "robust",
            "nominal flagship step",
            "value and gradient, 1 start",
            f"{1e3 * t_nom:.1f} ms",
            "",
            None,
            note=f"compile + first call {first_n:.1f} s",
        )
    ]
    for S in (16,) if quick else (64, 256):
        rp = aj.robust.RobustProblem(
            problem, spreads, aj.robust.RobustSpec(samples=S, chunk_size=min(S, 64))
        )
        cr = rp.unit_coefficients()
        first_r, t_rob = _time_step(rp, X, cr, max(1, rep - 2))
        gain = S * t_nom / t_rob
        cases.append(
            Case(
                "robust",
                f"robust step, S = {S}",
                f"{S} parts, CVaR_0.95 of every term",
                f"{t_rob:.3f} s",
                f"{S} nominal steps {S * t_nom:.3f} s",
                gain,
                **TARGETS["robust_step"].fields(),
                note=f"compile + first call {first_r:.1f} s; ratio = S nominal steps / one "
                "robust step (min over repeats, same cores)",
                extra={"samples": S, "robust_step_s": t_rob, "nominal_step_s": t_nom},
            )
        )
    return cases
