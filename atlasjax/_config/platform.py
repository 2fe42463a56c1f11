"""A configuration file into core objects: presets, merging, the platform tables
(`[layout]`/`[[wheel]]`, `[wheel_shape]`, `[platform]`), `[drive]` and `[run]`, and the
echo of what was used (reloadable TOML).

A file is merged onto a base case, a *preset* (`SIM_PRESETS`, written in the same schema),
so it only has to say what differs:

```toml
preset = "atlas"                 # base case (default "orthogonal"); --preset overrides
title = "my case"
[platform]
contact_damping_n_s_per_m = 20000.0
```

Merge rules: `[[wheel]]` tables replace the base's layout (with the file's `[layout]`);
without them `[layout]` is merged key by key onto the base's, unless it names another
`preset` (then it replaces it); `[wheel_shape]` likewise, unless its `kind` differs;
`[platform]` and `[run]` are merged key by key; `[drive]` replaces the base's; study
sections (`[optimize]`, `[montecarlo]`) are the file's.

Every bad value raises `ConfigError` naming the table and the key: the schema
(`schema.py`) checks types, ranges and unknown keys; the builders here check what needs the
layout (one value per wheel) or several keys; errors the core raises (`ValueError` from
`PlatformParams`, `WheelShape`, `Schedule`, `Drive`) get the table name prefixed.
"""

from __future__ import annotations

import copy
import functools
import math
import tomllib
from dataclasses import dataclass, field
from importlib.resources import files
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import tomlkit

from .._errors import ConfigError
from .._params import PlatformParams, make_params
from .._profiles import fillet_profile_names, or_quoted, variant
from .._schedule import Schedule
from .._simulate import Drive
from .._wheel_shape import WheelShape
from .layout import layout_from_dict, layout_to_dict, load_toml
from .schema import PER_WHEEL, ConfigFile, PlatformTable, RunTable, Table, strip_unit, validate

#: Built-in base cases, written as config files in the schema (`presets/<name>.toml`, with
#: the reasons for their values); every preset holds its contacts over its run.
PRESET_NAMES = ("orthogonal", "orthogonal_rigid", "perfect_world", "atlas", "atlas_mecanum")
DEFAULT_PRESET = "orthogonal"


def preset_text(name: str) -> str:
    """The text of a built-in config file (a preset, `flagship` or `montecarlo`)."""
    return (files(__package__) / "presets" / f"{name}.toml").read_text(encoding="utf-8")


SIM_PRESETS: dict[str, dict] = {n: tomllib.loads(preset_text(n)) for n in PRESET_NAMES}

#: `PlatformParams` fields whose name is not the `make_params` keyword (the key without
#: its unit suffix).
_FIELD_NAMES = {"wheel_mass": "wheel_masses", "wheel_inertia": "wheel_inertias"}


def platform_field(key: str) -> str:
    """The `PlatformParams` field a `[platform]` key sets."""
    target = strip_unit(key)
    return _FIELD_NAMES.get(target, target)


def _values(table: Table, where: str, n: int) -> dict:
    """The given values of a validated table; per-wheel lists must have `n` entries."""
    out = {}
    for name, v in table.given().items():
        if PER_WHEEL in type(table).model_fields[name].metadata and isinstance(v, list):
            if len(v) != n:
                raise ConfigError(
                    f"[{where}] `{name}` has {len(v)} entries but the layout has {n} wheels "
                    "(give one number for all wheels or one per wheel)."
                )
        out[name] = np.asarray(v, dtype=float) if isinstance(v, list) else v
    return out


def shape_from_table(table, layout) -> WheelShape:
    """`WheelShape` from a validated `[wheel_shape]` (defaults: 14-roller standard wheel,
    η = 0.4485, r_b = the layout's wheel radii)."""
    n = layout.num_wheels
    vals = _values(table, "wheel_shape", n)
    kind = vals.pop("kind", "standard")
    r_b = vals.get("base_radius_m", np.asarray(layout.wheel_radii))
    only = {
        "standard": ("roundness",),
        "mecanum": ("roller_radius_m",),
    }
    for k in only["mecanum" if kind == "standard" else "standard"]:
        if k in vals:
            other = "mecanum" if kind == "standard" else "standard"
            why = "" if kind == "standard" else " (Mecanum wheels have η = 1)"
            raise ConfigError(f'[wheel_shape] `{k}` applies to kind = "{other}" only{why}.')
    try:
        if kind == "standard":
            profile = vals.get("profile", "geometric")
            if profile == "races":
                # the races' rollers and radii are the layout's (`[[wheel]]`/preset): a
                # `num_rollers` or `base_radius_m` merged in from a base preset, or repeated
                # by a written-out config, does not apply to them
                return WheelShape.from_races(
                    layout,
                    vals.get("roundness", 0.4),
                    fillet_radius=vals.get("fillet_radius_m", 0.0),
                )
            filleted = fillet_profile_names("standard")
            if "fillet_radius_m" in vals and profile not in filleted:
                raise ConfigError(
                    f"[wheel_shape] `fillet_radius_m` applies to profile = {or_quoted(filleted)}"
                    " only."
                )
            return WheelShape.standard(
                vals.get("num_rollers", 14.0),
                vals.get("roundness", 0.4485),
                r_b,
                profile=profile,
                fillet_radius=vals.get("fillet_radius_m", 0.0),
                num_wheels=n,
            )
        # Mecanum wheels default to eq. 4.6 (the thesis' profile and the presets'); "geometric"
        # selects the ideal rollers' 3-D envelope (docs/model.md F21)
        profile = vals.get("profile", "thesis")
        try:
            filleted = variant(profile, "mecanum").fillet
        except ValueError as e:
            raise ConfigError(f"[wheel_shape] `profile`: {e}") from e
        if "fillet_radius_m" in vals and not filleted:
            raise ConfigError(
                "[wheel_shape] `fillet_radius_m` applies to profile = "
                f"{or_quoted(fillet_profile_names('mecanum'))} only for Mecanum wheels."
            )
        return WheelShape.mecanum(
            vals.get("num_rollers", 16.0),
            vals.get("roller_radius_m", 9.0e-3),
            r_b,
            profile=profile,
            fillet_radius=vals.get("fillet_radius_m", 0.0),
            num_wheels=n,
        )
    except ConfigError:
        raise
    except ValueError as e:
        raise ConfigError(f"[wheel_shape] {e}") from e


def params_from_tables(layout, shape, platform: PlatformTable) -> PlatformParams:
    kw = {}
    for name, v in _values(platform, "platform", layout.num_wheels).items():
        if name == "sphere_inertia_kg_m2":
            v = np.asarray(v, dtype=float)
            v = v * np.eye(3) if v.ndim == 0 else np.diag(v) if v.ndim == 1 else v
        kw[strip_unit(name)] = jnp.asarray(v, dtype=float) if isinstance(v, np.ndarray) else v
    if "closure_axis" in kw and float(jnp.linalg.norm(kw["closure_axis"])) == 0.0:
        raise ConfigError("[platform] `closure_axis` must be a non-zero vector.")
    try:
        return make_params(layout, shape, **kw)
    except ValueError as e:
        msg = str(e)
        key = next((k for k in PlatformTable.keys() if f"`{platform_field(k)}`" in msg), None)
        raise ConfigError(f"[platform] {msg}" + (f" (config key `{key}`)" if key else "")) from e


def check_step(dt: float, t_end: float, where: str, key: str = "t_end_s") -> None:
    """A time step longer than its run is refused, naming the table and the keys."""
    if dt > t_end:
        raise ConfigError(f"[{where}] `dt_s` = {dt} must not exceed `{key}` = {t_end}.")


def run_from_table(table: RunTable, where: str = "run") -> RunTable:
    check_step(table.dt_s, table.t_end_s, where)
    return table


def _times(v: dict, key: str) -> np.ndarray:
    t = np.asarray(v[key], dtype=float)
    if t[0] != 0.0:
        raise ConfigError(f"[drive] `{key}` must start at 0 s, got {t[0]!r}.")
    if np.any(np.diff(t) <= 0):
        raise ConfigError(
            f"[drive] `{key}` must be strictly increasing (an empty or reversed time span "
            f"is not allowed), got {t.tolist()}."
        )
    return t


def _rows(v: dict, key: str, times_key: str, num_times: int, width: int, what) -> np.ndarray:
    raw = v[key]
    if not all(isinstance(r, list) for r in raw):
        raise ConfigError(
            f"[drive] `{key}` must be a list of rows (one per entry of `{times_key}`), got {raw!r}."
        )
    if len(raw) != num_times:
        raise ConfigError(
            f"[drive] `{key}` has {len(raw)} rows but `{times_key}` has {num_times} entries."
        )
    for i, r in enumerate(raw):
        if len(r) != width:
            raise ConfigError(
                f"[drive] `{key}` row {i + 1} has {len(r)} columns, expected {width} ({what})."
            )
    return np.asarray(raw, dtype=float)


def drive_from_table(table, num_wheels: int) -> Drive:
    """`Drive` from a validated `[drive]` table for a layout with `num_wheels` wheels."""
    n = num_wheels
    v = table.given()
    mode = v.get("mode", "speed")
    unit = "rad/s" if mode == "speed" else "N m"
    interp = v.get("interpolation", "step")
    sched = [k for k in ("times_s", "values") if k in v]
    if "constant" in v and sched:
        raise ConfigError("[drive] give either `constant` or `times_s` + `values`, not both.")
    if "constant" in v:
        c = np.asarray(v["constant"])
        if c.shape[0] != n:
            raise ConfigError(
                f"[drive] `constant` has {c.shape[0]} values but the layout has {n} wheels "
                f"(one {unit} value per wheel)."
            )
        times, values, interp = np.zeros(1), c[None, :], "step"
    elif sched:
        for k in ("times_s", "values"):
            if k not in v:
                raise ConfigError(f"[drive] `{k}` is required with `{sched[0]}`.")
        times = _times(v, "times_s")
        values = _rows(v, "values", "times_s", times.shape[0], n, f"one {unit} value per wheel")
    else:
        raise ConfigError(
            "[drive] needs the wheel inputs: `constant` = [...] or `times_s` and `values`."
        )
    pf_interp = v.get("platform_force_interpolation", interp)
    if "platform_force_times_s" in v:
        if "platform_force_n" not in v:
            raise ConfigError(
                "[drive] `platform_force_n` rows are required with `platform_force_times_s`."
            )
        pf_t = _times(v, "platform_force_times_s")
        pf_v = _rows(v, "platform_force_n", "platform_force_times_s", pf_t.shape[0], 3, "Px,Py,Pz")
    else:
        p = np.asarray(v.get("platform_force_n", [0.0, 0.0, 0.0]), dtype=float)
        if p.shape != (3,):
            raise ConfigError(
                "[drive] `platform_force_n` must be 3 numbers [Px, Py, Pz] (or rows with "
                "`platform_force_times_s`)."
            )
        pf_t, pf_v, pf_interp = np.zeros(1), p[None, :], "step"
    th0 = v.get("wheel_angles0_rad", 0.0)
    if isinstance(th0, list) and len(th0) != n:
        raise ConfigError(
            f"[drive] `wheel_angles0_rad` has {len(th0)} entries but the layout has {n} wheels "
            "(give one number for all wheels or one per wheel)."
        )
    q0 = np.asarray(v.get("q0", [1.0, 0.0, 0.0, 0.0]))
    if np.linalg.norm(q0) == 0:
        raise ConfigError("[drive] `q0` must be a non-zero quaternion.")
    if "omega0_rad_s" in v and mode != "torque":
        raise ConfigError(
            '[drive] `omega0_rad_s` applies to mode = "torque" only (in speed mode Ω '
            "follows from the wheel speeds)."
        )
    try:
        return Drive(
            wheel=Schedule(jnp.asarray(times), jnp.asarray(values), interp),
            platform_force=Schedule(jnp.asarray(pf_t), jnp.asarray(pf_v), pf_interp),
            wheel_angles0=jnp.broadcast_to(jnp.asarray(th0, dtype=float), (n,)),
            q0=jnp.asarray(q0 / np.linalg.norm(q0)),
            Omega0=jnp.asarray(v.get("omega0_rad_s", [0.0, 0.0, 0.0]), dtype=float),
            mode=mode,
        )
    except ValueError as e:
        raise ConfigError(f"[drive] {e}") from e


# --------------------------------------------------------------------------------------
# Presets, merging, loading
# --------------------------------------------------------------------------------------


def merge_config(base: dict, override: dict) -> dict:
    """Merge a config onto a base (see the module docstring for the rules)."""
    out = copy.deepcopy(base)
    out.pop("title", None)
    ov = copy.deepcopy(override)
    if "wheel" in ov:
        out.pop("layout", None)
        out.pop("wheel", None)
    elif isinstance(ov.get("layout"), dict):
        b = out.pop("layout", {})
        lay = ov.pop("layout")
        out.pop("wheel", None)
        same = lay.get("preset", b.get("preset")) == b.get("preset")
        out["layout"] = {**b, **lay} if same else lay
    for key, val in ov.items():
        if key == "wheel_shape" and isinstance(val, dict):
            b = out.get("wheel_shape", {})
            if val.get("kind", "standard") != b.get("kind", "standard"):
                out["wheel_shape"] = val
            else:
                out["wheel_shape"] = {**b, **val}
        elif key in ("platform", "run") and isinstance(val, dict):
            out[key] = {**out.get(key, {}), **val}
        else:
            out[key] = val
    return out


@dataclass
class Config:
    """A resolved configuration file: the merged tables, validated, and the core objects
    they describe (built on first use, so a command builds only what it reads)."""

    tables: dict
    file: ConfigFile
    preset: str
    title: str
    source: str | None = None
    extra: dict = field(default_factory=dict)

    @functools.cached_property
    def layout(self):
        return layout_from_dict(self.tables)

    @functools.cached_property
    def params(self) -> PlatformParams:
        shape = shape_from_table(self.file.wheel_shape, self.layout)
        return params_from_tables(self.layout, shape, self.file.platform)

    @functools.cached_property
    def drive(self) -> Drive:
        return drive_from_table(self.file.drive, self.params.num_wheels)

    @functools.cached_property
    def run(self) -> RunTable:
        """`[run]`, validated (hashable: a key of the compiled-case cache)."""
        return run_from_table(self.file.run)

    def build(self) -> Config:
        """Build every core object now (bad input fails before any compile)."""
        self.params, self.drive, self.run  # noqa: B018
        return self

    def echo(self) -> dict:
        """The parameters actually used, complete and reloadable (see `dumps_toml`)."""
        out = config_to_dict(self.params, self.drive, self.run, title=self.title)
        for k in ("optimize", "montecarlo", "robust", "spec"):
            if k in self.tables:
                out[k] = copy.deepcopy(self.tables[k])
        return out


def resolve(
    cfg: dict,
    *,
    preset: str | None = None,
    source: str | None = None,
    overrides: dict | None = None,
    t_end: float | None = None,
    default_preset: str = DEFAULT_PRESET,
) -> Config:
    """Validate a parsed file (possibly empty), merge it onto its preset and apply the
    command-line `overrides` ({table: {key: value}}, merged last: flags win); `t_end` (the
    `--t-end` option) overrides `[run] t_end_s`."""
    if not isinstance(cfg, dict):
        raise ConfigError("a config must be a TOML table.")
    overrides = dict(overrides or {})
    if t_end is not None:
        if not (isinstance(t_end, (int, float)) and math.isfinite(t_end) and t_end > 0):
            raise ConfigError(
                f"`--t-end` must be a positive number of seconds (an empty or reversed time "
                f"span is not allowed), got {t_end!r}."
            )
        overrides["run"] = {**overrides.get("run", {}), "t_end_s": float(t_end)}
    validate(ConfigFile, cfg)
    name = preset if preset is not None else cfg.get("preset", default_preset)
    if name not in SIM_PRESETS:
        where = "--preset" if preset is not None else "`preset`"
        raise ConfigError(
            f"unknown simulation preset {name!r} ({where}); choose one of {', '.join(SIM_PRESETS)}."
        )
    base = SIM_PRESETS[name]
    mine = {k: v for k, v in cfg.items() if k != "preset"}
    merged = merge_config(base, mine) if mine else copy.deepcopy(base)
    for table, vals in overrides.items():
        merged[table] = {**merged.get(table, {}), **vals}
    file = validate(ConfigFile, merged)
    title = cfg.get("title") or (
        base["title"] if not mine else (Path(source).stem if source else name)
    )
    return Config(merged, file, name, title, source)


def load_config(path=None, **kw) -> Config:
    """Load a TOML file (or none: the preset alone) and `resolve` it."""
    cfg = load_toml(path) if path is not None else {}
    return resolve(cfg, source=str(path) if path is not None else None, **kw)


# --------------------------------------------------------------------------------------
# Echo: core objects → schema dicts → TOML
# --------------------------------------------------------------------------------------


def _py(x):
    a = np.asarray(x)
    if a.dtype == bool:
        return a.tolist()
    return np.asarray(a, dtype=float).tolist()


def params_to_dict(params: PlatformParams) -> dict:
    """`[layout]`/`[[wheel]]`, `[wheel_shape]` and `[platform]` describing `params` exactly."""
    out = layout_to_dict(params.layout)
    sh = params.shape
    ws = {"kind": sh.kind}
    if sh.kind == "standard":
        ws.update(profile="races" if sh.races > 1 else sh.profile, roundness=_py(sh.roundness))
        if variant(sh.profile, sh.kind).fillet:
            ws["fillet_radius_m"] = _py(sh.fillet_radius)
    else:
        ws.update(profile=sh.profile, roller_radius_m=_py(sh.roller_radius))
        if variant(sh.profile, sh.kind).fillet:
            ws["fillet_radius_m"] = _py(sh.fillet_radius)
    ws.update(num_rollers=_py(sh.num_rollers), base_radius_m=_py(sh.base_radius))
    out["wheel_shape"] = ws
    plat = {}
    for k in PlatformTable.model_fields:
        v = getattr(params, platform_field(k))
        plat[k] = v if isinstance(v, (bool, str)) else _py(v)
    out["platform"] = plat
    return out


def drive_to_dict(drive: Drive) -> dict:
    """`[drive]` describing `drive` exactly (a one-sample schedule as `constant` values)."""
    w, p = drive.wheel, drive.platform_force
    d = {"mode": drive.mode}
    if w.times.shape[0] == 1:
        d["constant"] = _py(w.values[0])
    else:
        d.update(times_s=_py(w.times), values=_py(w.values), interpolation=w.interpolation)
    if p.times.shape[0] == 1:
        d["platform_force_n"] = _py(p.values[0])
    else:
        d.update(
            platform_force_times_s=_py(p.times),
            platform_force_n=_py(p.values),
            platform_force_interpolation=p.interpolation,
        )
    d.update(wheel_angles0_rad=_py(drive.wheel_angles0), q0=_py(drive.q0))
    if drive.mode == "torque":
        d["omega0_rad_s"] = _py(drive.Omega0)
    return d


def config_to_dict(params, drive, run: RunTable, *, title: str | None = None) -> dict:
    """The complete, reloadable config of a simulation."""
    out = {"title": title} if title else {}
    out.update(params_to_dict(params))
    out["drive"] = drive_to_dict(drive)
    out["run"] = run.model_dump()
    return out


def toml_value(v) -> str:
    """One value in TOML spelling."""
    return tomlkit.item(v).as_string()


def dumps_toml(cfg: dict) -> str:
    """A config dict as TOML (tomlkit: tables, arrays of tables); None values are left out."""

    def given(v):
        if isinstance(v, dict):
            return {k: given(x) for k, x in v.items() if x is not None}
        return [given(x) for x in v] if isinstance(v, list) else v

    return tomlkit.dumps(given(cfg))
