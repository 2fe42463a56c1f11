"""The `[optimize]` study section into a `(Problem, OptimizeConfig)`.

The platform is the file's (its platform tables merged onto its preset, like every
command); `[optimize]` is merged over the flagship study (`FLAGSHIP_STUDY`):
`[optimize.variables]`, `[optimize.ties]` and `[optimize.objective]` replace the flagship's
tables, the others merge key by key. `atlasjax optimize` without a file runs `FLAGSHIP`
(= examples/optimize_flagship.toml; optimize/README.md documents every choice).
"""

from __future__ import annotations

import copy
import math

from .._errors import ConfigError
from .._limits import check_reachable, estimate
from .layout import check_keys
from .platform import Config, resolve
from .schema import OptimizeStudy, strip_unit, validate

#: The flagship study's `[optimize]` section: what it sets beyond the schema's defaults
#: (`schema.DutyCycleTable`, `ConstraintsTable`, `OptimizerTable` declare those).
FLAGSHIP_STUDY = {
    "study": "flagship: Atlas demonstrator layout, standard wheels",
    "variables": {
        "elevation": "tied",
        "tilt": "tied",
        "contact_stiffness": "tied",
        "contact_damping": "tied",
    },
    "ties": {},
    "bounds": {
        "elevation_deg": [10.0, 80.0],
        "contact_stiffness_n_per_m": [1.0e5, 1.0e6],
        "contact_damping_n_s_per_m": [2000.0, 20000.0],
    },
    "objective": {
        "isotropy": 1.0,
        "xi": 1.0,
        "vibration": 1.0,
        "slip_margin": 0.25,
        "preload": 0.0,
        "normalise": True,
        "options": {"xi": {"mode": "worst", "temperature": 0.02}},
    },
}
#: The flagship study: the Atlas demonstrator (the `atlas` preset) under gravity, which
#: carries the sphere's weight on the three wheels (rest-on-wheels constraint, slip margin).
FLAGSHIP = {
    "preset": "atlas",
    "title": "flagship: Atlas demonstrator layout, standard wheels",
    "platform": {"gravity_m_per_s2": [0.0, 0.0, -9.81]},
    "optimize": FLAGSHIP_STUDY,
}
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
    c = s.constraints.given()
    try:
        duty = DutyCycle.default(
            params.num_wheels,
            speed=d["speed_rad_s"],
            acceleration=d["acceleration_rad_s2"],
            directions=d["directions"],
            vibration_omegas=d["vibration_omegas_rad_s"],
            num_phases=d["num_phases"],
            num_speed_errors=d["num_speed_errors"],
            speed_error=d["speed_error"],
            seed=d["seed"],
            t1=d["t_end_s"],
            dt=d["dt_s"],
            substeps=d["substeps"],
            smooth_p=d["smooth_p"],
        )
    except ValueError as e:
        raise ConfigError(f"[optimize.duty_cycle] {e}") from e
    duty_checks(d, params.num_wheels)
    try:
        objective = Objective(
            {k: float(w) for k, w in obj.items()}, duty, options, normalise=normalise
        )
        constraints = Constraints(
            separation=c["separation"],
            clearance_m=c["clearance_m"],
            min_normal_fraction=c["min_normal_fraction"] or None,
            sigma_min=c["sigma_min"] or None,
            penalty_weight=c["penalty_weight"],
        )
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
