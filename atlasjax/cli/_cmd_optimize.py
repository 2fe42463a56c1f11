"""`atlasjax optimize`: differentiable layout optimisation.

Without arguments it runs the **flagship study**: the three-wheel Atlas layout of thesis ch. 4
(R = 1.22 m) with standard wheels (`thesis_atlas_params`, coupled vibration model, C = 8500 N s/m,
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
`convergence.png`, `layout.png`, `vibration.png`, `report.md` (why and where the run
stopped, the distinct optima of a multi-start), the checkpoint, `config_used.toml`
(reloadable with `--config`) and `design.toml` (the optimised platform, for `simulate`,
`montecarlo`, `export-mjcf` and `validate`). Exit codes: 0 ok; 2 bad input (message
names the key); 3 non-finite objective (message names term and variables; the last good
checkpoint is kept).
"""

from __future__ import annotations

import sys

from .._config.optimize import FLAGSHIP
from .._config.platform import load_config, resolve
from .._optimize.report import report_markdown
from .._optimize.run import NonFiniteObjectiveError
from .._optimize_case import run_study
from .._status import Status
from ._output import dump_json

EXIT_NONFINITE = 3


def register(sub):
    p = sub.add_parser(
        "optimize",
        help="differentiable layout optimisation (the main job: run with no arguments)",
        description="Optimise wheel layout, wheel type and compliance by gradients through "
        "the kinematics and the simulator. Without arguments: the flagship study (the "
        "three-wheel Atlas layout of thesis ch. 4, standard wheels, coupled vibration model), "
        "run until its stopping rule or the step cap: under a minute on 2 cores "
        "(optimize/README.md). Writes result.json, history.csv, report.md (with why it "
        "stopped), design.toml (the optimised platform) and PNG plots.",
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
    config = load_config(args.config) if args.config else resolve(FLAGSHIP)
    try:
        result, files = run_study(
            config,
            args.out,
            steps=args.steps,
            resume=args.resume,
            stop_after=args.stop_after,
            plots=not args.no_plots,
            progress=not args.json,
        )
    except NonFiniteObjectiveError as e:
        code = int(Status.NONFINITE)
        print(
            f"atlasjax optimize: error (status {code}, {Status(code).message}): {e}",
            file=sys.stderr,
        )
        return EXIT_NONFINITE
    if args.json:
        print(dump_json(result))
    else:
        print(report_markdown(result, files))
        print(f"outputs in {args.out}/")
    return 0
