"""`[layout]` and `[[wheel]]` tables (validated by `schema.LayoutTable`/`WheelTable`) into a
`Layout`, and back (see docs/config.md and examples/layout_atlas.toml)."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import jax.numpy as jnp

from .._errors import ConfigError
from .._layout import Layout, contact_frame
from .._presets import PRESETS, preset
from .schema import LayoutTable, WheelTable, strip_unit, validate


def check_keys(table: dict, allowed: set, where: str) -> None:
    """Unknown keys of a free-form table (objective terms) as a `ConfigError`."""
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise ConfigError(
            f"unknown key(s) {', '.join(repr(k) for k in unknown)} in [{where}]; "
            f"allowed: {', '.join(sorted(allowed))}."
        )


def load_toml(path) -> dict:
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"config file not found: {p}")
    try:
        return tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{p}: invalid TOML: {e}") from e


#: `[layout]` preset keys and the built-in layouts they apply to (`sphere_radius_m` and
#: `wheel_radius_m` apply to all but `atlas_demonstrator`, which ignores them).
_ONLY = {
    "elevation_deg": ("atlas", "atlas_demonstrator"),
    "convention": ("atlas", "atlas_demonstrator"),
    "roller_angle_deg": ("atlas", "orthogonal"),
}


def preset_layout(name: str, **keys) -> Layout:
    """A built-in layout with the `[layout]` preset keys (degrees, metres; None: not given)."""
    keys = {k: v for k, v in keys.items() if v is not None}
    if name not in PRESETS:
        raise ConfigError(f"[layout] unknown preset {name!r}; choose one of {', '.join(PRESETS)}.")
    for key, v in keys.items():
        if name not in _ONLY.get(key, (name,)):
            raise ConfigError(
                f"[layout] `{key}` applies to the {'/'.join(_ONLY[key])} presets, not {name!r}."
            )
    kw = {
        strip_unit(k): math.radians(v) if k.endswith("_deg") else v
        for k, v in keys.items()
        if name != "atlas_demonstrator" or not k.endswith("radius_m")
    }
    try:
        return preset(name, **kw)
    except ValueError as e:
        raise ConfigError(f"[layout] {e}") from e


def _wheel(i: int, w: dict):
    where = f"[wheel {i + 1}]"
    if "contact_dir" in w or "actuation_dir" in w:
        if not ("contact_dir" in w and "actuation_dir" in w):
            raise ConfigError(f"{where} needs both `contact_dir` and `actuation_dir`.")
        R, v = w["contact_dir"], w["actuation_dir"]
    else:
        missing = [k for k in ("azimuth_deg", "latitude_deg") if k not in w]
        if missing:
            raise ConfigError(
                f"{where} missing {', '.join(missing)} (or give contact_dir and actuation_dir)."
            )
        R, v = contact_frame(
            *(math.radians(w.get(k, 0.0)) for k in ("azimuth_deg", "latitude_deg", "tilt_deg"))
        )
    if "radius_m" not in w:
        raise ConfigError(f"{where} `radius_m` is required.")
    return [float(x) for x in R], [float(x) for x in v]


def layout_from_dict(cfg: dict) -> Layout:
    """A `Layout` from a parsed dict with `[layout]` and optional `[[wheel]]` tables."""
    lay = validate(LayoutTable, cfg.get("layout", {}), ("layout",)).given()
    wheels = cfg.get("wheel", [])
    if not isinstance(wheels, list):
        raise ConfigError("`wheel` must be an array of tables ([[wheel]]).")
    wheels = [validate(WheelTable, w, ("wheel", i)).given() for i, w in enumerate(wheels)]
    if not wheels:
        if "preset" not in lay:
            raise ConfigError("[layout] needs `preset` or at least three [[wheel]] tables.")
        return preset_layout(lay.pop("preset"), **lay)
    if "sphere_radius_m" not in lay:
        raise ConfigError("[layout] `sphere_radius_m` is required with [[wheel]] tables.")
    frames = [_wheel(i, w) for i, w in enumerate(wheels)]

    def col(name, default, f=float):
        return [f(w.get(name, default)) for w in wheels]

    try:
        return Layout.from_vectors(
            jnp.array([R for R, _ in frames]),
            jnp.array([v for _, v in frames]),
            sphere_radius=lay["sphere_radius_m"],
            wheel_radii=jnp.array(col("radius_m", 0.0)),
            roller_angles=jnp.radians(jnp.array(col("roller_angle_deg", 90.0))),
            race_types=tuple(col("race", "single", str)),
            race_offsets=jnp.array(col("race_offset_m", 0.0)),
            roller_radii=jnp.array(col("roller_radius_m", 0.0)),
            rollers_per_race=jnp.array(col("rollers_per_race", 8.0)),
        )
    except ValueError as e:
        raise ConfigError(f"[layout] invalid layout: {e}") from e


def layout_to_dict(layout: Layout) -> dict:
    """The `[layout]` and `[[wheel]]` tables of a layout (inverse of `layout_from_dict`)."""
    return {
        "layout": {"sphere_radius_m": float(layout.sphere_radius)},
        "wheel": [
            {
                "contact_dir": [float(x) for x in layout.contact_dirs[i]],
                "actuation_dir": [float(x) for x in layout.actuation_dirs[i]],
                "radius_m": float(layout.wheel_radii[i]),
                "roller_angle_deg": math.degrees(float(layout.roller_angles[i])),
                "race": layout.race_types[i],
                "race_offset_m": float(layout.race_offsets[i]),
                "roller_radius_m": float(layout.roller_radii[i]),
                "rollers_per_race": float(layout.rollers_per_race[i]),
            }
            for i in range(layout.num_wheels)
        ],
    }
