"""A configured Monte Carlo study: the file's platform, constant `[drive]` speeds and
`[montecarlo]` section joined into the study's `MonteCarloConfig` (what `atlasjax
montecarlo` runs; the CLI only parses its arguments and prints; docs/montecarlo.md).

The platform is the file's (merged onto its preset, like every command); the nominal wheel
speeds are its constant `[drive]` speeds; the per-sample runs use `[run]` with
`[montecarlo.run]` merged over it key by key. The schema (`_config`) validates the section,
the study package (`_montecarlo`) runs it; this module is the only one that knows both.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ._config.montecarlo import default_config_dict, study_parameters, study_table
from ._config.platform import Config, resolve, run_from_table
from ._config.schema import MonteCarloStudy
from ._errors import ConfigError
from ._limits import check_reachable, estimate, roller_pass
from ._montecarlo import model as mc
from ._montecarlo.run import MonteCarloConfig


def config_from_dict(
    cfg: dict | Config, *, samples=None, chunk_size=None, seed=None
) -> MonteCarloConfig:
    """A `MonteCarloConfig` from a file (a parsed dict or a resolved `Config`); the keyword
    arguments (the command-line options) override `[montecarlo]`.

    **Raises:** `ConfigError` naming the table and the key.
    """
    flags = dict(samples=samples, chunk_size=chunk_size, seed=seed)
    config = cfg if isinstance(cfg, Config) else resolve(cfg)
    study = study_table(config, {k: v for k, v in flags.items() if v is not None})
    params = config.params
    drive = config.file.drive
    if drive.mode not in (None, "speed") or drive.constant is None:
        raise ConfigError(
            "[drive] the Monte Carlo study needs constant wheel speeds: `constant` = [...] "
            'rad/s with mode = "speed".'
        )
    w = np.asarray(config.drive.wheel.values[0])
    run = run_from_table(study.run, "montecarlo.run")
    scenario = mc.Scenario(
        jnp.asarray(w),
        simulate=study.simulate,
        t1=run.t_end_s,
        dt=run.dt_s,
        substeps=run.substeps,
        worst_phase=study.worst_phase,
    )
    spreads = spreads_from_study(study, params)
    try:
        model = mc.UncertaintyModel(params, tuple(spreads))
    except ValueError as e:
        raise ConfigError(f"[montecarlo.parameters] {e}") from e
    mcc = MonteCarloConfig(
        model=model,
        scenario=scenario,
        samples=study.samples,
        seed=study.seed,
        chunk_size=study.chunk_size,
        sensitivities=study.sensitivities,
        devices=study.devices,
        description={**config.tables, "montecarlo": study.model_dump(exclude_none=True)},
    )
    mcc.checks = mc_estimate(mcc, params.num_wheels)  # refuses a run out of reach
    return mcc


def spreads_from_study(study: MonteCarloStudy | None, params) -> list:
    """The `ParameterSpread`s of `[montecarlo.parameters]` (the default set when absent),
    resolved against `params` (relative tolerances become absolute here)."""
    spreads = []
    kind = params.shape.kind
    for path, spec in study_parameters(study, kind).items():
        s = spec.given()
        if kind == "mecanum" and mc.ALIASES.get(path, path) == "roundness":
            raise ConfigError(
                f"[montecarlo.parameters.{path}] Mecanum wheels have η = 1 by construction "
                "(their rollers cover the circle): the roundness has no tolerance; drop the table."
            )
        try:
            spreads.append(
                mc.make_spread(
                    params,
                    path,
                    distribution=s.get("distribution", "normal"),
                    absolute=s.get("absolute"),
                    relative_pct=s.get("relative_pct"),
                    truncate=s.get("truncate", 3.0),
                    shared=s.get("shared", False),
                )
            )
        except ValueError as e:
            raise ConfigError(f"[montecarlo.parameters.{path}] {e}") from e
    return spreads


def default_config(**overrides) -> MonteCarloConfig:
    """The built-in default study: the Atlas layout (the `atlas` preset) with realistic
    tolerances."""
    return config_from_dict(default_config_dict(), **overrides)


def mc_estimate(mc, num_wheels: int) -> dict:
    """Steps and memory of one chunk of a Monte Carlo study (refused when out of reach)."""
    s = mc.scenario
    if not s.simulate:
        what = "kinematic and worst-phase metrics" if s.worst_phase else "kinematic metrics only"
        return {"num_steps": 0, "memory_bytes": 0.0, "message": what}
    est = estimate(
        s.t1, s.dt, s.substeps, num_wheels, save_history=False, batch=min(mc.chunk_size, mc.samples)
    )
    check_reachable(est, "montecarlo.run")
    rp = roller_pass(s.wheel_speeds, mc.model.nominal.shape.num_rollers, s.dt)
    est["roller_pass"] = rp
    est["message"] += " per chunk" + (f"; {rp['message']}" if rp["status"] else "")
    return est
