"""The Monte Carlo study: the built-in default study and the `[montecarlo]` tables
(docs/montecarlo.md) into a `MonteCarloConfig`."""

from __future__ import annotations

import math
import tomllib

import jax.numpy as jnp
import numpy as np

from .._errors import ConfigError
from .._montecarlo import model as mc
from .._montecarlo.run import MonteCarloConfig

#: The built-in default study (also examples/montecarlo_atlas.toml; see docs/montecarlo.md).
DEFAULT_CONFIG_TOML = """\
# Monte Carlo over the tolerances of the Atlas demonstrator (atlasjax montecarlo).
# Schema: docs/montecarlo.md. Tolerances: 1 sigma for normal laws (relative_pct in percent
# of the nominal, absolute in the parameter's unit), half-width for uniform laws.

[montecarlo]
samples = 1000
seed = 0
chunk_size = 256
sensitivities = true       # gradient-based sensitivities at the nominal (forward mode)

# The platform in the schema of `atlasjax simulate` (docs/config.md): [layout] (or
# [[wheel]] tables), [wheel_shape], [platform]. This is
# aj.thesis_atlas_params(vibration_model="coupled", contact_damping=8500).
[layout]
preset = "atlas"           # R = 1.22 m, r = 7.58 cm
elevation_deg = 40.0

[wheel_shape]
kind = "standard"          # 14 rollers, r_b = 7.58 cm
roundness = 0.4485

[platform]
vibration_model = "coupled"
contact_damping_n_s_per_m = 8500.0
# gravity_m_per_s2 = [0.0, 0.0, -9.81]   # loads the contacts statically (off in the thesis)

[drive]
wheel_speeds = [0.1, 1.2, 0.9]   # rad/s, commanded (nominal) wheel speeds

[simulation]
enabled = true
t1 = 1.0          # s
dt = 1e-3         # s (5e-5 relative accuracy on the peak, thesis case, docs/model.md F14)
substeps = 10

# Wheel placement: machining / assembly errors of the wheel mounts, 0.5 deg 1 sigma.
[parameters.placement_azimuth_deg]
distribution = "normal"
absolute = 0.5

[parameters.placement_latitude_deg]
distribution = "normal"
absolute = 0.5

[parameters.placement_tilt_deg]
distribution = "normal"
absolute = 0.5

# Stiffness spread of the roller contacts and the wheel mounts: 10 % 1 sigma.
[parameters.contact_stiffness]
distribution = "normal"
relative_pct = 10.0

[parameters.mount_stiffness]
distribution = "normal"
relative_pct = 10.0

# Wheel roundness eta (gap fraction, eq. 3.10): 0.02 1 sigma, truncated at 3 sigma.
[parameters.roundness]
distribution = "truncated_normal"
absolute = 0.02
truncate = 3.0

# Friction coefficient mu: 10 % 1 sigma, truncated at 3 sigma (stays positive).
[parameters.friction]
distribution = "truncated_normal"
relative_pct = 10.0
truncate = 3.0

# Sphere mass and inertia: 5 % 1 sigma each.
[parameters.sphere_mass]
distribution = "normal"
relative_pct = 5.0

[parameters.sphere_inertia_scale]
distribution = "normal"
relative_pct = 5.0

# Centre-of-mass offset of the sphere: 1 mm 1 sigma per axis.
[parameters.com_offset]
distribution = "normal"
absolute = 1e-3
"""

_MC_KEYS = {"samples", "seed", "chunk_size", "sensitivities", "devices"}
_SIM_KEYS = {"enabled", "t1", "dt", "substeps"}
_DRIVE_KEYS = {"wheel_speeds"}
_SPREAD_KEYS = {"distribution", "absolute", "relative_pct", "truncate", "shared"}


def _config_error(msg):
    return ConfigError(msg)


def default_config_dict() -> dict:
    """The built-in default study as a parsed TOML dict (`DEFAULT_CONFIG_TOML`)."""
    return tomllib.loads(DEFAULT_CONFIG_TOML)


def _check_keys(table, allowed, where):
    from .layout import check_keys

    if not isinstance(table, dict):
        raise _config_error(f"[{where}] must be a table.")
    check_keys(table, allowed, where)


def platform_from_dict(cfg: dict):
    """`PlatformParams` from `[layout]`/`[[wheel]]`, `[wheel_shape]` and `[platform]`, in the
    schema of `atlasjax simulate` (`atlasjax/_config/platform.py`, docs/config.md)."""
    from .platform import platform_from_dict as shared

    if "layout" not in cfg and "wheel" not in cfg:
        raise _config_error("the study needs a [layout] table (or [[wheel]] tables).")
    return shared(cfg)


def config_from_dict(cfg: dict, *, samples=None, chunk_size=None, seed=None) -> MonteCarloConfig:
    """Build a `MonteCarloConfig` from a parsed TOML dict (schema: docs/montecarlo.md).

    Tables: `[montecarlo]`; `[layout]` (or `[[wheel]]`), `[wheel_shape]` and `[platform]` in
    the schema of `atlasjax simulate`; `[drive]`, `[simulation]`, `[parameters.<path>]`.
    Keyword arguments override `[montecarlo]` (the command-line options).

    **Raises:** `ConfigError` naming the table and key for unknown keys or invalid values.
    """
    allowed_top = {"montecarlo", "platform", "drive", "simulation", "parameters", "layout"}
    allowed_top |= {"wheel", "wheel_shape"}
    _check_keys(cfg, allowed_top, "top level")
    m = dict(cfg.get("montecarlo", {}))
    _check_keys(m, _MC_KEYS, "montecarlo")
    params = platform_from_dict(cfg)
    n = params.num_wheels
    drive = dict(cfg.get("drive", {}))
    _check_keys(drive, _DRIVE_KEYS, "drive")
    w = np.asarray(drive.get("wheel_speeds", [0.1, 1.2, 0.9][:n] + [1.0] * max(0, n - 3)), float)
    if w.shape != (n,) or not np.all(np.isfinite(w)):
        raise _config_error(f"[drive] `wheel_speeds` needs {n} finite values, got {w.tolist()}.")
    sim = dict(cfg.get("simulation", {}))
    _check_keys(sim, _SIM_KEYS, "simulation")
    try:
        t1, dt = float(sim.get("t1", 1.0)), float(sim.get("dt", 1e-3))
        substeps = int(sim.get("substeps", 10))
    except (TypeError, ValueError) as e:
        raise _config_error(f"[simulation]: {e}") from e
    if not (t1 > 0 and dt > 0 and substeps >= 1 and math.isfinite(t1 + dt)):
        raise _config_error(
            f"[simulation] needs t1 > 0, dt > 0 and substeps >= 1; got t1={t1}, dt={dt}, "
            f"substeps={substeps}."
        )
    scenario = mc.Scenario(
        jnp.asarray(w), simulate=bool(sim.get("enabled", True)), t1=t1, dt=dt, substeps=substeps
    )
    table = cfg.get("parameters", {})
    if not isinstance(table, dict):
        raise _config_error("[parameters] must be a table of [parameters.<path>] tables.")
    spreads = []
    for path, spec in table.items():
        _check_keys(spec, _SPREAD_KEYS, f"parameters.{path}")
        try:
            spreads.append(
                mc.make_spread(
                    params,
                    path,
                    distribution=spec.get("distribution", "normal"),
                    absolute=spec.get("absolute"),
                    relative_pct=spec.get("relative_pct"),
                    truncate=float(spec.get("truncate", 3.0)),
                    shared=bool(spec.get("shared", False)),
                )
            )
        except ValueError as e:
            raise _config_error(f"[parameters.{path}]: {e}") from e
    try:
        model = mc.UncertaintyModel(params, tuple(spreads))
    except ValueError as e:
        raise _config_error(f"[parameters]: {e}") from e
    samples = int(m.get("samples", 1000) if samples is None else samples)
    chunk = int(m.get("chunk_size", 256) if chunk_size is None else chunk_size)
    seed = int(m.get("seed", 0) if seed is None else seed)
    devices = m.get("devices")
    if samples < 1 or chunk < 1:
        raise _config_error(f"`samples` and `chunk_size` must be >= 1, got {samples}, {chunk}.")
    if devices is not None and int(devices) < 1:
        raise _config_error(f"[montecarlo] `devices` must be >= 1, got {devices}.")
    return MonteCarloConfig(
        model=model,
        scenario=scenario,
        samples=samples,
        seed=seed,
        chunk_size=chunk,
        sensitivities=bool(m.get("sensitivities", True)),
        devices=None if devices is None else int(devices),
        description=cfg,
    )


def default_config(**overrides) -> MonteCarloConfig:
    """The built-in default study: the Atlas demonstrator with realistic tolerances."""
    return config_from_dict(default_config_dict(), **overrides)
