"""MuJoCo against atlasjax at roller level: cases, both runners, metrics and the report
(`atlasjax validate`, docs/validation.md). Needs the optional `mujoco` package."""

from __future__ import annotations

import time
from pathlib import Path

from .._io.output import dump_json
from ._compare import TARGETS as TARGETS
from ._compare import verdict as verdict
from ._report import convergence_plot, write_plots, write_report
from ._run import convergence, run_cases


def run_validation(out, *, quick: bool = False, progress=None) -> dict:
    """Run every case and the convergence sweep, write report.md, summary.json and PNGs
    into `out`. **Returns:** the summary dict (also written as summary.json)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    summary, traces = run_cases(quick, progress)
    summary["quick"] = quick
    summary["convergence"] = convergence(quick, progress)
    first = next(iter(traces.values()))
    summary["rolling_rate"] = bool(next(iter(first["profiles"].values()))[0].rolling)
    plots = write_plots(out, traces)
    cplot = convergence_plot(out, summary["convergence"])
    summary["wall_s"] = time.perf_counter() - t0
    summary["all_targets_met"] = all(v["passed"] for v in summary["verdicts"])
    write_report(out, summary, plots, cplot)
    dump_json(summary, out / "summary.json")
    return summary
