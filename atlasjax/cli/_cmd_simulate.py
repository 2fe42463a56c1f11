"""`atlasjax simulate`: run one simulation (thesis chapter 3) and write its time series,
plots and a JSON summary.

Without arguments it runs the thesis' orthogonal verification case (§3.2.1) with
K = 188 208 N/m and C = 8 500 N·s/m at constant wheel speeds ω = (0.1, 1.2, 0.3) rad/s
for 10 s (thesis Fig. 3.12, docs/model.md F14). `--preset` picks another built-in
case, `--config` a TOML file in the schema of docs/config.md (merged onto the preset).

Progress (tqdm, on stderr, only on a terminal): one bar over the phases (build the model,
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
import time
from pathlib import Path

import jax
import numpy as np
from tqdm import tqdm

from .._config.check import simulation_checks
from .._config.limits import contacts_verdict, roller_pass
from .._config.platform import SIM_PRESETS, dumps_toml, load_simulation_config
from .._errors import ConfigError
from .._io.thesis_figures import thesis_figures
from .._io.timeseries import timeseries_columns, write_timeseries
from .._kinematics import no_slip_condition
from .._kinematics import status_message as kinematic_status_message
from .._simulate import STATUS_NONFINITE, simulate
from .._simulate import status_message as simulation_status_message
from .._vibration import modal_analysis
from ._output import dump_json, ensure_dir

EXIT_SIMULATION_FAILED = 3
_RESULT_KEYS = (
    "peak_displacement_m",
    "peak_elastic_displacement_m",
    "smooth_peak_displacement_m",
    "smooth_peak_elastic_m",
    "min_slip_margin_n",
    "required_normal_forces_n",
    "required_preload_n",
    "max_dynamic_normal_force_n",
    "mean_rolling_rate_rad_s",
    "mean_rate_error_percent",
    "rate_ripple_peak_percent",
    "rate_ripple_p2p_percent",
)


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


# --------------------------------------------------------------------------------------


#: the bar the running simulation reports to (set by `run`; the compiled program calls the
#: module-level hook, so cached compilations stay valid across runs)
_PROGRESS_BAR = None


def _progress_hook(done: int, total: int) -> None:
    bar = _PROGRESS_BAR
    if bar is not None and done > bar.n:
        bar.total = total
        bar.update(done - bar.n)


#: Runs of at least this many fine steps report their progress from inside the scan.
LONG_RUN_STEPS = 2_000_000


def _simulate_compiled(cfg, progress: bool):
    """Lower and compile `aj.simulate` (plus `modal_analysis` and `no_slip_condition`) for
    this case; return (compiled, compile seconds)."""
    rs = cfg.run

    def sim(p, d):
        res = simulate(
            p,
            d,
            rs.t_end_s,
            dt=rs.dt_s,
            substeps=rs.substeps,
            save_history=True,
            smooth_p=rs.smooth_p,
            progress=_progress_hook if progress else None,
            recurrence="blocked",  # one run, not a batch: the blocked pass is faster here
        )
        # compiled together: eager dispatch of these small analyses costs more than the
        # simulation itself on a short run.
        return res, modal_analysis(p), no_slip_condition(p.layout)

    leaves, treedef = jax.tree_util.tree_flatten((cfg.params, cfg.drive))
    avals = tuple(
        (np.shape(x), str(getattr(x, "dtype", type(x))), getattr(x, "weak_type", None))
        for x in leaves
    )
    key = (rs, treedef, avals, progress)
    t0 = time.perf_counter()
    if key not in _COMPILED:
        if len(_COMPILED) >= _MAX_COMPILED:
            _COMPILED.pop(next(iter(_COMPILED)))  # oldest first
        try:
            _COMPILED[key] = jax.jit(sim).lower(cfg.params, cfg.drive).compile()
        except ValueError as e:
            raise ConfigError(f"invalid simulation setup: {e}") from e
    return _COMPILED[key], time.perf_counter() - t0


#: Compiled simulations by (run settings, pytree structure incl. static fields, leaf shapes,
#: dtypes and weak types): a second run of the same structure in one process (tests, other commands
#: calling `run`) skips the compile. Values do not matter; they are arguments.
_COMPILED: dict = {}
_MAX_COMPILED = 16


def run(args) -> int:
    t_start = time.perf_counter()
    phases = ["build model", "compile", "simulate", "write outputs"]
    with tqdm(total=len(phases), desc="simulate", unit="phase", disable=None) as bar:
        bar.set_postfix_str(phases[0])
        cfg = load_simulation_config(args.config, preset=args.preset, t_end=args.t_end)
        checks = simulation_checks(cfg)  # refuses a run out of reach before compiling
        params, drive, rs = cfg.params, cfg.drive, cfg.run
        bar.update(1)

        bar.set_postfix_str(phases[1])
        cached = jax.config.jax_compilation_cache_dir is not None
        progress = not cached or checks["num_steps"] >= LONG_RUN_STEPS
        compiled, compile_s = _simulate_compiled(cfg, progress)
        bar.update(1)

        bar.set_postfix_str(phases[2])
        global _PROGRESS_BAR
        t0 = time.perf_counter()
        with tqdm(total=100, desc="  simulated", unit="macro step", disable=None) as inner:
            _PROGRESS_BAR = inner
            try:
                res, modes, kin = jax.block_until_ready(compiled(params, drive))
                jax.effects_barrier()  # the last progress callbacks
            finally:
                _PROGRESS_BAR = None
        run_s = time.perf_counter() - t0
        bar.update(1)

        bar.set_postfix_str(phases[3])
        out = ensure_dir(args.out)
        status = int(res.status)
        traj = res.trajectory
        rp = checks.get("roller_pass") or roller_pass(
            np.asarray(traj.wheel_speeds), params.shape.num_rollers, rs.dt_s
        )
        if status == 0 and rp["status"]:
            status = rp["status"]  # the vibration result describes dt, not the platform
        cols = timeseries_columns(traj, params.num_wheels)
        csv, npz = write_timeseries(out, cols)
        (out / "config_used.toml").write_text(dumps_toml(cfg.echo()))
        refs = thesis_figures(params, drive)
        finite = all(np.all(np.isfinite(v)) for v in cols.values())
        figures, plots_note = {}, None
        if args.no_plots:
            plots_note = "skipped (--no-plots)"
        elif not finite:
            plots_note = "skipped: the trajectory is not finite"
        else:
            from .._io.plots import write_simulation_plots

            figures = write_simulation_plots(out, traj, figure_refs=refs, label=cfg.title)
        H = rs.dt_s * rs.substeps
        summary = {
            "command": "simulate",
            "title": cfg.title,
            "preset": cfg.preset,
            "config_file": cfg.source,
            "status": status,
            "status_message": rp["message"]
            if status == rp["status"] and status
            else simulation_status_message(status),
            "roller_pass_hz": rp["roller_pass_hz"],
            "steps_per_roller_pass": rp["steps_per_roller_pass"],
            "contacts": contacts_verdict(res.min_slip_margin_n, res.required_preload_n),
            "peak_displacement_m": res.peak_displacement_m,
            "peak_elastic_displacement_m": res.peak_elastic_displacement_m,
            "smooth_peak_displacement_m": res.smooth_peak_displacement_m,
            "smooth_peak_elastic_m": res.smooth_peak_elastic_m,
            "min_slip_margin_n": res.min_slip_margin_n,
            "required_normal_forces_n": res.required_normal_forces_n,
            "required_preload_n": res.required_preload_n,
            "static_normal_forces_n": res.static_normal_forces_n,
            "max_dynamic_normal_force_n": res.max_dynamic_normal_force_n,
            "natural_frequencies_hz": modes.frequencies_hz,
            "unstable_modes": int(np.sum(np.asarray(modes.unstable))),
            "no_slip_condition": bool(kin.no_slip),
            "kinematic_status_message": kinematic_status_message(kin.status),
            "final_Omega_rad_s": res.final_Omega,
            "mean_rolling_rate_rad_s": res.mean_rolling_rate,
            "mean_kinematic_rate_rad_s": res.mean_kinematic_rate,
            "mean_rate_error_percent": 100.0 * float(res.mean_rate_error),
            "rate_ripple_peak_percent": 100.0 * float(res.rate_ripple_peak),
            "rate_ripple_p2p_percent": 100.0 * float(res.rate_ripple_p2p),
            "final_q": res.final_q,
            "final_wheel_angles_rad": res.final_wheel_angles,
            "final_platform_position_m": traj.platform_position[-1],
            "num_steps": res.num_steps,
            "num_macro_steps": res.num_macro_steps,
            "num_samples": int(cols["t_s"].shape[0]),
            "sample_interval_s": H,
            "t_end_s": rs.t_end_s,
            "t_simulated_s": float(cols["t_s"][-1]),
            "wall_time_s": run_s,
            "compile_time_s": compile_s,
            "thesis_figures": refs,
            "figures": figures,
            "plots": plots_note or "written",
            "outputs": {
                "timeseries_csv": str(csv),
                "timeseries_npz": str(npz),
                "summary_json": str(out / "summary.json"),
                "config_used_toml": str(out / "config_used.toml"),
                "plots": [str(out / f) for f in figures],
            },
            "config": cfg.echo(),
        }
        if status == STATUS_NONFINITE:
            # the running peaks of a non-finite solve are not meaningful (a NaN state can
            # leave them at 0): report them as null rather than as numbers
            for k in _RESULT_KEYS:
                summary[k] = None
        summary["total_time_s"] = time.perf_counter() - t_start
        dump_json(summary, out / "summary.json")
        bar.update(1)

    if args.json:
        print(dump_json(summary))
    else:
        _print_summary(summary, out)
    if status != 0:
        print(
            f"atlasjax simulate: simulation failed (status {status}): {summary['status_message']}",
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
