"""One configured simulation case, end to end: compile, run, write the outputs, summarise
(what `atlasjax simulate` runs; the CLI only parses its arguments, shows progress and
prints the summary).

`run_simulation_case(config, out)` takes a resolved `Config` (`aj.config.load_config`), compiles
`aj.simulate` together with `modal_analysis` and `no_slip_condition` (cached per run
settings and pytree structure within the process, so a second case of the same structure
skips the compile), runs it with the history saved, writes `timeseries.csv`/`.npz`,
`config_used.toml`, the PNG plots and `summary.json` to `out`, and returns a `SimulationCaseRun`.

The status is the simulator's own (`SimulationResult.status`, shared `Status` codes),
including `Status.UNRESOLVED` when `dt_s` does not resolve the fastest roller pass of the
run; the message of that status carries the numbers. After a non-finite solve the peak and
margin entries of the summary are null (the running peaks of a NaN state are not
meaningful), and the plots are skipped.

Progress: `on_phase(name)` is called as each phase starts ("compile", "simulate",
"write outputs"); `progress(done, total)` receives the macro steps from inside the
compiled scan (`aj.simulate(progress=...)`) when `report_steps` is true. JAX does not keep
programs with host callbacks in its persistent compilation cache, so callers ask for
in-scan progress only for long runs (`LONG_RUN_STEPS`) or without the cache.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import jax
import numpy as np

from ._config.check import simulation_checks
from ._config.platform import Config, dumps_toml
from ._errors import ConfigError
from ._io.output import dump_json, ensure_dir
from ._io.thesis_figures import thesis_figures
from ._io.timeseries import timeseries_columns, write_timeseries
from ._kinematics import no_slip_condition
from ._limits import contacts_verdict, unresolved_message
from ._simulate import STATUS_NONFINITE, STATUS_UNRESOLVED, SimulationResult, simulate
from ._status import status_message
from ._vibration import modal_analysis

#: Runs of at least this many fine steps report their progress from inside the scan.
LONG_RUN_STEPS = 2_000_000

#: Summary entries that are null after a non-finite solve.
RESULT_KEYS = (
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


@dataclasses.dataclass
class SimulationCaseRun:
    """What `run_simulation_case` returns: the summary (as written to summary.json), the simulation
    result, the modal analysis and the kinematic condition, and the output folder."""

    summary: dict
    result: SimulationResult
    modes: object
    kinematics: object
    out: Path


#: the sink of the running case's in-scan progress (the compiled program calls the
#: module-level hook, so a cached compilation stays valid from one case to the next)
_PROGRESS_SINK = None


def _progress_hook(done, total) -> None:
    sink = _PROGRESS_SINK
    if sink is not None:
        sink(int(done), int(total))


#: Compiled cases by (run settings, pytree structure incl. static fields, leaf shapes,
#: dtypes and weak types, progress): values do not matter, they are arguments.
_COMPILED: dict = {}
_MAX_COMPILED = 16


def compile_case(config: Config, report_steps: bool = False):
    """Lower and compile the case's simulation (with `modal_analysis` and
    `no_slip_condition`: eager dispatch of those small analyses costs more than a short
    simulation); returns (compiled, compile seconds; ~0 when cached in this process)."""
    rs = config.run

    def sim(p, d):
        res = simulate(
            p,
            d,
            rs.t_end_s,
            dt=rs.dt_s,
            substeps=rs.substeps,
            save_history=True,
            smooth_p=rs.smooth_p,
            progress=_progress_hook if report_steps else None,
            recurrence="blocked",  # one run, not a batch: the blocked pass is faster here
        )
        return res, modal_analysis(p), no_slip_condition(p.layout)

    leaves, treedef = jax.tree_util.tree_flatten((config.params, config.drive))
    avals = tuple(
        (np.shape(x), str(getattr(x, "dtype", type(x))), getattr(x, "weak_type", None))
        for x in leaves
    )
    key = (rs, treedef, avals, report_steps)
    t0 = time.perf_counter()
    if key not in _COMPILED:
        if len(_COMPILED) >= _MAX_COMPILED:
            _COMPILED.pop(next(iter(_COMPILED)))  # oldest first
        try:
            _COMPILED[key] = jax.jit(sim).lower(config.params, config.drive).compile()
        except ValueError as e:
            raise ConfigError(f"invalid simulation setup: {e}") from e
    return _COMPILED[key], time.perf_counter() - t0


def resolution_message(result: SimulationResult, dt_s: float) -> str:
    """The message of the case's status; for `Status.UNRESOLVED` with the numbers."""
    status = int(result.status)
    if status != STATUS_UNRESOLVED:
        return status_message(status)
    return unresolved_message(
        float(result.roller_pass_hz), float(result.steps_per_roller_pass), dt_s
    )


def case_summary(config: Config, run: SimulationCaseRun, *, timing: dict, outputs: dict) -> dict:
    """The summary of a finished case (plain JSON types after `to_jsonable`)."""
    res, modes, kin = run.result, run.modes, run.kinematics
    rs = config.run
    traj = res.trajectory
    t = np.asarray(traj.ts)
    status = int(res.status)
    s = {
        "command": "simulate",
        "title": config.title,
        "preset": config.preset,
        "config_file": config.source,
        "status": status,
        "status_message": resolution_message(res, rs.dt_s),
        "roller_pass_hz": float(res.roller_pass_hz),
        "steps_per_roller_pass": float(res.steps_per_roller_pass),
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
        "kinematic_status_message": status_message(kin.status),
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
        "num_samples": int(t.shape[0]),
        "sample_interval_s": rs.dt_s * rs.substeps,
        "t_end_s": rs.t_end_s,
        "t_simulated_s": float(t[-1]),
        **timing,
        **outputs,
        "config": config.echo(),
    }
    if status == STATUS_NONFINITE:
        for k in RESULT_KEYS:
            s[k] = None
    return s


def run_simulation_case(
    config: Config,
    out,
    *,
    plots: bool = True,
    on_phase=None,
    progress=None,
    report_steps: bool | None = None,
) -> SimulationCaseRun:
    """Run the simulation case `config` and write its outputs to `out` (see the module
    docstring). `report_steps` (default: only for long runs, or without the persistent
    compilation cache) asks the compiled scan for `progress` calls.

    **Raises:** `ConfigError` for a run out of reach (before compiling) or an invalid setup;
    a failed simulation is not an error: its status is in the summary."""
    global _PROGRESS_SINK
    t_start = time.perf_counter()
    phase = on_phase or (lambda name: None)
    checks = simulation_checks(config)  # refuses a run out of reach before compiling
    if report_steps is None:
        cached = jax.config.jax_compilation_cache_dir is not None
        report_steps = progress is not None and (
            not cached or checks["num_steps"] >= LONG_RUN_STEPS
        )
    phase("compile")
    compiled, compile_s = compile_case(config, report_steps)
    phase("simulate")
    t0 = time.perf_counter()
    _PROGRESS_SINK = progress
    try:
        res, modes, kin = jax.block_until_ready(compiled(config.params, config.drive))
        jax.effects_barrier()  # the last progress callbacks
    finally:
        _PROGRESS_SINK = None
    run_s = time.perf_counter() - t0

    phase("write outputs")
    out = ensure_dir(out)
    traj = res.trajectory
    cols = timeseries_columns(traj, config.params.num_wheels)
    csv, npz = write_timeseries(out, cols)
    (out / "config_used.toml").write_text(dumps_toml(config.echo()))
    refs = thesis_figures(config.params, config.drive)
    finite = all(np.all(np.isfinite(v)) for v in cols.values())
    figures, plots_note = {}, "written"
    if not plots:
        plots_note = "skipped (--no-plots)"
    elif not finite:
        plots_note = "skipped: the trajectory is not finite"
    else:
        from ._io.plots import write_simulation_plots  # here: matplotlib is slow to import

        figures = write_simulation_plots(out, traj, figure_refs=refs, label=config.title)
    run = SimulationCaseRun({}, res, modes, kin, out)
    outputs = {
        "thesis_figures": refs,
        "figures": figures,
        "plots": plots_note,
        "outputs": {
            "timeseries_csv": str(csv),
            "timeseries_npz": str(npz),
            "summary_json": str(out / "summary.json"),
            "config_used_toml": str(out / "config_used.toml"),
            "plots": [str(out / f) for f in figures],
        },
    }
    timing = {"wall_time_s": run_s, "compile_time_s": compile_s}
    run.summary = case_summary(config, run, timing=timing, outputs=outputs)
    run.summary["total_time_s"] = time.perf_counter() - t_start
    dump_json(run.summary, out / "summary.json")
    return run
