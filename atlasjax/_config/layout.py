"""TOML schema for layouts (see docs/config.md and examples/layout_atlas.toml).

```toml
[layout]
sphere_radius_m = 0.15       # required unless `preset` is given
preset = "atlas"             # optional: start from a preset (orthogonal, atlas, ...)
elevation_deg = 40.0         # preset argument (atlas, atlas_demonstrator)
roller_angle_deg = 90.0      # preset argument (orthogonal, atlas)

[[wheel]]                    # one table per wheel (replaces the preset's wheels)
azimuth_deg = 0.0            # either angles ...
latitude_deg = -40.0
tilt_deg = 0.0
# contact_dir = [1, 0, 0]    # ... or unit vectors
# actuation_dir = [0, 1, 0]
radius_m = 0.025
roller_angle_deg = 90.0
race = "single"              # single | dual | triple
race_offset_m = 0.0
roller_radius_m = 0.0
rollers_per_race = 8
```
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import jax.numpy as jnp

from .._errors import ConfigError
from .._layout import Layout, contact_frame
from .._presets import PRESETS, preset

LAYOUT_KEYS = {
    "sphere_radius_m",
    "preset",
    "elevation_deg",
    "roller_angle_deg",
    "convention",
    "wheel_radius_m",
}
WHEEL_KEYS = {
    "azimuth_deg",
    "latitude_deg",
    "tilt_deg",
    "contact_dir",
    "actuation_dir",
    "radius_m",
    "roller_angle_deg",
    "race",
    "race_offset_m",
    "roller_radius_m",
    "rollers_per_race",
}


def check_keys(table: dict, allowed: set, where: str) -> None:
    unknown = sorted(set(table) - allowed)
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


def preset_layout(
    name: str,
    *,
    elevation_deg=None,
    roller_angle_deg=None,
    convention=None,
    sphere_radius_m=None,
    wheel_radius_m=None,
) -> Layout:
    if name not in PRESETS:
        raise ConfigError(f"unknown preset {name!r}; choose one of {', '.join(PRESETS)}.")
    kw = {}
    if elevation_deg is not None:
        if name not in ("atlas", "atlas_demonstrator"):
            raise ConfigError(f"`elevation_deg` applies to the atlas presets, not {name!r}.")
        kw["elevation"] = math.radians(float(elevation_deg))
    if convention is not None:
        kw["convention"] = str(convention)
    if roller_angle_deg is not None:
        if name not in ("atlas", "orthogonal"):
            raise ConfigError(f"`roller_angle_deg` applies to orthogonal/atlas, not {name!r}.")
        kw["roller_angle"] = math.radians(float(roller_angle_deg))
    if sphere_radius_m is not None and name != "atlas_demonstrator":
        kw["sphere_radius"] = float(sphere_radius_m)
    if wheel_radius_m is not None and name != "atlas_demonstrator":
        kw["wheel_radius"] = float(wheel_radius_m)
    try:
        return preset(name, **kw)
    except ValueError as e:
        raise ConfigError(str(e)) from e


def layout_from_dict(cfg: dict) -> Layout:
    """Build a `Layout` from a parsed TOML dict with `[layout]` and optional `[[wheel]]`."""
    lay = dict(cfg.get("layout", {}))
    check_keys(lay, LAYOUT_KEYS, "layout")
    wheels = cfg.get("wheel", [])
    if not isinstance(wheels, list):
        raise ConfigError("`wheel` must be an array of tables ([[wheel]]).")
    if not wheels:
        name = lay.get("preset")
        if name is None:
            raise ConfigError("[layout] needs `preset` or at least three [[wheel]] tables.")
        return preset_layout(
            name,
            elevation_deg=lay.get("elevation_deg"),
            roller_angle_deg=lay.get("roller_angle_deg"),
            convention=lay.get("convention"),
            sphere_radius_m=lay.get("sphere_radius_m"),
            wheel_radius_m=lay.get("wheel_radius_m"),
        )
    if "sphere_radius_m" not in lay:
        raise ConfigError("[layout] `sphere_radius_m` is required with [[wheel]] tables.")
    Rs, vs, kw = (
        [],
        [],
        {
            k: []
            for k in (
                "wheel_radii",
                "roller_angles",
                "race_types",
                "race_offsets",
                "roller_radii",
                "rollers_per_race",
            )
        },
    )
    for i, w in enumerate(wheels):
        check_keys(w, WHEEL_KEYS, f"wheel {i + 1}")
        if "contact_dir" in w or "actuation_dir" in w:
            if not ("contact_dir" in w and "actuation_dir" in w):
                raise ConfigError(f"[wheel {i + 1}] needs both `contact_dir` and `actuation_dir`.")
            for key in ("contact_dir", "actuation_dir"):
                if len(w[key]) != 3:
                    raise ConfigError(f"[wheel {i + 1}] `{key}` must have 3 components.")
            Rs.append([float(x) for x in w["contact_dir"]])
            vs.append([float(x) for x in w["actuation_dir"]])
        else:
            missing = [k for k in ("azimuth_deg", "latitude_deg") if k not in w]
            if missing:
                raise ConfigError(
                    f"[wheel {i + 1}] missing {', '.join(missing)} "
                    "(or give contact_dir and actuation_dir)."
                )
            R, v = contact_frame(
                math.radians(w["azimuth_deg"]),
                math.radians(w["latitude_deg"]),
                math.radians(w.get("tilt_deg", 0.0)),
            )
            Rs.append([float(x) for x in R])
            vs.append([float(x) for x in v])
        if "radius_m" not in w:
            raise ConfigError(f"[wheel {i + 1}] `radius_m` is required.")
        kw["wheel_radii"].append(float(w["radius_m"]))
        kw["roller_angles"].append(math.radians(float(w.get("roller_angle_deg", 90.0))))
        kw["race_types"].append(str(w.get("race", "single")))
        kw["race_offsets"].append(float(w.get("race_offset_m", 0.0)))
        kw["roller_radii"].append(float(w.get("roller_radius_m", 0.0)))
        kw["rollers_per_race"].append(float(w.get("rollers_per_race", 8)))
    try:
        return Layout.from_vectors(
            jnp.array(Rs),
            jnp.array(vs),
            sphere_radius=float(lay["sphere_radius_m"]),
            wheel_radii=jnp.array(kw["wheel_radii"]),
            roller_angles=jnp.array(kw["roller_angles"]),
            race_types=tuple(kw["race_types"]),
            race_offsets=jnp.array(kw["race_offsets"]),
            roller_radii=jnp.array(kw["roller_radii"]),
            rollers_per_race=jnp.array(kw["rollers_per_race"]),
        )
    except ValueError as e:
        raise ConfigError(f"invalid layout: {e}") from e


def layout_to_dict(layout: Layout) -> dict:
    """JSON/TOML-friendly description of a layout (inverse of `layout_from_dict`)."""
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
