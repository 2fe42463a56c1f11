"""Omnidirectional wheel shape: the contact radius r_w(θ) as a positional excitation.

Thesis §3.1.1 (standard wheels, eqs. 3.1-3.11) and §4.1 (Mecanum wheels, eqs. 4.1-4.6).
The distance r_w from a wheel's centre to its contact point with the sphere varies with
the wheel angle θ because of the gaps between rollers (standard wheels) or the
elliptical roller cross-sections (Mecanum wheels). This variation is the main source of
vibration in the thesis model; it enters the dynamics as a prescribed positional input
through ṙ_w and r̈_w (eqs. 3.2-3.3).

Units: lengths in metres, angles in radians. Everything is pure JAX and safe under
`jax.jit`, `jax.vmap` and `jax.grad`; gradients are finite everywhere, including at
η = 0, at the gap edges and at η = 1.
"""

import math
from collections.abc import Sequence
from typing import Literal, NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._custom_types import Array, ArrayLike, Bool, Float, ScalarLike, WheelVec

_KINDS = ("standard", "mecanum")
_PROFILES = ("thesis", "half_sine")
_ARRAY_FIELDS = ("num_rollers", "roundness", "base_radius", "roller_radius")


def _as_float_array(x: ArrayLike) -> Array:
    """Convert to a JAX array with a floating dtype (integers go to the default float)."""
    x = jnp.asarray(x)
    dtype = x.dtype if jnp.issubdtype(x.dtype, jnp.floating) else jnp.result_type(float)
    return jnp.asarray(x, dtype=dtype)  # an explicit dtype also drops weak typing (no retrace)


def _broadcast_fields(num_wheels: int | None, **fields: ArrayLike) -> dict[str, Array]:
    """Broadcast scalar fields to (wheels,); 1-D fields must all have the same length."""
    arrays = {name: _as_float_array(value) for name, value in fields.items()}
    lengths = {}
    for name, value in arrays.items():
        if value.ndim > 1:
            raise ValueError(f"{name} must be a scalar or a 1-D sequence, got shape {value.shape}")
        if value.ndim == 1:
            lengths[name] = value.shape[0]
    if num_wheels is None:
        num_wheels = next(iter(lengths.values()), 3)
    if num_wheels < 1:
        raise ValueError(f"num_wheels must be at least 1, got {num_wheels}")
    for name, length in lengths.items():
        if length != num_wheels:
            raise ValueError(
                f"{name} has {length} entries but there are {num_wheels} wheels "
                f"(set by num_wheels or by the other sequences)"
            )
    return {name: jnp.broadcast_to(value, (num_wheels,)) for name, value in arrays.items()}


class WheelShape(eqx.Module):
    """The geometry of a set of omnidirectional wheels, one entry per wheel.

    **Fields:**

    - `kind`: `"standard"` (rollers perpendicular to the wheel axis, eq. 3.11) or
      `"mecanum"` (45° rollers, eq. 4.6). Static.
    - `profile`: the standard wheel's gap profile. `"thesis"` is the printed eqs. 3.8/3.11,
      a full sine period inside the gap (a dip, then a bump above r_b). `"half_sine"` is a
      physically motivated alternative with a single dip that never exceeds r_b (see
      `radius_profile`). Ignored for Mecanum wheels. Static.
    - `num_rollers`: rollers per wheel n_i (float, so it can be a design variable).
    - `roundness`: the roundness ratio η_i = θ_s/(θ_s + θ_b) in [0, 1] (eq. 3.10);
      1 for Mecanum wheels.
    - `base_radius`: the maximal wheel radius r_b (m).
    - `roller_radius`: the Mecanum roller radius r_r (m, eq. 4.1); 0 and unused for
      standard wheels.

    The array fields have shape (wheels,) (or a common shape with leading batch axes when
    a batch of shapes is built for `jax.vmap`). Build instances with `WheelShape.standard`
    or `WheelShape.mecanum`.

    **Raises:**

    `ValueError` naming the field for an unknown `kind` or `profile`, mismatched shapes,
    and, when the values are concrete (not traced), for NaN, η outside [0, 1],
    `num_rollers` < 1, `base_radius` <= 0, or a Mecanum `roller_radius` <= 0.
    """

    kind: str = eqx.field(static=True)
    profile: str = eqx.field(static=True)
    num_rollers: WheelVec = eqx.field(converter=_as_float_array)
    roundness: WheelVec = eqx.field(converter=_as_float_array)
    base_radius: WheelVec = eqx.field(converter=_as_float_array)
    roller_radius: WheelVec = eqx.field(converter=_as_float_array)

    def __check_init__(self):
        if self.kind not in _KINDS:
            raise ValueError(f"kind must be one of {_KINDS}, got {self.kind!r}")
        if self.profile not in _PROFILES:
            raise ValueError(f"profile must be one of {_PROFILES}, got {self.profile!r}")
        reference = self.num_rollers.shape
        if len(reference) < 1:
            raise ValueError("num_rollers must have shape (wheels,), got a scalar")
        for name in _ARRAY_FIELDS:
            shape = getattr(self, name).shape
            if shape != reference:
                raise ValueError(
                    f"{name} has shape {shape}, expected {reference} (the shape of num_rollers)"
                )
        values = [getattr(self, name) for name in _ARRAY_FIELDS]
        if any(isinstance(value, jax.core.Tracer) for value in values):
            return  # value checks need concrete values; traced shapes are the caller's job
        # Host-side checks with NumPy: no XLA compilation just to validate a constructor.
        n, eta, r_b, r_r = (np.asarray(value) for value in values)
        for name, value in zip(_ARRAY_FIELDS, (n, eta, r_b, r_r)):
            if np.any(np.isnan(value)):
                raise ValueError(f"{name} contains NaN: {value}")
        if np.any((eta < 0.0) | (eta > 1.0)):
            raise ValueError(f"roundness (eta) must lie in [0, 1], got {eta}")
        if np.any(n < 1.0):
            raise ValueError(f"num_rollers must be at least 1, got {n}")
        if np.any(r_b <= 0.0):
            raise ValueError(f"base_radius must be positive, got {r_b}")
        if self.kind == "mecanum" and np.any(r_r <= 0.0):
            raise ValueError(f"roller_radius must be positive for Mecanum wheels, got {r_r}")

    @classmethod
    def standard(
        cls,
        num_rollers: Float[ArrayLike, "..."] | Sequence[float],
        roundness: Float[ArrayLike, "..."] | Sequence[float],
        base_radius: Float[ArrayLike, "..."] | Sequence[float],
        profile: Literal["thesis", "half_sine"] = "thesis",
        *,
        num_wheels: int | None = None,
    ) -> "WheelShape":
        """Standard omnidirectional wheels (eqs. 3.4-3.11).

        **Arguments:**

        - `num_rollers`: rollers per wheel n, scalar or one per wheel.
        - `roundness`: η in [0, 1], scalar or one per wheel.
        - `base_radius`: r_b (m), scalar or one per wheel.
        - `profile`: `"thesis"` (printed eq. 3.11) or `"half_sine"` (single dip).
        - `num_wheels`: the number of wheels that scalars are broadcast to. Defaults to the
          length of any sequence argument, else 3.

        **Returns:**

        A `WheelShape` with `kind="standard"` and `roller_radius` = 0.

        **Raises:**

        `ValueError` naming the argument when sequence lengths disagree, plus those of
        `WheelShape`.
        """
        arrays = _broadcast_fields(
            num_wheels, num_rollers=num_rollers, roundness=roundness, base_radius=base_radius
        )
        return cls(
            kind="standard",
            profile=profile,
            roller_radius=jnp.zeros_like(arrays["base_radius"]),
            **arrays,
        )

    @classmethod
    def mecanum(
        cls,
        num_rollers: Float[ArrayLike, "..."] | Sequence[float],
        roller_radius: Float[ArrayLike, "..."] | Sequence[float],
        base_radius: Float[ArrayLike, "..."] | Sequence[float],
        *,
        num_wheels: int | None = None,
    ) -> "WheelShape":
        """Mecanum wheels with 45° rollers (eqs. 4.1-4.6); η = 1 (continuous contact).

        **Arguments:**

        - `num_rollers`: rollers per wheel N, scalar or one per wheel.
        - `roller_radius`: r_r (m), scalar or one per wheel.
        - `base_radius`: r_b (m), scalar or one per wheel.
        - `num_wheels`: the number of wheels that scalars are broadcast to. Defaults to the
          length of any sequence argument, else 3.

        **Returns:**

        A `WheelShape` with `kind="mecanum"` and `roundness` = 1.

        **Raises:**

        `ValueError` naming the argument when sequence lengths disagree, plus those of
        `WheelShape`.
        """
        arrays = _broadcast_fields(
            num_wheels,
            num_rollers=num_rollers,
            roller_radius=roller_radius,
            base_radius=base_radius,
        )
        return cls(
            kind="mecanum",
            profile="thesis",
            roundness=jnp.ones_like(arrays["base_radius"]),
            **arrays,
        )

    @property
    def num_wheels(self) -> int:
        """The number of wheels (the last axis of the array fields)."""
        return self.num_rollers.shape[-1]


def _safe_sqrt(x: Array) -> Array:
    """sqrt(max(x, 0)) with a finite (zero) gradient where x <= 0 (double where)."""
    positive = x > 0.0
    return jnp.where(positive, jnp.sqrt(jnp.where(positive, x, 1.0)), 0.0)


def gap_depth(
    num_rollers: Float[ArrayLike, "..."],
    roundness: Float[ArrayLike, "..."],
    base_radius: Float[ArrayLike, "..."],
    sphere_radius: Float[ArrayLike, "..."],
) -> Float[Array, "..."]:
    """Depth Δr of the roller gap of a standard wheel on a sphere (eqs. 3.4-3.6, 3.9-3.10).

    With the gap angle θ_s = η 2π/n (eqs. 3.9-3.10) and the same gap seen from the sphere
    centre, sin(θ_R/2) = (r_b/R) sin(θ_s/2) (eq. 3.4),

        Δr = R (1 − cos(θ_R/2)) + r_b (1 − cos(θ_s/2))    (eq. 3.6).

    It is evaluated in the cancellation-free form
    R s²/(1 + √(1 − s²)) + 2 r_b sin²(θ_s/4) with s = sin(θ_R/2), which stays accurate
    (and differentiable) as η → 0. Valid for r_b sin(θ_s/2) < R.

    **Arguments:**

    - `num_rollers`: rollers per wheel n.
    - `roundness`: η in [0, 1].
    - `base_radius`: r_b (m).
    - `sphere_radius`: R (m).

    All broadcast against each other.

    **Returns:**

    Δr (m), >= 0; 0 exactly at η = 0.
    """
    half_gap = roundness * jnp.pi / num_rollers  # θ_s / 2
    s = (base_radius / sphere_radius) * jnp.sin(half_gap)  # sin(θ_R / 2), eq. 3.4
    sphere_term = sphere_radius * s**2 / (1.0 + _safe_sqrt(1.0 - s**2))
    wheel_term = 2.0 * base_radius * jnp.sin(0.5 * half_gap) ** 2
    return sphere_term + wheel_term


def mecanum_depth(
    roller_radius: Float[ArrayLike, "..."], sphere_radius: Float[ArrayLike, "..."]
) -> Float[Array, "..."]:
    """Amplitude Δr of a Mecanum wheel's radius variation (eq. 4.4).

    The printed form Δr = R + r_r − √(R (R + 2 r_r)) (R the *sphere* radius) subtracts two
    nearly equal numbers when r_r ≪ R. It is evaluated as the algebraically identical
    Δr = r_r² / (R + r_r + √(R (R + 2 r_r))), whose small-r_r limit is r_r²/(2R).

    **Arguments:**

    - `roller_radius`: r_r (m).
    - `sphere_radius`: R (m).

    **Returns:**

    Δr (m), >= 0.
    """
    root = _safe_sqrt(sphere_radius * (sphere_radius + 2.0 * roller_radius))
    return roller_radius**2 / (sphere_radius + roller_radius + root)


class ProfileConstants(NamedTuple):
    """Per-wheel constants of the radius profile, computed once per simulation (not per
    time step): the roller pitch 2π/n, the gap θ_s, the wavenumber k and the depth Δr."""

    pitch: WheelVec
    gap: WheelVec
    k: WheelVec
    depth: WheelVec


def profile_constants(shape: WheelShape, sphere_radius: ScalarLike) -> ProfileConstants:
    """The θ-independent part of `excitation_derivatives` (eqs. 3.6, 3.9-3.10, 4.4)."""
    n = jnp.asarray(shape.num_rollers, dtype=float)
    if shape.kind == "mecanum":
        depth = mecanum_depth(shape.roller_radius, sphere_radius)
        zero = jnp.zeros_like(depth)
        return ProfileConstants(zero, zero, n + zero, depth)
    pitch = 2.0 * jnp.pi / n  # θ_s + θ_b, eq. 3.9
    gap = shape.roundness * pitch  # θ_s, eq. 3.10
    safe_gap = jnp.where(gap > 0.0, gap, 1.0)  # double where: no division by zero anywhere
    cycles = 2.0 if shape.profile == "thesis" else 1.0
    k = cycles * jnp.pi / safe_gap
    depth = gap_depth(n, shape.roundness, shape.base_radius, sphere_radius)
    return ProfileConstants(pitch, gap, k, depth)


def _gap_phase(consts: ProfileConstants, theta: Array) -> tuple[Array, Array]:
    """Local angle φ = θ mod pitch ∈ [0, pitch) and whether it lies in the gap (φ < θ_s;
    never when η = 0): the reduction every standard-wheel profile form shares."""
    phi = jnp.mod(theta, consts.pitch)
    phi = jnp.where(phi >= consts.pitch, phi - consts.pitch, phi)  # mod can round up
    return phi, phi < consts.gap


def profile_derivatives(
    kind: str, consts: ProfileConstants, theta: WheelVec
) -> tuple[WheelVec, WheelVec, WheelVec]:
    """(e, de/dθ, d²e/dθ²) from precomputed `profile_constants` (the hot-loop form)."""
    if kind == "mecanum":
        s = jnp.sin(consts.k * theta)
        c = jnp.cos(consts.k * theta)
        d = consts.depth
        return -d * s, -d * consts.k * c, d * consts.k**2 * s
    phi, inside = _gap_phase(consts, theta)
    s = jnp.sin(consts.k * phi)
    c = jnp.cos(consts.k * phi)
    d = consts.depth
    e = jnp.where(inside, -d * s, 0.0)
    de = jnp.where(inside, -d * consts.k * c, 0.0)
    d2e = jnp.where(inside, d * consts.k**2 * s, 0.0)
    return e, de, d2e


def profile_value_rate(
    kind: str, consts: ProfileConstants, theta: Array, theta_dot: Array
) -> Array:
    """[e, ė] stacked on the last axis (…, 2·wheels), with ė = θ̇ de/dθ (eq. 3.2), from one
    sine evaluation: cos x = sin(x + π/2). The simulator's hot loop; same values as
    `profile_derivatives` to rounding."""
    if kind == "mecanum":
        x = consts.k * theta
        inside = jnp.ones(theta.shape, dtype=bool)
    else:
        phi, inside = _gap_phase(consts, theta)
        x = consts.k * phi
    d = jnp.broadcast_to(consts.depth, theta.shape)
    arg = jnp.concatenate([x, x + 0.5 * jnp.pi], -1)
    amp = jnp.concatenate([-d, -d * consts.k * theta_dot], -1)
    return jnp.where(jnp.concatenate([inside, inside], -1), amp * jnp.sin(arg), 0.0)


#: Taylor coefficients of sin y / y in powers of y², to y²⁶ (|error| < 3e-17 on [−π, π])
_SIN_TAYLOR = tuple((-1.0) ** j / math.factorial(2 * j + 1) for j in range(14))


def _sin_pi(y: Array) -> Array:
    """sin y for y ∈ [−π, π] (callers clip) by a degree-27 Taylor polynomial, Horner form:
    |error| ≲ 1e-15 (rounding of the alternating terms; truncation < 3e-17). Pure
    multiply-adds, so XLA vectorises it across batch members where the f64 `sin` of
    XLA:CPU runs element by element (~9 ns per element in the batched simulator loop)."""
    y2 = y * y
    acc = jnp.full_like(y, _SIN_TAYLOR[-1])
    for c in reversed(_SIN_TAYLOR[:-1]):
        acc = acc * y2 + c
    return y * acc


def profile_value_rate_members_last(
    kind: str, consts: ProfileConstants, theta: Array, theta_dot: Array
) -> Array:
    """`profile_value_rate` for a batch stored members-last: `consts` leaves (wheels, B) and
    `theta`, `theta_dot` (…, wheels, B) (B may be 1 for members that share them);
    returns [e; ė] stacked on axis −2, shape (…, 2·wheels, B). The batched simulator's
    kernel (`_simulate._profile`): elementwise in the members, so they fill the SIMD
    lanes. Standard wheels use `_sin_pi` on the reduced angle (inside the gap
    x = k φ ∈ [0, 2π) for the printed profile, [0, π) for the half-sine, so sin x =
    sin(π − x) and cos x = sin(π/2 − x) with both arguments wrapped into [−π, π]); equal to
    `profile_value_rate` within ~1e-15 relative to the depth (tested)."""
    if kind == "mecanum":
        x = consts.k * theta
        d = -consts.depth
        s, c = jnp.sin(x), jnp.cos(x)
    else:
        phi, inside = _gap_phase(consts, theta)
        x = consts.k * phi
        d = jnp.where(inside, -consts.depth, 0.0)
        # outside the gap x may be large (masked by d = 0): clip so the polynomial stays finite
        y1 = jnp.clip(jnp.pi - x, -jnp.pi, jnp.pi)
        y2 = 0.5 * jnp.pi - x
        y2 = jnp.clip(jnp.where(y2 < -jnp.pi, y2 + 2.0 * jnp.pi, y2), -jnp.pi, jnp.pi)
        s, c = _sin_pi(y1), _sin_pi(y2)
    return jnp.concatenate([d * s, (d * consts.k * theta_dot) * c], -2)


def excitation_derivatives(
    shape: WheelShape, theta: WheelVec, sphere_radius: ScalarLike
) -> tuple[WheelVec, WheelVec, WheelVec]:
    """(e, de/dθ, d²e/dθ²) with e = r_w − r_b, analytic on each smooth piece (eqs. 3.8,
    3.11, 4.6); see `radius_profile`."""
    theta = jnp.asarray(theta)
    return profile_derivatives(shape.kind, profile_constants(shape, sphere_radius), theta)


def radius_profile(
    shape: WheelShape, theta: WheelVec, sphere_radius: ScalarLike
) -> tuple[WheelVec, WheelVec, WheelVec]:
    """Contact radius r_w(θ) and its first two derivatives for every wheel (eqs. 3.8, 3.11, 4.6).

    Standard wheels, with the local angle φ = θ mod (2π/n) and θ_s = η 2π/n:

    - `profile="thesis"` (printed eqs. 3.8/3.11): r_w = r_b − Δr sin(2π φ/θ_s) for
      φ < θ_s, else r_b. A full sine period, a dip and then a bump to r_b + Δr.
    - `profile="half_sine"`: r_w = r_b − Δr sin(π φ/θ_s) for φ < θ_s, else r_b. A single
      dip of depth Δr that never exceeds r_b: the sphere sinks into the gap (a physically
      motivated alternative, see NOTES item 4).

    with Δr from `gap_depth`. At η = 0, r_w = r_b exactly. Mecanum wheels follow eq. 4.6,
    r_w = r_b − Δr sin(n θ), with Δr from `mecanum_depth` (smooth everywhere).

    The standard profiles have slope discontinuities at the gap edges (see `kink_angles`);
    the derivatives are analytic on each smooth piece and take the one-sided value from
    the right at a kink.

    **Arguments:**

    - `shape`: the wheels.
    - `theta`: wheel angles θ_i (rad), shape (wheels,), any real value.
    - `sphere_radius`: R (m).

    **Returns:**

    `(r_w, dr_dtheta, d2r_dtheta2)`, each of shape (wheels,), in m, m/rad and m/rad².
    """
    e, de, d2e = excitation_derivatives(shape, theta, sphere_radius)
    return shape.base_radius + e, de, d2e


def excitation(shape: WheelShape, theta: WheelVec, sphere_radius: ScalarLike) -> WheelVec:
    """Positional excitation e = r_w − r_b of every wheel (eqs. 3.11, 4.6); negative in a dip.

    Computed directly (not as a difference of radii), so it carries no cancellation error.

    **Arguments:**

    - `shape`: the wheels.
    - `theta`: wheel angles θ_i (rad), shape (wheels,).
    - `sphere_radius`: R (m).

    **Returns:**

    e (m), shape (wheels,).
    """
    return excitation_derivatives(shape, theta, sphere_radius)[0]


def radius_rates(
    dr_dtheta: WheelVec, d2r_dtheta2: WheelVec, theta_dot: WheelVec, theta_ddot: WheelVec
) -> tuple[WheelVec, WheelVec]:
    """Time derivatives of the contact radius by the chain rule (eqs. 3.2-3.3).

    ṙ_w = θ̇ r_w′ (eq. 3.2) and r̈_w = θ̇² r_w″ + θ̈ r_w′ (eq. 3.3). This is the smooth
    part only: the standard profiles' slope jumps at the gap edges make the true r̈_w
    contain impulses (θ̇² times the slope jump, at each kink crossing) that eq. 3.3, and
    therefore this function, ignores. Adaptive solvers should treat the kinks as
    discontinuities.

    **Arguments:**

    - `dr_dtheta`, `d2r_dtheta2`: r_w′ (m/rad) and r_w″ (m/rad²) from `radius_profile`.
    - `theta_dot`, `theta_ddot`: wheel speeds θ̇ (rad/s) and accelerations θ̈ (rad/s²).

    **Returns:**

    `(r_dot, r_ddot)` in m/s and m/s², each of shape (wheels,).
    """
    r_dot = theta_dot * dr_dtheta
    r_ddot = theta_dot**2 * d2r_dtheta2 + theta_ddot * dr_dtheta
    return r_dot, r_ddot


class KinkAngles(NamedTuple):
    """Local angles (within one roller pitch) of the profile's slope discontinuities.

    **Fields:**

    - `angles`: shape (wheels, 2), rad; column 0 is the gap start (0), column 1 the gap end
      θ_s. Always finite.
    - `mask`: shape (wheels, 2), bool; True where that angle is a real kink.
    """

    angles: Float[Array, "wheels 2"]
    mask: Bool[Array, "wheels 2"]


def kink_angles(shape: WheelShape) -> KinkAngles:
    """Where the wheel profile's slope jumps, as local angles in [0, 2π/n).

    Standard wheels with 0 < η < 1 have kinks at φ = 0 and φ = θ_s. At η = 1 the gap end
    coincides with the next gap start: the thesis profile is then a plain sine (no kink),
    the half-sine profile keeps one kink at 0. η = 0 and Mecanum wheels have none.

    **Arguments:**

    - `shape`: the wheels.

    **Returns:**

    A `KinkAngles` of fixed shape (wheels, 2) arrays, NaN-free.
    """
    gap = shape.roundness * 2.0 * jnp.pi / shape.num_rollers
    angles = jnp.stack([jnp.zeros_like(gap), gap], axis=-1)
    if shape.kind == "mecanum":
        return KinkAngles(angles, jnp.zeros(angles.shape, dtype=bool))
    has_gap = shape.roundness > 0.0
    partial = shape.roundness < 1.0
    start = has_gap & partial if shape.profile == "thesis" else has_gap
    end = has_gap & partial
    return KinkAngles(angles, jnp.stack([start, end], axis=-1))


class PeakExcitation(NamedTuple):
    """Peak magnitudes of the positional excitation at unit wheel speed (θ̇ = 1 rad/s).

    **Fields:**

    - `position`: max |e| (m).
    - `velocity`: max |de/dθ| (m/rad, i.e. m/s at 1 rad/s).
    - `acceleration`: max |d²e/dθ²| (m/rad², i.e. m/s² at 1 rad/s), smooth part only (the
      kink impulses of `radius_rates` are excluded).

    Each of shape (wheels,).
    """

    position: WheelVec
    velocity: WheelVec
    acceleration: WheelVec


def peak_excitation(shape: WheelShape, sphere_radius: ScalarLike) -> PeakExcitation:
    """Closed-form peak excitation magnitudes per wheel (thesis Figs. 4.4-4.6, 4.16-4.18).

    With amplitude Δr and wavenumber k of the sine in eqs. 3.11 / 4.6, the peaks are Δr,
    k Δr and k² Δr: k = 2π/θ_s = n/η (thesis profile), π/θ_s (half sine) or n (Mecanum).
    All three are 0 at η = 0 (with finite gradients there).

    **Arguments:**

    - `shape`: the wheels.
    - `sphere_radius`: R (m).

    **Returns:**

    A `PeakExcitation` of (wheels,) arrays.
    """
    n = shape.num_rollers
    if shape.kind == "mecanum":
        depth = mecanum_depth(shape.roller_radius, sphere_radius)
        return PeakExcitation(depth, depth * n, depth * n**2)
    gap = shape.roundness * 2.0 * jnp.pi / n
    has_gap = gap > 0.0
    cycles = 2.0 if shape.profile == "thesis" else 1.0
    k = cycles * jnp.pi / jnp.where(has_gap, gap, 1.0)
    depth = gap_depth(n, shape.roundness, shape.base_radius, sphere_radius)
    return PeakExcitation(
        depth,
        jnp.where(has_gap, depth * k, 0.0),
        jnp.where(has_gap, depth * k**2, 0.0),
    )
