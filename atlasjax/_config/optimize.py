"""The `[optimize]` study section into a `(Problem, OptimizeConfig)`.

The platform is the file's (its platform tables merged onto its preset, like every
command); `[optimize]` is merged over the flagship study (`FLAGSHIP_STUDY`):
`[optimize.variables]`, `[optimize.ties]` and `[optimize.objective]` replace the flagship's
tables, the others merge key by key. `atlasjax optimize` without a file runs `FLAGSHIP`
(`presets/flagship.toml`; examples/optimize_flagship.toml spells out every key, and
optimize/README.md documents every choice).
"""

from __future__ import annotations

import copy
import math
import tomllib

from .._errors import ConfigError
from .._limits import check_reachable, estimate
from .layout import check_keys
from .platform import Config, check_step, preset_text, resolve
from .schema import OptimizeStudy, strip_unit, validate

#: The flagship study (`presets/flagship.toml`): the Atlas demonstrator (the `atlas` preset)
#: under gravity; its `[optimize]` section sets what it needs beyond the schema's defaults.
FLAGSHIP = tomllib.loads(preset_text("flagship"))
FLAGSHIP_STUDY = FLAGSHIP["optimize"]
REPLACED_TABLES = ("variables", "ties", "objective")


def merge_study(user: dict | None) -> dict:
    """The flagship `[optimize]` section with `user` merged over it (module docstring),
    complete: every key of every study table, defaults included."""
    cfg = copy.deepcopy(FLAGSHIP_STUDY)
    validate(OptimizeStudy, user or {}, ("optimize",))
    for key, val in (user or {}).items():
        if key == "study" or key in REPLACED_TABLES:
            cfg[key] = copy.deepcopy(val)
        else:
            cfg[key] = {**cfg.get(key, {}), **copy.deepcopy(val)}
    return validate(OptimizeStudy, cfg, ("optimize",)).model_dump(exclude_none=True)


def duty_checks(d: dict, num_wheels: int) -> dict:
    """The estimate of one objective evaluation (every vibration run of the duty cycle,
    batched) and of the before/after traces; refuses either when out of reach."""
    for key in ("t_end_s", "trace_t_end_s"):
        check_step(d["dt_s"], d[key], "optimize.duty_cycle", key)
    runs = len(d["vibration_omegas_rad_s"]) * d["num_phases"]
    est = estimate(d["t_end_s"], d["dt_s"], d["substeps"], num_wheels, batch=runs)
    check_reachable(est, "optimize.duty_cycle")
    traces = estimate(
        d["trace_t_end_s"], d["dt_s"], 1, num_wheels, batch=len(d["vibration_omegas_rad_s"])
    )
    check_reachable(traces, "optimize.duty_cycle", key="trace_t_end_s")
    est["message"] += " per objective evaluation"
    return est


def _radians(kind_key: str, pair):
    return tuple(math.radians(v) for v in pair) if kind_key.endswith("_deg") else tuple(pair)


def build_study(cfg: dict | Config, *, steps: int | None = None):
    """(problem, OptimizeConfig, merged `[optimize]` section) of a file (a parsed dict or
    a resolved `Config`; without `[optimize]` the flagship study runs on its platform).
    `steps` (the `--steps` option) overrides `[optimize.optimizer] steps`.

    **Raises:** `ConfigError` naming the table and the key.
    """
    from .._optimize.constraints import Constraints
    from .._optimize.design import DesignSpace
    from .._optimize.objectives import TERMS, DutyCycle, Objective
    from .._optimize.run import OptimizeConfig, Problem

    config = cfg if isinstance(cfg, Config) else resolve(cfg)
    study = merge_study(config.tables.get("optimize"))
    if steps is not None:
        study["optimizer"]["steps"] = steps
    s = validate(OptimizeStudy, study, ("optimize",))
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
    kw = {strip_unit(k).replace("t_end", "t1"): v for k, v in d.items() if k != "trace_t_end_s"}
    try:
        duty = DutyCycle.default(params.num_wheels, **kw)
    except ValueError as e:
        raise ConfigError(f"[optimize.duty_cycle] {e}") from e
    duty_checks(d, params.num_wheels)
    try:
        objective = Objective(
            {k: float(w) for k, w in obj.items()}, duty, options, normalise=normalise
        )
        c = s.constraints.given()  # false (or 0) turns a bound off
        c.update({k: c[k] or None for k in ("min_normal_fraction", "sigma_min")})
        constraints = Constraints(**c)
        bounds = {}
        for key, val in s.bounds.given().items():
            bounds[strip_unit(key)] = None if val is False else _radians(key, val)
        space = DesignSpace(params, s.variables, s.ties, bounds)
        problem = Problem(space, objective, constraints)
        opt = OptimizeConfig(**s.optimizer.given())
    except ConfigError:
        raise
    except (ValueError, TypeError) as e:
        raise ConfigError(str(e)) from e
    return problem, opt, study
