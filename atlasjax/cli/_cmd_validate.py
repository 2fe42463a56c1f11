"""`atlasjax validate`: roller-level MuJoCo model against atlasjax, side by side.

Runs the cases of `atlasjax._validate` (Atlas 40° and 20° with standard wheels at
irrational speed ratios, Mecanum 45°, a four-wheel layout) on both simulators, sweeps
MuJoCo's time step and contact time constant, and writes report.md, summary.json and PNG
plots into --out. `--quick` runs a reduced set (about 1-2 minutes on two cores).

`--design design.toml` checks a design instead: that platform and its starting point
(`--start`, a platform config file or a preset name; default the design's own preset) run the
optimiser's constant-speed duty motions in MuJoCo, with the platforms' contact compliance
exported, and in atlasjax, like for like (`atlasjax._validate._design`): the same preload on
both platforms (`--preload`, default sized so that every contact stays pressed), metrics over
the same window after the start transient (`--settle`, `--t-end`). Prints and writes
summary.json: peak |ΔR|, per-axis peak-to-peak, mean rates, contacts, the improvement ratios
start/design in both engines and per motion the verdict (confirmed within 10 % or not).

Exit codes: 0 every target met (with --design: every improvement confirmed); 1 a target
missed (the report says which and by how much);
2 bad input; 4 MuJoCo is not installed (pip install 'atlasjax[mujoco]').
"""

from __future__ import annotations

import sys
from pathlib import Path

from tqdm import tqdm

from .._config.platform import SIM_PRESETS, load_config
from .._errors import ConfigError
from .._validate import run_validation
from .._validate._cases import build_cases
from .._validate._design import design_motions, summary_lines, validate_design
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
    p.add_argument(
        "--design",
        default=None,
        metavar="FILE.toml",
        help="check this platform config (e.g. an optimiser's design.toml) against --start",
    )
    p.add_argument(
        "--start",
        default=None,
        metavar="FILE.toml|PRESET",
        help="the starting point of --design: a platform config or a preset name (default: "
        "the design's preset)",
    )
    p.add_argument(
        "--t-end",
        type=float,
        default=None,
        metavar="S",
        help="with --design: simulated seconds per motion (default: the settle time + 1 s)",
    )
    p.add_argument(
        "--settle",
        default="auto",
        metavar="auto|S",
        help="with --design: seconds left out before the metrics' window (default auto: the "
        "platforms' slowest mode has decayed to 1e-3)",
    )
    p.add_argument(
        "--preload",
        default="auto",
        metavar="auto|N",
        help="with --design: preload [N] on both platforms along the sum of their contact "
        "directions, on top of their own load (default auto: 1.5x the least that keeps "
        "every atlasjax normal force >= 0)",
    )
    p.set_defaults(func=run)


def _total(quick: bool) -> int:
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
    if args.design is not None:
        return _run_design(args)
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


def _load_start(start, design_cfg):
    if start is None:
        return load_config(None, preset=design_cfg.preset), design_cfg.preset
    if Path(start).is_file():
        return load_config(start), start
    if start in SIM_PRESETS:
        return load_config(None, preset=start), start
    raise ConfigError(
        f"`--start` {start!r} is neither a config file nor a preset ({', '.join(SIM_PRESETS)})."
    )


def _option(value, flag):
    if value == "auto":
        return value
    try:
        v = float(value)
    except ValueError:
        raise ConfigError(f"`{flag}` must be 'auto' or a number, got {value!r}.") from None
    if not (v >= 0 and v < float("inf")):
        raise ConfigError(f"`{flag}` must be a non-negative number, got {value!r}.")
    return v


def _run_design(args) -> int:
    design = load_config(args.design)
    start, start_src = _load_start(args.start, design)
    settle = _option(args.settle, "--settle")
    preload = _option(args.preload, "--preload")
    if args.t_end is not None and not (args.t_end > 0 and args.t_end < float("inf")):
        raise ConfigError(f"`--t-end` must be a positive number of seconds, got {args.t_end!r}.")
    if args.t_end is not None and settle != "auto" and not args.t_end > settle:
        raise ConfigError(
            f"`--t-end` ({args.t_end:g} s) must be longer than `--settle` ({settle:g} s): the "
            "metrics are taken over [settle, t_end]."
        )
    bar = tqdm(
        total=2 * len(design_motions()),
        desc="validate --design",
        unit="run",
        file=sys.stderr,
        disable=not sys.stderr.isatty(),
    )

    def progress(label):
        bar.set_postfix_str(label)
        bar.update(1)

    try:
        summary = validate_design(
            design.params,
            start.params,
            t_end=args.t_end,
            settle=settle,
            preload=preload,
            progress=progress,
        )
    except ValueError as e:
        raise ConfigError(str(e)) from e
    finally:
        bar.close()
    summary["design"] = str(args.design)
    summary["start"] = str(start_src)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    text = dump_json(summary, out / "summary.json")
    lines = summary_lines(summary)
    (out / "report.md").write_text(
        f"# Design check: {args.design} against {start_src}\n\n"
        + "\n".join(f"- {line}" for line in lines)
        + "\n"
    )
    if args.json:
        print(text)
    else:
        for line in lines:
            print(line)
        print(f"wrote {out}/summary.json and report.md ({summary['wall_s']:.0f} s)")
    return 0 if summary["all_confirmed"] else 1
