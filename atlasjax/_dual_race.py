"""Dual-race omnidirectional wheels: alternating contact points (thesis §2.2.2).

Each dual-race wheel touches the sphere alternately with race 1 and race 2, at points
shifted by ±Δθ from the ideal contact along the wheel axle, with sin Δθ = d / (2(R + r_r))
(eq. 2.59). In vector form (docs/model.md F2, the safe general form of eq. 2.78)

    R̂ᵢⱼ = cos Δθ R̂ᵢ − sⱼ sin Δθ Ω̂ᵢ,   Ω̂ᵢⱼ = R̂ᵢⱼ × v̂ᵢ = cos Δθ Ω̂ᵢ + sⱼ sin Δθ R̂ᵢ,

with s₁ = +1 (race 1) and s₂ = −1 (race 2), which reproduces eqs. 2.63 and 2.65 and the
general closed form eq. 2.78 (the printed eq. 2.71 has typos, docs/model.md F2). The race in
contact follows from the integrated wheel angle φᵢ (eqs. 2.55-2.58): race index
floor(N φᵢ / π) mod 2 (0 → race 1, 1 → race 2) for 2N rollers per wheel.
"""

from __future__ import annotations

import itertools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._kinematics import constraint_rows, forward_kinematics, inverse_jacobian, jacobian
from ._layout import Layout
from ._metrics import safe_norm
from ._races import active_race
from ._schedule import Schedule


def race_offset_angle(layout: Layout):
    """Δθᵢ [rad] with sin Δθ = d / (2 (R + r_r)) (eq. 2.59)."""
    return jnp.arcsin(layout.race_offsets / (2.0 * (layout.sphere_radius + layout.roller_radii)))


def race_contact_dirs(layout: Layout):
    """Shifted contact directions R̂ᵢⱼ, shape (wheels, 2, 3) (eqs. 2.63, 2.69)."""
    dth = race_offset_angle(layout)[:, None]
    c, s = jnp.cos(dth), jnp.sin(dth)
    Rh, Om = layout.contact_dirs, layout.induced_dirs
    r1 = c * Rh - s * Om
    r2 = c * Rh + s * Om
    return jnp.stack([r1, r2], axis=1)


def race_indices(layout: Layout, wheel_angles):
    """Race in contact (0 = race 1, 1 = race 2) from wheel angles φ (eqs. 2.56-2.58), by the
    rule the vibration model's multi-race envelope uses too (`active_race`, docs/model.md
    F23)."""
    return active_race(wheel_angles, layout.rollers_per_race)


def race_rows(layout: Layout, indices):
    """Constraint rows aᵢⱼ for the races in contact (`indices` (wheels,) of 0/1)."""
    dirs = race_contact_dirs(layout)
    sel = jnp.take_along_axis(dirs, jnp.asarray(indices)[:, None, None], axis=1)[:, 0]
    return constraint_rows(layout, sel)


def dual_race_inverse_jacobian(layout: Layout, indices):
    """J⁻¹_lmn for the races in contact (eqs. 2.54, 2.72, 2.78)."""
    return inverse_jacobian(layout, race_rows(layout, indices))


def dual_race_inverse_jacobian_closed_form(layout: Layout, indices):
    """Eq. 2.78 as printed, for identical standard wheels: (R/r)/(2(R+r_r)) ·
    (sqrt(4(R+r_r)² − d²) [Ω̂ᵢᵀ] − d [(−1)^l R̂ᵢᵀ]) with l = index + 1."""
    R, r = layout.sphere_radius, layout.wheel_radii[:, None]
    rr, d = layout.roller_radii[:, None], layout.race_offsets[:, None]
    sign = jnp.where(jnp.asarray(indices)[:, None] == 0, -1.0, 1.0)  # (−1)^l, l = 1, 2
    root = jnp.sqrt(4 * (R + rr) ** 2 - d**2)
    return (R / r) / (2 * (R + rr)) * (root * layout.induced_dirs - d * sign * layout.contact_dirs)


def all_race_jacobians(layout: Layout):
    """The 2ⁿ Jacobians J_lmn for every race combination (eq. 2.54).

    **Returns:** `(combos (2ⁿ, wheels) int, J (2ⁿ, 3, wheels))`.
    """
    n = layout.num_wheels
    combos = jnp.array(list(itertools.product((0, 1), repeat=n)), dtype=jnp.int32)
    Js = jax.vmap(lambda idx: jacobian(layout, race_rows(layout, idx)))(combos)
    return combos, Js


def velocity_errors(Omega_ideal, Omega_true):
    """Magnitude error [%] and direction error ε [deg] (eq. 2.77) of Ω_true vs Ω_ideal.

    Both are 0 where Ω_ideal is zero (the error is undefined there).
    """
    n_id = safe_norm(Omega_ideal)
    n_tr = safe_norm(Omega_true)
    ok = n_id > 1e-12
    nid = jnp.where(ok, n_id, 1.0)
    mag = jnp.where(ok, 100.0 * jnp.abs(n_tr - n_id) / nid, 0.0)
    cosang = jnp.sum(Omega_ideal * Omega_true, -1) / (nid * jnp.where(n_tr > 1e-12, n_tr, 1.0))
    cosang = jnp.clip(cosang, -1.0, 1.0)
    # arccos has an infinite slope at ±1; measure the angle through atan2 instead.
    cross = safe_norm(jnp.cross(Omega_ideal, Omega_true))
    ang = jnp.degrees(jnp.arctan2(cross, cosang * nid * n_tr))
    return mag, jnp.where(ok & (n_tr > 1e-12), ang, 0.0)


#: Table 2.1: prescribed wheel inputs (time [s], ω1, ω2, ω3 [rad/s]).
TABLE_2_1 = np.array(
    [
        [0, 1, 0, 0],
        [0.1, 1, 1, 1],
        [1, 1, 2, 2],
        [2, 2, 1, 1],
        [3, 2, 1, 2],
        [4, 0, 0, 1],
        [5, 1, 0, 0],
        [6, 0, 1, 0],
        [7, 1, 2, 3],
        [8, 2, 1, 3],
        [9, 1, 3, 2],
        [10, 2, 3, 1],
        [11, 3, 1, 2],
        [12, 3, 2, 1],
        [13, 0, 0, 0],
    ],
    dtype=float,
)


class RaceTracking(eqx.Module):
    """Time series of the dual-race error study (Fig. 2.7)."""

    ts: jax.Array
    wheel_speeds: jax.Array
    wheel_angles: jax.Array
    race_indices: jax.Array
    Omega_ideal: jax.Array
    Omega: jax.Array
    magnitude_error_pct: jax.Array
    direction_error_deg: jax.Array
    peak_magnitude_error_pct: jax.Array
    peak_direction_error_deg: jax.Array


def _table(times, speeds, interpolation):
    return Schedule(
        jnp.asarray(times, dtype=float), jnp.asarray(speeds, dtype=float), interpolation
    )


def race_tracking(
    layout: Layout, times=None, speeds=None, *, interpolation="step", dt=1e-3, phi0=None
) -> RaceTracking:
    """Compare Ω from the ideal single-race Jacobian with the race-switching dual-race
    Jacobian along a wheel-speed schedule (thesis §2.2.2, Table 2.1, Fig. 2.7).

    Jit-compatible with `times` and `dt` concrete (they fix the sample count); `layout`,
    `speeds` and `phi0` may be traced, e.g. differentiated.

    The default schedule is Table 2.1; the thesis does not say whether its entries are
    steps or ramps (docs/model.md F3), so `interpolation` selects "step" or "linear".
    """
    if times is None:
        times, speeds = TABLE_2_1[:, 0], TABLE_2_1[:, 1:]
    if isinstance(times, jax.core.Tracer) or isinstance(dt, jax.core.Tracer):
        raise ValueError(
            "`times` and `dt` of race_tracking must be concrete (they fix the number of "
            "samples): close over them, or mark them static, when jitting; `layout`, `speeds` "
            "and `phi0` may be traced."
        )
    times_np = np.asarray(times, dtype=float)
    if times_np.ndim != 1 or times_np.size < 2 or np.any(np.diff(times_np) <= 0):
        raise ValueError("`times` must be a 1-D increasing sequence of at least two entries.")
    times = jnp.asarray(times_np)
    ts = jnp.asarray(np.arange(times_np[0], times_np[-1] + 0.5 * dt, dt))
    sched = _table(times, speeds, interpolation)
    w = jax.vmap(sched)(ts)
    phi = jax.vmap(sched.integral)(ts)
    if phi0 is not None:
        phi = phi + jnp.asarray(phi0)
    idx = jax.vmap(lambda p: race_indices(layout, p))(phi)
    Om_id = jax.vmap(lambda wk: forward_kinematics(layout, wk))(w)
    Om = jax.vmap(lambda wk, ik: forward_kinematics(layout, wk, race_rows(layout, ik)))(w, idx)
    mag, ang = velocity_errors(Om_id, Om)
    return RaceTracking(ts, w, phi, idx, Om_id, Om, mag, ang, jnp.max(mag), jnp.max(ang))
