"""Omnidirectional wheel shape: the contact radius r_w(θ) as a positional excitation.

Thesis §3.1.1 (standard wheels, eqs. 3.1-3.11) and §4.1 (Mecanum wheels, eqs. 4.1-4.6).
The distance r_w from a wheel's centre to its contact point with the sphere varies with
the wheel angle θ because of the gaps between rollers (standard wheels) or the
elliptical roller cross-sections (Mecanum wheels). This variation is the main source of
vibration in the thesis model; it enters the dynamics as a prescribed positional input
through ṙ_w and r̈_w (eqs. 3.2-3.3).

Standard wheels default to the roller-level rigid contact envelope (`profile="geometric"`):
barrel rollers whose outer surface lies on the rim circle r_b, with sharp or filleted ends.
In a gap the sphere rests on the nearer roller edge, so it sinks by at most the thesis' Δr
(eq. 3.6) at the gap centre, where the envelope has a cusp, and never rises above r_b. The
printed eq. 3.11 (a dip followed by a bump above r_b) stays selectable as `profile="thesis"`
for the reproduction of the thesis' figures, and a single-dip sine as `"half_sine"`.

Mecanum wheels default to eq. 4.6; `WheelShape.mecanum(..., profile="geometric")` selects
the 3-D contact envelope of ideal 45° rollers (`_mecanum.py`: rollers whose surface touches
the wheel's cylindrical envelope, the sphere resting on whichever reaches farthest).

Dual- and triple-race wheels (`WheelShape.multi_race`, form `"races"`, docs/model.md F23):
the upper envelope of the races' geometric envelopes, each race's derived from F19's with
its offset along the axle (`_races.py`), the race in contact chosen by the kinematics' rule
(eqs. 2.55-2.58, `active_race`). A multi-race wheel described by `WheelShape.standard`
keeps the single-contact envelope of F19.

Units: lengths in metres, angles in radians. Everything is pure JAX and safe under
`jax.jit`, `jax.vmap` and `jax.grad`; gradients are finite everywhere, including at
η = 0, at the gap edges and at η = 1.
"""

import math
from collections.abc import Sequence
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._custom_types import Array, ArrayLike, Bool, Float, ScalarLike, WheelVec
from ._mecanum import MecanumRollers, envelope_excitation
from ._profiles import (
    FORMS,
    KINDS,
    MecanumProfile,
    StandardProfile,
    fillet_profile_names,
    get_profile,
    or_quoted,
    variant,
)
from ._races import middle_setdown, race_phase, race_reach

_RACES = (1, 2, 3)
_ARRAY_FIELDS = ("num_rollers", "roundness", "base_radius", "roller_radius", "fillet_radius")


def _half_periods(shape) -> int:
    """The sine's half periods inside the gap of a `"sine"`-form profile (the registry's
    `Variant.sine_half_periods`: 2 for the printed eq. 3.11, 1 for the single dip)."""
    h = variant(shape.profile, shape.kind).sine_half_periods
    if h is None:
        raise ValueError(f"profile {shape.profile!r} is not a sine profile")
    return h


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
    - `profile`: the standard wheel's gap profile. `"geometric"` (default) is the rigid
      contact envelope of the sphere on barrel rollers whose outer surface lies on the rim
      circle (see `radius_profile`): the sphere rests on the nearer roller edge in a gap.
      `"thesis"` is the printed eqs. 3.8/3.11, a full sine period inside the gap (a dip, then
      a bump above r_b, which rollers cannot produce). `"half_sine"` is a single sine dip
      that never exceeds r_b. Mecanum wheels: `"thesis"` (eq. 4.6, the default) or
      `"geometric"` (the 3-D contact envelope of ideal 45° rollers, see `radius_profile`).
      Static. The names, the wheel kinds they apply to and their evaluator forms are the
      profile registry's (`_profiles.PROFILES`).
    - `num_rollers`: rollers per wheel n_i (float, so it can be a design variable).
    - `roundness`: the roundness ratio η_i = θ_s/(θ_s + θ_b) in [0, 1] (eq. 3.10);
      1 for Mecanum wheels.
    - `base_radius`: the maximal wheel radius r_b (m).
    - `roller_radius`: the Mecanum roller radius r_r (m, eq. 4.1); 0 and unused for
      standard wheels.
    - `fillet_radius`: ρ (m), the radius of the rounded roller ends of the geometric
      profile (0 = sharp ends); tangent to the rim arc and to the flat end face. Unused by
      the other profiles; for a geometric Mecanum wheel the end fillet of its rollers.
    - `races`: 1 (single race, the default), 2 (dual race) or 3 (triple race, §2.2.3).
      Static. With 2 or 3 races (`WheelShape.multi_race`) `num_rollers` counts the rollers
      N of one race, `roundness` is one race's gap share, `roller_radius` the race rollers'
      radius r_r at their middle and `race_offset` the distance d between the (outer)
      races (eq. 2.59); docs/model.md F23.
    - `race_offset`: d (m), shape (wheels,); `None` for single-race wheels.

    The array fields have shape (wheels,) (or a common shape with leading batch axes when
    a batch of shapes is built for `jax.vmap`). Build instances with `WheelShape.standard`
    or `WheelShape.mecanum`.

    **Raises:**

    `ValueError` naming the field for an unknown `kind` or `profile` (or a profile that
    does not apply to the kind; the message lists the names of the profile registry,
    `_profiles.PROFILES`, for that kind), mismatched shapes,
    and, when the values are concrete (not traced), for NaN, η outside [0, 1],
    `num_rollers` < 1, `base_radius` <= 0, a Mecanum `roller_radius` <= 0, a negative
    `fillet_radius`, or a fillet that does not fit on the roller (ρ ≥ the roller's half
    chord r_b sin(θ_b/2), θ_b = (1 − η) 2π/n). Multi-race wheels: `races` not 1, 2 or 3,
    a kind or profile other than standard / geometric, a missing or negative
    `race_offset`, a `roller_radius` not in (0, r_b) or too small for a barrel roller with
    an end face (r_b cos(θ_b/2) − (r_b − r_r) ≤ 0), or a fillet not below that end radius.
    """

    kind: str = eqx.field(static=True)
    profile: str = eqx.field(static=True)
    num_rollers: WheelVec = eqx.field(converter=_as_float_array)
    roundness: WheelVec = eqx.field(converter=_as_float_array)
    base_radius: WheelVec = eqx.field(converter=_as_float_array)
    roller_radius: WheelVec = eqx.field(converter=_as_float_array)
    fillet_radius: WheelVec = eqx.field(converter=_as_float_array)
    races: int = eqx.field(static=True, default=1)
    race_offset: WheelVec | None = eqx.field(
        default=None, converter=lambda x: None if x is None else _as_float_array(x)
    )

    def __check_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {KINDS}, got {self.kind!r}")
        get_profile(self.profile, self.kind)  # the registry's names for this kind, or raises
        self._check_races()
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
        n, eta, r_b, r_r, rho = (np.asarray(value) for value in values)
        for name, value in zip(_ARRAY_FIELDS, (n, eta, r_b, r_r, rho)):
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
        if self.kind == "mecanum" and self.profile == "geometric" and np.all(r_r < r_b):
            _mecanum_rollers(self.num_rollers, r_b, r_r, rho)  # fillet checks, naming the field
        elif self.kind == "mecanum" and self.profile == "geometric":
            raise ValueError(f"roller_radius {r_r} must be below base_radius {r_b}")
        if np.any(rho < 0.0):
            raise ValueError(f"fillet_radius must be >= 0, got {rho}")
        half_chord = r_b * np.sin(0.5 * (1.0 - eta) * 2.0 * np.pi / n)
        if self.kind == "standard" and np.any((rho > 0.0) & (rho >= half_chord)):
            raise ValueError(
                f"fillet_radius {rho} does not fit on the rollers: it must be smaller than "
                f"the roller half chord r_b sin(θ_b/2) = {half_chord}"
            )

    def _check_races(self):
        if self.races not in _RACES:
            raise ValueError(f"races must be one of {_RACES}, got {self.races!r}")
        if self.races == 1:
            if self.race_offset is not None:
                raise ValueError(
                    "race_offset applies to multi-race wheels (races = 2 or 3), got races = 1"
                )
            return
        if self.kind != "standard" or self.profile != "geometric":
            raise ValueError(
                f"races = {self.races} needs kind 'standard' and profile 'geometric' (the "
                f"races' roller envelopes), got kind {self.kind!r}, profile {self.profile!r}"
            )
        if self.race_offset is None or self.race_offset.shape != self.num_rollers.shape:
            got = None if self.race_offset is None else self.race_offset.shape
            raise ValueError(
                f"race_offset must have shape {self.num_rollers.shape} for races = "
                f"{self.races}, got {got}"
            )
        values = (self.num_rollers, self.roundness, self.base_radius, self.roller_radius)
        values += (self.fillet_radius, self.race_offset)
        if any(isinstance(v, jax.core.Tracer) for v in values):
            return
        n, eta, r_b, r_r, rho, d = (np.asarray(v) for v in values)
        if np.any(np.isnan(d)) or np.any(d < 0.0):
            raise ValueError(f"race_offset must be >= 0, got {d}")
        if np.any((r_r <= 0.0) | (r_r >= r_b)):
            raise ValueError(
                f"roller_radius (the race rollers' r_r) must lie in (0, base_radius), got {r_r}"
            )
        end = r_b * np.cos(0.5 * (1.0 - eta) * 2.0 * np.pi / n) - (r_b - r_r)
        if np.any(end <= 0.0):
            raise ValueError(
                f"roller_radius {r_r} is too small for barrel rollers covering (1 − η) of a "
                f"race pitch: the end radius r_b cos(θ_b/2) − (r_b − r_r) = {end} must be > 0"
            )
        if np.any((rho > 0.0) & (rho >= end)):
            raise ValueError(
                f"fillet_radius {rho} must be smaller than the roller end radius {end}"
            )

    @property
    def form(self) -> str:
        """The profile family the hot loop evaluates (static): `"geometric"` (roller
        envelope), `"sine"` (the printed eq. 3.11 and the half sine, both a sine of the gap
        angle), `"mecanum"` (eq. 4.6), `"mecanum_geometric"` (the ideal rollers' 3-D
        envelope) or `"races"` (the upper envelope of a dual- or triple-race wheel's races,
        docs/model.md F23)."""
        if self.races > 1:
            return "races"
        return variant(self.profile, self.kind).form  # `_profiles.PROFILES`

    @classmethod
    def standard(
        cls,
        num_rollers: Float[ArrayLike, "..."] | Sequence[float],
        roundness: Float[ArrayLike, "..."] | Sequence[float],
        base_radius: Float[ArrayLike, "..."] | Sequence[float],
        profile: StandardProfile = "geometric",
        *,
        fillet_radius: Float[ArrayLike, "..."] | Sequence[float] = 0.0,
        num_wheels: int | None = None,
    ) -> "WheelShape":
        """Standard omnidirectional wheels (eqs. 3.4-3.11).

        **Arguments:**

        - `num_rollers`: rollers per wheel n, scalar or one per wheel.
        - `roundness`: η in [0, 1], scalar or one per wheel.
        - `base_radius`: r_b (m), scalar or one per wheel.
        - `profile`: `"geometric"` (roller-level contact envelope, the default), `"thesis"`
          (printed eq. 3.11) or `"half_sine"` (single sine dip).
        - `fillet_radius`: ρ (m) of the rounded roller ends (geometric profile; 0 = sharp).
        - `num_wheels`: the number of wheels that scalars are broadcast to. Defaults to the
          length of any sequence argument, else 3.

        **Returns:**

        A `WheelShape` with `kind="standard"` and `roller_radius` = 0.

        **Raises:**

        `ValueError` naming the argument when sequence lengths disagree, plus those of
        `WheelShape`.
        """
        arrays = _broadcast_fields(
            num_wheels,
            num_rollers=num_rollers,
            roundness=roundness,
            base_radius=base_radius,
            fillet_radius=fillet_radius,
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
        profile: MecanumProfile = "thesis",
        *,
        fillet_radius: Float[ArrayLike, "..."] | Sequence[float] = 0.0,
        num_wheels: int | None = None,
    ) -> "WheelShape":
        """Mecanum wheels with 45° rollers (eqs. 4.1-4.6); η = 1 (continuous contact).

        **Arguments:**

        - `num_rollers`: rollers per wheel N, scalar or one per wheel.
        - `roller_radius`: r_r (m), scalar or one per wheel.
        - `base_radius`: r_b (m), scalar or one per wheel.
        - `profile`: `"thesis"` (eq. 4.6, the default) or `"geometric"`: ideal rollers of
          radius r_r at their middle, shaped to touch the wheel's cylindrical envelope of
          radius r_b, each spanning one pitch, and the sphere's exact 3-D contact envelope on
          them (`radius_profile`).
        - `fillet_radius`: ρ_f (m), the rollers' end fillets (geometric profile only; 0 =
          sharp ends).
        - `num_wheels`: the number of wheels that scalars are broadcast to. Defaults to the
          length of any sequence argument, else 3.

        **Returns:**

        A `WheelShape` with `kind="mecanum"` and `roundness` = 1.

        **Raises:**

        `ValueError` naming the argument when sequence lengths disagree, plus those of
        `WheelShape`.
        """
        filleted = variant(profile, "mecanum").fillet  # raises for a non-Mecanum profile
        arrays = _broadcast_fields(
            num_wheels,
            num_rollers=num_rollers,
            roller_radius=roller_radius,
            base_radius=base_radius,
            fillet_radius=fillet_radius,
        )
        if not filleted and not isinstance(arrays["fillet_radius"], jax.core.Tracer):
            if np.any(np.asarray(arrays["fillet_radius"]) != 0.0):
                names = or_quoted(fillet_profile_names("mecanum"))
                raise ValueError(f"fillet_radius applies to profile {names} Mecanum wheels only")
        return cls(
            kind="mecanum",
            profile=profile,
            roundness=jnp.ones_like(arrays["base_radius"]),
            **arrays,
        )

    @classmethod
    def multi_race(
        cls,
        races: int,
        rollers_per_race: Float[ArrayLike, "..."] | Sequence[float],
        roundness: Float[ArrayLike, "..."] | Sequence[float],
        base_radius: Float[ArrayLike, "..."] | Sequence[float],
        roller_radius: Float[ArrayLike, "..."] | Sequence[float],
        race_offset: Float[ArrayLike, "..."] | Sequence[float],
        *,
        fillet_radius: Float[ArrayLike, "..."] | Sequence[float] = 0.0,
        num_wheels: int | None = None,
    ) -> "WheelShape":
        """Dual- or triple-race standard wheels (§2.2.2-2.2.3), excitation by the races'
        upper envelope (form `"races"`, docs/model.md F23).

        Each race is a ring of N barrel rollers like the geometric standard wheel's (F19),
        radius r_r at the middle, the rim arc of radius r_b, covering (1 − η) of the race
        pitch 2π/N. Dual race: two races at ±d/2 along the axle, race 2 turned by half a
        pitch; triple race: a centre race in the mid-plane and two outer races at ±d/2 that
        touch together, turned by half a pitch from it, their reach raised so that they take
        over at the switching angle (F23). The race in contact follows eqs. 2.56-2.58
        (`active_race`), as in the kinematics: race 1 (dual) or the centre race (triple) on
        [0, π/N) modulo 2π/N. The excitation e = r_w − r_b is measured from the sphere's
        rest position on the middle of a roller of race 1 (dual) or of the centre race
        (triple); the constant set-down (R + r_r)(1 − cos Δθ) of an offset race (eq. 2.59)
        belongs to the nominal geometry, as the tilted contacts R̂ᵢⱼ of the kinematics do.

        **Arguments:**

        - `races`: 2 or 3.
        - `rollers_per_race`: N (the wheel has 2N rollers on a dual-race wheel, eq. 2.56).
        - `roundness`: η of one race (its gap share of the race pitch), in [0, 1].
        - `base_radius`: r_b (m), the wheel radius (`Layout.wheel_radii`).
        - `roller_radius`: the race rollers' r_r (m, eq. 2.59, `Layout.roller_radii`).
        - `race_offset`: d (m), the distance between the (outer) races (eq. 2.59).
        - `fillet_radius`: ρ (m) of the rollers' rounded ends (0 = sharp).
        - `num_wheels`: the number of wheels that scalars are broadcast to.

        **Returns:**

        A `WheelShape` with `kind="standard"`, `profile="geometric"` and `races` set.

        **Raises:**

        `ValueError` naming the argument (see `WheelShape`).
        """
        arrays = _broadcast_fields(
            num_wheels,
            num_rollers=rollers_per_race,
            roundness=roundness,
            base_radius=base_radius,
            roller_radius=roller_radius,
            fillet_radius=fillet_radius,
            race_offset=race_offset,
        )
        return cls(kind="standard", profile="geometric", races=races, **arrays)

    @classmethod
    def from_races(
        cls,
        layout,
        roundness: Float[ArrayLike, "..."] | Sequence[float] = 0.4,
        *,
        fillet_radius: Float[ArrayLike, "..."] | Sequence[float] = 0.0,
    ) -> "WheelShape":
        """`multi_race` with the geometry of a `Layout` whose wheels are all dual or all
        triple race: N = `rollers_per_race`, r_b = `wheel_radii`, r_r = `roller_radii`,
        d = `race_offsets`. `roundness` defaults to 0.4, the MJCF export's `dual_race_gap`.

        **Raises:** `ValueError` naming `race_types` for single-race or mixed layouts.
        """
        kinds = set(layout.race_types)
        if len(kinds) != 1 or kinds == {"single"}:
            raise ValueError(
                "race_types must be all 'dual' or all 'triple' for WheelShape.from_races, "
                f"got {layout.race_types}"
            )
        return cls.multi_race(
            2 if kinds == {"dual"} else 3,
            layout.rollers_per_race,
            roundness,
            layout.wheel_radii,
            layout.roller_radii,
            layout.race_offsets,
            fillet_radius=fillet_radius,
            num_wheels=layout.num_wheels,
        )

    @property
    def num_wheels(self) -> int:
        """The number of wheels (the last axis of the array fields)."""
        return self.num_rollers.shape[-1]


def _mecanum_rollers(num_rollers, base_radius, roller_radius, fillet_radius):
    """The rollers of `profile="geometric"` Mecanum wheels: α = π/4, each roller spanning
    one pitch (coverage 1), a cylindrical envelope of radius r_b (κ = 0: the envelope of a
    Mecanum wheel made for floors), radius r_r at the middle."""
    return MecanumRollers.ideal(
        num_rollers, base_radius, roller_radius, 0.25 * jnp.pi, fillet_radius=fillet_radius
    )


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
    time step). Every leaf has shape (wheels,) (or (wheels, members) members-last).

    - `pitch`: the roller pitch 2π/n (eq. 3.9); 0 for Mecanum wheels.
    - `gap`: the angular width of the excitation: θ_s (eq. 3.10) for the sine profiles,
      θ_s + 2δ for the geometric one (the fillets widen the off-rim interval by δ each side).
    - `k`: the sine's wavenumber (2π/θ_s printed, π/θ_s half sine, n Mecanum); 0 for the
      geometric profile.
    - `depth`: the deepest point, |e| at the gap centre (m).
    - `offset`: δ, the angle between a roller's sharp-corner position and its fillet centre,
      seen from the wheel centre (geometric profile; 0 otherwise).
    - `inner`, `outer`: a = r_b − ρ and b = R + ρ, the distances of the envelope's pivot (the
      fillet centre, or the corner when ρ = 0) from the wheel centre and from the sphere
      centre (geometric profile; 0 otherwise). Geometric Mecanum wheels: the roller radius
      r_r at the middle and the sphere radius R.
    - `base`, `fillet`: r_b and the fillet radius (geometric Mecanum wheels; 0 otherwise).
    - `axial1`, `axial2`: the axial offsets z of race 1 (dual) or the centre race (triple)
      and of race 2 or the outer races from the sphere centre's plane: d/2, d/2 (dual) or
      0, d/2 (triple) (races form; 0 otherwise). For the races form `k` is N, `pitch` the
      race pitch 2π/N and `gap`, `offset`, `inner`, `outer` those of one race's geometric
      envelope.
    - `axis`: a₀ = r_b − r_r, the race roller axes' distance from the wheel axis (races).
    - `lift2`: the raise of the outer races' reach of a triple-race wheel (0 otherwise).
    - `ref`: the reach at the reference roller middle minus R + r_b (races; 0 otherwise).
    """

    pitch: WheelVec
    gap: WheelVec
    k: WheelVec
    depth: WheelVec
    offset: WheelVec
    inner: WheelVec
    outer: WheelVec
    base: WheelVec
    fillet: WheelVec
    axial1: WheelVec
    axial2: WheelVec
    axis: WheelVec
    lift2: WheelVec
    ref: WheelVec


def _mecanum_geometric(consts: ProfileConstants, theta: Array) -> Array:
    """e(θ) of a geometric Mecanum wheel from its constants (elementwise)."""
    rollers = _mecanum_rollers(consts.k, consts.base, consts.inner, consts.fillet)
    return envelope_excitation(rollers, theta, consts.outer)


def _mecanum_geometric_derivatives(consts: ProfileConstants, theta: Array, order: int = 2):
    """(e, de/dθ[, d²e/dθ²]) of the geometric Mecanum envelope by forward differentiation
    of the elementwise envelope (smooth between the hand-over cusps)."""

    def e(t):
        return _mecanum_geometric(consts, t)

    def e_de(t):
        return jax.jvp(e, (t,), (jnp.ones_like(t),))

    if order == 1:
        return e_de(theta)
    (value, slope), (_, curvature) = jax.jvp(e_de, (theta,), (jnp.ones_like(theta),))
    return value, slope, curvature


def _check_form(form: str) -> None:
    if form not in FORMS:
        raise ValueError(
            f"profile form must be one of {FORMS} (use `WheelShape.form`), got {form!r}"
        )


def _geometric_value(inner: Array, outer: Array, psi: Array) -> Array:
    """e(ψ) = a cos ψ + √(b² − a² sin²ψ) − (a + b) ≤ 0: the drop of the sphere centre when it
    pivots on a roller edge at angle ψ from the contact line (triangle wheel centre, edge,
    sphere centre with sides a, b). Cancellation-free: −2a sin²(ψ/2) − a² sin²ψ/(q + b)."""
    s = jnp.sin(psi)
    q = jnp.sqrt(outer**2 - (inner * s) ** 2)
    return -2.0 * inner * jnp.sin(0.5 * psi) ** 2 - (inner * s) ** 2 / (q + outer)


def profile_constants(shape: WheelShape, sphere_radius: ScalarLike) -> ProfileConstants:
    """The θ-independent part of `excitation_derivatives` (eqs. 3.6, 3.9-3.10, 4.4).

    For the geometric profile (see `radius_profile`), with θ_b = (1 − η) 2π/n the roller's
    angular coverage, the half chord x_e = r_b sin(θ_b/2) and the fillet radius ρ: the fillet
    centre lies at a = r_b − ρ from the wheel centre, at angle φ_c = asin((x_e − ρ)/a) from
    the roller's middle, so δ = θ_b/2 − φ_c (0 for sharp ends).
    """
    n = jnp.asarray(shape.num_rollers, dtype=float)
    R = jnp.asarray(sphere_radius, dtype=float)
    if shape.kind == "mecanum" and shape.profile == "geometric":
        zero = jnp.zeros_like(shape.base_radius)
        consts = ProfileConstants(
            2.0 * jnp.pi / n,
            zero,
            n,
            zero,
            zero,
            shape.roller_radius,
            R + zero,
            shape.base_radius,
            shape.fillet_radius,
            *(zero,) * 5,
        )
        depth = -_mecanum_geometric(consts, 0.5 * jnp.pi / n)  # at the hand-over cusp
        return consts._replace(depth=depth)
    if shape.kind == "mecanum":
        depth = mecanum_depth(shape.roller_radius, sphere_radius)
        zero = jnp.zeros_like(depth)
        return ProfileConstants(zero, zero, n + zero, depth, *(zero,) * 10)
    pitch = 2.0 * jnp.pi / n  # θ_s + θ_b, eq. 3.9
    gap = shape.roundness * pitch  # θ_s, eq. 3.10
    zero = jnp.zeros_like(gap)
    if shape.profile == "geometric":
        rho = shape.fillet_radius
        r_b = shape.base_radius
        inner = r_b - rho
        outer = R + rho + zero
        offset = _fillet_offset(r_b, rho, 0.5 * (pitch - gap))
        width = gap + 2.0 * offset
        if shape.races > 1:
            return _race_constants(shape, R, pitch, width, offset, inner, outer)
        depth = -_geometric_value(inner, outer, 0.5 * width)
        return ProfileConstants(pitch, width, zero, depth, offset, inner, outer, *(zero,) * 7)
    safe_gap = jnp.where(gap > 0.0, gap, 1.0)  # double where: no division by zero anywhere
    k = _half_periods(shape) * jnp.pi / safe_gap
    depth = gap_depth(n, shape.roundness, shape.base_radius, sphere_radius)
    return ProfileConstants(pitch, gap, k, depth, *(zero,) * 10)


def _fillet_offset(r_b, rho, half_roller):
    """δ = θ_b/2 − asin((r_b sin(θ_b/2) − ρ)/(r_b − ρ)): how far a fillet centre lies
    inside the sharp corner's angle (0 for sharp ends), see `profile_constants`."""
    corner = jnp.arcsin(jnp.clip((r_b * jnp.sin(half_roller) - rho) / (r_b - rho), -1.0, 1.0))
    return jnp.where(rho > 0.0, half_roller - corner, 0.0)


def _race_constants(shape, R, pitch, width, offset, inner, outer) -> ProfileConstants:
    """The races form's constants (docs/model.md F23): one race's geometric envelope (the
    race pitch 2π/N), the axial offsets, the roller axis radius a₀ = r_b − r_r, the outer
    races' raise (triple) and the reference reach (see `_races_value`)."""
    zero = jnp.zeros_like(width)
    z = 0.5 * shape.race_offset
    axis = shape.base_radius - shape.roller_radius
    n = shape.num_rollers + zero
    dual = shape.races == 2
    consts = ProfileConstants(
        pitch, width, n, zero, offset, inner, outer, zero, zero,
        z if dual else zero, z, axis, zero,
        -middle_setdown(R, shape.roller_radius, z) if dual else zero,
    )  # fmt: skip
    if not dual:
        # the outer races take over at the switching angle π/(2N) from both middles
        half = 0.5 * jnp.pi / n
        reach = lambda zz: race_reach(lambda x: _race_plane_reach(consts, x), half, axis, zz)  # noqa: E731
        consts = consts._replace(lift2=reach(zero) - reach(z))
    return consts._replace(depth=-_races_value(consts, zero))  # θ = 0: a switch


def _race_plane_reach(consts: ProfileConstants, x: Array) -> tuple[Array, Array]:
    """ℓ(φ') = R + r_b + e₁(φ') and dℓ/dφ': one roller's planar geometric envelope (F19) in
    polar coordinates about O', φ' from the roller middle (the pivot interval starts at
    |φ'| = (2π/N − w)/2, w = `gap`)."""
    start = 0.5 * (consts.pitch - consts.gap)
    ax = jnp.abs(x)
    over = ax > start
    psi = jnp.where(over, ax - start, 0.0)
    a, b = consts.inner, consts.outer
    s, c = jnp.sin(psi), jnp.cos(psi)
    q = jnp.sqrt(b**2 - (a * s) ** 2)
    de = -a * s - a**2 * s * c / q
    return a + b + _geometric_value(a, b, psi), jnp.where(x < 0.0, -de, de)


def _races_value(consts: ProfileConstants, theta: Array) -> Array:
    """e(θ) of a dual- or triple-race wheel (elementwise; docs/model.md F23): the active race
    (`active_race`, eqs. 2.56-2.58) and the angle from its nearest roller middle, then that
    race's reach (`race_reach`) with its axial offset, raise and the reference subtracted."""
    index, phi = race_phase(theta, consts.k)
    second = index == 1
    z = jnp.where(second, consts.axial2, consts.axial1)
    lam = race_reach(lambda x: _race_plane_reach(consts, x), phi, consts.axis, z)
    lift = jnp.where(second, consts.lift2, 0.0)
    return (lam - (consts.inner + consts.outer)) + lift - consts.ref


def _races_derivatives(consts: ProfileConstants, theta: Array, order: int = 2):
    """(e, de/dθ[, d²e/dθ²]) of the races form by forward differentiation of the elementwise
    envelope (smooth between the switches; one-sided from the right at a switch)."""

    def e_de(t):
        return jax.jvp(lambda u: _races_value(consts, u), (t,), (jnp.ones_like(t),))

    if order == 1:
        return e_de(theta)
    (value, slope), (_, curvature) = jax.jvp(e_de, (theta,), (jnp.ones_like(theta),))
    return value, slope, curvature


def _gap_phase(
    consts: ProfileConstants, theta: Array, *, exact: bool = True
) -> tuple[Array, Array]:
    """Local angle φ = (θ + δ) mod pitch ∈ [0, pitch) and whether it lies in the excitation
    interval (φ < `gap`; never when it is empty): the reduction every standard-wheel profile
    form shares (δ = 0 except for the filleted geometric profile).

    `exact=False` reduces by φ = t − pitch·⌊t/pitch⌋ (a few vectorised operations instead of
    XLA:CPU's element-by-element f64 `fmod`, 16 vs 1.4 ns per element measured): φ is then
    within a few ulp of t of the exact remainder, and the profile is continuous at the gap
    edges, so e and ė change by rounding only."""
    t = theta + consts.offset
    if exact:
        phi = jnp.mod(t, consts.pitch)
    else:
        phi = t - consts.pitch * jnp.floor(t / consts.pitch)
        phi = jnp.where(phi < 0.0, phi + consts.pitch, phi)
    phi = jnp.where(phi >= consts.pitch, phi - consts.pitch, phi)  # mod can round up
    return phi, phi < consts.gap


def _geometric_derivatives(consts: ProfileConstants, theta: Array):
    """(e, de/dθ, d²e/dθ², ψ, inside) of the geometric envelope: ψ = min(φ, w − φ) is the
    angle from the contact line to the nearer pivot (edge or fillet centre)."""
    phi, inside = _gap_phase(consts, theta)
    first_half = phi < 0.5 * consts.gap
    psi = jnp.where(inside, jnp.where(first_half, phi, consts.gap - phi), 0.0)
    a, b = consts.inner, consts.outer
    s, c = jnp.sin(psi), jnp.cos(psi)
    q = jnp.sqrt(b**2 - (a * s) ** 2)
    e = _geometric_value(a, b, psi)
    de_dpsi = -a * s - a**2 * s * c / q
    d2e = -a * c - a**2 * (c**2 - s**2) / q - a**4 * (s * c) ** 2 / q**3
    sign = jnp.where(first_half, 1.0, -1.0)
    return (
        jnp.where(inside, e, 0.0),
        jnp.where(inside, sign * de_dpsi, 0.0),
        jnp.where(inside, d2e, 0.0),
        psi,
        inside,
    )


def profile_derivatives(
    form: str, consts: ProfileConstants, theta: WheelVec
) -> tuple[WheelVec, WheelVec, WheelVec]:
    """(e, de/dθ, d²e/dθ²) from precomputed `profile_constants` (the hot-loop form);
    `form` is `WheelShape.form`."""
    _check_form(form)
    if form == "races":
        return _races_derivatives(consts, theta)
    if form == "mecanum_geometric":
        return _mecanum_geometric_derivatives(consts, theta)
    if form == "mecanum":
        s = jnp.sin(consts.k * theta)
        c = jnp.cos(consts.k * theta)
        d = consts.depth
        return -d * s, -d * consts.k * c, d * consts.k**2 * s
    if form == "geometric":
        return _geometric_derivatives(consts, theta)[:3]
    phi, inside = _gap_phase(consts, theta)
    s = jnp.sin(consts.k * phi)
    c = jnp.cos(consts.k * phi)
    d = consts.depth
    e = jnp.where(inside, -d * s, 0.0)
    de = jnp.where(inside, -d * consts.k * c, 0.0)
    d2e = jnp.where(inside, d * consts.k**2 * s, 0.0)
    return e, de, d2e


def profile_value_rate(
    form: str, consts: ProfileConstants, theta: Array, theta_dot: Array
) -> Array:
    """[e, ė] stacked on the last axis (…, 2·wheels), with ė = θ̇ de/dθ (eq. 3.2). The
    simulator's sequential hot loop: `_value_rate_kernel` with XLA's `sin` (one call serves
    both halves, cos x = sin(x + π/2)) and the exact phase reduction; same values as
    `profile_derivatives` to rounding."""
    _check_form(form)
    e, e_dot = _value_rate_kernel(form, consts, theta, theta_dot, exact=True, polynomial=False)
    return jnp.concatenate([e, e_dot], -1)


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


def _geometric_envelope_fast(consts: ProfileConstants, phi):
    """The geometric envelope's depth e and slope de/dθ at gap phase φ (inside the gap),
    with the polynomial sine of `_sin_pi` (shared by the fast and members-last forms):
    the half-angle ψ = min(φ, gap − φ) gives sin ψ = 2 sh ch, cos ψ = 1 − 2 sh² with
    sh, ch the sine and cosine of ψ/2."""
    half = 0.5 * consts.gap
    first = phi < half
    psi = jnp.clip(jnp.where(first, phi, consts.gap - phi), 0.0, 0.5 * jnp.pi)
    sh = _sin_pi(0.5 * psi)
    ch = _sin_pi(0.5 * jnp.pi - 0.5 * psi)
    a, b = consts.inner, consts.outer
    s = 2.0 * sh * ch
    c = 1.0 - 2.0 * sh * sh
    q = jnp.sqrt(b * b - (a * s) ** 2)
    e = -2.0 * a * sh * sh - (a * s) ** 2 / (q + b)
    de = jnp.where(first, 1.0, -1.0) * (-a * s - a * a * s * c / q)
    return e, de


def _value_rate_kernel(
    form: str,
    consts: ProfileConstants,
    theta: Array,
    theta_dot: Array,
    *,
    exact: bool,
    polynomial: bool = True,
):
    """The one (e, ė) evaluator of every profile form (eqs. 3.2, 3.8-3.11, 4.6, the
    geometric and races envelopes), returned as a pair: every leaf of `consts` broadcasts
    against `theta`, in any layout. Its three callers differ only in these switches and in
    how they stack the pair:

    - `polynomial=False` (the sequential hot loop, `profile_value_rate`): XLA's `sin`, one
      call on [x, x + π/2] for both halves, and the reference's geometric derivatives;
    - `polynomial=True` (the members-last and blocked-pass layouts,
      `profile_value_rate_members_last`, `profile_value_rate_fast`): vectorisable
      operations only. The sine forms take `_sin_pi` of the reduced angle: inside the gap
      x = k φ ∈ [0, 2π) for the printed profile, [0, π) for the half sine, so
      sin x = sin(π − x) and cos x = sin(π/2 − x), both arguments wrapped into [−π, π];
      the geometric form takes sin(ψ/2) and cos(ψ/2) = sin(π/2 − ψ/2) by the same
      polynomial (ψ ∈ [0, π/2]) and a square root (`_geometric_envelope_fast`); eq. 4.6
      keeps `sin`/`cos`;
    - `exact`: the phase reduction of `_gap_phase` (True: `mod`; False: the vectorised
      floor form).

    The races and geometric Mecanum envelopes are the reference's own forward derivatives
    in every mode."""
    if form == "races":
        e, de = _races_derivatives(consts, theta, order=1)
        return e, de * theta_dot
    if form == "mecanum_geometric":
        e, de = _mecanum_geometric_derivatives(consts, theta, order=1)
        return e, de * theta_dot
    if not polynomial:
        if form == "geometric":
            e, de, _, _, _ = _geometric_derivatives(consts, theta)
            return e, de * theta_dot
        if form == "mecanum":
            x = consts.k * theta
            inside = jnp.ones(theta.shape, dtype=bool)
        else:
            phi, inside = _gap_phase(consts, theta)
            x = consts.k * phi
        d = jnp.broadcast_to(consts.depth, theta.shape)
        arg = jnp.concatenate([x, x + 0.5 * jnp.pi], -1)
        amp = jnp.concatenate([-d, -d * consts.k * theta_dot], -1)
        both = jnp.where(jnp.concatenate([inside, inside], -1), amp * jnp.sin(arg), 0.0)
        m = theta.shape[-1]
        return both[..., :m], both[..., m:]
    if form == "mecanum":
        x = consts.k * theta
        d = -consts.depth
        return d * jnp.sin(x), (d * consts.k * theta_dot) * jnp.cos(x)
    phi, inside = _gap_phase(consts, theta, exact=exact)
    if form == "geometric":
        e, de = _geometric_envelope_fast(consts, phi)
        return jnp.where(inside, e, 0.0), jnp.where(inside, de * theta_dot, 0.0)
    x = consts.k * phi
    d = jnp.where(inside, -consts.depth, 0.0)
    # outside the gap x may be large (masked by d = 0): clip so the polynomial stays finite
    y1 = jnp.clip(jnp.pi - x, -jnp.pi, jnp.pi)
    y2 = 0.5 * jnp.pi - x
    y2 = jnp.clip(jnp.where(y2 < -jnp.pi, y2 + 2.0 * jnp.pi, y2), -jnp.pi, jnp.pi)
    return d * _sin_pi(y1), (d * consts.k * theta_dot) * _sin_pi(y2)


def profile_value_rate_members_last(
    form: str, consts: ProfileConstants, theta: Array, theta_dot: Array, *, exact: bool = True
) -> Array:
    """`profile_value_rate` for a batch stored members-last: `consts` leaves (wheels, B) and
    `theta`, `theta_dot` (…, wheels, B) (B may be 1 for members that share them);
    returns [e; ė] stacked on axis −2, shape (…, 2·wheels, B). The batched simulator's
    kernel (`_simulate._profile`): elementwise in the members, so they fill the SIMD
    lanes; `_value_rate_kernel` with the exact phase reduction by default. Equal to
    `profile_value_rate` within ~1e-15 relative to the depth (tested, every profile of
    `_profiles.PROFILES`); `exact=False` takes the vectorised phase reduction of
    `_gap_phase` (within ~1e-13, tested)."""
    _check_form(form)
    return jnp.concatenate(_value_rate_kernel(form, consts, theta, theta_dot, exact=exact), -2)


def profile_value_rate_fast(
    form: str, consts: ProfileConstants, theta: Array, theta_dot: Array
) -> tuple[Array, Array]:
    """(e, ė) of `profile_value_rate`, elementwise (every leaf of `consts` broadcasts
    against `theta`, in any layout: the simulator puts the fine points on the minor axis,
    where they fill the SIMD lanes): `_value_rate_kernel` with the floor phase reduction
    (`_gap_phase(exact=False)`), the kernel of the members-last layout. The kernel of the
    simulator's blocked fine-step pass, where the excitation of every fine point of a chunk
    is evaluated at once (eqs. 3.2, 3.8-3.11): XLA:CPU's f64 `fmod` and `sin` run element
    by element (16 and 14 ns per element measured, against 1.4-1.5 ns for the
    replacements). Equal to `profile_value_rate` up to |de/dθ| times a few ulp of θ (the
    phase reduction) and ~1e-15 of the depth (the polynomial) (tested, every profile of
    `_profiles.PROFILES`); differentiable like any JAX function (the polynomial's own
    derivative)."""
    _check_form(form)
    return _value_rate_kernel(form, consts, theta, theta_dot, exact=False)


def rolling_radius(form: str, consts: ProfileConstants, theta: WheelVec, base_radius) -> WheelVec:
    """Effective rolling radius r_eff(θ): the sphere's contact point moves along the wheel's
    actuation direction at θ̇ r_eff, so R (R̂ᵢ × v̂ᵢ)·Ω = θ̇ᵢ r_eff,ᵢ − v̂ᵢ·Ṙ_c (eqs. 2.8-2.9
    with the contact point off the contact line and a moving sphere centre Ṙ_c).

    With P the wheel's contact point and u the unit normal from P to the sphere centre, the
    wheel's surface velocity along the contact tangent is θ̇ P·u. For the geometric profile
    in a gap the sphere pivots on the edge (or fillet) at angle ψ, tilted from the contact
    line by β with sin β = (a/b) sin ψ, so r_eff = a cos(ψ + β) + ρ (r_b on a roller). For the
    sine profiles and Mecanum wheels, whose contact point stays on the contact line, r_eff =
    r_w = r_b + e.

    **Arguments:**

    - `form`, `consts`: `WheelShape.form` and `profile_constants`.
    - `theta`: wheel angles (rad), (wheels,) or with leading axes.
    - `base_radius`: r_b (m), (wheels,).

    **Returns:**

    r_eff (m), the shape of `theta`.
    """
    _check_form(form)
    if form != "geometric":
        return base_radius + profile_derivatives(form, consts, theta)[0]
    _, _, _, psi, inside = _geometric_derivatives(consts, theta)
    a, b = consts.inner, consts.outer
    beta = jnp.arcsin(a * jnp.sin(psi) / b)
    rho = base_radius - a
    return jnp.where(inside, a * jnp.cos(psi + beta) + rho, base_radius)


def excitation_derivatives(
    shape: WheelShape, theta: WheelVec, sphere_radius: ScalarLike
) -> tuple[WheelVec, WheelVec, WheelVec]:
    """(e, de/dθ, d²e/dθ²) with e = r_w − r_b, analytic on each smooth piece (eqs. 3.6,
    3.8, 3.11, 4.6); see `radius_profile`."""
    theta = jnp.asarray(theta)
    return profile_derivatives(shape.form, profile_constants(shape, sphere_radius), theta)


def radius_profile(
    shape: WheelShape, theta: WheelVec, sphere_radius: ScalarLike
) -> tuple[WheelVec, WheelVec, WheelVec]:
    """Contact radius r_w(θ) and its first two derivatives for every wheel (eqs. 3.8, 3.11, 4.6).

    Standard wheels, with the local angle φ = θ mod (2π/n) and θ_s = η 2π/n (the gap is
    φ ∈ [0, θ_s), the roller φ ∈ [θ_s, 2π/n)):

    - `profile="geometric"` (default): the rigid contact envelope of a sphere of radius R
      on barrel rollers whose outer surface lies on the rim circle r_b (in the wheel plane,
      which holds the sphere centre, a roller's profile is an arc of that circle; the
      closest roller point to the sphere centre lies in that plane, so the 3-D contact is
      this planar one). On a roller r_w = r_b. In a gap the sphere pivots on the nearer
      roller edge at angle ψ = min(φ, θ_s − φ) from the contact line:
      r_w = r_b cos ψ + √(R² − r_b² sin²ψ) − R, which equals the thesis' eq. 3.6 depth at the
      gap centre, where the two edges hold the sphere together and the envelope has a cusp
      (the only slope discontinuity: at the edges the slope is continuous, only the
      curvature jumps). With rounded ends of fillet radius ρ the pivot is the fillet centre,
      at a = r_b − ρ from the wheel centre and δ beyond the corner position (see
      `profile_constants`): the same formula with r_b → a, R → R + ρ and the interval
      widened by δ on each side. The sphere never rises above r_b.
    - `profile="thesis"` (printed eqs. 3.8/3.11): r_w = r_b − Δr sin(2π φ/θ_s) for
      φ < θ_s, else r_b. A full sine period, a dip and then a bump to r_b + Δr.
    - `profile="half_sine"`: r_w = r_b − Δr sin(π φ/θ_s) for φ < θ_s, else r_b. A single
      dip of depth Δr that never exceeds r_b.

    with Δr from `gap_depth`. At η = 0 (and ρ = 0), r_w = r_b exactly. Mecanum wheels follow
    eq. 4.6, r_w = r_b − Δr sin(n θ), with Δr from `mecanum_depth` (smooth everywhere), or
    with `profile="geometric"` the exact 3-D contact envelope of ideal 45° rollers
    (`_mecanum.envelope_excitation`: r_w = r_b over each roller middle, a cusp at each
    hand-over θ = π/(2N) + k 2π/N, where eq. 4.6 has its minima).

    The standard profiles have slope discontinuities (see `kink_angles`); the derivatives
    are analytic on each smooth piece and take the one-sided value from the right at a kink.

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
    """Local angles (within one roller pitch, φ = θ mod 2π/n) of the profile's slope
    discontinuities.

    **Fields:**

    - `angles`: shape (wheels, 2), rad. Sine profiles: column 0 is the gap start (0),
      column 1 the gap end θ_s. Geometric profile: column 0 is the cusp at the gap centre
      θ_s/2, column 1 is unused (masked). Always finite.
    - `mask`: shape (wheels, 2), bool; True where that angle is a real kink.
    """

    angles: Float[Array, "wheels 2"]
    mask: Bool[Array, "wheels 2"]


def kink_angles(shape: WheelShape) -> KinkAngles:
    """Where the wheel profile's slope jumps, as local angles in [0, 2π/n).

    Sine profiles with 0 < η < 1 have kinks at φ = 0 and φ = θ_s. At η = 1 the gap end
    coincides with the next gap start: the thesis profile is then a plain sine (no kink),
    the half-sine profile keeps one kink at 0. The geometric envelope is C¹ at the roller
    edges (only its curvature jumps there) and has one kink, the cusp at the gap centre
    φ = θ_s/2, whenever its interval is not empty (η > 0 or a fillet). η = 0 (sharp ends)
    and eq. 4.6 Mecanum wheels have none; the geometric Mecanum envelope has one cusp per
    pitch, at the hand-over θ = π/(2N) (column 0).

    **Arguments:**

    - `shape`: the wheels.

    **Returns:**

    A `KinkAngles` of fixed shape (wheels, 2) arrays, NaN-free.
    """
    gap = shape.roundness * 2.0 * jnp.pi / shape.num_rollers
    angles = jnp.stack([jnp.zeros_like(gap), gap], axis=-1)
    if shape.races > 1:
        pitch = 2.0 * jnp.pi / shape.num_rollers
        offset = _fillet_offset(shape.base_radius, shape.fillet_radius, 0.5 * (pitch - gap))
        # a slope jump at a switch: the races' reach falls along an offset roller (d > 0),
        # or both races are in their gaps there (the excitation interval w > π/N)
        has = (shape.race_offset > 0.0) | (gap + 2.0 * offset > 0.5 * pitch)
        angles = jnp.stack([jnp.zeros_like(gap), 0.5 * pitch], axis=-1)
        return KinkAngles(angles, jnp.stack([has, has], axis=-1))
    if shape.kind == "mecanum" and shape.profile == "geometric":
        cusp = 0.5 * jnp.pi / shape.num_rollers  # the hand-over between rollers
        angles = jnp.stack([cusp, jnp.zeros_like(cusp)], axis=-1)
        has = jnp.ones(cusp.shape, dtype=bool)
        return KinkAngles(angles, jnp.stack([has, jnp.zeros_like(has)], axis=-1))
    if shape.kind == "mecanum":
        return KinkAngles(angles, jnp.zeros(angles.shape, dtype=bool))
    if shape.profile == "geometric":
        centre = jnp.stack([0.5 * gap, jnp.zeros_like(gap)], axis=-1)
        has = (shape.roundness > 0.0) | (shape.fillet_radius > 0.0)
        return KinkAngles(centre, jnp.stack([has, jnp.zeros_like(has)], axis=-1))
    has_gap = shape.roundness > 0.0
    partial = shape.roundness < 1.0
    # an even number of half periods joins the next gap smoothly at η = 1 (docs: `Variant`)
    start = has_gap & partial if _half_periods(shape) % 2 == 0 else has_gap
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
    For the geometric envelope (see `radius_profile`) the deepest point and the steepest
    slope are at the cusp, ψ = w/2 (w the interval width), and the largest curvature at the
    pivot, ψ = 0: |e''(0)| = a + a²/b (a = r_b − ρ, b = R + ρ). All three are 0 at η = 0
    (sharp ends) with finite gradients there.

    **Arguments:**

    - `shape`: the wheels.
    - `sphere_radius`: R (m).

    **Returns:**

    A `PeakExcitation` of (wheels,) arrays.
    """
    n = shape.num_rollers
    if shape.races > 1:
        consts = profile_constants(shape, sphere_radius)
        # both half pitches (two races), sampled up to 1e-9 of them from the switches
        frac = jnp.linspace(1e-9, 1.0 - 1e-9, 129)
        frac = jnp.concatenate([frac, 1.0 + frac])[:, None]
        e, de, d2e = _races_derivatives(consts, frac * jnp.pi / n)
        position = jnp.maximum(jnp.abs(consts.depth), jnp.max(jnp.abs(e), 0))
        return PeakExcitation(position, jnp.max(jnp.abs(de), 0), jnp.max(jnp.abs(d2e), 0))
    if shape.kind == "mecanum" and shape.profile == "geometric":
        consts = profile_constants(shape, sphere_radius)
        cusp = 0.5 * jnp.pi / n
        # the slope is steepest just before the cusp; the curvature is sampled on the smooth
        # half pitch from a roller middle (3π/(2N)) to the cusp
        frac = jnp.linspace(0.0, 1.0 - 1e-9, 65)[:, None]
        theta = 1.5 * jnp.pi / n + frac * jnp.pi / n
        _, de, d2e = _mecanum_geometric_derivatives(consts, theta)
        _, de_cusp = _mecanum_geometric_derivatives(consts, cusp * (1.0 - 1e-9), order=1)
        return PeakExcitation(
            consts.depth,
            jnp.maximum(jnp.abs(de_cusp), jnp.max(jnp.abs(de), 0)),
            jnp.max(jnp.abs(d2e), 0),
        )
    if shape.kind == "mecanum":
        depth = mecanum_depth(shape.roller_radius, sphere_radius)
        return PeakExcitation(depth, depth * n, depth * n**2)
    if shape.profile == "geometric":
        consts = profile_constants(shape, sphere_radius)
        has = consts.gap > 0.0
        psi = 0.5 * consts.gap
        a, b = consts.inner, consts.outer
        s, c = jnp.sin(psi), jnp.cos(psi)
        slope = a * s + a**2 * s * c / jnp.sqrt(b**2 - (a * s) ** 2)
        return PeakExcitation(consts.depth, slope, jnp.where(has, a + a**2 / b, 0.0))
    gap = shape.roundness * 2.0 * jnp.pi / n
    has_gap = gap > 0.0
    k = _half_periods(shape) * jnp.pi / jnp.where(has_gap, gap, 1.0)
    depth = gap_depth(n, shape.roundness, shape.base_radius, sphere_radius)
    return PeakExcitation(
        depth,
        jnp.where(has_gap, depth * k, 0.0),
        jnp.where(has_gap, depth * k**2, 0.0),
    )
