"""Per-part sizing over the motion envelope: the critical preload P* of a part and the
wheel torque and speed it needs at a given preload (thesis §3.2, eqs. 3.20, 3.29,
3.37-3.40).

For a part (one draw of the tolerance model) and a load case (Ω, Ω̇) the contacts must
supply the torque I_O Ω̇ + Ω × I_O Ω − τ_res(N) − M_s c × g (eq. 3.40), so the traction
multipliers are λ = T_λ(…) with T_λ the traction map (least-norm for n > 3). The static
normal forces are N(P) = N_g + P n_c (eq. 3.37 with a preload P along û), and the rolling
(eq. 3.20) and spin (eq. 3.29) resistances are linear in N (for N ≥ 0), so
λ(P) = c + P d is affine in P. The centre of mass may sit anywhere within r of the
centre, inertial frame; its term −M_s T_λ,ᵢ·(c × g) = −M_s c·(g × T_λ,ᵢ) is at most
e_i = M_s r |g × T_λ,ᵢ| in magnitude, attained for some c. Contact i holds in a case when
|λᵢ| / sin αᵢ ≤ μᵢ Nᵢ (the kinetic-slip margin of `kinetic_slip_margin`), for every
admissible c:

    |cᵢ + P dᵢ| + eᵢ ≤ μᵢ sin αᵢ (N_g,ᵢ + P n_c,ᵢ),

two linear inequalities in P. Their feasible set is an interval, so the part's critical
preload P* (the smallest P ≥ 0 that holds every contact in every case) is the largest of
the lower ends, or +∞ when the intervals do not meet (no preload holds the part). A part
slips at preload P exactly when P < P*.

At a preload P the wheel torque is Tᵢ = rᵢ λᵢ + I_w,ᵢ ω̇ᵢ + Nᵢ l_r,ᵢ sgn ωᵢ (eq. 3.39,
`wheel_torques`), with the centre-of-mass term adding at most rᵢ eᵢ to |Tᵢ|; the part
needs T* = max over cases and wheels of |Tᵢ|, and ω* = max |ωᵢ|, ωᵢ = (R/rᵢ)(A Ω)ᵢ.

Everything is jit/vmap-safe; `sample_*` evaluate chunks of parts drawn by index from the
tolerance model (`UncertaintyModel.draw`: part i from `fold_in(key, i)`).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._contact import smooth_sign
from .._custom_types import Array
from .._dynamics import (
    inertia_about_centre,
    kinetic_slip_margin,
    preload_response,
    resisting_torque,
    static_normal_forces,
    traction_forces,
    traction_map,
)
from .._kinematics import constraint_rows
from .._params import PlatformParams
from .._steady_state import worst_phase_vibration
from .envelope import Envelope

_IDENTITY = jnp.array([1.0, 0.0, 0.0, 0.0])


class PartLoads(eqx.Module):
    """What one part needs over the envelope, affine in the preload P [N]:
    λ = `c` + P `d` (cases, wheels) without the centre-of-mass term, `e` (wheels) its
    largest magnitude, N = `Ng` + P `nc` (wheels), and the wheel speeds `w` and
    accelerations `w_dot` (cases, wheels) [rad/s, rad/s²]; `ripple` (wheels) [N]: a
    normal-force drop the friction must survive on top (the roller gaps' vibration, 0 when
    not included; the resistances keep the static N, which is conservative)."""

    c: Array
    d: Array
    e: Array
    Ng: Array
    nc: Array
    w: Array
    w_dot: Array
    ripple: Array


def unit_resistances(params: PlatformParams, Omega) -> Array:
    """(wheels, 3): the resisting torque (eqs. 3.20, 3.29) per newton of normal force at
    each contact, so τ_res(N) = Uᵀ N for N ≥ 0."""
    n = params.num_wheels
    return jax.vmap(lambda e: resisting_torque(params, Omega, e))(jnp.eye(n, dtype=Omega.dtype))


def part_loads(params: PlatformParams, env: Envelope, direction, ripple=None) -> PartLoads:
    """The affine loads of one part (module docstring); `direction` is the unit preload
    direction û (fixed by the mechanism, not by the part); `ripple` (wheels) [N] the
    normal-force drop to survive (default none)."""
    lay = params.layout
    zero = jnp.zeros(3, dtype=direction.dtype)
    p0 = eqx.tree_at(lambda p: (p.preload, p.com_offset), params, (direction, zero))
    Ng, nc = preload_response(p0)
    T = traction_map(params)  # (n, 3)
    I_O = inertia_about_centre(params, _IDENTITY.astype(direction.dtype))
    need = env.omega_dot @ I_O.T + jnp.cross(env.omega, env.omega @ I_O.T)  # (C, 3)
    U = jax.vmap(unit_resistances, (None, 0))(params, env.omega)  # (C, n, 3)
    tau_g = jnp.einsum("cnk,n->ck", U, Ng)
    tau_c = jnp.einsum("cnk,n->ck", U, nc)
    c = (need - tau_g) @ T.T
    d = -tau_c @ T.T
    r_eff = env.com_offset_max + jnp.linalg.norm(params.com_offset)
    e = params.sphere_mass * r_eff * jnp.linalg.norm(jnp.cross(params.gravity, T), axis=-1)
    A = constraint_rows(lay)
    ratio = lay.sphere_radius / lay.wheel_radii
    w = (env.omega @ A.T) * ratio
    w_dot = (env.omega_dot @ A.T) * ratio
    ripple = jnp.zeros_like(Ng) if ripple is None else jnp.broadcast_to(ripple, Ng.shape)
    return PartLoads(c, d, e, Ng, nc, w, w_dot, ripple)


def slip_inequalities(params: PlatformParams, loads: PartLoads) -> tuple[Array, Array]:
    """(coef, rhs) (2 cases, wheels): contact i holds in a case at preload P exactly when
    coef · P ≥ rhs for both signs of its traction (module docstring)."""
    s = params.friction * jnp.sin(params.layout.roller_angles)
    a, b = s * (loads.Ng - loads.ripple), s * loads.nc
    coef = jnp.concatenate([b - loads.d, b + loads.d])
    rhs = jnp.concatenate([loads.c + loads.e - a, -loads.c + loads.e - a])
    return coef, rhs


def critical_preload(params: PlatformParams, loads: PartLoads) -> Array:
    """P* [N]: the smallest preload ≥ 0 holding every contact in every case (+∞ if none)."""
    coef, rhs = slip_inequalities(params, loads)
    s = params.friction * jnp.sin(params.layout.roller_angles)
    b = s * loads.nc
    tiny = 1e-12 * (jnp.max(jnp.abs(b)) + jnp.max(jnp.abs(loads.d)))
    pos, neg = coef > tiny, coef < -tiny
    lo = jnp.max(jnp.where(pos, rhs / jnp.where(pos, coef, 1.0), -jnp.inf))
    hi = jnp.min(jnp.where(neg, rhs / jnp.where(neg, coef, 1.0), jnp.inf))
    never = jnp.any(~pos & ~neg & (rhs > 1e-9))
    P = jnp.maximum(lo, 0.0)
    return jnp.where((P <= hi) & ~never, P, jnp.inf)


def wheel_torques_at(params: PlatformParams, loads: PartLoads, preload, N) -> Array:
    """(cases, wheels) [N m]: Tᵢ = rᵢ λᵢ + I_w,ᵢ ω̇ᵢ + Nᵢ l_r,ᵢ sgn ωᵢ (eq. 3.39) at `preload`,
    with the normal forces `N` given (the resistances' N ≥ 0), without the centre-of-mass
    term."""
    lam = loads.c + preload * loads.d
    roll = N * params.rolling_arm * smooth_sign(loads.w, params.sign_sharpness)
    return params.layout.wheel_radii * lam + params.wheel_inertias * loads.w_dot + roll


def torque_and_speed(params: PlatformParams, loads: PartLoads, preload) -> tuple[Array, Array]:
    """(T* [N m], ω* [rad/s]): the largest wheel torque and speed the part needs over the
    envelope at `preload` (module docstring; eq. 3.39)."""
    lay = params.layout
    T = wheel_torques_at(params, loads, preload, jnp.maximum(loads.Ng + preload * loads.nc, 0.0))
    T_max = jnp.max(jnp.abs(T) + lay.wheel_radii * loads.e)
    return T_max, jnp.max(jnp.abs(loads.w))


def direct_slip(params: PlatformParams, env: Envelope, direction, preload) -> Array:
    """Whether a part slips at `preload`, by plain evaluation (independent of the affine
    form above): the part's own centre-of-mass offset (identity attitude), static normal
    forces at F_ext = P û (eq. 3.37), tractions from `traction_forces` (eq. 3.40) and the
    kinetic-slip margin μᵢNᵢ − |λᵢ|/sin αᵢ of every case. Valid for `com_offset_max` = 0
    (the worst-case centre of mass is the affine form's)."""
    p = eqx.tree_at(lambda q: q.preload, params, preload * direction)
    N0 = static_normal_forces(p)
    q0 = _IDENTITY.astype(direction.dtype)
    zero = jnp.zeros(3, dtype=direction.dtype)

    def case(om, omd):
        lam = traction_forces(p, q0, om, omd, zero, N0=N0)
        return jnp.min(kinetic_slip_margin(p, N0, lam))

    margins = jax.vmap(case)(env.omega, env.omega_dot)
    return jnp.min(margins) < 0.0


def _part(model, key, i):
    return model.apply(model.draw(key, i))


@eqx.filter_jit
def sample_critical_preloads(model, env, direction, key, indices, ripple=None):
    """P* of the parts `indices` of `model` (vmapped); `ripple` as in `part_loads`."""

    def one(i):
        p = _part(model, key, i)
        return critical_preload(p, part_loads(p, env, direction, ripple))

    return jax.vmap(one)(indices)


@eqx.filter_jit
def sample_torques(model, env, direction, preload, key, indices):
    """(T*, ω*) of the parts `indices` at `preload` (vmapped)."""

    def one(i):
        p = _part(model, key, i)
        return torque_and_speed(p, part_loads(p, env, direction), preload)

    return jax.vmap(one)(indices)


@eqx.filter_jit
def sample_direct_slip(model, env, direction, preload, key, indices):
    """`direct_slip` of the parts `indices` at `preload` (vmapped)."""
    return jax.vmap(lambda i: direct_slip(_part(model, key, i), env, direction, preload))(indices)


@eqx.filter_jit
def sample_vibration_peaks(model, wheel_speeds, key, indices):
    """Each part's largest worst-phase steady-state peak [m] (`worst_phase_vibration`) over
    the rows of `wheel_speeds` (speeds, wheels): the commanded speeds of the nominal
    layout, which the built part is driven at (vmapped over parts and speeds)."""

    def one(i):
        p = _part(model, key, i)
        return jnp.max(jax.vmap(lambda w: worst_phase_vibration(p, w).peak_m)(wheel_speeds))

    return jax.vmap(one)(indices)


def chunked(fn, samples: int, chunk: int, *args, **kwargs) -> tuple[np.ndarray, ...]:
    """`fn(*args, indices, **kwargs)` over 0…samples−1 in chunks of `chunk` (the last one
    padded, so every chunk has one shape and compiles once); outputs concatenated on the
    host."""
    outs = []
    chunk = max(1, min(chunk, samples))
    for start in range(0, samples, chunk):
        idx = jnp.arange(start, start + chunk)
        r = fn(*args, idx, **kwargs)
        r = r if isinstance(r, tuple) else (r,)
        m = min(chunk, samples - start)
        outs.append([np.asarray(x)[:m] for x in r])
    return tuple(np.concatenate([o[j] for o in outs]) for j in range(len(outs[0])))
