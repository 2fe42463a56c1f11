"""A configured optimisation study, end to end (what `atlasjax optimize` runs; the CLI only
parses its arguments and prints).

`build_study(config)` joins a file's platform and its `[optimize]` section (merged over
the flagship study and validated by the schema, `_config/optimize.py`) into the study's
`Problem` and `OptimizeConfig`; `build_robust(config, problem)` adds its `[robust]`
section. `run_study(config, out)` builds both, runs `optimize` with its
checkpoint in `out`, and writes `history.csv`, the plots (`convergence.png`, `layout.png`,
`vibration.png`), `result.json`, `config_used.toml`, `report.md` and `design.toml` (the
optimised platform as a config file: `design_toml`). A non-finite
objective raises `NonFiniteObjectiveError` (the last good checkpoint is kept); bad input
raises `ConfigError` naming the key.

A runner beside `_simulation_case.py`: the only module that knows both the schema
(`_config`) and the optimisation and robust study packages.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from ._config.layout import check_keys
from ._config.optimize import duty_checks, study_section
from ._config.platform import Config, config_to_dict, dumps_toml, resolve
from ._config.schema import MonteCarloStudy, RobustStudy, strip_unit, validate
from ._errors import ConfigError
from ._io.output import dump_json, ensure_dir
from ._montecarlo_case import spreads_from_study
from ._optimize.constraints import Constraints
from ._optimize.design import DesignSpace
from ._optimize.objectives import TERMS, DutyCycle, Objective
from ._optimize.report import (
    held_out_check,
    import_plotting,
    prepare_held_out,
    report_markdown,
    result_dict,
    vibration_traces,
    write_plots,
)
from ._optimize.run import OptimizeConfig, Problem, optimize, write_history_csv
from ._robust.problem import ChanceConstraint, RobustProblem, RobustSpec
from ._trace_cache import start_quietly


def _radians(kind_key: str, pair):
    return tuple(math.radians(v) for v in pair) if kind_key.endswith("_deg") else tuple(pair)


def build_study(cfg: dict | Config, *, steps: int | None = None):
    """(problem, OptimizeConfig, merged `[optimize]` section) of a file (a parsed dict or
    a resolved `Config`; without `[optimize]` the flagship study runs on its platform).
    `steps` (the `--steps` option) overrides `[optimize.optimizer] steps`.

    **Raises:** `ConfigError` naming the table and the key.
    """
    config = cfg if isinstance(cfg, Config) else resolve(cfg)
    s, study = study_section(config.tables.get("optimize"), steps=steps)
    params = config.params
    d = s.duty_cycle.given()
    obj = dict(s.objective)
    normalise = obj.pop("normalise", True)
    options = obj.pop("options", {})
    check_keys(obj, set(TERMS), "optimize.objective")
    for k, w in obj.items():
        if not isinstance(w, (int, float)) or isinstance(w, bool) or not math.isfinite(w):
            raise ConfigError(f"[optimize.objective] `{k}` must be a finite weight, got {w!r}.")
    if not isinstance(normalise, bool):
        raise ConfigError(
            f"[optimize.objective] `normalise` must be true or false, got {normalise!r}."
        )
    if not isinstance(options, dict) or not all(isinstance(o, dict) for o in options.values()):
        raise ConfigError("[optimize.objective.options] must be a table of tables.")
    # the duty-cycle keyword is the key without its unit (`t_end_s` is `t1`)
    kw = {
        strip_unit(k).replace("t_end", "t1"): v
        for k, v in d.items()
        if k != "trace_t_end_s" and not k.startswith("check_")
    }
    try:
        duty = DutyCycle.default(params.num_wheels, **kw)
    except ValueError as e:
        raise ConfigError(f"[optimize.duty_cycle] {e}") from e
    duty_checks(d, params.num_wheels)
    try:
        bounds = {}
        for key, val in s.bounds.given().items():
            bounds[strip_unit(key)] = None if val is False else _radians(key, val)
        space = DesignSpace(params, s.variables, s.ties, bounds)
        options = _balanced(options)
        objective = Objective(
            {k: float(w) for k, w in obj.items()}, duty, options, normalise=normalise
        )
        c = s.constraints.given()  # false (or 0) turns a bound off
        c.update({k: c[k] or None for k in ("min_normal_fraction", "sigma_min")})
        constraints = Constraints(**c)
        problem = Problem(space, objective, constraints)
        opt = OptimizeConfig(**s.optimizer.given())
    except ConfigError:
        raise
    except (ValueError, TypeError) as e:
        raise ConfigError(str(e)) from e
    return problem, opt, study


def _balanced(options: dict) -> dict:
    """`vibration = {balance = "start"}` resolved to `motion_scales_m = "start"`: the start
    design's smooth worst-phase peak of each vibration motion, which the `Problem` reads
    from the optimiser's first evaluation (one compiled program, the loss's, gives them)."""
    vib = dict(options.get("vibration", {}))
    if "balance" not in vib:
        return options
    bal = vib.pop("balance")
    if bal not in ("start", "none"):
        raise ConfigError(
            f'[optimize.objective.options] vibration `balance` must be "start" or "none", '
            f"got {bal!r}."
        )
    if bal == "start":
        if vib.get("metric") != "worst_phase":
            raise ConfigError(
                '[optimize.objective.options] vibration `balance = "start"` needs '
                '`metric = "worst_phase"`.'
            )
        vib["motion_scales_m"] = "start"
    return {**options, "vibration": vib}


def build_robust(config: Config, problem):
    """A `RobustProblem` over `problem` when the file has `[robust]`, else None. The
    tolerances are the file's `[montecarlo.parameters]` (the default set when absent),
    resolved against the optimisation's start platform.

    **Raises:** `ConfigError` naming the table and the key.
    """
    raw = config.tables.get("robust")
    if raw is None:
        return None
    r = validate(RobustStudy, raw, ("robust",))
    mc_raw = config.tables.get("montecarlo")
    mc_study = None if mc_raw is None else validate(MonteCarloStudy, mc_raw, ("montecarlo",))
    spreads = spreads_from_study(mc_study, problem.space.base)
    g = r.given()
    try:
        chance = tuple(
            ChanceConstraint(c.term, c.threshold or 0.0, c.max_probability or 0.01)
            for c in (r.chance or [])
        )
        kw = {k: g[k] for k in g if k not in ("chance", "terms")}
        spec = RobustSpec(**kw, terms=dict(r.terms or {}), chance=chance)
        return RobustProblem(problem, spreads, spec)
    except ValueError as e:
        raise ConfigError(f"[robust] {e}") from e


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

    **Arguments:** `config`: a resolved `Config` (`aj.config.load_config`) or a parsed file
    (e.g. `aj.optimize.FLAGSHIP`); `steps` overrides `[optimize.optimizer] steps`; `resume`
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
    d_check = study["duty_cycle"]
    # the check compares vibration: a study without a vibration term has nothing to check
    check, from_run = None, False
    if int(d_check.get("check_phases", 0)) > 0 and problem.objective.weights.get("vibration"):
        vib = problem.objective.options.get("vibration", {})
        check = dict(
            phases=int(d_check["check_phases"]),
            t1=float(d_check["check_t_end_s"]),
            seed=int(d_check["check_seed"]),
            extra_omegas=d_check.get("check_omegas_rad_s", []),
            settle="auto" if d_check.get("check_settle", True) else 0.0,
            temperature=vib.get("temperature"),
        )
        from_run = robust is None and vib.get("metric") == "worst_phase"
    started = []  # work begun beside the loss's compile, joined before the outputs

    def while_compiling():
        """While the optimiser's loss compiles (after its trace: both are Python, on one
        core): the held-out check's programs are traced here and compiled on another thread
        (`prepare_held_out`), and matplotlib is imported on a third (about 1 s, which the
        plots would otherwise wait for at the end)."""
        if check is not None:
            tasks = prepare_held_out(problem, **check, worst_phases_from_run=from_run)
            started.append(start_quietly(tasks, name="atlasjax-held-out-compile"))
        if plots:
            started.append(start_quietly([import_plotting], name="atlasjax-plot-import"))

    try:
        res = optimize(
            problem if robust is None else robust,
            opt,
            out_dir=out,
            resume=resume,
            max_steps=stop_after,
            progress=progress,
            while_compiling=while_compiling,
        )
    except ValueError as e:
        if resume and not isinstance(e, ConfigError):  # a checkpoint of another study
            raise ConfigError(str(e)) from e
        raise
    finally:  # the check's compile ends before the check, and before an error leaves
        for th in started:
            th.join()
    write_history_csv(res, out / "history.csv")
    timing = {"optimize": res.wall_time_s, "first_call": res.first_call_s}
    files = []
    if check is not None:
        t0 = time.perf_counter()
        checks = held_out_check(problem, res, **check)
        timing["held_out_check"] = time.perf_counter() - t0
    else:
        checks = None
    if plots:
        t0 = time.perf_counter()
        traces, Oms, phase = vibration_traces(problem, res, cfg)
        timing["trace_peaks"] = {k: float(np.max(v[2])) for k, v in traces.items()}
        files = write_plots(out, problem, res, traces, (Oms, phase))
        timing["plots"] = time.perf_counter() - t0
    timing["total"] = time.perf_counter() - t_start
    result = result_dict(problem, res, cfg, timing)
    if checks is not None:
        result["held_out"] = checks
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
