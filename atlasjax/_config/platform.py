"""TOML configuration of a simulation: platform, wheel shape, layout, drive and run settings.

The schema is documented key by key in docs/config.md (generated from the tables below
and checked against them by tests/test_cli.py); examples live in `examples/`. A config is
merged onto a base case, a *simulation preset* (`SIM_PRESETS`, itself written in this
schema), so a file only has to say what differs:

```toml
preset = "orthogonal"            # base case (default "orthogonal"); --preset overrides
title = "my case"                # optional, used in plot titles

[layout]                         # and/or [[wheel]] tables: see atlasjax/_config/layout.py
preset = "orthogonal"

[wheel_shape]                    # eqs. 3.4-3.11 (standard) or 4.1-4.6 (mecanum)
kind = "standard"
roundness = 0.3

[platform]                       # every PlatformParams field, SI units in the key names
contact_damping_n_s_per_m = 20000.0

[drive]                          # wheel speeds [rad/s] or torques [N m] over time
mode = "speed"
times_s = [0.0, 5.0]
values = [[0.1, 1.2, 0.3], [0.2, 0.4, 0.6]]

[run]
t_end_s = 10.0
```

Merge rules: `[[wheel]]` tables replace the base's layout (with the file's `[layout]`);
without them `[layout]` is merged key by key onto the base's, unless it names another
`preset` (then it replaces it); `[wheel_shape]` likewise, unless its `kind` differs;
`[platform]` and `[run]` are merged key by key; `[drive]` replaces the base's.

Every bad value raises `ConfigError` naming the table and the key (unknown keys, wrong
types, NaN, negative masses or stiffnesses, η outside [0, 1], rollers < 1, empty or
reversed time spans, schedules of the wrong shape). Errors the core raises (`ValueError`
from `PlatformParams`, `WheelShape`, `Schedule`, `Drive`) are converted to `ConfigError`
with the table name prefixed.

Other commands reuse `platform_from_dict` (layout + wheel shape + platform tables),
`drive_from_dict`, `run_from_dict` and `load_simulation_config(..., extra_tables=...)`.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from .. import _params
from .._params import CLOSURE_SIGNS, VIBRATION_MODELS, PlatformParams, make_params
from .._schedule import INTERPOLATIONS, Schedule
from .._simulate import DRIVE_MODES, Drive
from .._wheel_shape import WheelShape
from .layout import (
    LAYOUT_KEYS,
    WHEEL_KEYS,
    ConfigError,
    check_keys,
    layout_from_dict,
    layout_to_dict,
    load_toml,
)

# --------------------------------------------------------------------------------------
# Schema
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Key:
    """One config key.

    - `kind`: "scalar" (a number), "wheel" (a number or one per wheel), "vec3", "vec4",
      "inertia" (scalar, 3 principal values or a 3x3 matrix), "bool", "choice", "int",
      "list" (1-D list of numbers), "rows" (list of rows), "string".
    - `check`: "finite", "pos" (> 0), "nonneg" (>= 0), "unit" ([0, 1]), "ge1" (>= 1).
    - `target`: the `make_params` keyword; `field`: the `PlatformParams` field it sets.
    """

    name: str
    kind: str
    unit: str
    default: str
    doc: str
    check: str = "finite"
    target: str | None = None
    field: str | None = None
    choices: tuple = ()


PLATFORM_SPEC = (
    Key("sphere_mass_kg", "scalar", "kg", "5.0", "sphere mass M_s (eqs. 3.37, 3.41)", "pos",
        "sphere_mass", "sphere_mass"),
    Key("platform_mass_kg", "scalar", "kg", "5.0",
        "linear (XYZ) platform mass M_l, wheels excluded (eq. 3.38)", "nonneg",
        "platform_mass", "platform_mass"),
    Key("wheel_mass_kg", "wheel", "kg", "0.25", "wheel masses mᵢ (eqs. 3.38, 3.42)", "pos",
        "wheel_mass", "wheel_masses"),
    Key("wheel_inertia_kg_m2", "wheel", "kg m²", "½ mᵢ rᵢ² (solid disc)",
        "wheel moments of inertia I_wᵢ about the axle (eq. 3.39)", "pos",
        "wheel_inertia", "wheel_inertias"),
    Key("sphere_inertia_kg_m2", "inertia", "kg m²", "⅔ M_s R² 𝟙 (thin shell)",
        "sphere inertia tensor [I_s] about the geometric centre, body frame (eq. 3.40): a "
        "scalar (isotropic), 3 principal values (diagonal) or a symmetric positive-definite "
        "3x3 matrix", "pos", "sphere_inertia", "sphere_inertia"),
    Key("com_offset_m", "vec3", "m", "[0, 0, 0]",
        "centre of mass of the sphere relative to its geometric centre, body frame",
        "finite", "com_offset", "com_offset"),
    Key("contact_stiffness_n_per_m", "wheel", "N/m", "188208.0",
        "sphere-wheel contact stiffness Kᵢ (eq. 3.41); ignored when `rigid_contact`",
        "nonneg", "contact_stiffness", "contact_stiffness"),
    Key("contact_damping_n_s_per_m", "wheel", "N s/m", "0.0",
        "contact damping Cᵢ (eq. 3.41); the thesis uses 0, 8500 and 20000", "nonneg",
        "contact_damping", "contact_damping"),
    Key("mount_stiffness_n_per_m", "wheel", "N/m", "200000.0",
        "wheel mount stiffness kᵢ (eq. 3.42; not in the thesis, docs/model.md F9); ignored when "
        "`rigid_mount`", "nonneg", "mount_stiffness", "mount_stiffness"),
    Key("mount_damping_n_s_per_m", "wheel", "N s/m", "50.0",
        "wheel mount damping cᵢ (eq. 3.42; docs/model.md F9)", "nonneg", "mount_damping",
        "mount_damping"),
    Key("closure_stiffness_n_per_m", "wheel", "N/m", "0.0",
        "kinematic closure stiffness K'ᵢ along each contact normal (eq. 3.41)", "nonneg",
        "closure_stiffness", "closure_stiffness"),
    Key("closure_axis", "vec3", "-", "[0, 0, 1]",
        "direction ĉ of the closure spring of the coupled model (normalised; must be "
        "non-zero)", "finite", "closure_axis", "closure_axis"),
    Key("closure_axis_stiffness_n_per_m", "scalar", "N/m", "0.0",
        "stiffness of the closure spring along `closure_axis` (coupled model only)", "nonneg",
        "closure_axis_stiffness", "closure_axis_stiffness"),
    Key("friction", "wheel", "-", "0.9", "friction coefficients μᵢ (eq. 3.45)", "pos",
        "friction", "friction"),
    Key("rolling_arm_m", "wheel", "m", "0.0",
        "rolling-resistance moment arm l_rᵢ (eq. 3.19; 0 = Hertz, eq. 3.22)", "nonneg",
        "rolling_arm", "rolling_arm"),
    Key("spin_lever_m", "wheel", "m", "0.0",
        "spin-resistance lever l_sᵢ (eq. 3.24; 0 switches spin resistance off)", "nonneg",
        "spin_lever", "spin_lever"),
    Key("gravity_m_per_s2", "vec3", "m/s²", "[0, 0, 0]",
        "gravity vector g in the inertial frame (sets the static normal forces)", "finite",
        "gravity", "gravity"),
    Key("preload_n", "vec3", "N", "[0, 0, 0]",
        "external preload force F_ext on the sphere, inertial frame (eq. 3.37)", "finite",
        "preload", "preload"),
    Key("sign_sharpness_rad_s", "scalar", "rad/s", "0.001",
        "width of the smooth sign functions of eqs. 3.20/3.25 (docs/model.md F10)", "pos",
        "sign_sharpness", "sign_sharpness"),
    Key("rigid_contact", "bool", "-", "false",
        "rigid sphere: exact constraint δᵢ ≡ 0 instead of Kᵢ, Cᵢ (docs/model.md F6)",
        target="rigid_contact", field="rigid_contact"),
    Key("rigid_mount", "bool", "-", "false",
        "rigid wheel mounts: exact constraint Δᵢ ≡ 0 instead of kᵢ, cᵢ",
        target="rigid_mount", field="rigid_mount"),
    Key("closure_sign", "choice", "-", '"physical"',
        'sign of K\' in eq. 3.41: "physical" (+K\', restoring) or "printed" (−K\', as '
        "printed; docs/model.md F5)", target="closure_sign", field="closure_sign",
        choices=CLOSURE_SIGNS),
    Key("vibration_model", "choice", "-", '"thesis"',
        '"thesis" (independent per-contact 1-D models, §3.1.2) or "coupled" (3-D sphere '
        "centre, exact for any layout, docs/model.md F13)", target="vibration_model",
        field="vibration_model", choices=VIBRATION_MODELS),
)  # fmt: skip

if hasattr(_params, "EXCITATION_FORMS"):  # static field added with the eq. 3.3 forcing option
    PLATFORM_SPEC += (
        Key("excitation_form", "choice", "-", '"kinematic"',
            '"kinematic" (contact spring acts on s − Δ − e, exact for the kinked printed '
            'profile) or "eq_3_3" (printed eq. 3.41 forcing −M_s r̈_w with r̈_w from eq. 3.3, '
            "no impulses at the gap edges; docs/model.md F4; thesis model only)",
            target="excitation_form", field="excitation_form",
            choices=_params.EXCITATION_FORMS),
    )  # fmt: skip

SHAPE_SPEC = (
    Key("kind", "choice", "-", '"standard"',
        '"standard" (eqs. 3.4-3.11) or "mecanum" (45° rollers, eqs. 4.1-4.6)',
        choices=("standard", "mecanum")),
    Key("profile", "choice", "-", '"geometric"',
        'standard wheels only: "geometric" (contact envelope of barrel rollers on the rim '
        'circle: the sphere rests on the roller edges in a gap), "thesis" (printed eq. 3.11, '
        'dip then bump above r_b) or "half_sine" (single sine dip)',
        choices=("geometric", "thesis", "half_sine")),
    Key("fillet_radius_m", "wheel", "m", "0",
        'standard wheels, profile "geometric" only: radius of the rounded roller ends '
        "(0 = sharp ends)", "nonneg"),
    Key("num_rollers", "wheel", "-", "14 (standard), 16 (mecanum)",
        "rollers per wheel nᵢ (may be fractional: a design variable)", "ge1"),
    Key("roundness", "wheel", "-", "0.4485",
        "standard wheels only: roundness ratio η = θ_s/(θ_s + θ_b) in [0, 1] (eq. 3.10)",
        "unit"),
    Key("base_radius_m", "wheel", "m", "the layout's wheel radii",
        "maximal wheel radius r_b (eq. 3.6)", "pos"),
    Key("roller_radius_m", "wheel", "m", "0.009",
        "mecanum wheels only: roller radius r_r (eq. 4.1; an assumption, docs/model.md F8)",
        "pos"),
)  # fmt: skip

DRIVE_SPEC = (
    Key("mode", "choice", "-", '"speed"',
        '"speed": prescribed wheel speeds ω(t) [rad/s]; "torque": wheel torques T(t) [N m]',
        choices=DRIVE_MODES),
    Key("constant", "list", "rad/s or N m", "-",
        "constant wheel speeds or torques, one per wheel (instead of `times_s`/`values`)"),
    Key("times_s", "list", "s", "-",
        "schedule sample times: start at 0, strictly increasing (with `values`)"),
    Key("values", "rows", "rad/s or N m", "-",
        "schedule values: one row per entry of `times_s`, one column per wheel"),
    Key("interpolation", "choice", "-", '"step"',
        '"step" (value held until the next time) or "linear"; the last value is held',
        choices=INTERPOLATIONS),
    Key("platform_force_n", "rows", "N", "[0, 0, 0]",
        "force P on the linear platform (eq. 3.38): one 3-vector (constant) or one row per "
        "entry of `platform_force_times_s`"),
    Key("platform_force_times_s", "list", "s", "-",
        "sample times of a platform-force schedule (start at 0, strictly increasing)"),
    Key("platform_force_interpolation", "choice", "-", "same as `interpolation`",
        "interpolation of the platform-force schedule", choices=INTERPOLATIONS),
    Key("wheel_angles0_rad", "wheel", "rad", "0.0",
        "initial wheel angles θᵢ(0) (they set the initial roller phase)"),
    Key("q0", "vec4", "-", "[1, 0, 0, 0]",
        "initial attitude quaternion (w, x, y, z), normalised (eq. 2.21)"),
    Key("omega0_rad_s", "vec3", "rad/s", "[0, 0, 0]",
        "torque mode only: initial sphere angular velocity Ω(0)"),
)  # fmt: skip

RUN_SPEC = (
    Key("t_end_s", "scalar", "s", "10.0", "simulated time span [0, t_end]", "pos"),
    Key("dt_s", "scalar", "s", "0.00025",
        "vibration time step (exact LTI discretisation); history is saved every "
        "`substeps`·`dt_s`", "pos"),
    Key("substeps", "int", "-", "40",
        "vibration steps per rigid-body macro step (>= 1)", "ge1"),
    Key("smooth_p", "scalar", "-", "16.0",
        "exponent of the smooth (p-norm) peak surrogate", "pos"),
)  # fmt: skip

TOP_KEYS = {"preset", "title", "layout", "wheel", "wheel_shape", "platform", "drive", "run"}

_SPECS = {
    "platform": PLATFORM_SPEC,
    "wheel_shape": SHAPE_SPEC,
    "drive": DRIVE_SPEC,
    "run": RUN_SPEC,
}


def spec_keys(table: str) -> set[str]:
    """The allowed keys of a table (`platform`, `wheel_shape`, `drive`, `run`)."""
    return {k.name for k in _SPECS[table]}


def _spec(table: str, name: str) -> Key:
    return next(k for k in _SPECS[table] if k.name == name)


# --------------------------------------------------------------------------------------
# Built-in simulation presets (written in the schema above)
# --------------------------------------------------------------------------------------

_ORTHO_LAYOUT = {"preset": "orthogonal", "sphere_radius_m": 1.22, "wheel_radius_m": 0.0758}
_ATLAS_LAYOUT = {
    "preset": "atlas",
    "elevation_deg": 40.0,
    "sphere_radius_m": 1.22,
    "wheel_radius_m": 0.0758,
}
_STANDARD = {"kind": "standard", "profile": "geometric", "num_rollers": 14, "roundness": 0.4485}

SIM_PRESETS: dict[str, dict] = {
    "orthogonal": {
        "title": "orthogonal case, K = 188208 N/m, C = 8500 N s/m (thesis §3.2.1)",
        "layout": dict(_ORTHO_LAYOUT),
        "wheel_shape": dict(_STANDARD),
        "platform": {"contact_damping_n_s_per_m": 8500.0},
        "drive": {"mode": "speed", "constant": [0.1, 1.2, 0.3]},
        "run": {"t_end_s": 10.0},
    },
    "orthogonal_rigid": {
        "title": "orthogonal case, rigid contact and mount (thesis Figs. 3.6-3.9)",
        "layout": dict(_ORTHO_LAYOUT),
        "wheel_shape": dict(_STANDARD),
        "platform": {"rigid_contact": True, "rigid_mount": True},
        "drive": {"mode": "speed", "constant": [0.1, 1.2, 0.3]},
        "run": {"t_end_s": 10.0},
    },
    "perfect_world": {
        "title": "perfect world: rigid, round wheels, torque drive (thesis §3.2.1)",
        "layout": dict(_ORTHO_LAYOUT),
        "wheel_shape": dict(_STANDARD, roundness=0.0),
        "platform": {"rigid_contact": True, "rigid_mount": True},
        "drive": {
            "mode": "torque",
            "constant": [0.1, 0.2, 0.3],
            "platform_force_n": [0.1, 0.2, 0.3],
        },
        "run": {"t_end_s": 10.0},
    },
    "atlas": {
        "title": "Atlas layout (40°), standard wheels, coupled model, C = 8500 N s/m",
        "layout": dict(_ATLAS_LAYOUT),
        "wheel_shape": dict(_STANDARD),
        "platform": {"vibration_model": "coupled", "contact_damping_n_s_per_m": 8500.0},
        "drive": {"mode": "speed", "constant": [0.1, 1.2, 0.9]},
        "run": {"t_end_s": 10.0},
    },
    "atlas_mecanum": {
        "title": "Atlas layout (40°), Mecanum wheels, coupled model, C = 8500 N s/m",
        "layout": dict(_ATLAS_LAYOUT, roller_angle_deg=45.0),
        "wheel_shape": {"kind": "mecanum", "num_rollers": 16, "roller_radius_m": 9.0e-3},
        "platform": {"vibration_model": "coupled", "contact_damping_n_s_per_m": 8500.0},
        "drive": {"mode": "speed", "constant": [0.1, 1.2, 0.9]},
        "run": {"t_end_s": 10.0},
    },
}
DEFAULT_PRESET = "orthogonal"


# --------------------------------------------------------------------------------------
# Value parsing
# --------------------------------------------------------------------------------------


def _fmt(v) -> str:
    if isinstance(v, np.ndarray):
        return np.array2string(v, separator=", ", threshold=20)
    return repr(v)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _numeric(value, key: str, where: str) -> np.ndarray:
    """A number or (nested, rectangular) list of numbers as a float array."""

    def ok(v):
        return _is_number(v) or (isinstance(v, list) and all(ok(x) for x in v))

    if not ok(value):
        raise ConfigError(
            f"[{where}] `{key}` must be a number or a list of numbers, got {value!r}."
        )
    try:
        return np.asarray(value, dtype=float)
    except ValueError as e:  # ragged nested lists
        raise ConfigError(f"[{where}] `{key}` has rows of different lengths: {value!r}.") from e


def _check(arr: np.ndarray, key: str, where: str, check: str, unit: str = "") -> None:
    u = f" {unit}" if unit and unit != "-" else ""
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"[{where}] `{key}` must be finite (no NaN or inf), got {_fmt(arr)}.")
    if check == "pos" and np.any(arr <= 0):
        raise ConfigError(f"[{where}] `{key}` must be positive{u}, got {_fmt(arr)}.")
    if check == "nonneg" and np.any(arr < 0):
        raise ConfigError(f"[{where}] `{key}` must be non-negative{u}, got {_fmt(arr)}.")
    if check == "unit" and np.any((arr < 0) | (arr > 1)):
        raise ConfigError(f"[{where}] `{key}` must lie in [0, 1], got {_fmt(arr)}.")
    if check == "ge1" and np.any(arr < 1):
        raise ConfigError(f"[{where}] `{key}` must be at least 1, got {_fmt(arr)}.")


def _value(table: dict, spec: Key, where: str, n: int | None = None):
    """Parse and check `table[spec.name]` according to its kind (the key must be present)."""
    v = table[spec.name]
    key = spec.name
    if spec.kind == "bool":
        if not isinstance(v, bool):
            raise ConfigError(f"[{where}] `{key}` must be true or false, got {v!r}.")
        return v
    if spec.kind == "choice":
        if v not in spec.choices:
            raise ConfigError(
                f"[{where}] `{key}` must be one of {', '.join(map(repr, spec.choices))}, got {v!r}."
            )
        return v
    if spec.kind == "string":
        if not isinstance(v, str):
            raise ConfigError(f"[{where}] `{key}` must be a string, got {v!r}.")
        return v
    if spec.kind == "int":
        if isinstance(v, float) and v.is_integer():
            v = int(v)
        if not (isinstance(v, int) and not isinstance(v, bool)):
            raise ConfigError(f"[{where}] `{key}` must be an integer, got {v!r}.")
        _check(np.asarray(float(v)), key, where, spec.check, spec.unit)
        return v
    a = _numeric(v, key, where)
    if spec.kind == "scalar":
        if a.ndim != 0:
            raise ConfigError(f"[{where}] `{key}` must be a single number, got {v!r}.")
        _check(a, key, where, spec.check, spec.unit)
        return float(a)
    if spec.kind == "wheel":
        if a.ndim == 1 and n is not None and a.shape[0] != n:
            raise ConfigError(
                f"[{where}] `{key}` has {a.shape[0]} entries but the layout has {n} wheels "
                "(give one number for all wheels or one per wheel)."
            )
        if a.ndim > 1:
            raise ConfigError(
                f"[{where}] `{key}` must be a number or a list with one number per wheel."
            )
        _check(a, key, where, spec.check, spec.unit)
        return a
    if spec.kind in ("vec3", "vec4"):
        m = 3 if spec.kind == "vec3" else 4
        if a.shape != (m,):
            raise ConfigError(f"[{where}] `{key}` must be a list of {m} numbers, got {v!r}.")
        _check(a, key, where, spec.check, spec.unit)
        return a
    if spec.kind == "inertia":
        _check(a, key, where, "finite")
        if a.ndim == 0:
            a = float(a) * np.eye(3)
        elif a.shape == (3,):
            a = np.diag(a)
        elif a.shape != (3, 3):
            raise ConfigError(
                f"[{where}] `{key}` must be a number, 3 principal values or a 3x3 matrix, "
                f"got shape {a.shape}."
            )
        if not np.allclose(a, a.T, rtol=1e-12, atol=1e-12 * np.max(np.abs(a))):
            raise ConfigError(f"[{where}] `{key}` must be symmetric, got {_fmt(a)}.")
        if np.min(np.linalg.eigvalsh(a)) <= 0:
            raise ConfigError(f"[{where}] `{key}` must be positive definite, got {_fmt(a)}.")
        return a
    if spec.kind == "list":
        if a.ndim != 1 or a.shape[0] == 0:
            raise ConfigError(f"[{where}] `{key}` must be a non-empty list of numbers, got {v!r}.")
        _check(a, key, where, spec.check, spec.unit)
        return a
    if spec.kind == "rows":
        _check(a, key, where, spec.check, spec.unit)
        return a
    raise AssertionError(spec.kind)  # pragma: no cover


def _times(table: dict, key: str, where: str) -> np.ndarray:
    t = _value(table, _spec("drive", key), where)
    if t[0] != 0.0:
        raise ConfigError(f"[{where}] `{key}` must start at 0 s, got {t[0]!r}.")
    if np.any(np.diff(t) <= 0):
        raise ConfigError(
            f"[{where}] `{key}` must be strictly increasing (an empty or reversed time span "
            f"is not allowed), got {_fmt(t)}."
        )
    return t


def _rows(table: dict, key: str, where: str, times_key: str, num_times: int, width: int, what):
    raw = table[key]
    if not isinstance(raw, list) or not all(isinstance(r, list) for r in raw):
        raise ConfigError(
            f"[{where}] `{key}` must be a list of rows (one per entry of `{times_key}`), "
            f"got {raw!r}."
        )
    if len(raw) != num_times:
        raise ConfigError(
            f"[{where}] `{key}` has {len(raw)} rows but `{times_key}` has {num_times} entries."
        )
    for i, r in enumerate(raw):
        if len(r) != width:
            raise ConfigError(
                f"[{where}] `{key}` row {i + 1} has {len(r)} columns, expected {width} ({what})."
            )
    return _value(table, _spec("drive", key), where)


# --------------------------------------------------------------------------------------
# Tables → core objects
# --------------------------------------------------------------------------------------


def _layout(cfg: dict):
    try:
        return layout_from_dict(cfg)
    except ConfigError as e:
        msg = str(e)
        if "[layout]" in msg or "[wheel" in msg:
            raise
        raise ConfigError(f"[layout] {msg}") from e
    except (ValueError, TypeError, KeyError) as e:
        raise ConfigError(f"[layout] invalid value: {e}") from e


def shape_from_dict(table: dict, layout, where: str = "wheel_shape") -> WheelShape:
    """`WheelShape` from a `[wheel_shape]` table (defaults: 14-roller standard wheel,
    η = 0.4485, r_b = the layout's wheel radii)."""
    if not isinstance(table, dict):
        raise ConfigError(f"[{where}] must be a table.")
    check_keys(table, spec_keys("wheel_shape"), where)
    n = layout.num_wheels
    kind = _value(table, _spec("wheel_shape", "kind"), where) if "kind" in table else "standard"
    vals = {
        k.name: _value(table, k, where, n)
        for k in SHAPE_SPEC
        if k.name in table and k.name != "kind"
    }
    r_b = vals.get("base_radius_m", np.asarray(layout.wheel_radii))
    try:
        if kind == "standard":
            if "roller_radius_m" in vals:
                raise ConfigError(f'[{where}] `roller_radius_m` applies to kind = "mecanum" only.')
            profile = vals.get("profile", "geometric")
            if "fillet_radius_m" in vals and profile != "geometric":
                raise ConfigError(
                    f'[{where}] `fillet_radius_m` applies to profile = "geometric" only.'
                )
            return WheelShape.standard(
                vals.get("num_rollers", 14.0),
                vals.get("roundness", 0.4485),
                r_b,
                profile=profile,
                fillet_radius=vals.get("fillet_radius_m", 0.0),
                num_wheels=n,
            )
        for k in ("roundness", "profile", "fillet_radius_m"):
            if k in vals:
                raise ConfigError(
                    f'[{where}] `{k}` applies to kind = "standard" only '
                    "(Mecanum wheels have η = 1)."
                )
        return WheelShape.mecanum(
            vals.get("num_rollers", 16.0),
            vals.get("roller_radius_m", 9.0e-3),
            r_b,
            num_wheels=n,
        )
    except ConfigError:
        raise
    except ValueError as e:
        raise ConfigError(f"[{where}] {e}") from e


def platform_from_dict(cfg: dict) -> PlatformParams:
    """`PlatformParams` from `[layout]`/`[[wheel]]`, `[wheel_shape]` and `[platform]`.

    Keys that are absent take the `make_params` defaults (docs/config.md). No preset is
    merged here: see `load_simulation_config` for that.
    """
    layout = _layout(cfg)
    n = layout.num_wheels
    shape = shape_from_dict(cfg.get("wheel_shape", {}), layout)
    table = cfg.get("platform", {})
    if not isinstance(table, dict):
        raise ConfigError("[platform] must be a table.")
    check_keys(table, spec_keys("platform"), "platform")
    kw = {}
    for k in PLATFORM_SPEC:
        if k.name in table:
            v = _value(table, k, "platform", n)
            kw[k.target] = jnp.asarray(v, dtype=float) if isinstance(v, np.ndarray) else v
    if "closure_axis" in kw and float(jnp.linalg.norm(kw["closure_axis"])) == 0.0:
        raise ConfigError("[platform] `closure_axis` must be a non-zero vector.")
    try:
        return make_params(layout, shape, **kw)
    except ValueError as e:
        raise ConfigError(f"[platform] {_with_config_names(str(e))}") from e


def _with_config_names(msg: str) -> str:
    """Add the config key to a core message that names a `PlatformParams` field."""
    for k in PLATFORM_SPEC:
        if f"`{k.field}`" in msg:
            return f"{msg} (config key `{k.name}`)"
    return msg


@dataclass(frozen=True)
class RunSettings:
    """`[run]`: time span and steps of `aj.simulate` (static numbers: they fix the scan)."""

    t_end_s: float = 10.0
    dt_s: float = 2.5e-4
    substeps: int = 40
    smooth_p: float = 16.0


def run_from_dict(table: dict, where: str = "run") -> RunSettings:
    if not isinstance(table, dict):
        raise ConfigError(f"[{where}] must be a table.")
    check_keys(table, spec_keys("run"), where)
    vals = {k.name: _value(table, k, where) for k in RUN_SPEC if k.name in table}
    rs = RunSettings(**vals)
    if rs.dt_s > rs.t_end_s:
        raise ConfigError(f"[{where}] `dt_s` = {rs.dt_s} must not exceed `t_end_s` = {rs.t_end_s}.")
    return rs


def drive_from_dict(table: dict, num_wheels: int, where: str = "drive") -> Drive:
    """`Drive` from a `[drive]` table for a layout with `num_wheels` wheels."""
    if not isinstance(table, dict):
        raise ConfigError(f"[{where}] must be a table.")
    check_keys(table, spec_keys("drive"), where)
    n = num_wheels
    spec = {k.name: k for k in DRIVE_SPEC}
    mode = _value(table, spec["mode"], where) if "mode" in table else "speed"
    unit = "rad/s" if mode == "speed" else "N m"
    interp = _value(table, spec["interpolation"], where) if "interpolation" in table else "step"
    sched_keys = [k for k in ("times_s", "values") if k in table]
    if "constant" in table and sched_keys:
        raise ConfigError(f"[{where}] give either `constant` or `times_s` + `values`, not both.")
    if "constant" in table:
        c = _value(table, spec["constant"], where)
        if c.shape[0] != n:
            raise ConfigError(
                f"[{where}] `constant` has {c.shape[0]} values but the layout has {n} wheels "
                f"(one {unit} value per wheel)."
            )
        times, values, interp = np.zeros(1), c[None, :], "step"
    elif sched_keys:
        for k in ("times_s", "values"):
            if k not in table:
                raise ConfigError(f"[{where}] `{k}` is required with `{sched_keys[0]}`.")
        times = _times(table, "times_s", where)
        values = _rows(
            table, "values", where, "times_s", times.shape[0], n, f"one {unit} value per wheel"
        )
    else:
        raise ConfigError(
            f"[{where}] needs the wheel inputs: `constant` = [...] or `times_s` and `values`."
        )
    pf_interp = (
        _value(table, spec["platform_force_interpolation"], where)
        if "platform_force_interpolation" in table
        else interp
    )
    if "platform_force_times_s" in table:
        if "platform_force_n" not in table:
            raise ConfigError(
                f"[{where}] `platform_force_n` rows are required with `platform_force_times_s`."
            )
        pf_t = _times(table, "platform_force_times_s", where)
        pf_v = _rows(
            table, "platform_force_n", where, "platform_force_times_s", pf_t.shape[0], 3, "Px,Py,Pz"
        )
    else:
        pf_t = np.zeros(1)
        if "platform_force_n" in table:
            p = _value(table, spec["platform_force_n"], where)
            if p.shape != (3,):
                raise ConfigError(
                    f"[{where}] `platform_force_n` must be 3 numbers [Px, Py, Pz] (or rows "
                    "with `platform_force_times_s`)."
                )
        else:
            p = np.zeros(3)
        pf_v, pf_interp = p[None, :], "step"
    th0 = (
        np.broadcast_to(_value(table, spec["wheel_angles0_rad"], where, n), (n,))
        if "wheel_angles0_rad" in table
        else np.zeros(n)
    )
    q0 = _value(table, spec["q0"], where) if "q0" in table else np.array([1.0, 0, 0, 0])
    if np.linalg.norm(q0) == 0:
        raise ConfigError(f"[{where}] `q0` must be a non-zero quaternion.")
    q0 = q0 / np.linalg.norm(q0)
    if "omega0_rad_s" in table:
        if mode != "torque":
            raise ConfigError(
                f'[{where}] `omega0_rad_s` applies to mode = "torque" only (in speed mode Ω '
                "follows from the wheel speeds)."
            )
        Om0 = _value(table, spec["omega0_rad_s"], where)
    else:
        Om0 = np.zeros(3)
    try:
        return Drive(
            wheel=Schedule(jnp.asarray(times), jnp.asarray(values), interp),
            platform_force=Schedule(jnp.asarray(pf_t), jnp.asarray(pf_v), pf_interp),
            wheel_angles0=jnp.asarray(th0, dtype=float),
            q0=jnp.asarray(q0),
            Omega0=jnp.asarray(Om0),
            mode=mode,
        )
    except ValueError as e:
        raise ConfigError(f"[{where}] {e}") from e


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
class SimulationConfig:
    """A fully resolved simulation: core objects plus where they came from."""

    params: PlatformParams
    drive: Drive
    run: RunSettings
    preset: str
    title: str
    source: str | None = None
    extra: dict = field(default_factory=dict)

    def echo(self) -> dict:
        """The parameters actually used, in the config schema (reloadable: see
        `dumps_toml`)."""
        return config_to_dict(self.params, self.drive, self.run, title=self.title)


def simulation_config_from_dict(
    cfg: dict,
    *,
    preset: str | None = None,
    t_end: float | None = None,
    source: str | None = None,
    extra_tables: tuple[str, ...] = (),
) -> SimulationConfig:
    """Resolve a parsed config dict (possibly empty) into a `SimulationConfig`.

    **Arguments:**

    - `cfg`: the parsed TOML (top-level keys `TOP_KEYS`, plus `extra_tables`).
    - `preset`: base simulation preset; overrides the file's `preset` key.
    - `t_end`: overrides `[run] t_end_s` (the `--t-end` option).
    - `extra_tables`: top-level tables another command handles; returned raw in `.extra`.

    **Raises:** `ConfigError` naming the table and key.
    """
    if not isinstance(cfg, dict):
        raise ConfigError("a config must be a TOML table.")
    check_keys(cfg, TOP_KEYS | set(extra_tables), "top level")
    name = preset if preset is not None else cfg.get("preset", DEFAULT_PRESET)
    if not isinstance(name, str) or name not in SIM_PRESETS:
        where = "--preset" if preset is not None else "`preset`"
        raise ConfigError(
            f"unknown simulation preset {name!r} ({where}); choose one of {', '.join(SIM_PRESETS)}."
        )
    if "title" in cfg and not isinstance(cfg["title"], str):
        raise ConfigError(f"[top level] `title` must be a string, got {cfg['title']!r}.")
    base = SIM_PRESETS[name]
    mine = {k: v for k, v in cfg.items() if k in TOP_KEYS and k != "preset"}
    merged = merge_config(base, mine) if mine else copy.deepcopy(base)
    title = cfg.get("title") or (
        base["title"] if not mine else (Path(source).stem if source else name)
    )
    for t, allowed in (("layout", LAYOUT_KEYS), ("wheel_shape", None), ("drive", None)):
        if t in merged and not isinstance(merged[t], dict):
            raise ConfigError(f"[{t}] must be a table.")
        if allowed is not None and t in merged:
            check_keys(merged[t], allowed, t)
    for i, w in enumerate(merged.get("wheel", []) if isinstance(merged.get("wheel"), list) else []):
        if not isinstance(w, dict):
            raise ConfigError(f"[[wheel]] entry {i + 1} must be a table.")
        check_keys(w, WHEEL_KEYS, f"wheel {i + 1}")
    params = platform_from_dict(merged)
    drive = drive_from_dict(merged.get("drive", {}), params.num_wheels)
    run_table = dict(merged.get("run", {}))
    if t_end is not None:
        if not (_is_number(t_end) and math.isfinite(t_end) and t_end > 0):
            raise ConfigError(
                f"`--t-end` must be a positive number of seconds (an empty or reversed time "
                f"span is not allowed), got {t_end!r}."
            )
        run_table["t_end_s"] = float(t_end)
    run = run_from_dict(run_table)
    extra = {k: cfg[k] for k in extra_tables if k in cfg}
    return SimulationConfig(params, drive, run, name, title, source, extra)


def load_simulation_config(
    path=None, *, preset=None, t_end=None, extra_tables: tuple[str, ...] = ()
) -> SimulationConfig:
    """Load a TOML config (or none: the preset alone) and resolve it."""
    cfg = load_toml(path) if path is not None else {}
    return simulation_config_from_dict(
        cfg,
        preset=preset,
        t_end=t_end,
        source=str(path) if path is not None else None,
        extra_tables=extra_tables,
    )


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
        ws.update(profile=sh.profile, roundness=_py(sh.roundness))
        if sh.profile == "geometric":
            ws["fillet_radius_m"] = _py(sh.fillet_radius)
    else:
        ws["roller_radius_m"] = _py(sh.roller_radius)
    ws.update(num_rollers=_py(sh.num_rollers), base_radius_m=_py(sh.base_radius))
    out["wheel_shape"] = ws
    plat = {}
    for k in PLATFORM_SPEC:
        v = getattr(params, k.field)
        plat[k.name] = v if isinstance(v, (bool, str)) else _py(v)
    out["platform"] = plat
    return out


def drive_to_dict(drive: Drive) -> dict:
    d = {
        "mode": drive.mode,
        "times_s": _py(drive.wheel.times),
        "values": _py(drive.wheel.values),
        "interpolation": drive.wheel.interpolation,
        "platform_force_times_s": _py(drive.platform_force.times),
        "platform_force_n": _py(drive.platform_force.values),
        "platform_force_interpolation": drive.platform_force.interpolation,
        "wheel_angles0_rad": _py(drive.wheel_angles0),
        "q0": _py(drive.q0),
    }
    if drive.mode == "torque":
        d["omega0_rad_s"] = _py(drive.Omega0)
    return d


def config_to_dict(params, drive, run: RunSettings, *, title: str | None = None) -> dict:
    """The complete, reloadable config of a simulation."""
    out = {"title": title} if title else {}
    out.update(params_to_dict(params))
    out["drive"] = drive_to_dict(drive)
    out["run"] = dataclasses.asdict(run)
    return out


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def dumps_toml(cfg: dict) -> str:
    """Write a config dict (scalars, lists, tables, arrays of tables) as TOML."""
    lines = []
    tables = []
    for k, v in cfg.items():
        if isinstance(v, dict) or (isinstance(v, list) and v and isinstance(v[0], dict)):
            tables.append((k, v))
        else:
            lines.append(f"{k} = {_toml_value(v)}")
    for k, v in tables:
        entries = v if isinstance(v, list) else [v]
        for e in entries:
            lines.append("")
            lines.append(f"[[{k}]]" if isinstance(v, list) else f"[{k}]")
            lines.extend(f"{kk} = {_toml_value(vv)}" for kk, vv in e.items())
    return "\n".join(lines).lstrip("\n") + "\n"


def schema_markdown() -> str:
    """Markdown tables of every key (used to write and check docs/config.md)."""
    parts = []
    for table, spec in _SPECS.items():
        parts.append(f"### `[{table}]`\n")
        parts.append("| key | unit | default | meaning |")
        parts.append("|---|---|---|---|")
        for k in spec:
            doc = k.doc.replace("|", "\\|")
            parts.append(f"| `{k.name}` | {k.unit} | {k.default} | {doc} |")
        parts.append("")
    return "\n".join(parts)
