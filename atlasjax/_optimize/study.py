"""A configured optimisation study, end to end (what `atlasjax optimize` runs; the CLI only
parses its arguments and prints).

`run_study(config, out)` builds the study of a resolved `Config` (its `[optimize]` section
merged over the flagship study, `[robust]` when present), runs `optimize` with its
checkpoint in `out`, and writes `history.csv`, the plots (`convergence.png`, `layout.png`,
`vibration.png`), `result.json`, `config_used.toml`, `report.md` and `design.toml` (the
optimised platform as a config file: `design_toml`). A non-finite
objective raises `NonFiniteObjectiveError` (the last good checkpoint is kept); bad input
raises `ConfigError` naming the key.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from .._config.optimize import build_study
from .._config.platform import Config, config_to_dict, dumps_toml, resolve
from .._config.robust import build_robust
from .._errors import ConfigError
from .._io.output import dump_json, ensure_dir
from .report import report_markdown, result_dict, vibration_traces, write_plots
from .run import optimize, write_history_csv


def run_study(
    config: Config | dict,
    out,
    *,
    steps: int | None = None,
    resume: bool = False,
    stop_after: int | None = None,
    plots: bool = True,
    progress: bool = True,
) -> tuple[dict, list[str]]:
    """Run the optimisation study of `config`, writing its outputs to `out`.

    **Arguments:** `config`: a resolved `Config` (`aj.load_config`) or a parsed file
    (e.g. `aj.FLAGSHIP_STUDY`); `steps` overrides `[optimize.optimizer] steps`; `resume`
    continues from the checkpoint in `out`; `stop_after` stops after that step as if
    interrupted (the checkpoint is written); `plots=False` skips the PNG plots and the
    before/after traces.

    **Returns:** `(result, plot files)`: the dict written to result.json, and the plots.
    """
    t_start = time.perf_counter()
    if steps is not None and steps < 1:
        raise ConfigError(f"`--steps` must be >= 1, got {steps}.")
    config = config if isinstance(config, Config) else resolve(config)
    problem, opt, study = build_study(config, steps=steps)
    robust = build_robust(config, problem)
    cfg = {**config.echo(), "optimize": study}
    out = ensure_dir(out)
    try:
        res = optimize(
            problem if robust is None else robust,
            opt,
            out_dir=out,
            resume=resume,
            max_steps=stop_after,
            progress=progress,
        )
    except ValueError as e:
        if resume and not isinstance(e, ConfigError):  # a checkpoint of another study
            raise ConfigError(str(e)) from e
        raise
    write_history_csv(res, out / "history.csv")
    timing = {"optimize": res.wall_time_s, "first_call": res.first_call_s}
    files = []
    if plots:
        t0 = time.perf_counter()
        traces, Oms, phase = vibration_traces(problem, res, cfg)
        timing["trace_peaks"] = {k: float(np.max(v[2])) for k, v in traces.items()}
        files = write_plots(out, problem, res, traces, (Oms, phase))
        timing["plots"] = time.perf_counter() - t0
    timing["total"] = time.perf_counter() - t_start
    result = result_dict(problem, res, cfg, timing)
    if robust is not None:  # the terms reported are the risk measures over the parts
        result["robust"] = {
            **dataclasses.asdict(robust.spec),
            "spreads": [s.path for s in robust.model.spreads],
            "terms_are": "risk measures over the sampled parts (docs/robust.md)",
        }
    dump_json(result, out / "result.json")
    (out / "config_used.toml").write_text(dumps_toml(cfg))
    (out / "report.md").write_text(report_markdown(result, files))
    (out / "design.toml").write_text(design_toml(config, res.params, result["study"]))
    return result, files


def design_toml(config: Config, params, study: str) -> str:
    """The optimised platform `params` as a config file of the one schema (docs/config.md):
    every platform table written out in full (`[[wheel]]` tables with the optimised
    contact and actuation directions, `[wheel_shape]`, `[platform]`), the file's own
    `[drive]` and `[run]` (the same wheel speeds or torques as the start design), its
    `[montecarlo]` section if it had one, and no `[optimize]` section (the optimum may sit
    closer to a bound than a start may). `atlasjax simulate`, `montecarlo`, `export-mjcf`,
    `validate` and `config check` accept it as written."""
    cfg = {"preset": config.preset}
    cfg.update(config_to_dict(params, config.drive, config.run, title=f"optimised: {study}"))
    if "montecarlo" in config.tables:
        cfg["montecarlo"] = config.tables["montecarlo"]
    head = (
        f"# The optimised platform of `atlasjax optimize` ({study}): every platform key\n"
        "# written out, the start file's [drive] and [run]. Run it with\n"
        "#   atlasjax simulate --config design.toml (or montecarlo, export-mjcf, validate).\n"
    )
    return head + dumps_toml(cfg)
