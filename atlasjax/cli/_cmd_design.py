"""`atlasjax design`: from a specification to a sized platform (docs/design.md)."""

from __future__ import annotations

import os
import sys

from .._config.platform import load_config
from .._design_case import default_design_config, run_design_case
from ._output import dump_json


def register(sub):
    p = sub.add_parser(
        "design",
        help="size layout, preload and motor torque so that the built parts meet a specification",
        description="For each candidate wheel type and count of [spec.choices]: the "
        "isotropic layout, the smallest preload with P(slip) <= [spec.requirements] "
        "slip_probability_max over the motion envelope for parts drawn from the "
        "[montecarlo.parameters] tolerances (an order-statistic 95 %% bound), the motor "
        "torque at the same probability, and an independent check. Writes report.md, "
        "summary.json and design.toml. Without --config: the built-in specification.",
    )
    p.add_argument(
        "--config",
        default=None,
        metavar="FILE.toml",
        help="platform, [spec] and [montecarlo.parameters] (docs/config.md)",
    )
    p.add_argument(
        "--samples",
        type=int,
        default=None,
        metavar="N",
        help="sizing parts ([spec.sizing] samples)",
    )
    p.add_argument(
        "--seed",
        type=int,
        default=None,
        metavar="N",
        help="seed of the sizing parts ([spec.sizing] seed)",
    )
    p.add_argument(
        "--out", default="design_out", metavar="DIR", help="output folder (default: %(default)s)"
    )
    p.add_argument("--json", action="store_true", help="print summary.json to stdout")
    p.add_argument("--no-progress", action="store_true", help="hide the progress lines")
    p.set_defaults(func=run)


def run(args) -> int:
    if "scipy.linalg" not in sys.modules:  # as `atlasjax montecarlo`: small batched solves
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    cfg = load_config(args.config) if args.config else default_design_config()

    def progress(msg):
        if not args.no_progress and not args.json:
            print(msg, file=sys.stderr, flush=True)

    s = run_design_case(cfg, args.out, samples=args.samples, seed=args.seed, progress=progress)
    if args.json:
        print(dump_json(s))
        return 0
    c = next(c for c in s["candidates"] if c["label"] == s["chosen"])
    v = c["verification"]["slip"]
    print(
        f"chosen: {c['label']}: preload {c['preload_n']:.6g} N, motor torque "
        f"{c['motor_torque_n_m']:.6g} N m, wheel speed {c['wheel_speed_rad_s']:.5g} rad/s"
    )
    print(
        f"P(slip) on {v['samples']} independent parts: {v['share']:.4%} "
        f"[{v['low']:.4%}, {v['high']:.4%}] (target {s['spec']['slip_probability_max']:.4%})"
    )
    for k, f in s["files"].items():
        print(f"{k}: {f}")
    return 0
