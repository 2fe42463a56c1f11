"""Multi-race wheels: which race touches the sphere, and how far an axially offset race reaches.

Thesis §2.2.2-2.2.3 and docs/model.md F23. A dual-race wheel carries two races of N barrel
rollers each, their planes ±d/2 from the wheel's mid-plane along the axle, the second race
turned by half a pitch; a triple-race wheel a centre race in the mid-plane and two outer races
at ±d/2 that touch together, alternating with the centre race (eq. 2.79). The kinematics pick
the race in contact from the integrated wheel angle (eqs. 2.55-2.58), and the vibration model's
envelope picks the same race through the same function, `active_race`.

**The offset race's reach.** The sphere centre C lies in the wheel's mid-plane; a roller of a
race whose plane is offset by z along the axle is a surface of revolution about its own axis,
so the distance from C to it depends only on C's coordinates (s, h) in the roller's meridian
plane through C: s along the roller axis, h the distance from it. In that plane the roller's
profile is the standard wheel's cross-section (the rim arc of radius r_b about the point O' at
a₀ = r_b − r_r behind the axis, with sharp or filleted ends), so the set of sphere-centre
positions at distance R from it is F19's planar envelope: in polar coordinates about O',
ℓ(φ') = R + r_b + e₁(φ') with e₁ the single-race geometric envelope of one roller (φ' from
the roller middle). With C at distance λ from the wheel axis and wheel angle φ from the
roller middle, s = λ sin φ and h² = (λ cos φ − a₀)² + z², so a point (ℓ, φ') of the planar
envelope is reached at

    λ sin φ = ℓ sin φ',   λ cos φ = a₀ + √((ℓ cos φ' − a₀)² − z²),

explicit in φ'; `race_reach` inverts φ(φ') by Newton's method from φ' = φ (φ − φ' is
O(z²/(R a₀)); three steps reach rounding). At z = 0 the map is the identity
(F19's planar contact). At the roller middle λ = a₀ + √((R + r_r)² − z²): the sphere rests
(R + r_r)(1 − cos Δθ) deeper than on a single race, with sin Δθ = z/(R + r_r) (eq. 2.59 with
z = d/2), which is the kinematics' tilted contact R̂ᵢⱼ; and λ is no longer constant along a
roller but falls as the roller turns away.

Pure JAX, elementwise in every argument; safe under `jit`, `vmap` and `grad`.
"""

from collections.abc import Callable

import jax.numpy as jnp

from ._custom_types import Array, ArrayLike, Float, Int

#: Newton steps of `race_reach`. Measured (N = 8, r_b = 25 mm, r_r = 4.85 mm, R = 15 cm,
#: η = 0.6, against 8 steps): d = 12.5 mm is at rounding after 2 steps; d = 100 and 200 mm
#: (a 40° contact tilt) after 3, with 2 steps leaving 8e-17 and 2e-12 m.
NEWTON_STEPS = 3


def race_phase(
    wheel_angle: Float[ArrayLike, "..."], rollers_per_race: Float[ArrayLike, "..."]
) -> tuple[Int[Array, "..."], Float[Array, "..."]]:
    """The race in contact and the wheel angle from its nearest roller middle (eqs. 2.55-2.58).

    With N rollers on each race (2N on the wheel), the contact changes race every half pitch
    π/N: race index j = floor(N φ/π) mod 2 (0: race 1 of a dual-race wheel, or the centre race
    of a triple-race wheel; 1: race 2, or the two outer races). The active race's roller
    middles lie at the centres of its intervals, (floor(N φ/π) + ½) π/N, so the local angle
    from the nearest middle lies in [−π/(2N), π/(2N)).

    **Arguments:**

    - `wheel_angle`: the integrated wheel angle φ (rad, eq. 2.55), any shape.
    - `rollers_per_race`: N, broadcast against `wheel_angle`.

    **Returns:**

    `(index, local_angle)`: the race index (int32) and the angle from the active race's
    nearest roller middle (rad).
    """
    phi = jnp.asarray(wheel_angle)
    n = jnp.asarray(rollers_per_race, dtype=phi.dtype)
    u = n * phi / jnp.pi
    k = jnp.floor(u)
    index = jnp.mod(k, 2.0).astype(jnp.int32)
    return index, (u - k - 0.5) * (jnp.pi / n)


def active_race(
    wheel_angle: Float[ArrayLike, "..."], rollers_per_race: Float[ArrayLike, "..."]
) -> Int[Array, "..."]:
    """The race in contact, floor(N φ/π) mod 2 (eqs. 2.56-2.58; see `race_phase`).

    The one switching rule of the library: the dual- and triple-race kinematics
    (`race_indices`, `triple_race_phase`) and the multi-race excitation envelope
    (`WheelShape.multi_race`, docs/model.md F23) all call it.
    """
    return race_phase(wheel_angle, rollers_per_race)[0]


def offset_race_map(
    plane_reach: Callable[[Array], tuple[Array, Array]],
    x: Array,
    axis: Array,
    axial: Array,
) -> tuple[Array, Array, Array]:
    """The wheel angle φ, its slope dφ/dφ' and the reach λ at which the sphere centre (in the
    mid-plane) meets the planar envelope point at in-plane angle φ' = `x` of a race offset by
    `axial` (z) along the axle (see the module docstring).

    **Arguments:**

    - `plane_reach`: φ' ↦ (ℓ, dℓ/dφ'), the planar envelope about O' (m, m/rad).
    - `x`: φ' (rad).
    - `axis`: a₀ = r_b − r_r, the roller axis' distance from the wheel axis (m).
    - `axial`: z (m), with |z| < ℓ cos φ' − a₀ (the sphere centre outside the roller's axis
      cylinder of radius |z|).

    **Returns:**

    `(phi, dphi_dx, lam)`.
    """
    ell, dell = plane_reach(x)
    s, c = jnp.sin(x), jnp.cos(x)
    S = ell * s
    dS = dell * s + ell * c
    h = ell * c - axis
    dh = dell * c - ell * s
    q = jnp.sqrt(h * h - axial * axial)
    C = axis + q
    dC = h * dh / q
    r2 = S * S + C * C
    return jnp.arctan2(S, C), (C * dS - S * dC) / r2, jnp.sqrt(r2)


def race_reach(
    plane_reach: Callable[[Array], tuple[Array, Array]],
    phi: Float[ArrayLike, "..."],
    axis: Float[ArrayLike, "..."],
    axial: Float[ArrayLike, "..."],
) -> Float[Array, "..."]:
    """λ(φ): the sphere-centre distance from the wheel axis when it rests on one roller of a
    race offset by `axial` (z) from the sphere centre's plane, at wheel angle φ from the
    roller middle (docs/model.md F23; eq. 2.59 at the roller middle).

    Newton's method on φ(φ') = φ from φ' = φ (`NEWTON_STEPS` steps, unrolled, so forward and
    reverse derivatives of every order are those of the converged solution to rounding).
    At z = 0 the map is the identity: λ = ℓ(φ), F19's planar envelope.

    **Arguments:**

    - `plane_reach`, `axis`, `axial`: as in `offset_race_map`.
    - `phi`: φ (rad), |φ| up to about half a race pitch.

    **Returns:**

    λ (m).
    """
    phi = jnp.asarray(phi)
    x = phi
    for _ in range(NEWTON_STEPS):
        g, dg, _ = offset_race_map(plane_reach, x, axis, axial)
        x = x - (g - phi) / dg
    return offset_race_map(plane_reach, x, axis, axial)[2]


def middle_setdown(
    sphere_radius: Float[ArrayLike, "..."],
    roller_radius: Float[ArrayLike, "..."],
    axial: Float[ArrayLike, "..."],
) -> Float[Array, "..."]:
    """(R + r_r)(1 − cos Δθ) ≥ 0 with sin Δθ = z/(R + r_r) (eq. 2.59, z = d/2): how much
    deeper the sphere rests on the middle of a race offset by z than on a single race, in the
    cancellation-free form z²/(R + r_r + √((R + r_r)² − z²))."""
    b = jnp.asarray(sphere_radius) + jnp.asarray(roller_radius)
    z2 = jnp.asarray(axial) ** 2
    return z2 / (b + jnp.sqrt(b * b - z2))
