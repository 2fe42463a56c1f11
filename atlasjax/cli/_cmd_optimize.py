"""`atlasjax optimize`: differentiable layout optimisation.

Without arguments it runs the **flagship study**: the three-wheel Atlas demonstrator
layout with standard wheels (`thesis_atlas_params`, coupled vibration model, C = 8500 N s/m,
elevation 40°, gravity on) is optimised over its shared contact elevation, shared actuation
tilt and shared contact stiffness and damping, for the documented duty cycle of
optimize/README.md, under the collision, rest-on-wheels and σ_min constraints. The same
study is `examples/optimize_flagship.toml`.

`--config FILE` runs the file's platform (the same tables as every command, merged onto
its `preset`) with its `[optimize]` section merged over the flagship study (docs/config.md,
"[optimize]"); `--steps` overrides `[optimize.optimizer] steps`. With a `[robust]` section
every objective term becomes a risk measure over parts drawn from the file's
`[montecarlo.parameters]` tolerances (docs/robust.md).

Writes to `--out` (default `optimize_out`): `result.json`, `history.csv`,
`convergence.png`, `layout.png`, `vibration.png`, `report.md`, the checkpoint, and
`config_used.toml` (reloadable with `--config`). Exit codes: 0 ok; 2 bad input (message
names the key); 3 non-finite objective (message names term and variables; the last good
checkpoint is kept).
"""

from __future__ import annotations

import sys
import time

from .._config.optimize import FLAGSHIP, build_study
from .._config.platform import dumps_toml, load_config, resolve
from .._config.robust import build_robust
from .._errors import ConfigError
from .._status import Status
from ._output import dump_json, ensure_dir

EXIT_NONFINITE = 3


def register(sub):
    p = sub.add_parser(
        "optimize",
        help="differentiable layout optimisation (the main job: run with no arguments)",
        description="Optimise wheel layout, wheel type and compliance by gradients through "
        "the kinematics and the simulator. Without arguments: the flagship study (the "
        "three-wheel Atlas demonstrator layout, standard wheels, coupled vibration model), "
        "under 2 minutes on 2 cores. Writes result.json, history.csv, report.md and PNG plots.",
    )
    p.add_argument("--config", default=None, metavar="FILE.toml", help="study config (TOML)")
    p.add_argument("--out", default="optimize_out", metavar="DIR", help="output folder")
    p.add_argument("--resume", action="store_true", help="continue from DIR's checkpoint")
    p.add_argument("--json", action="store_true", help="print result.json to stdout")
    p.add_argument("--steps", type=int, default=None, metavar="N", help="optimiser steps")
    p.add_argument(
        "--stop-after",
        type=int,
        default=None,
        metavar="K",
        help="stop after step K as if interrupted (a checkpoint is written; --resume continues)",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.set_defaults(func=run)


def run(args) -> int:
    t_start = time.perf_counter()
    if args.steps is not None and args.steps < 1:
        raise ConfigError(f"`--steps` must be >= 1, got {args.steps}.")
    config = load_config(args.config) if args.config else resolve(FLAGSHIP)
    problem, opt, study = build_study(config, steps=args.steps)
    robust = build_robust(config, problem)
    cfg = {**config.echo(), "optimize": study}
    import numpy as np

    from .._optimize.report import report_markdown, result_dict, vibration_traces, write_plots
    from .._optimize.run import NonFiniteObjectiveError, optimize, write_history_csv

    out = ensure_dir(args.out)
    try:
        res = optimize(
            problem if robust is None else robust,
            opt,
            out_dir=out,
            resume=args.resume,
            max_steps=args.stop_after,
            progress=not args.json,
        )
    except NonFiniteObjectiveError as e:
        code = int(Status.NONFINITE)
        print(
            f"atlasjax optimize: error (status {code}, {Status(code).message}): {e}",
            file=sys.stderr,
        )
        return EXIT_NONFINITE
    except ValueError as e:
        if args.resume:
            raise ConfigError(str(e)) from e
        raise
    write_history_csv(res, out / "history.csv")
    timing = {"optimize": res.wall_time_s, "first_call": res.first_call_s}
    files = []
    if not args.no_plots:
        t0 = time.perf_counter()
        traces, Oms, phase = vibration_traces(problem, res, cfg)
        timing["trace_peaks"] = {k: float(np.max(v[2])) for k, v in traces.items()}
        files = write_plots(out, problem, res, traces, (Oms, phase))
        timing["plots"] = time.perf_counter() - t0
    timing["total"] = time.perf_counter() - t_start
    result = result_dict(problem, res, cfg, timing)
    if robust is not None:  # the terms reported are the risk measures over the parts
        import dataclasses

        result["robust"] = {
            **dataclasses.asdict(robust.spec),
            "spreads": [s.path for s in robust.model.spreads],
            "terms_are": "risk measures over the sampled parts (docs/robust.md)",
        }
    dump_json(result, out / "result.json")
    (out / "config_used.toml").write_text(dumps_toml(cfg))
    (out / "report.md").write_text(report_markdown(result, files))
    if args.json:
        print(dump_json(result))
    else:
        print(report_markdown(result, files))
        print(f"outputs in {out}/")
    return 0
