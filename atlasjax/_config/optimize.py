"""The `atlasjax optimize` study: the flagship study and the config tables of an
optimisation (`FLAGSHIP`, `merge_config`, `platform_from_config`, `duty_from_config`,
`build_study`). See the `atlasjax optimize` help and optimize/README.md.
"""

from __future__ import annotations

import copy
import math

from .._errors import ConfigError
from .layout import check_keys, layout_from_dict

#: The flagship study (optimize/README.md documents every choice).
FLAGSHIP = {
    "study": "flagship: Atlas demonstrator layout, standard wheels",
    "platform": {
        "preset": "thesis_atlas",
        "elevation_deg": 40.0,
        "wheel": "standard",
        "eta": 0.4485,
        "vibration_model": "coupled",
        "contact_damping_n_s_per_m": 8500.0,
        "gravity_m_per_s2": [0.0, 0.0, -9.81],
    },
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
    "duty_cycle": {
        "speed_rad_s": 1.0,
        "acceleration_rad_s2": 2.0,
        "directions": 26,
        "vibration_omegas_rad_s": [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]],
        "num_phases": 8,
        "t1_s": 0.25,
        "dt_s": 1.0e-3,
        "substeps": 10,
        "smooth_p": 16.0,
        "num_speed_errors": 8,
        "speed_error": 0.01,
        "seed": 0,
        "trace_t1_s": 1.0,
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
    "constraints": {
        "separation": True,
        "clearance_m": 0.0,
        "min_normal_fraction": 0.1,
        "sigma_min": 0.2,
        "penalty_weight": 1000.0,
    },
    "optimizer": {
        "method": "adam",
        "steps": 150,
        "learning_rate": 0.05,
        "schedule": "cosine",
        "final_lr_fraction": 0.01,
        "warmup_steps": 0,
        "num_starts": 1,
        "start_scale": 0.5,
        "seed": 0,
        "gtol": 1e-8,
        "ftol": 0.0,
        "patience": 5,
        "checkpoint_every": 25,
    },
}
REPLACED_TABLES = ("variables", "ties", "objective")
PLATFORM_KEYS = {
    "preset",
    "elevation_deg",
    "wheel",
    "eta",
    "num_rollers",
    "vibration_model",
    "contact_stiffness_n_per_m",
    "contact_damping_n_s_per_m",
    "mount_stiffness_n_per_m",
    "mount_damping_n_s_per_m",
    "sphere_mass_kg",
    "wheel_mass_kg",
    "friction",
    "gravity_m_per_s2",
    "preload_n",
}
PLATFORM_FIELDS = {
    "contact_stiffness_n_per_m": "contact_stiffness",
    "contact_damping_n_s_per_m": "contact_damping",
    "mount_stiffness_n_per_m": "mount_stiffness",
    "mount_damping_n_s_per_m": "mount_damping",
    "sphere_mass_kg": "sphere_mass",
    "wheel_mass_kg": "wheel_mass",
    "friction": "friction",
    "gravity_m_per_s2": "gravity",
    "preload_n": "preload",
}
BOUND_UNITS = {
    "azimuth": "deg",
    "elevation": "deg",
    "tilt": "deg",
    "roller_angle": "deg",
    "wheel_radius": "m",
    "contact_stiffness": "n_per_m",
    "contact_damping": "n_s_per_m",
    "mount_stiffness": "n_per_m",
    "mount_damping": "n_s_per_m",
    "roundness": "",
}
DUTY_KEYS = set(FLAGSHIP["duty_cycle"])
TOP_KEYS = {"study", "platform", "layout", "wheel", *FLAGSHIP}


# ---------------------------------------------------------------------------- config
def merge_config(user: dict | None) -> dict:
    """The flagship config with `user` merged over it (see the module docstring)."""
    cfg = copy.deepcopy(FLAGSHIP)
    if not user:
        return cfg
    check_keys(user, TOP_KEYS, "top level")
    for key, val in user.items():
        if key in ("study", "layout", "wheel"):
            cfg[key] = val
        elif key in REPLACED_TABLES:
            if not isinstance(val, dict):
                raise ConfigError(f"[{key}] must be a table.")
            cfg[key] = copy.deepcopy(val)
        else:
            if not isinstance(val, dict):
                raise ConfigError(f"[{key}] must be a table.")
            cfg[key].update(copy.deepcopy(val))
    if user.get("platform", {}).get("preset") not in (None, "thesis_atlas"):
        for key in ("elevation_deg", "wheel"):  # flagship keys of the thesis_atlas preset
            if key not in user["platform"]:
                cfg["platform"].pop(key, None)
    return cfg


def _floats(v, key, where, n=None):
    try:
        out = [float(x) for x in v] if isinstance(v, (list, tuple)) else float(v)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"[{where}] `{key}` must be numeric, got {v!r}.") from e
    if n is not None and (not isinstance(out, list) or len(out) != n):
        raise ConfigError(f"[{where}] `{key}` must be a list of {n} numbers, got {v!r}.")
    return out


def platform_from_config(cfg: dict):
    import atlasjax as aj

    tab = dict(cfg["platform"])
    check_keys(tab, PLATFORM_KEYS, "platform")
    kw = {}
    for key, field in PLATFORM_FIELDS.items():
        if key in tab:
            n = 3 if key in ("gravity_m_per_s2", "preload_n") else None
            kw[field] = _floats(tab[key], key, "platform", n)
    kw["vibration_model"] = str(tab.get("vibration_model", "coupled"))
    preset = tab.get("preset", "thesis_atlas")
    try:
        if preset == "thesis_atlas":
            if "num_rollers" in tab:
                raise ConfigError("[platform] `num_rollers` applies to preset = 'layout' only.")
            return aj.thesis_atlas_params(
                elevation_deg=float(tab.get("elevation_deg", 40.0)),
                wheel=str(tab.get("wheel", "standard")),
                eta=float(tab.get("eta", 0.4485)),
                **kw,
            )
        if preset == "thesis_orthogonal":
            for bad in ("elevation_deg", "wheel", "num_rollers"):
                if bad in tab:
                    raise ConfigError(f"[platform] `{bad}` does not apply to 'thesis_orthogonal'.")
            return aj.thesis_orthogonal_params(eta=float(tab.get("eta", 0.4485)), **kw)
        if preset == "layout":
            if "elevation_deg" in tab or "wheel" in tab:
                raise ConfigError("[platform] preset 'layout' takes the geometry from [layout].")
            lay = layout_from_dict({"layout": cfg.get("layout", {}), "wheel": cfg.get("wheel", [])})
            shape = aj.WheelShape.standard(
                float(tab.get("num_rollers", 14.0)),
                float(tab.get("eta", 0.4485)),
                lay.wheel_radii,
                num_wheels=lay.num_wheels,
            )
            return aj.make_params(lay, shape, **kw)
    except ValueError as e:
        if isinstance(e, ConfigError):
            raise
        raise ConfigError(f"[platform] invalid platform: {e}") from e
    raise ConfigError(
        f"[platform] unknown preset {preset!r}; choose thesis_atlas, thesis_orthogonal or layout."
    )


def _bounds(tab: dict) -> dict:
    from .._optimize.design import KINDS

    out = {}
    allowed = {f"{k}_{u}" if u else k: k for k, u in BOUND_UNITS.items()}
    check_keys(tab, set(allowed), "bounds")
    for key, val in tab.items():
        kind = allowed[key]
        assert kind in KINDS
        if val is None or val is False:
            out[kind] = None
            continue
        lo, hi = _floats(val, key, "bounds", 2)
        if BOUND_UNITS[kind] == "deg":
            lo, hi = math.radians(lo), math.radians(hi)
        out[kind] = (lo, hi)
    return out


def duty_from_config(tab: dict, num_wheels: int):
    from .._optimize.objectives import DutyCycle

    check_keys(tab, DUTY_KEYS, "duty_cycle")
    vo = tab["vibration_omegas_rad_s"]
    if not isinstance(vo, list) or not all(isinstance(r, list) and len(r) == 3 for r in vo):
        raise ConfigError("[duty_cycle] `vibration_omegas_rad_s` must be a list of [x, y, z].")
    try:
        return DutyCycle.default(
            num_wheels,
            speed=float(tab["speed_rad_s"]),
            acceleration=float(tab["acceleration_rad_s2"]),
            directions=int(tab["directions"]),
            vibration_omegas=[_floats(r, "vibration_omegas_rad_s", "duty_cycle", 3) for r in vo],
            num_phases=int(tab["num_phases"]),
            num_speed_errors=int(tab["num_speed_errors"]),
            speed_error=float(tab["speed_error"]),
            seed=int(tab["seed"]),
            t1=float(tab["t1_s"]),
            dt=float(tab["dt_s"]),
            substeps=int(tab["substeps"]),
            smooth_p=float(tab["smooth_p"]),
        )
    except ValueError as e:
        if isinstance(e, ConfigError):
            raise
        raise ConfigError(f"[duty_cycle] {e}") from e


def build_study(cfg: dict):
    """(problem, OptimizeConfig) of a study config (merged over the flagship first);
    `ConfigError` names bad keys."""
    from .._optimize.constraints import Constraints
    from .._optimize.design import DesignSpace
    from .._optimize.objectives import TERMS, Objective
    from .._optimize.run import OptimizeConfig, Problem

    cfg = merge_config(cfg)
    params = platform_from_config(cfg)
    duty = duty_from_config(cfg["duty_cycle"], params.num_wheels)
    obj_tab = dict(cfg["objective"])
    normalise = bool(obj_tab.pop("normalise", True))
    options = obj_tab.pop("options", {})
    check_keys(obj_tab, set(TERMS), "objective")
    if not isinstance(options, dict):
        raise ConfigError("[objective.options] must be a table of tables.")
    try:
        objective = Objective(
            {k: float(v) for k, v in obj_tab.items()}, duty, options, normalise=normalise
        )
        ctab = dict(cfg["constraints"])
        check_keys(ctab, set(FLAGSHIP["constraints"]), "constraints")
        constraints = Constraints(
            separation=bool(ctab.get("separation", True)),
            clearance_m=float(ctab.get("clearance_m", 0.0)),
            min_normal_fraction=_none_or_float(ctab.get("min_normal_fraction", 0.1)),
            sigma_min=_none_or_float(ctab.get("sigma_min", 0.2)),
            penalty_weight=float(ctab.get("penalty_weight", 1e3)),
        )
        space = DesignSpace(params, cfg["variables"], cfg["ties"], _bounds(cfg["bounds"]))
        problem = Problem(space, objective, constraints)
        otab = dict(cfg["optimizer"])
        check_keys(otab, set(FLAGSHIP["optimizer"]), "optimizer")
        opt = OptimizeConfig(**otab)
    except ConfigError:
        raise
    except (ValueError, TypeError) as e:
        raise ConfigError(str(e)) from e
    return problem, opt


def _none_or_float(v):
    return None if v is None or v is False else float(v)
