"""The one configuration schema of every command, declared once with pydantic.

A file describes a **platform** (`[layout]`/`[[wheel]]`, `[wheel_shape]`, `[platform]`,
`[drive]`, `[run]`), merged onto a base `preset`, and optionally **study sections** on top
(`[optimize]`, `[montecarlo]`). Every key carries its unit in its name (`_kg`, `_m`,
`_n_per_m`, `_s`, ...; `unit_of`). docs/config.md's key tables and
docs/atlasjax.schema.json are generated from these classes (`docs/scripts/config_docs.py`).

Why pydantic (v2): the declaration is ordinary typed classes, from which it builds both the
validator and a JSON Schema that editors use for TOML completion (taplo, VS Code Even
Better TOML); it is widely used and maintained, and its errors carry the location of the
bad value, which `config_error` turns into "[table] `key` ..." messages. The physical
checks (finite, positive, η in [0, 1], ...) are small validators shared by all tables.
Checks that need the layout (one value per wheel) or several keys at once are made where
the tables become core objects (`build.py`).
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, ValidationError, model_validator
from pydantic import ValidationInfo as Info
from pydantic_core import PydanticCustomError

from .._errors import ConfigError
from .._params import CLOSURE_SIGNS, EXCITATION_FORMS, VIBRATION_MODELS
from .._profiles import KINDS, config_profile_names, fillet_profile_names, or_quoted
from .._profiles import describe as describe_profiles
from .._schedule import INTERPOLATIONS
from .._simulate import DRIVE_MODES

#: Unit of a key from its suffix (longest suffix first); keys without one are unitless.
UNIT_SUFFIXES = (
    ("_n_s_per_m", "N s/m"),
    ("_n_per_m", "N/m"),
    ("_m_per_s2", "m/s²"),
    ("_rad_s2", "rad/s²"),
    ("_rad_s", "rad/s"),
    ("_kg_m2", "kg m²"),
    ("_n_m", "N m"),
    ("_kg", "kg"),
    ("_deg", "deg"),
    ("_rad", "rad"),
    ("_pct", "%"),
    ("_m", "m"),
    ("_n", "N"),
    ("_s", "s"),
)


def unit_of(key: str) -> str:
    return next((u for s, u in UNIT_SUFFIXES if key.endswith(s)), "-")


def strip_unit(key: str) -> str:
    return next((key[: -len(s)] for s, _ in UNIT_SUFFIXES if key.endswith(s)), key)


# ------------------------------------------------------------------------- value checks
def _fail(msg: str):
    raise PydanticCustomError("value", msg)


def _fmt(v) -> str:
    if isinstance(v, np.ndarray) and v.ndim == 0:
        return repr(float(v))
    if isinstance(v, np.ndarray):
        return np.array2string(v, separator=", ", threshold=20)
    return repr(v)


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _array(v) -> np.ndarray:
    def ok(x):
        return _is_number(x) or (isinstance(x, list) and all(ok(y) for y in x))

    if not ok(v):
        _fail(f"must be a number or a list of numbers, got {v!r}.")
    try:
        return np.asarray(v, dtype=float)
    except ValueError:  # ragged nested lists
        _fail(f"has rows of different lengths: {v!r}.")


CHECKS = {
    "finite": (lambda a: True, ""),
    "pos": (lambda a: np.all(a > 0), "must be positive{u}"),
    "nonneg": (lambda a: np.all(a >= 0), "must be non-negative{u}"),
    "unit": (lambda a: np.all((a >= 0) & (a <= 1)), "must lie in [0, 1]"),
    "ge1": (lambda a: np.all(a >= 1), "must be at least 1"),
    "ge3": (lambda a: np.all(a >= 3), "must be at least 3"),
    "prob": (lambda a: np.all((a > 0) & (a < 1)), "must lie strictly between 0 and 1"),
}


def _checked(a: np.ndarray, check: str, key: str) -> np.ndarray:
    if not np.all(np.isfinite(a)):
        _fail(f"must be finite (no NaN or inf), got {_fmt(a)}.")
    ok, msg = CHECKS[check]
    if not ok(a):
        u = unit_of(key)
        _fail(msg.format(u=f" {u}" if u != "-" else "") + f", got {_fmt(a)}.")
    return a


#: Shapes of numeric keys: a number, a number or one per wheel, fixed-length vectors, a
#: non-empty list, rows (a list of numbers or of lists; row lengths checked on build).
_SHAPE_ERRORS = {
    "scalar": (lambda a: a.ndim == 0, "must be a single number, got {v!r}."),
    "wheel": (lambda a: a.ndim <= 1, "must be a number or a list with one number per wheel."),
    "vec2": (lambda a: a.shape == (2,), "must be a list of 2 numbers, got {v!r}."),
    "vec3": (lambda a: a.shape == (3,), "must be a list of 3 numbers, got {v!r}."),
    "vec4": (lambda a: a.shape == (4,), "must be a list of 4 numbers, got {v!r}."),
    "list": (
        lambda a: a.ndim == 1 and a.size > 0,
        "must be a non-empty list of numbers, got {v!r}.",
    ),
    "rows": (lambda a: True, ""),
}


def _numbers(shape: str, check: str = "finite"):
    ok, msg = _SHAPE_ERRORS[shape]

    def f(v, info: Info):
        if shape == "rows" and isinstance(v, list) and v and all(isinstance(r, list) for r in v):
            return [f(r, info) for r in v]
        a = _array(v)
        if not ok(a):
            _fail(msg.format(v=v))
        a = _checked(a, check, info.field_name)
        return float(a) if shape == "scalar" else a.tolist()

    return f


def _integer(check):
    def f(v, info: Info):
        if isinstance(v, float) and v.is_integer():
            v = int(v)
        if not (isinstance(v, int) and not isinstance(v, bool)):
            _fail(f"must be an integer, got {v!r}.")
        _checked(np.asarray(float(v)), check, info.field_name)
        return v

    return f


def _inertia(v, info: Info):
    a = _checked(_array(v), "finite", info.field_name)
    if a.ndim == 0:
        a = float(a) * np.eye(3)
    elif a.shape == (3,):
        a = np.diag(a)
    elif a.shape != (3, 3):
        _fail(f"must be a number, 3 principal values or a 3x3 matrix, got shape {a.shape}.")
    if not np.allclose(a, a.T, rtol=1e-12, atol=1e-12 * np.max(np.abs(a))):
        _fail(f"must be symmetric, got {_fmt(a)}.")
    if np.min(np.linalg.eigvalsh(a)) <= 0:
        _fail(f"must be positive definite, got {_fmt(a)}.")
    return v


def _strict_bool(v):
    if not isinstance(v, bool):
        _fail(f"must be true or false, got {v!r}.")
    return v


def _choice(options):
    def f(v):
        if v not in options:
            _fail(f"must be one of {', '.join(map(repr, options))}, got {v!r}.")
        return v

    return f


def _string(v):
    if not isinstance(v, str):
        _fail(f"must be a string, got {v!r}.")
    return v


#: Marks a per-wheel key (one number or one per wheel; its length is checked on build).
PER_WHEEL = "per-wheel"


def Number(check="finite"):  # noqa: N802 (a type factory)
    return Annotated[float, BeforeValidator(_numbers("scalar", check))]


def PerWheel(check="finite"):  # noqa: N802
    return Annotated[float | list[float], BeforeValidator(_numbers("wheel", check)), PER_WHEEL]


def Int(check="finite"):  # noqa: N802
    return Annotated[int, BeforeValidator(_integer(check))]


def Choice(*options):  # noqa: N802
    return Annotated[Literal[options], BeforeValidator(_choice(options))]


Vec3 = Annotated[list[float], BeforeValidator(_numbers("vec3")), Field(min_length=3, max_length=3)]
Vec4 = Annotated[list[float], BeforeValidator(_numbers("vec4")), Field(min_length=4, max_length=4)]
NumList = Annotated[list[float], BeforeValidator(_numbers("list"))]
Rows = Annotated[list[list[float]] | list[float], BeforeValidator(_numbers("rows"))]
Inertia = Annotated[float | list[float] | list[list[float]], BeforeValidator(_inertia)]
Bool = Annotated[bool, BeforeValidator(_strict_bool)]
Str = Annotated[str, BeforeValidator(_string)]


def _shown(v) -> str:
    """A default as the docs show it (TOML spelling)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'`"{v}"`'
    return str(v).replace("'", '"')


def key(doc: str, default: str | None = None, value=None):
    """A documented key: `doc` (meaning, thesis equation) and its default. Platform keys
    have `value` None (absent unless the file or its preset sets it; the builder's default,
    documented as `default`, applies); study keys declare their `value` here, once (the
    documented default is then that value unless `default` says more)."""
    shown = default if default is not None else "-" if value is None else _shown(value)
    return Field(value, description=doc, json_schema_extra={"x-default": shown})


def table(cls, doc: str):
    """A nested study table: absent keys take the table's declared defaults."""
    return Field(default_factory=cls, description=doc, json_schema_extra={"x-default": "-"})


#: Keys of the former per-command dialects, and where they live now (named in the error).
RENAMED = {
    "eta": "[wheel_shape] `roundness`",
    "elevation_deg": "[layout] `elevation_deg`",
    "wheel": '[wheel_shape] `kind` (or preset = "atlas_mecanum")',
    "wheel_speeds": "[drive] `constant`",
    "t1": "`t_end_s` ([montecarlo.run])",
    "dt": "`dt_s` ([montecarlo.run])",
    "t1_s": "`t_end_s`",
    "trace_t1_s": "`trace_t_end_s`",
    "enabled": "[montecarlo] `simulate`",
    "simulation": "[montecarlo] `simulate` and [montecarlo.run]",
    "parameters": "[montecarlo.parameters.<path>]",
    "duty_cycle": "[optimize.duty_cycle]",
    "variables": "[optimize.variables]",
    "objective": "[optimize.objective]",
    "optimizer": "[optimize.optimizer]",
    "study": "[optimize] `study`",
    "preset": 'the top-level `preset` (e.g. preset = "atlas")',
    "patience": "`window` (the loss change is measured over `window` steps)",
    "start_scale": "unused: the starts are a scrambled Halton sequence in the bounds",
}


class Table(BaseModel):
    """A TOML table: unknown keys are an error that lists the allowed ones."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    @model_validator(mode="before")
    @classmethod
    def _known_keys(cls, v):
        if not isinstance(v, dict):
            raise PydanticCustomError("table", "@ must be a table.")
        unknown = sorted(set(v) - set(cls.model_fields))
        if unknown:
            listed = ", ".join(repr(k) for k in unknown)
            moved = "".join(f" `{k}` is now {RENAMED[k]}." for k in unknown if k in RENAMED)
            raise PydanticCustomError(
                "table",
                f"unknown key(s) {listed} in @; allowed: {', '.join(sorted(cls.model_fields))}."
                + moved,
            )
        return v

    @classmethod
    def keys(cls) -> set[str]:
        return set(cls.model_fields)

    def given(self) -> dict:
        """The keys the file (or its preset) set, validated."""
        return self.model_dump(exclude_none=True)


# fmt: off
# ------------------------------------------------------------------------- the platform
class LayoutTable(Table):
    """`[layout]`: a built-in layout (no `[[wheel]]` tables) or the sphere of a wheel list."""

    preset: Choice("orthogonal", "atlas", "collinear", "orthogonal6", "atlas_demonstrator") = key(
        "`orthogonal` (eqs. 2.37-2.43), `atlas` (eqs. 2.44-2.49), `collinear` (eqs. "
        "2.99-2.100), `orthogonal6` (eqs. 2.101-2.110), `atlas_demonstrator` (dual race, "
        "§2.2.2); required unless `[[wheel]]` tables are given")
    sphere_radius_m: Number("pos") = key(
        "sphere radius R; required with `[[wheel]]` tables; ignored by `atlas_demonstrator` (R "
        "= 0.15 m)", "preset's (1.22 orthogonal/atlas, 1.0 collinear/orthogonal6)")
    wheel_radius_m: Number("pos") = key(
        "wheel radius rᵢ of all wheels of a preset; ignored by `atlas_demonstrator`",
        "preset's (0.0758 orthogonal/atlas, 0.05 collinear/orthogonal6)")
    elevation_deg: Number() = key("Atlas elevation θ below the equator (atlas presets only)", "40")
    roller_angle_deg: Number() = key(
        "roller angle α of all wheels (orthogonal and atlas presets only): 90 standard, 45 "
        "Mecanum", "90")
    convention: Choice("2.44", "2.94") = key(
        'Atlas convention: `"2.44"` (eqs. 2.44-2.47) or `"2.94"` (eqs. 2.94-2.96, docs/model.md '
        "F1)", '`"2.44"`')


class WheelTable(Table):
    """`[[wheel]]`: one table per wheel (at least three; they replace the preset's)."""

    azimuth_deg: Number() = key("azimuth of the contact point R̂ᵢ about z", "required\\*")
    latitude_deg: Number() = key(
        "latitude of R̂ᵢ (negative below the equator; Atlas elevation θ ⇒ −θ)", "required\\*")
    tilt_deg: Number() = key(
        "actuation direction v̂ᵢ in the tangent plane: 0 = local east, 90 = local north", "0")
    contact_dir: Vec3 = key("\\*instead of the angles: unit vector R̂ᵢ (with `actuation_dir`)")
    actuation_dir: Vec3 = key("unit vector v̂ᵢ ⟂ R̂ᵢ (with `contact_dir`)")
    radius_m: Number("pos") = key("wheel radius rᵢ", "required")
    roller_angle_deg: Number() = key("roller angle αᵢ (eq. 2.113)", "90")
    race: Choice("single", "dual", "triple") = key(
        "`single`, `dual` or `triple` race", '`"single"`')
    race_offset_m: Number("nonneg") = key("distance d between races (eq. 2.59)", "0")
    roller_radius_m: Number("nonneg") = key("race roller radius r_r (eq. 2.59)", "0")
    rollers_per_race: Number("ge1") = key("rollers N on one race (a dual-race wheel has 2N)", "8")


class WheelShapeTable(Table):
    """`[wheel_shape]`: eqs. 3.4-3.11 (standard) or 4.1-4.6 (Mecanum)."""

    kind: Choice(*KINDS) = key(
        '"standard" (eqs. 3.4-3.11) or "mecanum" (45° rollers, eqs. 4.1-4.6)', '"standard"')
    # the names and their descriptions are the profile registry's (`_profiles.PROFILES`)
    profile: Choice(*config_profile_names()) = key(
        f"standard wheels: {describe_profiles('standard')}; Mecanum wheels: "
        f"{describe_profiles('mecanum')}", '"geometric" (standard), "thesis" (mecanum)')
    fillet_radius_m: PerWheel("nonneg") = key(
        f"profile {or_quoted(fillet_profile_names('standard'))} (standard) or "
        f"{or_quoted(fillet_profile_names('mecanum'))} (mecanum) only: radius of the rounded "
        "roller ends (0 = sharp ends)", "0")
    num_rollers: PerWheel("ge1") = key(
        "rollers per wheel nᵢ (may be fractional: a design variable)",
        "14 (standard), 16 (mecanum)")
    roundness: PerWheel("unit") = key(
        "standard wheels only: roundness ratio η = θ_s/(θ_s + θ_b) in [0, 1] (eq. 3.10)", "0.4485")
    base_radius_m: PerWheel("pos") = key(
        "maximal wheel radius r_b (eq. 3.6)", "the layout's wheel radii")
    roller_radius_m: PerWheel("pos") = key(
        "mecanum wheels only: roller radius r_r (eq. 4.1; an assumption, docs/model.md F8)",
        "0.009")


class PlatformTable(Table):
    """`[platform]`: every `PlatformParams` field (the `make_params` keyword is the key
    without its unit suffix; defaults are `make_params`')."""

    sphere_mass_kg: Number("pos") = key("sphere mass M_s (eqs. 3.37, 3.41)", "5.0")
    platform_mass_kg: Number("nonneg") = key(
        "linear (XYZ) platform mass M_l, wheels excluded (eq. 3.38)", "5.0")
    wheel_mass_kg: PerWheel("pos") = key("wheel masses mᵢ (eqs. 3.38, 3.42)", "0.25")
    wheel_inertia_kg_m2: PerWheel("pos") = key(
        "wheel moments of inertia I_wᵢ about the axle (eq. 3.39)", "½ mᵢ rᵢ² (solid disc)")
    sphere_inertia_kg_m2: Inertia = key(
        "sphere inertia tensor [I_s] about the geometric centre, body frame (eq. 3.40): a "
        "scalar (isotropic), 3 principal values (diagonal) or a symmetric positive-definite 3x3 "
        "matrix", "⅔ M_s R² 𝟙 (thin shell)")
    com_offset_m: Vec3 = key(
        "centre of mass of the sphere relative to its geometric centre, body frame", "[0, 0, 0]")
    contact_stiffness_n_per_m: PerWheel("nonneg") = key(
        "sphere-wheel contact stiffness Kᵢ (eq. 3.41); ignored when `rigid_contact`", "188208.0")
    contact_damping_n_s_per_m: PerWheel("nonneg") = key(
        "contact damping Cᵢ (eq. 3.41); the thesis uses 0, 8500 and 20000", "0.0")
    mount_stiffness_n_per_m: PerWheel("nonneg") = key(
        "wheel mount stiffness kᵢ (eq. 3.42; not in the thesis, docs/model.md F9); ignored when "
        "`rigid_mount`", "200000.0")
    mount_damping_n_s_per_m: PerWheel("nonneg") = key(
        "wheel mount damping cᵢ (eq. 3.42; docs/model.md F9)", "50.0")
    closure_stiffness_n_per_m: PerWheel("nonneg") = key(
        "kinematic closure stiffness K'ᵢ along each contact normal (eq. 3.41)", "0.0")
    closure_axis: Vec3 = key(
        "direction ĉ of the closure spring of the coupled model (normalised; must be non-zero)",
        "[0, 0, 1]")
    closure_axis_stiffness_n_per_m: Number("nonneg") = key(
        "stiffness of the closure spring along `closure_axis` (coupled model only)", "0.0")
    friction: PerWheel("pos") = key("friction coefficients μᵢ (eq. 3.45)", "0.9")
    rolling_arm_m: PerWheel("nonneg") = key(
        "rolling-resistance moment arm l_rᵢ (eq. 3.19; 0 = Hertz, eq. 3.22)", "0.0")
    spin_lever_m: PerWheel("nonneg") = key(
        "spin-resistance lever l_sᵢ (eq. 3.24; 0 switches spin resistance off)", "0.0")
    gravity_m_per_s2: Vec3 = key(
        "gravity vector g in the inertial frame (sets the static normal forces)", "[0, 0, 0]")
    preload_n: Vec3 = key(
        "external preload force F_ext on the sphere, inertial frame (eq. 3.37)", "[0, 0, 0]")
    sign_sharpness_rad_s: Number("pos") = key(
        "width of the smooth sign functions of eqs. 3.20/3.25 (docs/model.md F10)", "0.001")
    rigid_contact: Bool = key(
        "rigid sphere: exact constraint δᵢ ≡ 0 instead of Kᵢ, Cᵢ (docs/model.md F6)", "false")
    rigid_mount: Bool = key(
        "rigid wheel mounts: exact constraint Δᵢ ≡ 0 instead of kᵢ, cᵢ", "false")
    closure_sign: Choice(*CLOSURE_SIGNS) = key(
        'sign of K\' in eq. 3.41: "physical" (+K\', restoring) or "printed" (−K\', as printed; '
        "docs/model.md F5)", '"physical"')
    vibration_model: Choice(*VIBRATION_MODELS) = key(
        '"thesis" (independent per-contact 1-D models, §3.1.2) or "coupled" (3-D sphere centre, '
        "exact for any layout, the default; docs/model.md F13)", '"coupled"')
    excitation_form: Choice(*EXCITATION_FORMS) = key(
        '"kinematic" (contact spring acts on s − Δ − e, exact for the kinked printed profile) '
        'or "eq_3_3" (printed eq. 3.41 forcing −M_s r̈_w with r̈_w from eq. 3.3, no impulses at '
        "the gap edges; docs/model.md F4; thesis model only)", '"kinematic"')
    rolling_inertia: Bool = key(
        "coupled model only: the sphere centre carries the rolling added mass of the no-slip "
        "wheels (docs/model.md F20)", "false")


class DriveTable(Table):
    """`[drive]`: wheel speeds [rad/s] or torques [N m] over time, platform force,
    initial state."""

    mode: Choice(*DRIVE_MODES) = key(
        '"speed": prescribed wheel speeds ω(t) [rad/s]; "torque": wheel torques T(t) [N m]',
        '"speed"')
    constant: NumList = key(
        "constant wheel speeds [rad/s] or torques [N m], one per wheel (instead of "
        "`times_s`/`values`)")
    times_s: NumList = key("schedule sample times: start at 0, strictly increasing (with `values`)")
    values: Rows = key(
        "schedule values [rad/s or N m]: one row per entry of `times_s`, one column per wheel")
    interpolation: Choice(*INTERPOLATIONS) = key(
        '"step" (value held until the next time) or "linear"; the last value is held', '"step"')
    platform_force_n: Rows = key(
        "force P on the linear platform (eq. 3.38): one 3-vector (constant) or one row per "
        "entry of `platform_force_times_s`", "[0, 0, 0]")
    platform_force_times_s: NumList = key(
        "sample times of a platform-force schedule (start at 0, strictly increasing)")
    platform_force_interpolation: Choice(*INTERPOLATIONS) = key(
        "interpolation of the platform-force schedule", "same as `interpolation`")
    wheel_angles0_rad: PerWheel() = key(
        "initial wheel angles θᵢ(0) (they set the initial roller phase)", "0.0")
    q0: Vec4 = key(
        "initial attitude quaternion (w, x, y, z), normalised (eq. 2.21)", "[1, 0, 0, 0]")
    omega0_rad_s: Vec3 = key("torque mode only: initial sphere angular velocity Ω(0)", "[0, 0, 0]")


class RunTable(Table):
    """`[run]`: the time settings of `aj.simulate` (static numbers: they fix the scan)."""

    t_end_s: Number("pos") = key("simulated time span [0, t_end]", value=10.0)
    dt_s: Number("pos") = key(
        "vibration time step (exact LTI discretisation); history is saved every "
        "`substeps`·`dt_s`", value=2.5e-4)
    substeps: Int("ge1") = key("vibration steps per rigid-body macro step (>= 1)", value=40)
    smooth_p: Number("pos") = key("exponent of the smooth (p-norm) peak surrogate", value=16.0)


# ------------------------------------------------------------------------- study: optimize
def _or_false(f):
    return lambda v, info: v if v is False else f(v, info)


Bound = Annotated[list[float] | Literal[False], BeforeValidator(_or_false(_numbers("vec2")))]
Fraction = Annotated[
    float | Literal[False], BeforeValidator(_or_false(_numbers("scalar", "nonneg")))
]


class BoundsTable(Table):
    """`[optimize.bounds]`: `[lo, hi]` of a design variable kind, enforced by the
    parameterisation (a sigmoid); `false` keeps the built-in bounds."""

    azimuth_deg: Bound = key("azimuth bounds")
    elevation_deg: Bound = key("elevation bounds", "[10, 80] (flagship)")
    tilt_deg: Bound = key("actuation tilt bounds")
    roller_angle_deg: Bound = key("roller angle bounds")
    wheel_radius_m: Bound = key("wheel radius bounds")
    contact_stiffness_n_per_m: Bound = key("contact stiffness bounds", "[1e5, 1e6] (flagship)")
    contact_damping_n_s_per_m: Bound = key("contact damping bounds", "[2000, 20000] (flagship)")
    mount_stiffness_n_per_m: Bound = key("mount stiffness bounds")
    mount_damping_n_s_per_m: Bound = key("mount damping bounds")
    roundness: Bound = key("roundness η bounds")
    num_rollers: Bound = key("roller count bounds (a continuous relaxation)", "[n₀/2, 2n₀]")


class DutyCycleTable(Table):
    """`[optimize.duty_cycle]`: the motions and runs every objective term is averaged over."""

    speed_rad_s: Number("pos") = key("|Ω| of every kinematic/load case", value=1.0)
    acceleration_rad_s2: Number("nonneg") = key(
        "|dΩ/dt| of the load cases (slip margin, preload)", value=2.0)
    directions: Int("ge1") = key("directions of Ω: cube faces, edges and corners", value=26)
    vibration_omegas_rad_s: list[Vec3] = key(
        "the sphere motions Ω of the vibration runs", value=[[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    num_phases: Int("ge1") = key("Halton initial roller phases per vibration motion", value=8)
    t_end_s: Number("pos") = key("simulated time per vibration run", value=0.25)
    dt_s: Number("pos") = key("vibration time step of the runs", value=1e-3)
    substeps: Int("ge1") = key("vibration steps per macro step", value=10)
    smooth_p: Number("pos") = key("exponent of the smooth peak surrogate", value=16.0)
    num_speed_errors: Int("ge1") = key("speed-error samples of the slip term (n > 3)", value=8)
    speed_error: Number("nonneg") = key(
        "relative 1σ wheel-speed error of the slip term", value=0.01)
    seed: Int() = key("seed of the speed-error samples", value=0)
    trace_t_end_s: Number("pos") = key(
        "length of the before/after traces in vibration.png", value=1.0)
    check_phases: Int("nonneg") = key(
        "random initial roller phases per motion of the held-out check (0: no check)", value=4)
    check_t_end_s: Number("pos") = key(
        "simulated time per held-out run, after the settle", value=2.0)
    check_settle: Bool = key(
        "the held-out runs first settle from rest, until the slowest mode of both designs has "
        "decayed to 1e-3 (as `atlasjax validate --design`), and compare the peaks after it; "
        "false: from rest, the start-up transient of a sudden speed step included", value=True)
    check_seed: Int() = key("seed of the held-out phases", value=1)
    check_omegas_rad_s: list[Vec3] = key(
        "extra motions of the held-out check, beside the vibration motions",
        value=[[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])


class ConstraintsTable(Table):
    """`[optimize.constraints]`: penalised design constraints."""

    separation: Bool = key("wheels must not collide (angular separation)", value=True)
    clearance_m: Number("nonneg") = key("extra clearance between wheels", value=0.0)
    min_normal_fraction: Fraction = key(
        "rest on wheels: the smallest static normal force / weight (false: off)", value=0.1)
    sigma_min: Fraction = key("smallest singular value of the Jacobian (false: off)", value=0.2)
    penalty_weight: Number("nonneg") = key("weight of the penalty", value=1000.0)


class OptimizerTable(Table):
    """`[optimize.optimizer]`: `aj.optimize.OptimizeConfig`."""

    method: Choice("adam", "lbfgs", "adam+lbfgs") = key(
        '"adam", "lbfgs" (optax.lbfgs, strong Wolfe line search) or "adam+lbfgs" '
        "(`adam_steps` Adam steps, then L-BFGS)", value="adam")
    steps: Int("ge1") = key(
        "maximum number of steps, the cap (`--steps` overrides; the flagship sets 300)",
        value=2500)
    adam_steps: Int("nonneg") = key("Adam steps before L-BFGS (method \"adam+lbfgs\")", value=50)
    learning_rate: Number("pos") = key("Adam peak rate (unconstrained units)", value=0.05)
    schedule: Choice("cosine", "constant") = key(
        "learning-rate schedule (decays over the Adam steps)", value="cosine")
    final_lr_fraction: Number("nonneg") = key("final rate / peak rate (cosine)", value=0.01)
    warmup_steps: Int("nonneg") = key("linear warm-up steps", value=0)
    num_starts: Int("ge1") = key(
        "starts optimised together under vmap: the start design, then a scrambled Halton "
        "sequence in the bounds", value=1)
    seed: Int() = key("seed of the Halton scrambling", value=0)
    gtol: Number("nonneg") = key(
        "stop when the projected-gradient norm (scaled variables: box position, turns, "
        "decades) of the normalised loss is below this (0: off)", value=1e-6)
    ftol: Number("nonneg") = key(
        "stop when the loss range over the last `window` steps, relative to max(|f|, 1), is "
        "below this (0: off)", value=1e-7)
    window: Int("ge1") = key("steps over which the loss change is measured", value=10)
    cluster_distance: Number("nonneg") = key(
        "starts ending within this distance (scaled variables) and `cluster_loss` reached "
        "one optimum", value=0.02)
    cluster_loss: Number("nonneg") = key(
        "relative loss difference (to max(|f|, 1)) within which two optima are one", value=1e-4)
    checkpoint_every: Int("nonneg") = key("steps between checkpoints (0: at the end)", value=25)
    evaluate: Choice("auto", "batched", "per_start") = key(
        '"batched": every evaluation runs all starts in one vmapped call; "per_start": one '
        "call per start, only the starts still running (in a line search, those whose search "
        'is open); "auto": per start on a CPU backend with several starts, else batched',
        value="auto")


class OptimizeStudy(Table):
    """`[optimize]`: a layout optimisation of the file's platform (merged over the
    flagship study: `[optimize.variables]`, `[optimize.ties]` and `[optimize.objective]`
    replace the flagship's, the other tables merge key by key)."""

    study: Str = key("name of the study (report title)", "the flagship's")
    variables: dict[str, Any] = key(
        'design variables: kind = "tied" | "all" | [wheel indices] | false (kinds: azimuth, '
        "elevation, tilt, roller_angle, wheel_radius, contact_stiffness, contact_damping, "
        "mount_stiffness, mount_damping, roundness, num_rollers)",
        "elevation, tilt, contact stiffness and damping, tied")
    ties: dict[str, Any] = key('kind = "all" | [[wheels], ...]', "none")
    bounds: BoundsTable = table(BoundsTable, "see `[optimize.bounds]`")
    duty_cycle: DutyCycleTable = table(DutyCycleTable, "see `[optimize.duty_cycle]`")
    objective: dict[str, Any] = key(
        "term = weight (isotropy, xi, vibration, slip_margin, slip, preload, ...), `normalise` "
        "= true|false, `[optimize.objective.options]` term = {option = value}",
        "isotropy 1, xi 1, vibration 1, slip_margin 0.25, preload 0")
    constraints: ConstraintsTable = table(ConstraintsTable, "see `[optimize.constraints]`")
    optimizer: OptimizerTable = table(OptimizerTable, "see `[optimize.optimizer]`")


# ------------------------------------------------------------------------- study: montecarlo
class SpreadTable(Table):
    """`[montecarlo.parameters.<path>]`: the tolerance law of one parameter."""

    distribution: Choice("normal", "uniform", "truncated_normal", "lognormal") = key(
        "law of the part value (lognormal: mean = nominal, std = the tolerance; laws that "
        "draw impossible parts are refused: docs/montecarlo.md)", '"normal"')
    absolute: PerWheel("nonneg") = key(
        "1σ (normal laws, lognormal) or half-width (uniform) in the parameter's unit")
    relative_pct: PerWheel("nonneg") = key("the same in percent of the nominal value")
    truncate: Number("pos") = key("truncation of truncated_normal, in σ", "3.0")
    shared: Bool = key("one draw shared by every wheel", "false")


class MonteCarloStudy(Table):
    """`[montecarlo]`: Monte Carlo over tolerances of the file's platform at its constant
    `[drive]` wheel speeds (docs/montecarlo.md)."""

    samples: Int("ge1") = key("number of samples (`--samples` overrides)", value=1000)
    seed: Int() = key("PRNG seed (`--seed` overrides)", value=0)
    chunk_size: Int("ge1") = key("samples per vmapped chunk (`--chunk-size` overrides)", value=256)
    sensitivities: Bool = key("gradient sensitivities at the nominal (forward mode)", value=True)
    devices: Int("ge1") = key("devices to shard each chunk over", "all")
    simulate: Bool = key("simulate every sample (false: kinematic metrics only)", value=True)
    worst_phase: Bool = key(
        "also the worst steady-state vibration of every sample over all its roller phases "
        "(`worst_phase_peak_m`, `worst_phase_elastic_peak_m`; docs/model.md F22): independent "
        "of the horizon and of where the part's rollers happen to start", value=False)
    run: RunTable = key(
        "time settings of the per-sample runs, merged key by key over `[run]`", "`[run]`")
    parameters: dict[str, SpreadTable] = key(
        "tolerances: `[montecarlo.parameters.<path>]` tables (paths: docs/montecarlo.md); "
        "replace the default set when given", "the default study's")


# ------------------------------------------------------------------------- study: robust
class ChanceTable(Table):
    """`[[robust.chance]]`: P(`term` < `threshold`) ≤ `max_probability` over the parts."""

    term: Str = key("an objective term (weight 0 allowed), e.g. \"slip_margin\"")
    threshold: Number() = key("the threshold, in the term's unit", "0.0")
    max_probability: Number("pos") = key("the largest allowed probability, in (0, 1)", "0.01")


class RobustStudy(Table):
    """`[robust]`: `atlasjax optimize` takes every objective term as a risk measure over
    sampled parts of the `[montecarlo.parameters]` tolerances (the default set when the
    file has none): docs/robust.md."""

    samples: Int("ge1") = key("parts per optimiser step (>= 2)", "64")
    chunk_size: Int("ge1") = key("parts evaluated at once (memory)", "32")
    seed: Int() = key("seed of the common random numbers", "0")
    resample_every: Int("nonneg") = key("steps per sample set (0: one set for the run)", "0")
    measure: Choice("nominal", "mean", "mean_std", "cvar", "quantile") = key(
        "default risk measure of every term", '"cvar"')
    beta: Number("pos") = key("level of cvar and quantile, in (0, 1)", "0.95")
    k: Number() = key("k of mean_std (mean + k std)", "2.0")
    width: Number("pos") = key("smoothing width / the samples' std", "0.1")
    chance_weight: Number("nonneg") = key("penalty weight of the chance constraints", "100.0")
    terms: dict[str, Any] = key(
        "per-term overrides: term = {measure = ..., beta = ..., k = ...}", "none")
    chance: list[ChanceTable] = key("`[[robust.chance]]` tables", "none")


# ------------------------------------------------------------------------- study: design
class SpecPayloadTable(Table):
    """`[spec.payload]`: what the sphere carries, added to the `[platform]` sphere."""

    mass_kg: Number("nonneg") = key("payload mass, added to `sphere_mass_kg`", value=20.0)
    inertia_kg_m2: Number("nonneg") = key(
        "payload moment of inertia about the sphere centre (isotropic), added to "
        "`sphere_inertia_kg_m2`", value=4.0)
    com_offset_max_m: Number("nonneg") = key(
        "the centre of mass of sphere and payload may lie anywhere within this distance of "
        "the sphere centre (every direction: the sphere turns without limit)", value=0.02)


class SpecMotionTable(Table):
    """`[spec.motion]`: the quasi-static envelope every part must reach (docs/design.md):
    every speed |Ω| d_j with every acceleration |Ω̇| d_k, and the accelerations from rest."""

    speed_rad_s: Number("nonneg") = key("|Ω| to reach about every direction", value=2.0)
    acceleration_rad_s2: Number("nonneg") = key(
        "|dΩ/dt| to reach about every direction, at every speed", value=8.0)
    directions: Choice(6, 14, 26) = key(
        "directions d: the cube's faces (6), faces and corners (14), or faces, edges and "
        "corners (26)", value=14)
    direction_list: list[Vec3] = key(
        "instead of `directions`: the directions as a list of 3-vectors (normalised)")


class SpecRequirementsTable(Table):
    """`[spec.requirements]`: what every built part must meet, and with what
    probability."""

    slip_probability_max: Number("prob") = key(
        "largest allowed probability that a built part slips on a wheel somewhere in the "
        "envelope, in (0, 1)", value=0.01)
    confidence: Number("prob") = key(
        "confidence of the distribution-free bounds the preload and torque are sized by",
        value=0.95)
    motor_torque_max_n_m: Number("pos") = key(
        "the motor's largest wheel torque (none: not checked)", "none")
    motor_speed_max_rad_s: Number("pos") = key(
        "the motor's largest wheel speed (none: not checked)", "none")
    vibration_peak_max_m: Number("pos") = key(
        "largest worst-phase steady-state sphere-centre displacement of the nominal design at "
        "the envelope's speeds (docs/model.md F22; none: not checked; a compile per candidate)",
        "none")
    vibration_probability_max: Number("prob") = key(
        "with `vibration_peak_max_m`: the largest allowed probability that a built part's "
        "worst-phase peak exceeds it, in (0, 1), sized at `confidence` on "
        "[spec.sizing] `vibration_samples` parts (none: the nominal part only)", "none")


class SpecChoicesTable(Table):
    """`[spec.choices]`: the candidates, one sized design per wheel type and count."""

    wheel_types: list[Choice("standard", "mecanum")] = key(
        '"standard" (α = 90°) and/or "mecanum" (α = 45°)', value=["standard", "mecanum"])
    wheel_counts: list[Int("ge3")] = key("wheel counts (>= 3)", value=[3, 4])
    rank_by: Choice("preload", "torque") = key(
        "the candidates meeting every requirement are ranked by their design preload or "
        "their motor torque", value="preload")
    layout: Choice("isotropic", "optimized") = key(
        '"isotropic": each candidate is the closed-form isotropic ring; "optimized": also '
        "the layout the converged optimiser finds for the parts' motor torque (every "
        "wheel's azimuth, latitude and tilt), both sized, the better by `rank_by` kept",
        value="isotropic")


class SpecSizingTable(Table):
    """`[spec.sizing]`: the samples of the chance constraints (docs/design.md)."""

    samples: Int("ge1") = key(
        "parts drawn from `[montecarlo.parameters]` to size preload and torque", value=20000)
    seed: Int() = key("seed of the sizing parts", value=0)
    verify_samples: Int("ge1") = key(
        "parts of the independent check of the chosen design", value=10000)
    verify_seed: Int() = key("seed of the independent check (differs from `seed`)", value=1)
    chunk_size: Int("ge1") = key("parts evaluated at once (memory)", value=1024)
    vibration_samples: Int("ge1") = key(
        "parts whose worst-phase peaks size `vibration_probability_max` (and as many with "
        "`verify_seed` check it)", value=1000)
    vibration_ripple: Bool = key(
        "the slip test also survives each wheel's worst-phase normal-force drop of the "
        "nominal design at the envelope's speeds (docs/model.md F22; a compile per "
        "candidate)", value=False)


class SpecStudy(Table):
    """`[spec]`: a specification for `atlasjax design` (docs/design.md); the tolerances
    are `[montecarlo.parameters]` (the design's default set when absent), the sphere,
    wheel radius, friction and resistances the file's platform."""

    payload: SpecPayloadTable = table(SpecPayloadTable, "see `[spec.payload]`")
    motion: SpecMotionTable = table(SpecMotionTable, "see `[spec.motion]`")
    requirements: SpecRequirementsTable = table(
        SpecRequirementsTable, "see `[spec.requirements]`")
    choices: SpecChoicesTable = table(SpecChoicesTable, "see `[spec.choices]`")
    sizing: SpecSizingTable = table(SpecSizingTable, "see `[spec.sizing]`")


class ConfigFile(Table):
    """A configuration file: a platform merged onto `preset`, and study sections."""

    preset: Str = key("base case the file is merged onto (`--preset` overrides)", '"orthogonal"')
    title: Str = key("free text used in plot titles and summaries", "the file name")
    layout: LayoutTable = key("the layout (see `[layout]`)")
    wheel: list[WheelTable] = key("one `[[wheel]]` table per wheel")
    wheel_shape: WheelShapeTable = table(WheelShapeTable, "see `[wheel_shape]`")
    platform: PlatformTable = table(PlatformTable, "see `[platform]`")
    drive: DriveTable = table(DriveTable, "see `[drive]`")
    run: RunTable = table(RunTable, "see `[run]`")
    optimize: OptimizeStudy = key("the optimisation study (see `[optimize]`)")
    montecarlo: MonteCarloStudy = key("the Monte Carlo study (see `[montecarlo]`)")
    robust: RobustStudy = key("robust optimisation settings (see `[robust]`)")
    spec: SpecStudy = key("a specification for `atlasjax design` (see `[spec]`)")


# fmt: on
#: Tables by their TOML name, in documentation order.
TABLES: dict[str, type[Table]] = {
    "layout": LayoutTable,
    "wheel": WheelTable,
    "wheel_shape": WheelShapeTable,
    "platform": PlatformTable,
    "drive": DriveTable,
    "run": RunTable,
    "optimize": OptimizeStudy,
    "optimize.bounds": BoundsTable,
    "optimize.duty_cycle": DutyCycleTable,
    "optimize.constraints": ConstraintsTable,
    "optimize.optimizer": OptimizerTable,
    "montecarlo": MonteCarloStudy,
    "montecarlo.parameters.<path>": SpreadTable,
    "robust": RobustStudy,
    "[robust.chance]": ChanceTable,
    "spec": SpecStudy,
    "spec.payload": SpecPayloadTable,
    "spec.motion": SpecMotionTable,
    "spec.requirements": SpecRequirementsTable,
    "spec.choices": SpecChoicesTable,
    "spec.sizing": SpecSizingTable,
}


# ------------------------------------------------------------------------- errors
def _where(loc) -> tuple[str, str | None]:
    """(table, key) of a pydantic error location."""
    parts: list[str] = []
    for p in loc:
        if isinstance(p, int):
            parts[-1] = f"{parts[-1]} {p + 1}"
        else:
            parts.append(str(p))
    return parts


def config_error(e: ValidationError, prefix: tuple = ()) -> ConfigError:
    """The first error of a validation as a `ConfigError` naming the table and the key."""
    err = e.errors(include_url=False)[0]
    parts = _where(prefix + tuple(err["loc"]))
    kind, msg = err["type"], err["msg"]
    if kind == "table":
        table = ".".join(parts) or "top level"
        return ConfigError(msg.replace("@", f"[{table}]"))
    table = ".".join(parts[:-1]) or "top level"
    name = parts[-1] if parts else "?"
    if kind == "missing":
        return ConfigError(f"[{table}] `{name}` is required.")
    if kind in ("dict_type", "model_type", "model_attributes_type"):
        return ConfigError(f"[{'.'.join(parts)}] must be a table.")
    if kind == "list_type" and name == "wheel":
        return ConfigError("`wheel` must be an array of tables ([[wheel]]).")
    if kind != "value":
        msg = f"{msg}, got {err.get('input')!r}."
    return ConfigError(f"[{table}] `{name}` {msg}")


def validate(model: type[Table], data, prefix: tuple = ()):
    try:
        return model.model_validate(data)
    except ValidationError as e:
        raise config_error(e, prefix) from None
