"""Velocity kinematics of a sphere driven by n omnidirectional wheels (thesis §2.1, §2.2.4).

For each contact the no-slip condition in the actuation direction is (eq. 2.118)

    (Ω̂ᵢ + cot αᵢ v̂ᵢ) · Ω = (rᵢ / R) ωᵢ,

which reduces to eq. 2.12 for standard wheels (α = 90°). Stacking the rows aᵢ = Ω̂ᵢ + cot αᵢ v̂ᵢ
gives [A] Ω = [r] ω / R (eqs. 2.13, 2.24, 2.119). The inverse Jacobian is
J⁻¹ = R [r]⁻¹ [A] (eqs. 2.22, 2.27) and the forward Jacobian is the exact inverse for
n = 3 (eqs. 2.19, 2.121) or the least-squares one (eq. 2.31) for n > 3; both are
J = ([A]ᵀ[A])⁻¹[A]ᵀ[r] / R.

Singular layouts (e.g. Mecanum α = 45° on the orthogonal layout, eq. 2.127) are reported by
`no_slip_condition` through a flag and status code; the Jacobian stays finite there (a
Tikhonov-regularised minimum-norm solve is substituted with the double-where trick, so
gradients elsewhere are untouched).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from ._custom_types import Array, Float, Int
from ._layout import Layout
from ._status import Status
from ._status import status_message as _status_message

#: Layouts whose scale-free singularity measure falls below this are flagged singular.
SINGULAR_TOL = 1e-9
#: Condition numbers above this are flagged ill-conditioned (`Status.ILL_CONDITIONED`).
ILL_CONDITIONED = 1e6

# the shared status codes (`atlasjax._status.Status`)
STATUS_OK = int(Status.OK)
STATUS_SINGULAR = int(Status.SINGULAR)
STATUS_ILL_CONDITIONED = int(Status.ILL_CONDITIONED)
STATUS_NONFINITE = int(Status.NONFINITE)


def cot(x):
    return jnp.cos(x) / jnp.sin(x)


def constraint_rows(layout: Layout, contact_dirs=None) -> Float[Array, "wheels 3"]:
    """Rows aᵢ = R̂ᵢ × v̂ᵢ + cot αᵢ v̂ᵢ of the no-slip system (eqs. 2.11, 2.118).

    `contact_dirs` overrides R̂ᵢ (used for shifted dual/triple-race contact points, eq. 2.53).
    """
    Rh = layout.contact_dirs if contact_dirs is None else contact_dirs
    vh = layout.actuation_dirs
    return jnp.cross(Rh, vh) + cot(layout.roller_angles)[:, None] * vh


def rolling_directions(layout: Layout) -> Float[Array, "wheels 3"]:
    """dᵢ = v̂ᵢ − cot αᵢ (R̂ᵢ × v̂ᵢ): R aᵢ·Ω = (Ω × R R̂ᵢ)·dᵢ for the rows aᵢ of
    `constraint_rows` (eq. 2.118), so the no-slip condition of a wheel whose sphere centre
    moves with velocity Ṙ_c reads R aᵢ·Ω = rᵢ ωᵢ − dᵢ·Ṙ_c (d = v̂ for standard wheels)."""
    vh = layout.actuation_dirs
    axle = jnp.cross(layout.contact_dirs, vh)
    return vh - cot(layout.roller_angles)[:, None] * axle


def inverse_jacobian(layout: Layout, rows=None) -> Float[Array, "wheels 3"]:
    """J⁻¹ = R [r]⁻¹ [A] so that ω = J⁻¹ Ω (eqs. 2.22, 2.27, inverse of 2.121)."""
    A = constraint_rows(layout) if rows is None else rows
    return layout.sphere_radius * A / layout.wheel_radii[:, None]


def _gram_measure(G):
    """Scale-free singularity measure sqrt(det G) / (tr G / 3)^{3/2} ∈ [0, 1] of a 3×3 Gram
    matrix (= |det A| / rms-row-norm³ for n = 3); smooth, no SVD."""
    tr = jnp.trace(G) / 3.0
    det = jnp.linalg.det(G)
    pos = (det > 0) & (tr > 0)  # a zero matrix (no rows, zero weights) is singular: 0, not 0/0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, det, 1.0)) / jnp.where(pos, tr, 1.0) ** 1.5, 0.0)


def least_squares_solve(rows, rhs, weights=None):
    """Solve [A] Ω = b in the (weighted) least-squares sense, finite even when singular.

    **Arguments:** `rows` (m, 3), `rhs` (m,) or (m, k), optional `weights` (m,).
    **Returns:** `(Omega, singular)`.
    """
    w = jnp.ones(rows.shape[0], rows.dtype) if weights is None else weights
    G = rows.T @ (w[:, None] * rows)
    b = rows.T @ (w.reshape((-1,) + (1,) * (rhs.ndim - 1)) * rhs)
    singular = _gram_measure(G) < SINGULAR_TOL
    eps = 1e-12 * jnp.trace(G) + 1e-300
    G_safe = jnp.where(singular, G + eps * jnp.eye(3, dtype=G.dtype), G)
    return _solve_sym3(G_safe, b), singular


def _solve_sym3(G, b):
    """Solve G x = b for the symmetric positive (semi)definite 3×3 Gram matrix above by a
    closed-form LDLᵀ factorisation (no pivoting needed for SPD matrices; backward stable
    like LU): elementwise under `vmap`, where a batched LAPACK `solve` costs a kernel call
    per layout (on 2 cores about 0.4 µs, more than the rest of J, S and ξ together for 10⁶
    layouts). Tested against `jnp.linalg.solve` up to condition numbers of 1e12."""
    a, bb, c = G[0, 0], G[0, 1], G[0, 2]
    d, e, f = G[1, 1], G[1, 2], G[2, 2]
    tiny = 1e-300
    d0 = jnp.where(jnp.abs(a) > tiny, a, tiny)
    l10, l20 = bb / d0, c / d0
    d1 = d - l10 * bb
    d1 = jnp.where(jnp.abs(d1) > tiny, d1, tiny)
    l21 = (e - l20 * bb) / d1
    d2 = f - l20 * c - l21 * l21 * d1
    d2 = jnp.where(jnp.abs(d2) > tiny, d2, tiny)
    # L y = b, D z = y, Lᵀ x = z
    y0 = b[0]
    y1 = b[1] - l10 * y0
    y2 = b[2] - l20 * y0 - l21 * y1
    x2 = y2 / d2
    x1 = y1 / d1 - l21 * x2
    x0 = y0 / d0 - l10 * x1 - l20 * x2
    return jnp.stack([x0, x1, x2])


def jacobian(layout: Layout, rows=None) -> Float[Array, "3 wheels"]:
    """Forward Jacobian J with Ω = J ω (eq. 2.19 / 2.121 for n = 3, eq. 2.31 for n > 3)."""
    A = constraint_rows(layout) if rows is None else rows
    J, _ = least_squares_solve(A, jnp.diag(layout.wheel_radii) / layout.sphere_radius)
    return J


def forward_kinematics(layout: Layout, wheel_speeds, rows=None) -> Float[Array, 3]:
    """Sphere angular velocity Ω [rad/s] from wheel speeds ω [rad/s] (eq. 2.17 / 2.30)."""
    A = constraint_rows(layout) if rows is None else rows
    b = layout.wheel_radii * jnp.asarray(wheel_speeds) / layout.sphere_radius
    Om, _ = least_squares_solve(A, b)
    return Om


def inverse_kinematics(layout: Layout, Omega, rows=None) -> Float[Array, " wheels"]:
    """Wheel speeds ω = J⁻¹ Ω that produce Ω without kinematic slip (eqs. 2.23, 2.27)."""
    return inverse_jacobian(layout, rows) @ jnp.asarray(Omega)


def slip_velocities(layout: Layout, wheel_speeds, Omega=None, rows=None):
    """Actuation-direction slip velocities ΔVᵢ = rᵢωᵢ − R aᵢ·Ω [m/s] (eq. 2.34 generalised
    with eq. 2.118); Ω defaults to the least-squares forward kinematics (eq. 2.33)."""
    A = constraint_rows(layout) if rows is None else rows
    w = jnp.asarray(wheel_speeds)
    if Omega is None:
        Omega = forward_kinematics(layout, w, A)
    return layout.wheel_radii * w - layout.sphere_radius * (A @ Omega)


def slip_ratios(layout: Layout, wheel_speeds, Omega=None, rows=None):
    """Slip ratios Sᵢ = ΔVᵢ / (rᵢ ωᵢ) (eq. 2.35).

    The ratio is undefined for a stopped wheel; for wheels whose speed is below 1e-9 of the
    fastest wheel's, Sᵢ is reported as 0 (use `slip_velocities` for the dimensional slip).
    Finite gradients everywhere.
    """
    w = jnp.asarray(wheel_speeds)
    dv = slip_velocities(layout, w, Omega, rows)
    V = layout.wheel_radii * w
    return safe_ratio(dv, V)


def safe_ratio(num, den):
    """num / den, with 0 where |den| is below 1e-9 of max|den| (double-where, finite grads)."""
    small = jnp.abs(den) <= 1e-9 * jnp.max(jnp.abs(den)) + 1e-300
    return jnp.where(small, 0.0, num / jnp.where(small, 1.0, den))


def slip_indicator(layout: Layout, wheel_speeds, Omega=None, rows=None):
    """Overall slip indicator S = sqrt(Σ Sᵢ²) (eq. 2.36), smooth at S = 0."""
    s = slip_ratios(layout, wheel_speeds, Omega, rows)
    ss = jnp.sum(s**2)
    pos = ss > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, ss, 1.0)), 0.0)


def master_slave_speeds(layout: Layout, master_speeds, masters=(0, 1, 2)):
    """Wheel speeds of a master-slave scheme (§2.1.3, eq. 2.109): the three `masters` set Ω,
    every other wheel is driven at the speed that makes its slip zero.

    **Returns:** `(wheel_speeds (wheels,), Omega (3,))`.
    """
    masters = tuple(int(m) for m in masters)
    if len(masters) != 3 or len(set(masters)) != 3:
        raise ValueError(f"`masters` must name 3 distinct wheels, got {masters}.")
    if max(masters) >= layout.num_wheels or min(masters) < 0:
        raise ValueError(f"`masters` {masters} out of range for {layout.num_wheels} wheels.")
    A = constraint_rows(layout)
    idx = jnp.array(masters)
    Am = A[idx]
    b = layout.wheel_radii[idx] * jnp.asarray(master_speeds) / layout.sphere_radius
    Om, _ = least_squares_solve(Am, b)
    return inverse_kinematics(layout, Om, A), Om


class KinematicCondition(eqx.Module):
    """No-slip / singularity report of a layout (eqs. 2.15, 2.31, 2.127, 2.132).

    - `determinant`: det[A] for n = 3 (eqs. 2.48, 2.127, 2.132; sign as printed in the
      thesis' row order), sqrt(det [A]ᵀ[A]) for n > 3.
    - `measure`: scale-free singularity measure in [0, 1] (1 = isotropic).
    - `singular_values`: of the Jacobian J [rad/s per rad/s], descending.
    - `condition_number`: σ_max/σ_min of J (inf when singular).
    - `isotropy`: 3 / (‖A‖_F ‖A⁺‖_F) in (0, 1], smooth (1 iff all σ equal).
    - `sigma_min_lower`: smooth lower bound 1/sqrt(tr(AᵀA)⁻¹) on σ_min of [A].
    - `no_slip`: bool, the layout admits slip-free motion (non-singular).
    - `status`: int code (0 ok, 1 singular, 2 ill-conditioned, 3 non-finite).
    """

    determinant: Float[Array, ""]
    measure: Float[Array, ""]
    singular_values: Float[Array, 3]
    condition_number: Float[Array, ""]
    isotropy: Float[Array, ""]
    sigma_min_lower: Float[Array, ""]
    no_slip: Array
    status: Int[Array, ""]


def no_slip_condition(layout: Layout, rows=None) -> KinematicCondition:
    """Evaluate the no-slip (non-singularity) condition of a layout (eqs. 2.15, 2.31)."""
    A = constraint_rows(layout) if rows is None else rows
    G = A.T @ A
    if A.shape[0] == 3:
        det = jnp.linalg.det(A)
    else:
        dG = jnp.linalg.det(G)
        det = jnp.where(dG > 0, jnp.sqrt(jnp.where(dG > 0, dG, 1.0)), 0.0)
    measure = _gram_measure(G)
    singular = measure < SINGULAR_TOL
    J = jacobian(layout, A)
    sv = jnp.linalg.svd(jax.lax.stop_gradient(J), compute_uv=False)
    cond = jnp.where(singular, jnp.inf, sv[0] / jnp.where(singular, 1.0, sv[-1]))
    G_safe = jnp.where(singular, jnp.eye(3, dtype=G.dtype), G)
    tr_inv = jnp.trace(jnp.linalg.inv(G_safe))
    iso = jnp.where(singular, 0.0, 3.0 / jnp.sqrt(jnp.trace(G) * tr_inv))
    smin = jnp.where(singular, 0.0, 1.0 / jnp.sqrt(tr_inv))
    finite = jnp.all(jnp.isfinite(A))
    status = jnp.where(
        ~finite,
        STATUS_NONFINITE,
        jnp.where(
            singular,
            STATUS_SINGULAR,
            jnp.where(cond > ILL_CONDITIONED, STATUS_ILL_CONDITIONED, STATUS_OK),
        ),
    )
    return KinematicCondition(
        determinant=det,
        measure=measure,
        singular_values=sv,
        condition_number=cond,
        isotropy=iso,
        sigma_min_lower=smin,
        no_slip=jnp.logical_and(~singular, finite),
        status=status.astype(jnp.int32),
    )


def status_message(code) -> str:
    """Human-readable message for a status code (`Status`)."""
    return _status_message(code)
