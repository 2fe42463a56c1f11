"""Monte Carlo over manufacturing tolerances and model uncertainty: the pure core.

A Monte Carlo study is declared as data:

- an `UncertaintyModel`: the nominal `PlatformParams` and a tuple of `ParameterSpread`s, each
  addressing one parameter by its path name (`contact_stiffness`, `roundness`,
  `placement_latitude_deg`, ...; see `PARAMETER_PATHS`) with a distribution (normal,
  uniform, truncated normal or lognormal) and a tolerance, resolved to the parameter's unit.
  Every path has a physical domain (`PARAMETER_DOMAINS`); a law that would draw parts
  outside it (more than `MAX_IMPOSSIBLE_SHARE` of them, computed exactly by
  `impossible_share`) is refused by `make_spread`;
- a `Scenario`: the nominal wheel-speed set ω and the simulation settings.

Sample i draws its standard variates from `jax.random.fold_in(key, i)` (then one
sub-stream per parameter, keyed by a hash of its path name), so a sample never depends on the
chunk it was computed in, on the device count, or on which other parameters are declared.

Each sample yields the metrics of `metric_names(scenario)`:

- kinematics (thesis ch. 2, §4.2): the slip indicator S for the commanded (nominal) wheel
  speeds (eq. 2.36; identically 0 for three wheels, where the square system never slips),
  the transmission effectiveness ξ (eq. 4.8) and σ_min, the smallest singular value of the
  Jacobian J (eqs. 2.19/2.31);
- statics: the smallest static normal force (eq. 3.37 at rest; 0 without gravity or preload);
- simulation (`simulate`, ch. 3): peak sphere-centre displacement, its elastic part, the
  required preload (eqs. 3.45-3.46), the minimum kinetic-slip margin;
- steady state (`worst_phase_vibration`, docs/model.md F22; `Scenario.worst_phase`): the
  worst steady-state peak |ΔR| over every initial roller phase and its elastic part, which
  depend neither on the horizon nor on where the part's rollers happen to start;
- a status (`atlasjax._status.Status`): simulation failures, a singular layout, or non-finite
  values; a failed sample names its drawn coordinate furthest out (`furthest_parameters`).

Everything here is jit/vmap/grad-safe; execution (chunking, sharding, checkpoints, files) is
in `run.py`, `summary.py` and `outputs.py`.
"""

from __future__ import annotations

import math
import zlib
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._custom_types import Array
from .._dynamics import static_normal_forces
from .._kinematics import forward_kinematics, jacobian, no_slip_condition, slip_indicator
from .._layout import contact_frame, layout_angles
from .._metrics import transmission_effectiveness
from .._params import PlatformParams
from .._simulate import _unstable, constant_speed_drive, simulate
from .._status import Status
from .._status import status_message as _status_message
from .._steady_state import worst_phase_vibration
from .._vibration import build_linear_model

DISTRIBUTIONS = ("normal", "uniform", "truncated_normal", "lognormal")

#: A tolerance law is refused before the run when more than this share of its parts would
#: have a value outside the parameter's physical domain (`PARAMETER_DOMAINS`): a study of 10⁶
#: parts (the largest documented) then expects at most 10⁻³ impossible parts. A normal law
#: passes up to 1σ ≈ nominal/6 on one coordinate (Φ(−6) ≈ 1e-9); a bounded law passes
#: whenever its support stays inside the domain (share 0). docs/montecarlo.md.
MAX_IMPOSSIBLE_SHARE = 1e-9

# the shared status codes (`atlasjax._status.Status`); a sample's `sim_status` and
# `kinematic_status` keep the layer that failed
STATUS_OK = int(Status.OK)
STATUS_SIM_NONFINITE = STATUS_NONFINITE = int(Status.NONFINITE)
STATUS_SIM_UNSTABLE = int(Status.UNSTABLE)
STATUS_SINGULAR = int(Status.SINGULAR)

KINEMATIC_METRICS = (
    "slip_indicator",
    "transmission_effectiveness",
    "sigma_min",
    "min_static_normal_force_n",
)
SIMULATION_METRICS = (
    "peak_displacement_m",
    "peak_elastic_displacement_m",
    "required_preload_n",
    "min_slip_margin_n",
)
WORST_PHASE_METRICS = ("worst_phase_peak_m", "worst_phase_elastic_peak_m")

# Plain array fields of `PlatformParams` (and its layout / wheel shape) that a spread may
# address, with their unit (for reports). Aliases map friendly names onto them.
_PARAM_FIELDS = {
    "sphere_mass": "kg",
    "platform_mass": "kg",
    "wheel_masses": "kg",
    "wheel_inertias": "kg m^2",
    "com_offset": "m",
    "contact_stiffness": "N/m",
    "contact_damping": "N s/m",
    "mount_stiffness": "N/m",
    "mount_damping": "N s/m",
    "closure_stiffness": "N/m",
    "closure_axis_stiffness": "N/m",
    "friction": "1",
    "rolling_arm": "m",
    "spin_lever": "m",
    "gravity": "m/s^2",
    "preload": "N",
}
_LAYOUT_FIELDS = {
    "sphere_radius": "m",
    "wheel_radii": "m",
    "roller_angles": "rad",
    "race_offsets": "m",
    "roller_radii": "m",
}
_SHAPE_FIELDS = {"roundness": "1", "base_radius": "m", "roller_radius": "m", "num_rollers": "1"}
_SPECIAL = {
    "sphere_inertia_scale": "1",  # multiplies the sphere inertia tensor, nominal 1
    "placement_azimuth_deg": "deg",  # wheel placement errors, via `contact_frame`
    "placement_latitude_deg": "deg",
    "placement_tilt_deg": "deg",
}
ALIASES = {
    "eta": "roundness",
    "shape.roundness": "roundness",
    "mu": "friction",
    "layout.sphere_radius": "sphere_radius",
    "layout.wheel_radii": "wheel_radii",
}
# the key names of the `atlasjax simulate` config schema (units in the names) also work
ALIASES.update(
    sphere_mass_kg="sphere_mass",
    platform_mass_kg="platform_mass",
    wheel_mass_kg="wheel_masses",
    wheel_inertia_kg_m2="wheel_inertias",
    com_offset_m="com_offset",
    contact_stiffness_n_per_m="contact_stiffness",
    contact_damping_n_s_per_m="contact_damping",
    mount_stiffness_n_per_m="mount_stiffness",
    mount_damping_n_s_per_m="mount_damping",
    closure_stiffness_n_per_m="closure_stiffness",
    closure_axis_stiffness_n_per_m="closure_axis_stiffness",
    rolling_arm_m="rolling_arm",
    spin_lever_m="spin_lever",
    gravity_m_per_s2="gravity",
    preload_n="preload",
    base_radius_m="base_radius",
    roller_radius_m="roller_radius",
)
for _f in _LAYOUT_FIELDS:
    ALIASES.setdefault(f"layout.{_f}", _f)
for _f in _SHAPE_FIELDS:
    ALIASES.setdefault(f"shape.{_f}", _f)

#: Every path a `ParameterSpread` may address, with its unit.
PARAMETER_PATHS = {**_PARAM_FIELDS, **_LAYOUT_FIELDS, **_SHAPE_FIELDS, **_SPECIAL}
_PLACEMENT = ("placement_azimuth_deg", "placement_latitude_deg", "placement_tilt_deg")


class Domain(NamedTuple):
    """The values a built part can have for one parameter coordinate: `low` ≤ x ≤ `high`,
    an end excluded where it is open (`low_open`, `high_open`)."""

    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False

    def contains(self, x) -> np.ndarray:
        """Elementwise: does x lie in the domain?"""
        x = np.asarray(x, dtype=float)
        lo = x > self.low if self.low_open else x >= self.low
        hi = x < self.high if self.high_open else x <= self.high
        return lo & hi

    @property
    def free(self) -> bool:
        return self.low == -math.inf and self.high == math.inf

    def text(self) -> str:
        """Interval notation, e.g. "(0, ∞)", "[0, 1]", "(0, π)", "(−∞, ∞)"."""

        def end(x):
            if x == math.pi:
                return "π"
            if math.isinf(x):
                return "∞" if x > 0 else "−∞"
            return f"{x:g}"

        left = "(" if self.low_open or math.isinf(self.low) else "["
        right = ")" if self.high_open or math.isinf(self.high) else "]"
        return f"{left}{end(self.low)}, {end(self.high)}{right}"


_FREE = Domain()
_POSITIVE = Domain(0.0, low_open=True)
_NONNEGATIVE = Domain(0.0)

#: The physical domain of every path: the values a built part can have. Each end is open or
#: closed as the constructors accept the nominal (`PlatformParams`, `Layout`, `WheelShape`):
#: a zero damping is an undamped model, a zero closure stiffness no closure spring, a zero
#: race offset a single race. A single value has probability 0 under every law here, so the
#: share of impossible parts (`impossible_share`) does not depend on whether an end is open.
PARAMETER_DOMAINS = {
    "sphere_mass": _POSITIVE,
    "platform_mass": _NONNEGATIVE,
    "wheel_masses": _POSITIVE,
    "wheel_inertias": _POSITIVE,
    "com_offset": _FREE,
    "contact_stiffness": _NONNEGATIVE,
    "contact_damping": _NONNEGATIVE,
    "mount_stiffness": _NONNEGATIVE,
    "mount_damping": _NONNEGATIVE,
    "closure_stiffness": _NONNEGATIVE,
    "closure_axis_stiffness": _NONNEGATIVE,
    "friction": _POSITIVE,
    "rolling_arm": _NONNEGATIVE,
    "spin_lever": _NONNEGATIVE,
    "gravity": _FREE,
    "preload": _FREE,
    "sphere_radius": _POSITIVE,
    "wheel_radii": _POSITIVE,
    "roller_angles": Domain(0.0, math.pi, low_open=True, high_open=True),  # α ∈ (0, π)
    "race_offsets": _NONNEGATIVE,
    "roller_radii": _NONNEGATIVE,
    "roundness": Domain(0.0, 1.0),  # η = θ_s/(θ_s + θ_b), a ratio (eq. 3.10)
    "base_radius": _POSITIVE,
    "roller_radius": _NONNEGATIVE,
    "num_rollers": Domain(1.0),
    "sphere_inertia_scale": _POSITIVE,  # multiplies a positive definite tensor
    "placement_azimuth_deg": _FREE,
    "placement_latitude_deg": _FREE,
    "placement_tilt_deg": _FREE,
}


def canonical_path(path: str) -> str:
    """The canonical name of a parameter path (resolving `ALIASES`).

    **Raises:** `ValueError` naming the path when it is unknown.
    """
    p = ALIASES.get(path, path)
    if p not in PARAMETER_PATHS:
        raise ValueError(
            f"unknown parameter path {path!r}; known: {', '.join(sorted(PARAMETER_PATHS))} "
            f"(aliases: {', '.join(sorted(ALIASES))})."
        )
    return p


def nominal_value(params: PlatformParams, path: str) -> Array:
    """Nominal value of a parameter path as a flat float array (degrees for placement);
    traceable (use `np.asarray` on the result for host-side work)."""
    p = canonical_path(path)
    if p in _PARAM_FIELDS:
        v = getattr(params, p)
    elif p in _LAYOUT_FIELDS:
        v = getattr(params.layout, p)
    elif p in _SHAPE_FIELDS:
        v = getattr(params.shape, p)
    elif p == "sphere_inertia_scale":
        v = 1.0
    else:
        az, lat, tilt = layout_angles(params.layout)
        v = {"placement_azimuth_deg": az, "placement_latitude_deg": lat}.get(p, tilt)
        v = jnp.degrees(v)
    return jnp.ravel(jnp.asarray(v, dtype=float))


class ParameterSpread(eqx.Module):
    """One uncertain parameter: `value = nominal + scale · u`, u a standard variate.

    **Fields:**

    - `path` (static): canonical parameter path (see `PARAMETER_PATHS`).
    - `distribution` (static): "normal" (u ~ N(0, 1), `scale` = 1σ), "uniform"
      (u ~ U(−1, 1), `scale` = half-width), "truncated_normal" (u ~ N(0, 1) truncated to
      ±`truncate`, `scale` = 1σ of the untruncated normal) or "lognormal" (the part value
      nominal · exp(σ_ln z − σ_ln²/2), z ~ N(0, 1), σ_ln² = ln(1 + r²), r = `relative`: its
      mean is the nominal and its std `scale` exactly; u = expm1(σ_ln z − σ_ln²/2)/r has
      mean 0 and std 1).
    - `shared` (static): one draw shared by every coordinate (e.g. one batch of wheels),
      instead of independent draws per coordinate (per wheel, per axis).
    - `scale`: absolute scale per coordinate, in the parameter's unit (relative tolerances
      are resolved against the nominal by `make_spread`).
    - `truncate`: truncation bound of the truncated normal, in σ.
    - `relative`: lognormal only (None otherwise): the relative 1σ r = `scale`/nominal per
      coordinate (0 where `scale` is 0; one common value for a shared draw).
    """

    path: str = eqx.field(static=True)
    distribution: str = eqx.field(static=True)
    shared: bool = eqx.field(static=True)
    scale: Array
    truncate: Array
    relative: Array | None = None

    @property
    def size(self) -> int:
        """Number of parameter coordinates (wheels, axes, or 1)."""
        return int(self.scale.shape[0])

    @property
    def num_draws(self) -> int:
        """Number of independent standard variates drawn per sample."""
        return 1 if self.shared else self.size

    @property
    def stream(self) -> int:
        """Sub-stream id of this parameter: a stable hash of its path name."""
        return zlib.crc32(self.path.encode()) & 0x7FFFFFFF

    def transform(self, v) -> Array:
        """Standard variates u from v ~ U(−1, 1) (num_draws,), by the inverse CDF:
        normal √2 erf⁻¹(v); uniform v; truncated normal √2 erf⁻¹(v erf(c/√2)) ∈ (−c, c);
        lognormal expm1(σ_ln z − σ_ln²/2)/r with z = √2 erf⁻¹(v) (u > −1/r: value > 0)."""
        if self.distribution == "uniform":
            return v
        if self.distribution == "normal":
            return math.sqrt(2.0) * jax.scipy.special.erfinv(v)
        if self.distribution == "lognormal":
            z = math.sqrt(2.0) * jax.scipy.special.erfinv(v)
            r = self.relative[: self.num_draws].astype(v.dtype)
            live = r > 0
            r1 = jnp.where(live, r, 1.0)
            sig = jnp.sqrt(jnp.log1p(r1 * r1))
            # r → 0: u → z (a zero tolerance moves nothing whatever u is)
            return jnp.where(live, jnp.expm1(sig * z - 0.5 * sig * sig) / r1, z)
        c = self.truncate.astype(v.dtype)
        return math.sqrt(2.0) * jax.scipy.special.erfinv(
            v * jax.scipy.special.erf(c / math.sqrt(2))
        )

    def deviation(self, u) -> Array:
        """Deviation from the nominal (size,), in the parameter's unit."""
        return jnp.broadcast_to(u, (self.size,)) * self.scale

    def variate_std(self) -> Array:
        """Standard deviation of u: 1 (normal, lognormal), 1/√3 (uniform), truncated-normal
        std."""
        if self.distribution in ("normal", "lognormal"):
            return jnp.ones((), self.scale.dtype)
        if self.distribution == "uniform":
            return jnp.asarray(1.0 / math.sqrt(3.0), self.scale.dtype)
        return truncated_normal_std(self.truncate)


def truncated_normal_std(c):
    """Std of N(0, 1) truncated to [−c, c]: sqrt(1 − 2 c φ(c) / (2 Φ(c) − 1))."""
    c = jnp.asarray(c, dtype=float)
    phi = jnp.exp(-0.5 * c * c) / math.sqrt(2 * math.pi)
    mass = jax.scipy.special.erf(c / math.sqrt(2.0))
    return jnp.sqrt(1.0 - 2.0 * c * phi / mass)


_PHI = np.vectorize(lambda x: 0.5 * math.erfc(-x / math.sqrt(2.0)), otypes=[float])


def _normal_cdf(x) -> np.ndarray:
    """Φ(x) through erfc: accurate in both tails (host side)."""
    return _PHI(np.asarray(x, dtype=float))


def variate_cdf(spread: ParameterSpread, x, upper: bool = False) -> np.ndarray:
    """P(u < x) (or P(u > x) with `upper`) of each coordinate's standard variate, exactly,
    for x of shape (size,) (host side, NumPy): Φ for the normal law, (x + 1)/2 clipped for
    the uniform law, (Φ(x) − Φ(−c))/(Φ(c) − Φ(−c)) clipped to ±c for the truncated normal,
    Φ((ln(1 + r x) + σ_ln²/2)/σ_ln) for the lognormal law (0 for x ≤ −1/r)."""
    x = np.asarray(x, dtype=float)
    d = spread.distribution
    if d == "lognormal":
        r = np.asarray(spread.relative, dtype=float)
        r1 = np.where(r > 0, r, 1.0)
        sig = np.sqrt(np.log1p(r1 * r1))
        with np.errstate(invalid="ignore", divide="ignore"):
            y = 1.0 + r1 * x
            t = (np.log(np.where(y > 0, y, 1.0)) + 0.5 * sig * sig) / sig
        if upper:
            return np.where(y > 0, _normal_cdf(-t), 1.0)
        return np.where(y > 0, _normal_cdf(t), 0.0)
    if upper:  # the other laws are symmetric
        x = -x
    if d == "normal":
        return _normal_cdf(x)
    if d == "uniform":
        return np.clip((x + 1.0) / 2.0, 0.0, 1.0)
    c = float(spread.truncate)
    lo = _normal_cdf(-c)
    return (_normal_cdf(np.clip(x, -c, c)) - lo) / (1.0 - 2.0 * lo)


def impossible_share(spread: ParameterSpread, nominal) -> tuple[float, np.ndarray, np.ndarray]:
    """The exact probability that a part drawn from `spread` around `nominal` has a value
    outside the path's physical domain (`PARAMETER_DOMAINS`), from the law's CDF
    (`variate_cdf`). A value x = nominal + scale·u leaves [low, high] exactly when
    u < (low − nominal)/scale or u > (high − nominal)/scale.

    **Returns:** `(part, per_coordinate, bound)`: the share of parts with at least one
    coordinate outside (one draw for a shared spread: the union of the coordinates' bad
    sets; independent draws: 1 − Π(1 − pⱼ)), the share pⱼ of each coordinate's draws, and
    the bound of each coordinate in tolerances, (bound − nominal)/scale, of its likelier side.
    """
    dom = PARAMETER_DOMAINS[spread.path]
    nom = np.asarray(nominal, dtype=float)
    s = np.asarray(spread.scale, dtype=float)
    live = s > 0
    s1 = np.where(live, s, 1.0)
    a = np.where(live, (dom.low - nom) / s1, -np.inf)  # value < low ⟺ u < a
    b = np.where(live, (dom.high - nom) / s1, np.inf)  # value > high ⟺ u > b
    below, above = variate_cdf(spread, a), variate_cdf(spread, b, upper=True)
    # a coordinate without spread is its nominal (validated by the constructors)
    per = np.where(live, np.minimum(below + above, 1.0), (~dom.contains(nom)).astype(float))
    bound = np.where(below >= above, a, b)
    if spread.shared and np.any(live):
        # one u for every coordinate (and one law: a shared lognormal has one r)
        lo, hi = np.full(s.shape, np.max(a[live])), np.full(s.shape, np.min(b[live]))
        part = float(variate_cdf(spread, lo)[0] + variate_cdf(spread, hi, upper=True)[0])
        part = max(min(part, 1.0), float(np.max(per[~live], initial=0.0)))
    else:
        part = float(-np.expm1(np.sum(np.log1p(-np.minimum(per, 1.0)))))
    return part, per, bound


def make_spread(
    params: PlatformParams,
    path: str,
    *,
    distribution: str = "normal",
    absolute=None,
    relative_pct=None,
    truncate: float = 3.0,
    shared: bool = False,
) -> ParameterSpread:
    """Declare the spread of one parameter around its nominal value in `params`.

    **Arguments:**

    - `path`: parameter path (`PARAMETER_PATHS`, `ALIASES`).
    - `distribution`: "normal", "uniform", "truncated_normal" or "lognormal".
    - `absolute`: tolerance in the parameter's unit (scalar or one per coordinate), or
    - `relative_pct`: tolerance in percent of the nominal value (exactly one of the two).
      The tolerance is 1σ for the normal laws (of the untruncated normal for
      "truncated_normal"), the std of the part value for "lognormal" (whose mean is the
      nominal) and the half-width for the uniform law.
    - `truncate`: truncated normal bounds at ±`truncate` σ.
    - `shared`: one draw for all coordinates of the parameter.

    **Returns:** a `ParameterSpread`.

    **Raises:** `ValueError` naming the path for an unknown path or distribution, a missing or
    doubled tolerance, a negative or non-finite tolerance, a relative tolerance on a zero
    nominal, a tolerance of the wrong length, a lognormal law around a nominal ≤ 0 (or a
    shared one with unequal relative spreads), and a law that draws a value outside the
    path's physical domain (`PARAMETER_DOMAINS`) in more than `MAX_IMPOSSIBLE_SHARE` of the
    parts (the message gives the share, computed exactly from the law's CDF).
    """
    p = canonical_path(path)
    if distribution not in DISTRIBUTIONS:
        raise ValueError(
            f"`{path}`: distribution must be one of {DISTRIBUTIONS}, got {distribution!r}."
        )
    if (absolute is None) == (relative_pct is None):
        raise ValueError(f"`{path}`: give exactly one of `absolute` and `relative_pct`.")
    nom = np.asarray(nominal_value(params, p))
    tol = np.atleast_1d(np.asarray(absolute if relative_pct is None else relative_pct, float))
    if tol.size not in (1, nom.size):
        raise ValueError(
            f"`{path}`: tolerance has {tol.size} values, the parameter has {nom.size}."
        )
    if not np.all(np.isfinite(tol)) or np.any(tol < 0):
        raise ValueError(f"`{path}`: tolerance must be finite and non-negative, got {tol}.")
    tol = np.broadcast_to(tol, nom.shape)
    if relative_pct is not None:
        if np.any((nom == 0) & (tol > 0)):
            raise ValueError(
                f"`{path}`: a relative tolerance of a parameter whose nominal value is 0 "
                "means no spread; give an absolute tolerance in the parameter's unit."
            )
        scale = tol / 100.0 * np.abs(nom)
    else:
        scale = tol
    if not (math.isfinite(truncate) and truncate > 0):
        raise ValueError(f"`{path}`: `truncate` must be positive, got {truncate}.")
    relative = None
    if distribution == "lognormal":
        relative = _lognormal_relative(path, nom, scale, bool(shared))
    spread = ParameterSpread(
        path=p,
        distribution=distribution,
        shared=bool(shared),
        scale=jnp.asarray(scale, dtype=float),
        truncate=jnp.asarray(float(truncate)),
        relative=None if relative is None else jnp.asarray(relative, dtype=float),
    )
    share, per, bound = impossible_share(spread, nom)
    if share > MAX_IMPOSSIBLE_SHARE:
        raise ValueError(
            _impossible_message(path, spread, nom, tol, relative_pct, share, per, bound)
        )
    return spread


def _lognormal_relative(path, nom, scale, shared) -> np.ndarray:
    """The relative 1σ r = scale/nominal of a lognormal spread (validated)."""
    live = scale > 0
    if np.any(live & (nom <= 0)):
        raise ValueError(
            f"`{path}`: the lognormal law draws positive values around a positive nominal, "
            f"and this parameter's nominal is {_fmt_values(nom)} (≤ 0 where it has a "
            "tolerance). Use a normal law."
        )
    rel = np.where(live, scale / np.where(live, nom, 1.0), 0.0)
    if shared and np.any(live):
        r = rel[live]
        if np.ptp(r) > 1e-12 * np.max(r):
            raise ValueError(
                f"`{path}`: a shared lognormal draw is one factor for every coordinate, so "
                f"their relative spreads must be equal, got {_fmt_values(100 * rel)} %: give "
                "`relative_pct`, or absolute tolerances proportional to the nominal values."
            )
        rel = np.full_like(rel, r[0])
    return rel


def _fmt_values(x) -> str:
    x = np.atleast_1d(np.asarray(x, dtype=float))
    if x.size == 1 or np.all(x == x[0]):
        return f"{x[0]:.4g}"
    return "[" + ", ".join(f"{v:.4g}" for v in x) + "]"


_LAW_TEXT = {
    "normal": "normal law",
    "uniform": "uniform law",
    "truncated_normal": "truncated normal law",
    "lognormal": "lognormal law",
}


def _impossible_message(path, spread, nom, tol, relative_pct, share, per, bound) -> str:
    """Why a spread is refused: the share of impossible draws and parts, and the laws that
    keep every part inside the domain."""
    p = spread.path
    dom = PARAMETER_DOMAINS[p]
    unit = PARAMETER_PATHS[p]
    unit = "" if unit == "1" else f" {unit}"
    what = "half-width" if spread.distribution == "uniform" else "1σ"
    law = _LAW_TEXT[spread.distribution]
    if spread.distribution == "truncated_normal":
        law += f" (±{float(spread.truncate):g} σ)"
    amount = (
        f"{_fmt_values(tol)} % of the nominal"
        if relative_pct is not None
        else f"{_fmt_values(tol)}{unit}"
    )
    j = int(np.argmax(per))
    name = p if spread.size == 1 else f"{p}[{j}]"
    where = (
        f"{share:.4g} of the parts"
        if spread.size == 1 or spread.shared
        else f"{per[j]:.4g} of the draws of `{name}` and {share:.4g} of the parts"
    )
    msg = (
        f"`{path}`: the {law} with {what} = {amount} draws values outside the parameter's "
        f"physical domain {dom.text()}{unit}, which no built part can have: {where} "
        f"({100 * share:.4g} %), exactly from the law's CDF at (bound − nominal)/tolerance = "
        f"{bound[j]:.4g}. A law with more than {MAX_IMPOSSIBLE_SHARE:.0e} of its parts outside "
        "is refused before the run (docs/montecarlo.md, Parts that can exist)."
    )
    live = np.asarray(spread.scale) > 0
    s1 = np.where(live, np.asarray(spread.scale, dtype=float), 1.0)
    room = np.minimum((nom - dom.low) / s1, (dom.high - nom) / s1)[live]
    c = float(np.min(room)) if room.size else 0.0
    fixes = []
    if dom.low == 0.0 and dom.high == math.inf and spread.distribution != "lognormal":
        fixes.append('distribution = "lognormal" (positive parts of the same mean and 1σ)')
    if c > 0:
        fixes.append(
            f'distribution = "truncated_normal" with truncate ≤ {c:.4g} (the nearest bound '
            f"lies {c:.4g} tolerances from the nominal)"
        )
    if c <= 0:
        return msg + (
            " The nominal lies on the domain's bound, so no law of that spread keeps the parts "
            "inside: give this coordinate no tolerance."
        )
    fixes.append("a smaller tolerance")
    return msg + " Choose a law that stays inside: " + ", or ".join(fixes) + "."


class UncertaintyModel(eqx.Module):
    """The nominal platform and the declared parameter spreads (paths must be distinct)."""

    nominal: PlatformParams
    spreads: tuple[ParameterSpread, ...]

    def __check_init__(self):
        paths = [s.path for s in self.spreads]
        dup = sorted({p for p in paths if paths.count(p) > 1})
        if dup:
            raise ValueError(f"parameter path(s) declared twice: {', '.join(dup)}.")

    @property
    def num_draws(self) -> int:
        return sum(s.num_draws for s in self.spreads)

    def draw_names(self) -> list[str]:
        """Names of the standard variates, e.g. `contact_stiffness[0]`."""
        return _names(self.spreads, draws=True)

    def parameter_names(self) -> list[str]:
        """Names of the parameter coordinates reported per sample."""
        return _names(self.spreads, draws=False)

    def nominal_values(self) -> Array:
        """Nominal values of all parameter coordinates (degrees for placement)."""
        vals = [nominal_value(self.nominal, s.path) for s in self.spreads]
        return jnp.concatenate(vals) if vals else jnp.zeros(0)

    def draw(self, key, index) -> Array:
        """All standard variates u (num_draws,) of sample `index`.

        Parameter j of sample i draws from `fold_in(fold_in(key, i), stream_j)`; all the
        parameters' uniforms come from one vmapped threefry call (compiling one call per
        parameter is slow on XLA:CPU) and are mapped to each law by `transform`.
        """
        if not self.spreads:
            return jnp.zeros(0)
        ki = jax.random.fold_in(key, index)
        streams = jnp.array([s.stream for s in self.spreads], dtype=jnp.uint32)
        width = max(s.num_draws for s in self.spreads)
        dtype = self.spreads[0].scale.dtype
        lo = float(np.nextafter(-1.0, 0.0))

        def uniforms(stream):
            return jax.random.uniform(
                jax.random.fold_in(ki, stream), (width,), dtype, minval=lo, maxval=1.0
            )

        v = jax.vmap(uniforms)(streams)
        return jnp.concatenate(
            [s.transform(v[j, : s.num_draws]) for j, s in enumerate(self.spreads)]
        )

    def split(self, u) -> list[Array]:
        out, k = [], 0
        for s in self.spreads:
            out.append(u[k : k + s.num_draws])
            k += s.num_draws
        return out

    def deviations(self, u) -> list[Array]:
        return [s.deviation(ui) for s, ui in zip(self.spreads, self.split(u))]

    def values(self, u) -> Array:
        """Parameter coordinate values nominal + deviation (parameter_names order)."""
        devs = self.deviations(u)
        if not devs:
            return jnp.zeros(0)
        return self.nominal_values() + jnp.concatenate(devs)

    def variate_std(self) -> Array:
        """Std of each standard variate (num_draws,)."""
        parts = [jnp.broadcast_to(s.variate_std(), (s.num_draws,)) for s in self.spreads]
        return jnp.concatenate(parts) if parts else jnp.zeros(0)

    def apply(self, u) -> PlatformParams:
        """The perturbed `PlatformParams` for standard variates u (exactly the nominal at 0)."""
        return apply_deviations(self.nominal, self.spreads, self.deviations(u))


def _names(spreads, draws: bool) -> list[str]:
    names = []
    for s in spreads:
        m = s.num_draws if draws else s.size
        if m == 1 and (s.size == 1 or draws):
            names.append(s.path)
        else:
            names.extend(f"{s.path}[{j}]" for j in range(m))
    return names


def apply_deviations(params: PlatformParams, spreads, deviations) -> PlatformParams:
    """Add each spread's deviation to the nominal parameters.

    Placement errors [deg] move the wheels through `contact_frame` (the map behind
    `Layout.from_angles`): R̂ and v̂ become nominal + (frame(angles + δ) − frame(angles)), which
    is exact for δ = 0 and differentiable in δ.
    """
    p = params
    place = {}
    for s, d in zip(spreads, deviations):
        path = s.path
        if path in _PLACEMENT:
            place[path] = jnp.radians(d)
        elif path == "sphere_inertia_scale":
            p = eqx.tree_at(lambda q: q.sphere_inertia, p, p.sphere_inertia * (1.0 + d[0]))
        elif path in _PARAM_FIELDS:
            old = getattr(p, path)
            p = eqx.tree_at(lambda q: getattr(q, path), p, old + d.reshape(old.shape))
        elif path in _LAYOUT_FIELDS:
            old = getattr(p.layout, path)
            p = eqx.tree_at(lambda q: getattr(q.layout, path), p, old + d.reshape(old.shape))
        else:
            old = getattr(p.shape, path)
            p = eqx.tree_at(lambda q: getattr(q.shape, path), p, old + d.reshape(old.shape))
    if place:
        lay = p.layout
        az, lat, tilt = layout_angles(lay)
        zero = jnp.zeros_like(az)
        az1 = az + place.get("placement_azimuth_deg", zero)
        lat1 = lat + place.get("placement_latitude_deg", zero)
        tilt1 = tilt + place.get("placement_tilt_deg", zero)
        R0, v0 = contact_frame(az, lat, tilt)
        R1, v1 = contact_frame(az1, lat1, tilt1)
        p = eqx.tree_at(
            lambda q: (q.layout.contact_dirs, q.layout.actuation_dirs),
            p,
            (lay.contact_dirs + (R1 - R0), lay.actuation_dirs + (v1 - v0)),
        )
    return p


class Scenario(eqx.Module):
    """What each sample evaluates: the nominal (commanded) wheel speeds ω [rad/s], and the
    simulation settings (static: `simulate`, `t1`, `dt`, `substeps`; see `simulate`);
    `worst_phase` adds the worst steady-state vibration over every roller phase
    (`worst_phase_vibration`)."""

    wheel_speeds: Array
    simulate: bool = eqx.field(static=True, default=True)
    t1: float = eqx.field(static=True, default=1.0)
    dt: float = eqx.field(static=True, default=1e-3)
    substeps: int = eqx.field(static=True, default=10)
    worst_phase: bool = eqx.field(static=True, default=False)


def metric_names(scenario: Scenario) -> tuple[str, ...]:
    """Names of the per-sample metrics, in the order of `evaluate`'s output."""
    return (
        KINEMATIC_METRICS
        + (SIMULATION_METRICS if scenario.simulate else ())
        + (WORST_PHASE_METRICS if scenario.worst_phase else ())
    )


def sigma_min(layout) -> Array:
    """Smallest singular value of J, sqrt(λ_min(J Jᵀ)) (differentiable, unlike the SVD in
    `no_slip_condition`, whose gradient is stopped)."""
    J = jacobian(layout)
    lam = jnp.linalg.eigvalsh(J @ J.T)[0]
    pos = lam > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, lam, 1.0)), 0.0)


def evaluate(params: PlatformParams, scenario: Scenario):
    """Metrics of one platform.

    **Returns:** `(metrics (len(metric_names),), status int32, sim_status int32,
    kinematic_status int32)`.
    """
    lay = params.layout
    w = scenario.wheel_speeds
    Om = forward_kinematics(lay, w)
    n = params.num_wheels
    slip = slip_indicator(lay, w, Om) if n > 3 else jnp.zeros((), w.dtype)
    xi = transmission_effectiveness(lay, w, Om)
    cond = no_slip_condition(lay)
    N0 = static_normal_forces(params)
    vals = [slip, xi, sigma_min(lay), jnp.min(N0)]
    sim_status = jnp.zeros((), jnp.int32)
    if scenario.simulate:
        res = simulate(
            params,
            constant_speed_drive(w),
            scenario.t1,
            dt=scenario.dt,
            substeps=scenario.substeps,
            save_history=False,
        )
        vals += [
            res.peak_displacement_m,
            res.peak_elastic_displacement_m,
            res.required_preload_n,
            res.min_slip_margin_n,
        ]
        sim_status = res.status.astype(jnp.int32)
    if scenario.worst_phase:
        wp = worst_phase_vibration(params, w)
        vals += [wp.peak_m, wp.peak_elastic_m]
        if not scenario.simulate:  # the same instability test as `simulate`'s status 2
            unstable = _unstable(build_linear_model(params))
            sim_status = jnp.where(unstable, 2, sim_status).astype(jnp.int32)
    metrics = jnp.stack([jnp.asarray(v, dtype=w.dtype) for v in vals])
    leaves = [x for x in jax.tree_util.tree_leaves(params) if jnp.issubdtype(x.dtype, jnp.floating)]
    finite = jnp.all(jnp.isfinite(metrics))
    for x in leaves:
        finite = finite & jnp.all(jnp.isfinite(x))
    status = jnp.where(finite, STATUS_OK, STATUS_NONFINITE)
    status = jnp.where(cond.no_slip, status, STATUS_SINGULAR)
    status = jnp.where(sim_status == 2, STATUS_SIM_UNSTABLE, status)
    status = jnp.where(sim_status == 1, STATUS_SIM_NONFINITE, status)
    return metrics, status.astype(jnp.int32), sim_status, cond.status.astype(jnp.int32)


class SampleResult(eqx.Module):
    """Per-sample outputs (leading batch axis under vmap)."""

    index: Array
    variates: Array  # u (num_draws,)
    values: Array  # parameter coordinates (parameter_names)
    metrics: Array  # (metric_names,)
    status: Array
    sim_status: Array
    kinematic_status: Array


def evaluate_sample(model: UncertaintyModel, scenario: Scenario, key, index) -> SampleResult:
    """Draw sample `index` from `fold_in(key, index)` and evaluate it."""
    u = model.draw(key, index)
    metrics, status, sim_status, kin_status = evaluate(model.apply(u), scenario)
    return SampleResult(index, u, model.values(u), metrics, status, sim_status, kin_status)


def evaluate_batch(model: UncertaintyModel, scenario: Scenario, key, indices) -> SampleResult:
    """`evaluate_sample` vmapped over `indices` (one chunk)."""
    return jax.vmap(evaluate_sample, in_axes=(None, None, None, 0))(model, scenario, key, indices)


def nominal_sensitivities(model: UncertaintyModel, scenario: Scenario):
    """Metrics at the nominal and their first-order sensitivities.

    The Jacobian G = ∂metric/∂u at u = 0 is computed in forward mode (`jax.jacfwd`: one
    tangent per standard variate; equivalent to `jax.grad` of each metric, and cheaper here
    because there are fewer variates × metrics in a pass than reverse mode's checkpointing
    needs). `G · std(u)` is each variate's contribution to the metric's standard deviation:
    for a metric linear in the parameters, std(metric) = ‖G · std(u)‖₂ exactly.

    **Returns:** `(nominal_metrics (K,), status, contributions (K, num_draws))`.
    """
    u0 = jnp.zeros(model.num_draws)

    def f(u):
        m, st, _, _ = evaluate(model.apply(u), scenario)
        return m, st

    (m0, st0) = f(u0)
    G = jax.jacfwd(lambda u: f(u)[0])(u0)
    return m0, st0, G * model.variate_std()[None, :]


def status_message(code, sim_status=0) -> str:
    """Human-readable message for a Monte Carlo sample status (`Status`), naming the
    simulation when it is the layer that failed (`sim_status` ≠ 0)."""
    msg = _status_message(code)
    return f"simulation: {msg}" if int(sim_status) != 0 and int(code) != 0 else msg


def stable_when_reset(model: UncertaintyModel, u) -> Array:
    """For each spread: is the part of variates u stable once that spread alone is set back
    to its nominal (its draws 0, the others as drawn)? The simulator's stability check
    (a negative eigenvalue of the reduced model's mass-normalised stiffness), so for a part
    of status `UNSTABLE` a True names a parameter whose drawn value it needs to be unstable.
    jit/vmap-safe.

    **Returns:** (num_spreads,) bool.
    """
    offsets = np.cumsum([0] + [s.num_draws for s in model.spreads])
    flags = []
    for j in range(len(model.spreads)):
        uj = u.at[offsets[j] : offsets[j + 1]].set(0.0)
        lin = build_linear_model(model.apply(uj))
        flags.append(~_unstable(lin) if lin.num_dof else jnp.asarray(True))
    return jnp.stack(flags) if flags else jnp.zeros(0, bool)


def standard_scores(model: UncertaintyModel, values) -> tuple[np.ndarray, np.ndarray]:
    """How far each drawn coordinate lies out, on the host (NumPy).

    **Arguments:** `values`: (n, coordinates) parameter values (`parameter_names` order).

    **Returns:** `(z, outside)`, both (n, coordinates): z = (value − nominal)/(tolerance ·
    std(u)), the distance from the nominal in standard deviations of the coordinate's law
    (0 where it has no tolerance), and whether the value lies outside the path's physical
    domain (`PARAMETER_DOMAINS`).
    """
    values = np.atleast_2d(np.asarray(values, dtype=float))
    nom = np.asarray(model.nominal_values(), dtype=float)
    sd = np.concatenate(
        [np.asarray(s.scale, dtype=float) * float(s.variate_std()) for s in model.spreads]
        or [np.zeros(0)]
    )
    live = sd > 0
    z = np.where(live, (values - nom) / np.where(live, sd, 1.0), 0.0)
    inside = np.concatenate(
        [
            PARAMETER_DOMAINS[s.path].contains(values[:, k : k + s.size])
            for s, k in zip(model.spreads, np.cumsum([0] + [s.size for s in model.spreads]))
        ]
        or [np.ones((len(values), 0), bool)],
        axis=1,
    )
    return z, ~inside


def furthest_parameters(model: UncertaintyModel, values) -> tuple[np.ndarray, np.ndarray]:
    """Per sample, the drawn coordinate furthest out: one outside its physical domain if
    any (the largest |z| of those), otherwise the largest |z| (`standard_scores`).

    **Returns:** `(index, z)`, both (n,): the coordinate's index in `parameter_names` (−1
    when no coordinate has a tolerance) and its z.
    """
    z, outside = standard_scores(model, values)
    if z.shape[1] == 0:
        return np.full(len(z), -1), np.zeros(len(z))
    # an outside coordinate outranks every inside one
    any_out = np.any(outside, axis=1, keepdims=True)
    idx = np.argmax(np.where(outside | ~any_out, np.abs(z), -1.0), axis=1)
    zi = z[np.arange(len(z)), idx]
    moved = np.any(z != 0, axis=1) | np.any(outside, axis=1)
    return np.where(moved, idx, -1), np.where(moved, zi, 0.0)


def describe_parameter(model: UncertaintyModel, values, index: int) -> dict:
    """The drawn coordinate `index` of one sample (`values`, one row) in words and numbers:
    name, value, nominal, unit, z, whether it lies outside its domain, and a sentence."""
    names = model.parameter_names()
    if index < 0:
        return {"parameter": None, "message": "no parameter has a tolerance"}
    z, outside = standard_scores(model, np.asarray(values)[None, :])
    owner = [s for s in model.spreads for _ in range(s.size)][index]
    unit = PARAMETER_PATHS[owner.path]
    u = "" if unit == "1" else f" {unit}"
    v = float(np.asarray(values)[index])
    nom = float(np.asarray(model.nominal_values())[index])
    out = bool(outside[0, index])
    zi = float(z[0, index])
    dom = PARAMETER_DOMAINS[owner.path].text()
    if out:
        msg = f"{names[index]} = {v:.6g}{u} lies outside its physical domain {dom}{u}"
    else:
        msg = (
            f"the drawn parameter furthest from its nominal: {names[index]} = {v:.6g}{u} "
            f"(nominal {nom:.6g}{u}, {zi:+.3g} σ)"
        )
    return {
        "parameter": names[index],
        "value": v,
        "nominal": nom,
        "unit": unit,
        "z": zi,
        "outside_domain": out,
        "message": msg,
    }


def rank(x: np.ndarray) -> np.ndarray:
    """Ranks along axis 0 with ties averaged (for Spearman's ρ)."""
    x = np.asarray(x, dtype=float)
    order = np.argsort(x, axis=0, kind="mergesort")
    r = np.empty_like(x)
    ar = np.arange(x.shape[0], dtype=float)
    if x.ndim == 1:
        r[order] = ar
        xs = x[order]
        # average ties
        _, start, counts = np.unique(xs, return_index=True, return_counts=True)
        for s, c in zip(start, counts):
            if c > 1:
                r[order[s : s + c]] = s + 0.5 * (c - 1)
        return r
    return np.stack([rank(x[:, j]) for j in range(x.shape[1])], axis=1)


def spearman(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Spearman rank correlation between every column of x (n, p) and of y (n, k).

    **Returns:** (p, k); NaN where a column is constant (e.g. zero tolerance) or n < 3.
    """
    x = np.asarray(x, float).reshape(len(x), -1)
    y = np.asarray(y, float).reshape(len(y), -1)
    out = np.full((x.shape[1], y.shape[1]), np.nan)
    if x.shape[0] < 3:
        return out
    rx, ry = rank(x), rank(y)
    rx -= rx.mean(0)
    ry -= ry.mean(0)
    sx = np.sqrt((rx**2).sum(0))
    sy = np.sqrt((ry**2).sum(0))
    with np.errstate(invalid="ignore", divide="ignore"):
        c = (rx.T @ ry) / np.outer(sx, sy)
    ok = np.outer(sx > 0, sy > 0)
    out[ok] = c[ok]
    # rank-transform of a continuous variable with zero spread gives sx = 0: stays NaN
    return out


__all__ = [
    "ParameterSpread",
    "UncertaintyModel",
    "Scenario",
    "SampleResult",
    "make_spread",
    "evaluate",
    "evaluate_sample",
    "evaluate_batch",
    "nominal_sensitivities",
    "metric_names",
    "spearman",
]
