"""The `[montecarlo]` study section into a `MonteCarloConfig` (docs/montecarlo.md).

The platform is the file's (merged onto its preset, like every command); the nominal wheel
speeds are its constant `[drive]` speeds; the per-sample runs use `[run]` with
`[montecarlo.run]` merged over it key by key.
"""

from __future__ import annotations

import tomllib

import jax.numpy as jnp
import numpy as np

from .._errors import ConfigError
from .._montecarlo import model as mc
from .._montecarlo.run import MonteCarloConfig
from .platform import Config, preset_text, resolve, run_from_table
from .schema import MonteCarloStudy, validate

#: The built-in default study (`presets/montecarlo.toml`, also examples/montecarlo_atlas.toml;
#: see docs/montecarlo.md).
DEFAULT_CONFIG_TOML = preset_text("montecarlo")


def default_config_dict() -> dict:
    """The built-in default study as a parsed TOML dict (`DEFAULT_CONFIG_TOML`)."""
    return tomllib.loads(DEFAULT_CONFIG_TOML)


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
    from .check import mc_estimate

    mcc.checks = mc_estimate(mcc, params.num_wheels)  # refuses a run out of reach
    return mcc


def study_table(config: Config, flags: dict | None = None) -> MonteCarloStudy:
    """`[montecarlo]` of `config`, complete and reloadable: the command-line `flags` over
    the file's keys, `[montecarlo.run]` merged over `[run]`, the default tolerances when the
    file gives none."""
    raw = {**config.tables.get("montecarlo", {}), **(flags or {})}
    raw["run"] = {**config.tables.get("run", {}), **raw.get("run", {})}
    raw.setdefault("parameters", default_config_dict()["montecarlo"]["parameters"])
    return validate(MonteCarloStudy, raw, ("montecarlo",))


def spreads_from_study(study: MonteCarloStudy | None, params) -> list:
    """The `ParameterSpread`s of `[montecarlo.parameters]` (the default set when absent),
    resolved against `params` (relative tolerances become absolute here)."""
    spreads_given = None if study is None else study.parameters
    if spreads_given is None:
        default = {"parameters": default_config_dict()["montecarlo"]["parameters"]}
        spreads_given = validate(MonteCarloStudy, default, ("montecarlo",)).parameters
    spreads = []
    for path, spec in spreads_given.items():
        s = spec.given()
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
    """The built-in default study: the Atlas demonstrator with realistic tolerances."""
    return config_from_dict(default_config_dict(), **overrides)
