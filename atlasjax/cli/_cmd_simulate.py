"""`atlasjax simulate`: run one simulation (thesis chapter 3) and write its time series,
plots and a JSON summary.

Without arguments it runs the thesis' orthogonal verification case (§3.2.1) with
K = 188 208 N/m and C = 8 500 N·s/m at constant wheel speeds ω = (0.1, 1.2, 0.3) rad/s
for 10 s (thesis Fig. 3.12, docs/model.md F14). `--preset` picks another built-in
case, `--config` a TOML file in the schema of docs/config.md (merged onto the preset).

The case itself (compile, run, outputs, summary) is `atlasjax._simulation_case.run_simulation_case`;
this module parses the arguments, shows progress and prints. Progress (tqdm, on stderr,
only on a terminal): one bar over the phases (build the model,
compile, which dominates short runs, simulate, write outputs) and, while the compiled scan
runs, a second bar over the simulated time fed by `simulate(progress=...)` (a
`jax.debug.callback` about 100 times per run). JAX does not keep programs with host
callbacks in its persistent compilation cache, so the second bar is shown only for long runs
(`LONG_RUN_STEPS`) or with the cache off: a short run's second start loads its program
instead of compiling it. The summary reports the compile and run times separately.

Exit codes: 0 ok; 2 bad input (`ConfigError`, message names the table and key); 3 the
simulation failed (status ≠ 0: the message goes to stderr, all outputs but the plots of a
non-finite trajectory are still written; after a non-finite solve the peak and margin
entries of the summary are null).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
from tqdm import tqdm

from .._config.platform import SIM_PRESETS, load_config
from .._simulation_case import run_simulation_case
from ._output import dump_json

EXIT_SIMULATION_FAILED = 3


def register(sub):
    p = sub.add_parser(
        "simulate",
        help="simulate the platform dynamics and roller-induced vibration (thesis ch. 3)",
        description="Simulate a sphere driven by omnidirectional wheels: rigid-body motion "
        "and roller-induced vibration (thesis ch. 3). Without arguments: the orthogonal "
        "verification case, K = 188208 N/m, C = 8500 N s/m, w = (0.1, 1.2, 0.3) rad/s, "
        "10 s (cf. thesis Fig. 3.12). Writes timeseries.csv/.npz, summary.json, "
        "config_used.toml and PNG plots to --out.",
    )
    p.add_argument(
        "--config",
        default=None,
        metavar="FILE.toml",
        help="simulation config (schema: docs/config.md; examples: examples/simulate_*.toml)",
    )
    p.add_argument(
        "--preset",
        default=None,
        metavar="NAME",
        help=f"built-in case / base of --config: {' | '.join(SIM_PRESETS)} (default orthogonal)",
    )
    p.add_argument(
        "--out", default="out/simulate", metavar="DIR", help="output folder (out/simulate)"
    )
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument(
        "--t-end",
        type=float,
        default=None,
        metavar="S",
        help="simulated time [s], overrides [run] t_end_s",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.set_defaults(func=run)


def run(args) -> int:
    phases = ["build model", "compile", "simulate", "write outputs"]
    with tqdm(total=len(phases), desc="simulate", unit="phase", disable=None) as bar:
        bar.set_postfix_str(phases[0])
        cfg = load_config(args.config, preset=args.preset, t_end=args.t_end).build()

        def on_phase(name):
            bar.update(1)
            bar.set_postfix_str(name)

        with tqdm(total=100, desc="  simulated", unit="macro step", disable=None) as inner:

            def progress(done, total):
                if done > inner.n:
                    inner.total = total
                    inner.update(done - inner.n)

            case = run_simulation_case(
                cfg, args.out, plots=not args.no_plots, on_phase=on_phase, progress=progress
            )
        bar.update(1)
    summary = case.summary
    if args.json:
        print(dump_json(summary))
    else:
        _print_summary(summary, case.out)
    if summary["status"] != 0:
        print(
            f"atlasjax simulate: simulation failed (status {summary['status']}): "
            f"{summary['status_message']}",
            file=sys.stderr,
        )
        return EXIT_SIMULATION_FAILED
    return 0


def _num(x) -> str:
    return "nan" if x is None else f"{float(x):.6g}"


def _print_summary(s: dict, out: Path) -> None:
    def mm(x):
        x = float(x)
        return f"{x * 1e3:.6g} mm" if math.isfinite(x) else "nan"

    f = np.asarray(s["natural_frequencies_hz"], dtype=float)
    print(f"case: {s['title']}")
    print(f"status: {s['status']} ({s['status_message']})")
    print(
        f"simulated {s['t_simulated_s']:g} s in {s['num_steps']} steps "
        f"(compile {s['compile_time_s']:.2f} s, run {s['wall_time_s']:.3f} s)"
    )
    print(f"peak displacement |dR|:         {mm(s['peak_displacement_m'])}")
    print(f"peak elastic displacement:      {mm(s['peak_elastic_displacement_m'])}")
    print(f"smooth peak displacement:       {mm(s['smooth_peak_displacement_m'])}")
    print(
        f"sphere rate vs J omega:         mean error {s['mean_rate_error_percent']:.4g} %, "
        f"ripple peak {s['rate_ripple_peak_percent']:.4g} %, "
        f"peak-to-peak {s['rate_ripple_p2p_percent']:.4g} %"
    )
    print(f"min kinetic-slip margin:        {_num(s['min_slip_margin_n'])} N")
    print(f"contacts:                       {s['contacts']}")
    print(f"required preload:               {_num(s['required_preload_n'])} N")
    print(
        "natural frequencies [Hz]:       "
        + (", ".join(f"{v:.4g}" for v in f) if f.size else "none (rigid)")
    )
    if s["thesis_figures"]:
        refs = ", ".join(f"{k}: {v}" for k, v in s["thesis_figures"].items())
        print(f"thesis figures:                 {refs}")
    print(f"outputs in {out}/ (plots: {s['plots']})")
