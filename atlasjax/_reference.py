"""Monolithic diffrax solve of the full model: the tight-tolerance cross-check of the fast path.

One ODE state holds the rigid part (q, Ω, θ, R_l, V_l) and the reduced vibration state X;
the vector field has the diffrax shape f(t, y, args) and evaluates the excitation e(θ(t))
and ė = e′(θ) θ̇ continuously (no interpolation). It is stiff (the damping on the 0.25 kg
wheels puts an eigenvalue near −C/m; docs/model.md F11) and the roller-gap profile has kinks, so the
default solver is the implicit `Kvaerno5` with a PID controller; for constant wheel speeds the
kink times are known and are passed as `jump_ts` so the solver restarts there.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._dynamics import torque_drive_acceleration
from ._kinematics import constraint_rows, forward_kinematics
from ._metrics import safe_norm
from ._params import PlatformParams
from ._quaternion import quat_derivative
from ._simulate import Drive
from ._vibration import build_linear_model, equilibrium_state, outputs, state_space
from ._wheel_shape import excitation, kink_angles, radius_profile

if TYPE_CHECKING:  # imported where used: diffrax costs 0.4 s of every command's start
    import diffrax


class ReferenceResult(eqx.Module):
    ts: jax.Array
    displacement: jax.Array
    elastic_displacement: jax.Array
    peak_displacement_m: jax.Array
    peak_elastic_displacement_m: jax.Array
    num_steps: jax.Array
    result: diffrax.RESULTS


def _field(t, y, args):
    params, drive, ss = args
    q, Om, th, Rl, Vl, X = y
    lay = params.layout
    a = drive.platform_force(t) / params.total_mass
    if drive.mode == "speed":
        w = drive.wheel(t)
        Om_use = forward_kinematics(lay, w)
        dOm = forward_kinematics(lay, drive.wheel.rate(t))
    else:
        Om_use = Om
        w = (lay.sphere_radius / lay.wheel_radii) * (constraint_rows(lay) @ Om)
        dOm = torque_drive_acceleration(params, q, Om, drive.wheel(t), a)
    e = excitation(params.shape, th, lay.sphere_radius)
    _, de, d2e = radius_profile(params.shape, th, lay.sphere_radius)
    if X.shape[0]:
        dX = ss.A @ X + ss.B_e @ e + ss.B_v @ (de * w) + ss.B_a @ a
        if params.excitation_form == "eq_3_3":
            # eq. 3.3 (θ̈ neglected here: constant or slowly varying speeds)
            dX = dX + ss.B_r @ (w**2 * d2e)
    else:
        dX = X
    return quat_derivative(q, Om_use), dOm, w, Vl, a, dX


def constant_speed_kink_times(params: PlatformParams, wheel_speeds, t1, theta0=None):
    """Times in (0, t1) at which a wheel crosses a slope discontinuity of its profile (the gap
    edges of the sine profiles, the gap-centre cusp of the geometric one; `kink_angles`), for
    constant wheel speeds. NumPy, host side."""
    sh = params.shape
    if sh.kind == "mecanum":
        return np.zeros(0)
    w = np.asarray(wheel_speeds, float)
    th0 = np.zeros_like(w) if theta0 is None else np.asarray(theta0, float)
    pitch = 2 * np.pi / np.broadcast_to(np.asarray(sh.num_rollers, float), w.shape)
    kinks = kink_angles(sh)
    angles, mask = np.asarray(kinks.angles), np.asarray(kinks.mask)
    times = []
    for i in range(w.shape[0]):
        if abs(w[i]) < 1e-15:
            continue
        th1 = th0[i] + w[i] * t1
        lo, hi = sorted((th0[i], th1))
        for edge in angles[i][mask[i]]:
            k0 = math.floor((lo - edge) / pitch[i])
            k1 = math.ceil((hi - edge) / pitch[i])
            ang = edge + pitch[i] * np.arange(k0, k1 + 1)
            tt = (ang - th0[i]) / w[i]
            times.append(tt[(tt > 0) & (tt < t1)])
    return np.unique(np.concatenate(times)) if times else np.zeros(0)


def simulate_reference(
    params: PlatformParams,
    drive: Drive,
    t1: float,
    *,
    save_dt: float = 1e-4,
    solver=None,
    rtol: float = 1e-8,
    atol: float = 1e-12,
    max_steps: int = 400_000,
    jump_ts=None,
) -> ReferenceResult:
    """Tight-tolerance diffrax solve of the whole model; peaks from samples every `save_dt`."""
    import diffrax

    lay = params.layout
    model = build_linear_model(params)
    ss = state_space(model)
    solver = diffrax.Kvaerno5() if solver is None else solver
    q0 = drive.q0 / safe_norm(drive.q0)
    th0 = drive.wheel_angles0
    e0 = excitation(params.shape, th0, lay.sphere_radius)
    X0 = equilibrium_state(model, e0) if model.num_dof else jnp.zeros(0)
    Om0 = forward_kinematics(lay, drive.wheel(0.0)) if drive.mode == "speed" else drive.Omega0
    y0 = (q0, Om0, th0, jnp.zeros(3), jnp.zeros(3), X0)
    n_save = int(round(t1 / save_dt))
    ts = jnp.linspace(0.0, t1, n_save + 1)
    ctrl = diffrax.PIDController(rtol=rtol, atol=atol)
    if jump_ts is not None and len(jump_ts):
        ctrl = diffrax.ClipStepSizeController(ctrl, jump_ts=jnp.asarray(jump_ts))
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(_field),
        solver,
        0.0,
        t1,
        save_dt,
        y0,
        args=(params, drive, ss),
        saveat=diffrax.SaveAt(ts=ts),
        stepsize_controller=ctrl,
        max_steps=max_steps,
        throw=False,
    )
    q, Om, th, Rl, Vl, X = sol.ys
    R = lay.sphere_radius

    def out(th_k, X_k, t):
        w = drive.wheel(t) if drive.mode == "speed" else jnp.zeros_like(th_k)
        e = excitation(params.shape, th_k, R)
        _, de, _ = radius_profile(params.shape, th_k, R)
        if model.num_dof:
            dR, el, _ = outputs(model, X_k, e, de * w)
        else:
            dR = model.H @ (model.P @ e)
            el = dR - model.rigid_map @ e
        return dR, el

    dR, el = jax.vmap(out)(th, X, ts)
    return ReferenceResult(
        ts,
        dR,
        el,
        jnp.max(safe_norm(dR)),
        jnp.max(safe_norm(el)),
        sol.stats["num_steps"],
        sol.result,
    )
