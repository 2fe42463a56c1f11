"""Robust design study: the Atlas flagship optimised for the parts that will be built.

Starts from the flagship study (`atlasjax optimize`, optimize/README.md) under the default
Monte Carlo tolerances (`atlasjax montecarlo`: placement 0.5° 1σ, stiffnesses 10 %,
roundness, friction, ...). Stage 1 is the flagship's nominal optimisation. From its result,
with its term weighting and the same optimiser settings, stage 2 runs twice: the nominal
objective (the nominal design) and the robust one (the robust design: every term as the
smooth CVaR_0.95 of its bad tail over S sampled parts, common random numbers, plus
P(slip margin < 0) ≤ 1 %). Both designs are then judged on an independent Monte Carlo
(another seed, 10⁴ parts by default, the same parts for every design) and the study writes
report.md, summary.json, histograms.png and the samples (evaluation_samples.npz).

    python optimize/robust_atlas.py [--out DIR] [--samples S] [--eval-samples N] [--steps K]
                                    [--resample-every n] [--keep]

Runs with no arguments in a few minutes on a 2-core machine. With `--keep` the run's
summary is kept as optimize/robust_atlas.json and docs/robust.md quotes its report between
`<!-- robust:begin -->` and `<!-- robust:end -->` (`render`);
tests/test_robust_quote.py checks that the quote equals the rendering of the kept run.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import platform
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
KEPT = ROOT / "optimize" / "robust_atlas.json"
DOCS = ROOT / "docs" / "robust.md"
BEGIN, END = "<!-- robust:begin -->", "<!-- robust:end -->"

#: stage 1 runs the flagship's optimiser settings for 1500 steps at most (the stopping rule
#: may end it sooner; the former default of 150 steps stopped short: the nominal loss still
#: fell from -0.031 to -0.079 by 1500 steps, docs/robust.md)
STAGE1_STEPS = 1500
#: stage 2 (both designs): a refinement from the stage-1 optimum
REFINE_STEPS, REFINE_LR = 150, 0.01


def build(samples: int, steps: int | None, seed: int = 0, resample_every: int = 0):
    """(nominal problem, robust problem, stage-1 optimiser settings) of the study."""
    import atlasjax as aj

    problem, config, *_ = aj.optimize.build_study(aj.optimize.FLAGSHIP)
    mc = aj.montecarlo.default_config()
    config = dataclasses.replace(config, steps=int(STAGE1_STEPS if steps is None else steps))
    # the spreads' scales are absolute (relative tolerances were resolved against the
    # Monte Carlo platform, whose values are the flagship's start values)
    spreads = mc.model.spreads
    spec = aj.robust.RobustSpec(
        samples=samples,
        chunk_size=min(samples, 32),
        seed=seed,
        resample_every=resample_every,
        measure="cvar",
        beta=0.95,
        chance=(aj.robust.ChanceConstraint("slip_margin", 0.0, 0.01),),
    )
    return problem, aj.robust.RobustProblem(problem, spreads, spec), config


def main(argv=None) -> int:
    import atlasjax as aj

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="optimize_out/robust_atlas")
    # 128, not 32: CVaR_0.95 over 32 fixed parts rests on fewer than two of them, and the
    # robust optimiser fitted those: with 32 the robust design came out significantly worse
    # than the nominal one on the independent parts (docs/robust.md)
    ap.add_argument("--samples", type=int, default=128, help="parts per optimisation step")
    ap.add_argument(
        "--resample-every", type=int, default=0, help="new parts every n steps (0: never)"
    )
    ap.add_argument("--eval-samples", type=int, default=10000, help="independent parts")
    ap.add_argument("--eval-seed", type=int, default=1)
    ap.add_argument(
        "--steps", type=int, default=None, help=f"stage-1 steps (default {STAGE1_STEPS})"
    )
    ap.add_argument(
        "--refine-steps", type=int, default=REFINE_STEPS, help="stage-2 steps (both designs)"
    )
    ap.add_argument("--keep", action="store_true", help="keep the run and quote it")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    nominal, robust, config = build(args.samples, args.steps, resample_every=args.resample_every)
    # Stage 1: the flagship's nominal optimisation, run to convergence. Stage 2, from its
    # result and with its term scales (the same weighting), twice with the same refinement
    # settings: the nominal objective (the nominal design) and the robust one (the robust
    # design), so that both designs have had the same steps. Started from the flagship's
    # start instead, the robust optimiser settles in another local minimum whose robust
    # loss is higher than the nominal optimum's on the optimiser's own parts
    # (docs/robust.md): the comparison would then measure the basin, not robustness.
    # the stopping rule off in stage 2: both designs get exactly the same steps of the same
    # Adam refinement, from the one stage-1 optimum (one start)
    refine = dataclasses.replace(
        config,
        method="adam",
        num_starts=1,
        steps=int(args.refine_steps),
        learning_rate=REFINE_LR,
        checkpoint_every=0,
        gtol=0.0,
        ftol=0.0,
    )
    print(f"nominal optimisation, stage 1 ({config.steps} steps) ...")
    r_nom0 = aj.optimize.optimize(nominal, config, progress=True)
    x1 = np.asarray(r_nom0.x)[None]
    print(f"nominal optimisation, stage 2 ({refine.steps} steps) ...")
    r_nom = aj.optimize.optimize(nominal, refine, progress=True, x0=x1, scales=r_nom0.scales)
    print(f"robust optimisation, stage 2 ({refine.steps} steps, {args.samples} parts/step) ...")
    r_rob = aj.optimize.optimize(robust, refine, progress=True, x0=x1, scales=r_nom0.scales)
    designs = {
        "start": np.asarray(nominal.space.initial_vector()),
        "nominal": r_nom.x,
        "robust": r_rob.x,
    }
    print(f"independent Monte Carlo: {args.eval_samples} parts, seed {args.eval_seed} ...")
    cmp, samples = aj.robust.compare_designs(
        robust, designs, num_samples=args.eval_samples, seed=args.eval_seed
    )
    names = list(robust.term_names)
    weights = robust.weights()
    scales = {k: float(r_nom0.scales[i]) for i, k in enumerate(names)}
    scores = aj.robust.objective_scores(cmp, weights, scales)
    senses = {k: robust.objective.sense(k) for k in names}
    d, lo, hi = aj.robust.paired_score_difference(
        samples["robust"], samples["nominal"], names, senses, weights, scales, seed=args.eval_seed
    )
    scores["difference"] = {"difference": d, "low": lo, "high": hi}
    paired = {}
    for k in ("vibration", "xi", "slip_margin"):
        j = names.index(k)
        q = 0.95 if robust.objective.sense(k) > 0 else 0.05
        d, lo, hi = aj.robust.paired_quantile_difference(
            samples["robust"][:, j], samples["nominal"][:, j], q, seed=args.eval_seed
        )
        paired[k] = {"quantile": q, "difference": d, "low": lo, "high": hi}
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
        "resample_every": robust.spec.resample_every,
        "optimisation_steps": {"stage_1": config.steps, "stage_2": refine.steps},
        "refine_learning_rate": REFINE_LR,
        "evaluation_samples": args.eval_samples,
        "evaluation_seed": args.eval_seed,
        "headline_terms": ["vibration", "xi", "slip_margin"],
        "comparison": cmp,
        "scores": scores,
        "score_scales": scales,
        "paired_differences": paired,
        "design_variables": variables,
        "optimiser": {
            "nominal_stage_1": {
                "method": config.method,
                "starts": config.num_starts,
                "steps": r_nom0.num_steps,
                "reason": r_nom0.reason,
                "loss": r_nom0.value,
                "wall_s": r_nom0.wall_time_s,
            },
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
    aj.robust.write_outputs(out, summary, samples)
    print((out / "report.md").read_text())
    if args.keep:
        summary["meta"] = {
            "command": "python optimize/robust_atlas.py --keep",
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "arguments": {k: v for k, v in vars(args).items() if k != "keep"},
        }
        KEPT.write_text(json.dumps(summary, indent=1, default=float) + "\n")
        DOCS.write_text(quoted(DOCS.read_text(), json.loads(KEPT.read_text())))
        print(f"kept {KEPT.relative_to(ROOT)}; quoted in {DOCS.relative_to(ROOT)}")
    return 0


def render(summary: dict) -> str:
    """The kept run as docs/robust.md quotes it: its provenance, then the study's own
    report (`aj.robust.report_markdown`, every sentence computed from the summary) with
    its headings one level down."""
    import atlasjax as aj

    m = summary["meta"]
    o = summary["optimiser"]
    s1 = o["nominal_stage_1"]
    head = (
        f"Kept run (`{m['command']}`, {m['cpus']} CPUs, {m['date']}, {summary['wall_s']:.0f} s "
        f"wall). Stage 1: {s1['method']}, {s1['starts']} starts, {s1['reason']} after "
        f"{s1['steps']} steps; stage 2: {o['nominal']['steps']} Adam steps for each design "
        f"(nominal: {o['nominal']['reason']}; robust: {o['robust']['reason']})."
    )
    body = aj.robust.report_markdown(summary).split("\n")
    body = [("#" + ln if ln.startswith("#") else ln) for ln in body[1:]]  # drop the title
    body = [ln for ln in body if not ln.startswith("Histograms:")]
    return head + "\n" + "\n".join(body).rstrip() + "\n"


def quoted(text: str, summary: dict) -> str:
    a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
    return text[:a] + "\n" + render(summary) + text[b:]


def _fmt(name, v):
    if name.startswith(("elevation", "tilt", "azimuth", "roller_angle")):
        return f"{math.degrees(v):.3f} deg"
    return f"{v:.6g}"


if __name__ == "__main__":
    raise SystemExit(main())
