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
from .platform import Config, resolve, run_from_table
from .schema import MonteCarloStudy, RunTable, validate

#: The built-in default study (also examples/montecarlo_atlas.toml; see docs/montecarlo.md).
DEFAULT_CONFIG_TOML = """\
# Monte Carlo over the tolerances of the Atlas demonstrator (atlasjax montecarlo).
# Schema: docs/config.md; tolerance paths and laws: docs/montecarlo.md. Tolerances: 1 sigma
# for normal laws (relative_pct in percent of the nominal, absolute in the parameter's
# unit), half-width for uniform laws.

# aj.thesis_atlas_params(vibration_model="coupled", contact_damping=8500): the Atlas layout
# at 40 deg elevation, R = 1.22 m, standard wheels (14 rollers, r_b = 7.58 cm, eta = 0.4485).
preset = "atlas"

[platform]
# The three wheels below the equator carry the sphere's weight: every contact is pressed
# (static normal force 25.4 N per wheel), so the kinetic-slip margin of a sample says
# whether that sample holds its contacts.
gravity_m_per_s2 = [0.0, 0.0, -9.81]

[drive]
constant = [0.1, 1.2, 0.9]   # rad/s, commanded (nominal) wheel speeds

[montecarlo]
samples = 1000
seed = 0
chunk_size = 256
sensitivities = true       # gradient-based sensitivities at the nominal (forward mode)
simulate = true

[montecarlo.run]           # the per-sample runs (over [run])
t_end_s = 1.0
dt_s = 1e-3                # 5e-5 relative accuracy on the peak, thesis case (docs/model.md F14)
substeps = 10

# Wheel placement: machining / assembly errors of the wheel mounts, 0.5 deg 1 sigma.
[montecarlo.parameters.placement_azimuth_deg]
distribution = "normal"
absolute = 0.5

[montecarlo.parameters.placement_latitude_deg]
distribution = "normal"
absolute = 0.5

[montecarlo.parameters.placement_tilt_deg]
distribution = "normal"
absolute = 0.5

# Stiffness spread of the roller contacts and the wheel mounts: 10 % 1 sigma.
[montecarlo.parameters.contact_stiffness]
distribution = "normal"
relative_pct = 10.0

[montecarlo.parameters.mount_stiffness]
distribution = "normal"
relative_pct = 10.0

# Wheel roundness eta (gap fraction, eq. 3.10): 0.02 1 sigma, truncated at 3 sigma.
[montecarlo.parameters.roundness]
distribution = "truncated_normal"
absolute = 0.02
truncate = 3.0

# Friction coefficient mu: 10 % 1 sigma, truncated at 3 sigma (stays positive).
[montecarlo.parameters.friction]
distribution = "truncated_normal"
relative_pct = 10.0
truncate = 3.0

# Sphere mass and inertia: 5 % 1 sigma each.
[montecarlo.parameters.sphere_mass]
distribution = "normal"
relative_pct = 5.0

[montecarlo.parameters.sphere_inertia_scale]
distribution = "normal"
relative_pct = 5.0

# Centre-of-mass offset of the sphere: 1 mm 1 sigma per axis.
[montecarlo.parameters.com_offset]
distribution = "normal"
absolute = 1e-3
"""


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
    flags = {k: v for k, v in flags.items() if v is not None}
    config = cfg if isinstance(cfg, Config) else resolve(cfg)
    raw = {**config.tables.get("montecarlo", {}), **flags}
    study = validate(MonteCarloStudy, raw, ("montecarlo",))
    params = config.params
    drive = config.file.drive
    if drive.mode not in (None, "speed") or drive.constant is None:
        raise ConfigError(
            "[drive] the Monte Carlo study needs constant wheel speeds: `constant` = [...] "
            'rad/s with mode = "speed".'
        )
    w = np.asarray(config.drive.wheel.values[0])
    run_raw = {**config.tables.get("run", {}), **raw.get("run", {})}
    run = run_from_table(validate(RunTable, run_raw, ("montecarlo", "run")), "montecarlo.run")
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
        description=config.tables,
    )
    from .check import mc_estimate

    mcc.checks = mc_estimate(mcc, params.num_wheels)  # refuses a run out of reach
    return mcc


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
