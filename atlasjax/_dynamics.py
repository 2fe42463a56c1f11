"""Rigid-body dynamics of the sphere, wheels and platform (thesis §3.2, eqs. 3.37-3.46).

The no-slip constraints R aᵢ·Ω = rᵢ ωᵢ (eq. 2.118) are imposed with Lagrange multipliers
λᵢ, the traction force of wheel i on the sphere measured along v̂ᵢ. The sphere feels the
torque R [A]ᵀλ (eq. 3.40: Σ fᵢ × Rᵢ), wheel i the reaction −rᵢλᵢ (eq. 3.39). Eliminating λ:

    (I_O + R² [A]ᵀ diag(I_w / r²) [A]) Ω̇ = R [A]ᵀ diag(1/r) T − Ω × I_O Ω − τ_res + τ_com,

with I_O the inertia about the geometric centre in the inertial frame, τ_res the rolling
(eq. 3.20) and spin (eq. 3.29) resistances and τ_com = M_s c × (g − a_l) the moment of
gravity and platform acceleration on an offset centre of mass. For n > 3 wheels the same
equation holds (the wheels are slaved to Ω, §2.1.3). For isotropic [I_s] and no resistance
the multipliers at the friction limit reproduce eq. 3.46.

The traction force has magnitude |λᵢ| / sin αᵢ (it is perpendicular to the free-rolling
direction, eq. 2.113), so kinetic slip is avoided when μᵢ Nᵢ ≥ |λᵢ| / sin αᵢ.
The translational platform carries the sphere: R̈_l = P / M_T (eq. 3.38 with eq. 3.37).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from ._contact import smooth_abs, smooth_sign
from ._kinematics import constraint_rows, forward_kinematics
from ._metrics import safe_norm
from ._params import PlatformParams
from ._quaternion import quat_to_matrix


def inertia_about_centre(params: PlatformParams, q):
    """[I_s] rotated to the inertial frame: R(q) [I_s] R(q)ᵀ."""
    Rm = quat_to_matrix(q)
    return Rm @ params.sphere_inertia @ Rm.T


def effective_inertia(params: PlatformParams, q):
    """I_O + R² [A]ᵀ diag(I_w / r²) [A]: sphere plus reflected wheel inertia [kg m²]."""
    lay = params.layout
    A = constraint_rows(lay)
    refl = params.wheel_inertias / lay.wheel_radii**2
    return inertia_about_centre(params, q) + lay.sphere_radius**2 * A.T @ (refl[:, None] * A)


def static_normal_forces(params: PlatformParams):
    """Static normal forces N⁰ [N] from Σ Nᵢ R̂ᵢ = F_ext + M_s g (eq. 3.37 at rest);
    least-norm for n > 3. Positive means compression (the sphere rests on the wheel)."""
    Rh = params.layout.contact_dirs
    F = params.preload + params.sphere_mass * params.gravity
    if Rh.shape[0] == 3:
        return jnp.linalg.solve(Rh.T, F)
    return Rh @ jnp.linalg.solve(Rh.T @ Rh, F)


def preload_response(params: PlatformParams):
    """`(N_g, n_c)`: static normal forces without preload (gravity only) and the normal forces
    per newton of preload along the preload direction û — the configured `preload` direction,
    else Σ R̂ᵢ (pressing the sphere onto the wheels) — so N⁰(P) = N_g + P n_c (eq. 3.37)."""
    Rh = params.layout.contact_dirs
    d = params.preload
    dn = safe_norm(d)
    default = jnp.sum(Rh, 0)
    u = jnp.where(dn > 0, d / jnp.where(dn > 0, dn, 1.0), default / safe_norm(default))
    Ng = static_normal_forces(eqx.tree_at(lambda p: p.preload, params, jnp.zeros(3)))
    if Rh.shape[0] == 3:
        nc = jnp.linalg.solve(Rh.T, u)
    else:
        nc = Rh @ jnp.linalg.solve(Rh.T @ Rh, u)
    return Ng, nc


def resisting_torque(params: PlatformParams, Omega, normal_forces):
    """Total resisting moment on the sphere: rolling (eq. 3.20) and spin (eq. 3.29), smooth
    signs (docs/model.md F10); both oppose the motion."""
    lay = params.layout
    N = jnp.maximum(normal_forces, 0.0)
    eps = params.sign_sharpness
    Om_hat = lay.induced_dirs
    roll = (N * params.rolling_arm * smooth_sign(Om_hat @ Omega, eps))[:, None] * Om_hat
    spin = (params.friction * N * params.spin_lever * smooth_sign(lay.contact_dirs @ Omega, eps))[
        :, None
    ] * lay.contact_dirs
    return -jnp.sum(roll + spin, axis=0)


def com_torque(params: PlatformParams, q, platform_accel):
    """Moment about the geometric centre of gravity and platform acceleration acting on an
    offset centre of mass: M_s (R(q) c) × (g − a_l)."""
    c = quat_to_matrix(q) @ params.com_offset
    return params.sphere_mass * jnp.cross(c, params.gravity - platform_accel)


def wheel_rolling_torque(params: PlatformParams, wheel_speeds, normal_forces):
    """Rolling-resistance moment on each wheel, N l_r sgn(ωᵢ) (eq. 3.39)."""
    N = jnp.maximum(normal_forces, 0.0)
    return N * params.rolling_arm * smooth_sign(wheel_speeds, params.sign_sharpness)


def torque_drive_acceleration(params: PlatformParams, q, Omega, torques, platform_accel):
    """Ω̇ [rad/s²] under wheel torques T [N m] (eqs. 3.39-3.40 with eq. 2.118)."""
    lay = params.layout
    A = constraint_rows(lay)
    N0 = static_normal_forces(params)
    w = (lay.sphere_radius / lay.wheel_radii) * (A @ Omega)
    T_eff = torques - wheel_rolling_torque(params, w, N0)
    I_O = inertia_about_centre(params, q)
    rhs = (
        lay.sphere_radius * A.T @ (T_eff / lay.wheel_radii)
        - jnp.cross(Omega, I_O @ Omega)
        + resisting_torque(params, Omega, N0)
        + com_torque(params, q, platform_accel)
    )
    return jnp.linalg.solve(effective_inertia(params, q), rhs)


def traction_map(params: PlatformParams):
    """The matrix that takes the torque the contacts must supply to the traction multipliers
    (eq. 3.40 solved for λ; least-norm for n > 3): λ = T_λ need. Depends on the layout only,
    so simulations factor it once."""
    lay = params.layout
    A = constraint_rows(lay)
    if A.shape[0] == 3:
        return jnp.linalg.inv(lay.sphere_radius * A.T)
    return A @ jnp.linalg.inv(A.T @ A) / lay.sphere_radius


def traction_forces(
    params: PlatformParams, q, Omega, Omega_dot, platform_accel, *, N0=None, tmap=None
):
    """Traction multipliers λᵢ [N] along v̂ᵢ needed to produce (Ω, Ω̇) (eq. 3.40 solved for the
    contact forces; least-norm for n > 3). `N0` (`static_normal_forces`) and `tmap`
    (`traction_map`) may be passed precomputed."""
    N0 = static_normal_forces(params) if N0 is None else N0
    I_O = inertia_about_centre(params, q)
    need = (
        I_O @ Omega_dot
        + jnp.cross(Omega, I_O @ Omega)
        - resisting_torque(params, Omega, N0)
        - com_torque(params, q, platform_accel)
    )
    return (traction_map(params) if tmap is None else tmap) @ need


def wheel_torques(params: PlatformParams, q, Omega, Omega_dot, platform_accel):
    """Actuation torques Tᵢ [N m] for a prescribed motion (inverse dynamics, eq. 3.39)."""
    lay = params.layout
    A = constraint_rows(lay)
    lam = traction_forces(params, q, Omega, Omega_dot, platform_accel)
    w = (lay.sphere_radius / lay.wheel_radii) * (A @ Omega)
    w_dot = (lay.sphere_radius / lay.wheel_radii) * (A @ Omega_dot)
    N0 = static_normal_forces(params)
    return (
        lay.wheel_radii * lam + params.wheel_inertias * w_dot + wheel_rolling_torque(params, w, N0)
    )


def traction_from_torques(params: PlatformParams, q, Omega, torques, platform_accel):
    """λᵢ from the wheel equation (eq. 3.39): λ = (T − T_r − I_w ω̇) / r."""
    lay = params.layout
    A = constraint_rows(lay)
    Om_dot = torque_drive_acceleration(params, q, Omega, torques, platform_accel)
    w = (lay.sphere_radius / lay.wheel_radii) * (A @ Omega)
    w_dot = (lay.sphere_radius / lay.wheel_radii) * (A @ Om_dot)
    N0 = static_normal_forces(params)
    T_eff = torques - wheel_rolling_torque(params, w, N0)
    return (T_eff - params.wheel_inertias * w_dot) / lay.wheel_radii


def minimum_normal_forces(params: PlatformParams, traction, sharpness=None):
    """Normal forces at the friction limit, Nᵢ = |λᵢ| / (μᵢ sin αᵢ) [N] (eq. 3.46 with the
    absolute value, docs/model.md F12; smooth |·| with `sharpness` in N, default 1e-9 N)."""
    s = 1e-9 if sharpness is None else sharpness
    return smooth_abs(traction, s) / (params.friction * jnp.sin(params.layout.roller_angles))


def normal_forces_eq_3_46(params: PlatformParams, torques):
    """Eq. 3.46 as printed (signed): {N} = ([I_w] R² [r_w]⁻¹ [I_s]⁻¹ [Ω]ᵀ[Ω] [μ] + [r_w][μ])⁻¹ {T}.

    [Ω] has the induced directions Ω̂ᵢ as columns; valid for standard wheels, isotropic
    sphere inertia, no resistance (the conditions of its derivation).
    """
    lay = params.layout
    Om = lay.induced_dirs.T
    Iw = jnp.diag(params.wheel_inertias)
    rw_inv = jnp.diag(1.0 / lay.wheel_radii)
    mu = jnp.diag(params.friction)
    Is_inv = jnp.linalg.inv(params.sphere_inertia)
    M = Iw @ (lay.sphere_radius**2 * rw_inv) @ (Om.T @ Is_inv @ Om) @ mu
    M = M + jnp.diag(lay.wheel_radii) @ mu
    return jnp.linalg.solve(M, torques)


def preload_for_friction_limit(params: PlatformParams, q, Omega, Omega_dot, platform_accel):
    """External force F_ext [N] on the sphere that puts every contact exactly at its friction
    limit (the intent of eq. 3.45), derived from the sphere's force balance (eq. 3.37):

        F_ext = M_s (a_l − g) − Σ λᵢ t̂ᵢ + Σ N_min,ᵢ R̂ᵢ,

    with t̂ᵢ = v̂ᵢ + cot αᵢ (v̂ᵢ × R̂ᵢ) the traction direction (|t̂ᵢ| = 1/sin αᵢ) and
    N_min from `minimum_normal_forces`. The printed eq. 3.45 is dimensionally inconsistent
    (an R² factor outside the inverse) and carries a factor M_s/(M_T − M_s); see
    docs/model.md. Verified against a direct solve of eq. 3.37 in the tests.
    """
    lay = params.layout
    lam = traction_forces(params, q, Omega, Omega_dot, platform_accel)
    Nmin = minimum_normal_forces(params, lam)
    t_dir = traction_directions(params)
    return (
        params.sphere_mass * (platform_accel - params.gravity)
        - t_dir.T @ lam
        + lay.contact_dirs.T @ Nmin
    )


def traction_directions(params: PlatformParams):
    """t̂ᵢ = v̂ᵢ + cot αᵢ (v̂ᵢ × R̂ᵢ): direction (and 1/sin αᵢ length) of the traction force per
    unit λᵢ; perpendicular to the roller's free-rolling direction (eq. 2.113)."""
    lay = params.layout
    cot = jnp.cos(lay.roller_angles) / jnp.sin(lay.roller_angles)
    return lay.actuation_dirs + cot[:, None] * jnp.cross(lay.actuation_dirs, lay.contact_dirs)


def contact_forces_from_balance(params: PlatformParams, F_ext, traction, platform_accel):
    """Direct solve of the sphere force balance (eq. 3.37) for the normal forces, given the
    external force and the tractions: Σ Nᵢ R̂ᵢ = F_ext + M_s g − M_s a_l + Σ λᵢ t̂ᵢ (n = 3)."""
    lay = params.layout
    rhs = (
        F_ext
        + params.sphere_mass * (params.gravity - platform_accel)
        + traction_directions(params).T @ traction
    )
    return jnp.linalg.solve(lay.contact_dirs.T, rhs)


def kinetic_energy(params: PlatformParams, q, Omega):
    """½ Ωᵀ I_O Ω + ½ Σ I_wᵢ ωᵢ² [J] with the wheels slaved to Ω."""
    lay = params.layout
    w = (lay.sphere_radius / lay.wheel_radii) * (constraint_rows(lay) @ Omega)
    return 0.5 * Omega @ inertia_about_centre(params, q) @ Omega + 0.5 * jnp.sum(
        params.wheel_inertias * w**2
    )


def speed_drive_omega(params: PlatformParams, wheel_speeds):
    """Ω from prescribed wheel speeds (eq. 2.17 / 2.30)."""
    return forward_kinematics(params.layout, wheel_speeds)


def kinetic_slip_margin(params: PlatformParams, normal_forces, traction):
    """μᵢ Nᵢ − |λᵢ| / sin αᵢ [N]: positive when the contact holds (f ≤ μ N, §3.2)."""
    return params.friction * normal_forces - smooth_abs(traction, 1e-9) / jnp.sin(
        params.layout.roller_angles
    )
