"""`atlasjax validate`: roller-level MuJoCo model against atlasjax, side by side.

Runs the cases of `atlasjax._validate` (Atlas 40° and 20° with standard wheels at
irrational speed ratios, Mecanum 45°, a four-wheel layout) on both simulators, sweeps
MuJoCo's time step and contact time constant, and writes report.md, summary.json and PNG
plots into --out. `--quick` runs a reduced set (about 1-2 minutes on two cores).

Exit codes: 0 every target met; 1 a target missed (the report says which and by how much);
2 bad input; 4 MuJoCo is not installed (pip install 'atlasjax[mujoco]').
"""

from __future__ import annotations

import sys

from tqdm import tqdm

from ._output import dump_json


def register(sub):
    p = sub.add_parser(
        "validate",
        help="compare atlasjax with a roller-level MuJoCo model (needs mujoco)",
        description="Run a roller-level MuJoCo model (atlasjax export-mjcf) and atlasjax side "
        "by side: mean sphere rate against J w, rate ripple, sphere-centre displacement "
        "(traces, spectra, peaks) for every wheel profile, and the convergence with MuJoCo's "
        "time step and contact softness. Writes report.md, summary.json and PNG plots.",
    )
    p.add_argument("--quick", action="store_true", help="reduced cases and sweep (1-2 min)")
    p.add_argument("--out", default="out/validate", metavar="DIR", help="output folder")
    p.add_argument("--json", action="store_true", help="print the verdicts as JSON")
    p.set_defaults(func=run)


def _total(quick: bool) -> int:
    from .._validate._cases import build_cases

    n = sum(len(c.profiles) for c in build_cases(quick))
    return n + (3 if quick else 8)


def run(args) -> int:
    try:
        import mujoco  # noqa: F401
    except ImportError:
        print(
            "atlasjax validate: error: needs the `mujoco` package "
            "(pip install 'atlasjax[mujoco]').",
            file=sys.stderr,
        )
        return 4
    from .._validate import run_validation

    bar = tqdm(
        total=_total(args.quick),
        desc="validate",
        unit="run",
        file=sys.stderr,
        disable=not sys.stderr.isatty(),
    )

    def progress(label):
        bar.set_postfix_str(label)
        bar.update(1)

    try:
        summary = run_validation(args.out, quick=args.quick, progress=progress)
    finally:
        bar.close()
    if args.json:
        print(
            dump_json(
                {
                    "verdicts": summary["verdicts"],
                    "wall_s": summary["wall_s"],
                    "all_targets_met": summary["all_targets_met"],
                }
            )
        )
    else:
        for v in summary["verdicts"]:
            print(v["sentence"])
        print(f"wrote {args.out}/report.md, summary.json and plots ({summary['wall_s']:.0f} s)")
    return 0 if summary["all_targets_met"] else 1
