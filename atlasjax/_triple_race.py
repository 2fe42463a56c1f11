"""Triple-race omnidirectional wheels (thesis §2.2.3).

A triple-race wheel alternates between its centre race (one contact at R̂ᵢ) and its two
outer races (two simultaneous contacts R̂ᵢ₁, R̂ᵢ₂ at ±Δθ, eq. 2.59 with d the distance between
the outer races). With three wheels 3 to 6 contacts are active (eq. 2.79). The contact set is
represented with a fixed shape (2 rows per wheel plus a 0/1 weight) so it jit/vmaps; the
motion is the least-squares solution (eq. 2.28) and its slip follows eqs. 2.34-2.36.

Slip-free operation with the outer races engaged needs the effective contact directions R̂ᵢ
linearly dependent while the Ω̂ᵢ are independent (eqs. 2.83-2.86).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from ._dual_race import race_contact_dirs
from ._kinematics import (
    SINGULAR_TOL,
    _gram_measure,
    constraint_rows,
    least_squares_solve,
    safe_ratio,
)
from ._layout import Layout
from ._races import active_race


def triple_race_phase(layout: Layout, wheel_angles):
    """0 when the centre race touches, 1 when the two outer races touch (alternating every
    half pitch π/N, as eqs. 2.56-2.58), by the rule the vibration model's multi-race
    envelope uses too (`active_race`, docs/model.md F23)."""
    return active_race(wheel_angles, layout.rollers_per_race)


def contact_set(layout: Layout, phases):
    """Rows (2·wheels, 3), weights (2·wheels,) and owning wheel (2·wheels,) of the active
    contacts (eq. 2.79). Centre race: one row (second weight 0); outer races: two rows."""
    centre = constraint_rows(layout)
    outer = race_contact_dirs(layout)
    o1 = constraint_rows(layout, outer[:, 0])
    o2 = constraint_rows(layout, outer[:, 1])
    ph = jnp.asarray(phases)[:, None]
    row1 = jnp.where(ph == 1, o1, centre)
    row2 = jnp.where(ph == 1, o2, centre)
    rows = jnp.stack([row1, row2], 1).reshape(-1, 3)
    w2 = jnp.where(phases == 1, 1.0, 0.0)
    weights = jnp.stack([jnp.ones_like(w2), w2], 1).reshape(-1)
    owner = jnp.repeat(jnp.arange(layout.num_wheels), 2)
    return rows, weights, owner


class TripleRaceMotion(eqx.Module):
    """Least-squares motion and slip of a triple-race contact set."""

    Omega: jax.Array
    slip_ratios: jax.Array  # (2·wheels,), 0 for inactive rows
    active: jax.Array  # (2·wheels,) bool
    slip_indicator: jax.Array
    num_contacts: jax.Array


def triple_race_motion(layout: Layout, wheel_speeds, phases) -> TripleRaceMotion:
    """Ω in the least-squares sense over the active contacts, and their slip (eqs. 2.79, 2.28,
    2.35-2.36)."""
    rows, w, owner = contact_set(layout, phases)
    speeds = jnp.asarray(wheel_speeds)
    V = (layout.wheel_radii * speeds)[owner]
    Om, _ = least_squares_solve(rows, V / layout.sphere_radius, w)
    dv = V - layout.sphere_radius * rows @ Om
    s = safe_ratio(dv, V) * w
    ss = jnp.sum(s**2)
    S = jnp.where(ss > 0, jnp.sqrt(jnp.where(ss > 0, ss, 1.0)), 0.0)
    return TripleRaceMotion(Om, s, w > 0, S, jnp.sum(w).astype(jnp.int32))


class TripleRaceCondition(eqx.Module):
    """Eqs. 2.83-2.86: `contacts_dependent` (det[R̂ᵢ] ≈ 0), `induced_independent`
    (det[Ω̂ᵢ + cot α v̂ᵢ] ≠ 0) and `no_slip` (both)."""

    det_contact_dirs: jax.Array
    det_rows: jax.Array
    contacts_dependent: jax.Array
    induced_independent: jax.Array
    no_slip: jax.Array


def triple_race_condition(layout: Layout) -> TripleRaceCondition:
    """Whether a triple-race layout moves without slip: its contacts dependent and its
    induced directions independent (eqs. 2.83-2.86, `TripleRaceCondition`)."""
    Rh = layout.contact_dirs
    A = constraint_rows(layout)
    dR = jnp.linalg.det(Rh[:3]) if Rh.shape[0] == 3 else jnp.sqrt(jnp.linalg.det(Rh.T @ Rh))
    dA = jnp.linalg.det(A[:3]) if A.shape[0] == 3 else jnp.sqrt(jnp.linalg.det(A.T @ A))
    dep = _gram_measure(Rh.T @ Rh) < 1e-6
    ind = _gram_measure(A.T @ A) >= SINGULAR_TOL
    return TripleRaceCondition(dR, dA, dep, ind, jnp.logical_and(dep, ind))


def all_phase_motions(layout: Layout, wheel_speeds):
    """Motion for every one of the 2ⁿ phase combinations (3 to 6 contacts for n = 3)."""
    n = layout.num_wheels
    combos = jnp.array([[(k >> i) & 1 for i in range(n)] for k in range(2**n)], dtype=jnp.int32)
    return combos, jax.vmap(lambda p: triple_race_motion(layout, wheel_speeds, p))(combos)
