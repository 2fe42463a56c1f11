"""Robust design study: the Atlas flagship optimised for the parts that will be built.

Starts from the flagship study (`atlasjax optimize`, optimize/README.md) under the default
Monte Carlo tolerances (`atlasjax montecarlo`: placement 0.5° 1σ, stiffnesses 10 %,
roundness, friction, ...). Finds the nominal-optimal design (the flagship optimisation) and
the robust-optimal one (every term as the smooth CVaR_0.95 of its bad tail over S sampled
parts per step, common random numbers, plus P(slip margin < 0) ≤ 1 %), then evaluates both
on an independent Monte Carlo (another seed, 10⁴ parts by default) and writes report.md,
summary.json, histograms.png and the samples (evaluation_samples.npz).

    python optimize/robust_atlas.py [--out DIR] [--samples S] [--eval-samples N] [--steps K]

Runs with no arguments in a few minutes on a 2-core machine.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np


def build(samples: int, steps: int | None, seed: int = 0):
    """(nominal problem, robust problem, optimiser settings) of the study."""
    import atlasjax as aj

    problem, config, *_ = aj.build_optimize_study(aj.FLAGSHIP_STUDY)
    mc = aj.default_montecarlo_config()
    if steps is not None:
        import dataclasses

        config = dataclasses.replace(config, steps=int(steps))
    # the spreads' scales are absolute (relative tolerances were resolved against the
    # Monte Carlo platform, whose values are the flagship's start values)
    spreads = mc.model.spreads
    spec = aj.RobustSpec(
        samples=samples,
        chunk_size=min(samples, 32),
        seed=seed,
        measure="cvar",
        beta=0.95,
        chance=(aj.ChanceConstraint("slip_margin", 0.0, 0.01),),
    )
    return problem, aj.RobustProblem(problem, spreads, spec), config


def main(argv=None) -> int:
    import atlasjax as aj
    from atlasjax._robust.study import compare_designs, write_outputs

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="optimize_out/robust_atlas")
    ap.add_argument("--samples", type=int, default=16, help="parts per optimisation step")
    ap.add_argument("--eval-samples", type=int, default=10000, help="independent parts")
    ap.add_argument("--eval-seed", type=int, default=1)
    ap.add_argument("--steps", type=int, default=None, help="optimiser steps (both designs)")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    nominal, robust, config = build(args.samples, args.steps)
    print(f"nominal optimisation ({config.steps} steps) ...")
    r_nom = aj.optimize(nominal, config, progress=True)
    print(f"robust optimisation ({config.steps} steps, {args.samples} parts per step) ...")
    r_rob = aj.optimize(robust, config, progress=True)
    designs = {
        "start": np.asarray(nominal.space.initial_vector()),
        "nominal": r_nom.x,
        "robust": r_rob.x,
    }
    print(f"independent Monte Carlo: {args.eval_samples} parts, seed {args.eval_seed} ...")
    cmp, samples = compare_designs(
        robust, designs, num_samples=args.eval_samples, seed=args.eval_seed
    )
    variables = {
        k: {d: _fmt(k, cmp[d]["design"][k]) for d in cmp} for k in cmp["nominal"]["design"]
    }
    summary = {
        "study": "Atlas flagship (atlasjax optimize) under the default Monte Carlo tolerances",
        "spreads": [s.path for s in robust.model.spreads],
        "robust_objective": "every term as the smooth CVaR_0.95 of its bad tail; "
        "P(slip_margin < 0 N) <= 1 % (smooth surrogate)",
        "optimisation_samples": args.samples,
        "optimisation_seed": robust.spec.seed,
        "optimisation_steps": config.steps,
        "evaluation_samples": args.eval_samples,
        "evaluation_seed": args.eval_seed,
        "headline_terms": ["vibration", "xi", "slip_margin"],
        "comparison": cmp,
        "design_variables": variables,
        "optimiser": {
            "nominal": {
                "steps": r_nom.num_steps,
                "reason": r_nom.reason,
                "wall_s": r_nom.wall_time_s,
            },
            "robust": {
                "steps": r_rob.num_steps,
                "reason": r_rob.reason,
                "wall_s": r_rob.wall_time_s,
            },
        },
        "wall_s": time.perf_counter() - t0,
    }
    out = Path(args.out)
    write_outputs(out, summary, samples)
    print((out / "report.md").read_text())
    return 0


def _fmt(name, v):
    if name.startswith(("elevation", "tilt", "azimuth", "roller_angle")):
        return f"{math.degrees(v):.3f} deg"
    return f"{v:.6g}"


if __name__ == "__main__":
    raise SystemExit(main())
