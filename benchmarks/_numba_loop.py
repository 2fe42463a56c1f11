"""The baseline a performance-minded user would write by hand: the simulator's exact
first-order-hold discretisation of the vibration model as a compiled loop (numba, one core,
float64).

The matrices (Φ, W₀, W₁, C, D_e, D_v) and the initial state come from the model once per
member (host setup, timed with the loop); the loop then steps
X_{k+1} = Φ X_k + W₀ e_k + W₁ e_{k+1} with the sine gap profile (eq. 3.11) evaluated at every
step, forms y = C X + D_e e + D_v ė, and keeps the running peaks, exactly as
`atlasjax.simulate` does on its fine steps. `batched` runs members one after the other on
the same core (numba's own loop, no threads).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=False, fastmath=False)
def _profile(theta, w, pitch, gap, kk, depth, offset, e, ed):
    for i in range(theta.shape[0]):
        t = theta[i] + offset[i]
        phi = t - pitch[i] * math.floor(t / pitch[i])
        if phi < gap[i]:
            x = kk[i] * phi
            e[i] = -depth[i] * math.sin(x)
            ed[i] = -depth[i] * kk[i] * w[i] * math.cos(x)
        else:
            e[i] = 0.0
            ed[i] = 0.0


@njit(cache=False, fastmath=False)
def foh_loop(Phi, W0, W1, C, De, Dv, X0, th0, w, h, nsteps, pitch, gap, kk, depth, offset):
    """Peaks (|ΔR|, |ΔR elastic|) over steps 1..nsteps of the first-order-hold recurrence
    (outputs y = [ΔR (3); ΔR elastic (3); ...])."""
    N = X0.shape[0]
    n = th0.shape[0]
    ny = C.shape[0]
    X = X0.copy()
    Xn = np.empty(N)
    e0 = np.empty(n)
    ed0 = np.empty(n)
    e1 = np.empty(n)
    ed1 = np.empty(n)
    th = np.empty(n)
    y = np.empty(ny)
    _profile(th0, w, pitch, gap, kk, depth, offset, e0, ed0)
    best_t = 0.0
    best_e = 0.0
    for k in range(1, nsteps + 1):
        for i in range(n):
            th[i] = th0[i] + w[i] * (k * h)
        _profile(th, w, pitch, gap, kk, depth, offset, e1, ed1)
        for a in range(N):
            s = 0.0
            for b in range(N):
                s += Phi[a, b] * X[b]
            for i in range(n):
                s += W0[a, i] * e0[i] + W1[a, i] * e1[i]
            Xn[a] = s
        for a in range(N):
            X[a] = Xn[a]
        for r in range(6):
            s = 0.0
            for b in range(N):
                s += C[r, b] * X[b]
            for i in range(n):
                s += De[r, i] * e1[i] + Dv[r, i] * ed1[i]
            y[r] = s
        rt = y[0] * y[0] + y[1] * y[1] + y[2] * y[2]
        re = y[3] * y[3] + y[4] * y[4] + y[5] * y[5]
        if rt > best_t:
            best_t = rt
        if re > best_e:
            best_e = re
        for i in range(n):
            e0[i] = e1[i]
    return math.sqrt(best_t), math.sqrt(best_e)


def model_arrays(params, wheel_angles0=None) -> dict:
    """The member's model as NumPy arrays: A, B_e, B_v, C, D_e, D_v, the static-equilibrium
    initial state X0 at the initial angles and the sine profile's constants (what a user
    would assemble once per member; not timed)."""
    import jax.numpy as jnp

    from atlasjax._vibration import (
        build_linear_model,
        equilibrium_state,
        output_maps,
        state_space,
    )
    from atlasjax._wheel_shape import profile_constants, profile_value_rate

    if params.shape.form != "sine":
        raise ValueError("the compiled-loop baseline evaluates the sine profile (eq. 3.11) only")
    model = build_linear_model(params)
    ss = state_space(model)
    om = output_maps(model)
    n = params.num_wheels
    th0 = np.zeros(n) if wheel_angles0 is None else np.asarray(wheel_angles0, float)
    consts = profile_constants(params.shape, params.layout.sphere_radius)
    e0 = profile_value_rate(params.shape.form, consts, jnp.asarray(th0), jnp.zeros(n))[:n]
    cs = tuple(
        np.broadcast_to(np.asarray(getattr(consts, f), float), (n,)).copy()
        for f in ("pitch", "gap", "k", "depth", "offset")
    )
    return dict(
        A=np.asarray(ss.A), Be=np.asarray(ss.B_e), Bv=np.asarray(ss.B_v), C=np.asarray(om.C),
        De=np.asarray(om.D_e), Dv=np.asarray(om.D_v),
        X0=np.asarray(equilibrium_state(model, e0)), th0=th0, consts=cs,
    )  # fmt: skip


def step_maps(A, Be, Bv, h: float):
    """(Φ, W₀, W₁) of the first-order hold over h, from one scipy `expm` of the augmented
    matrix [[A h, I h, 0], [0, 0, I], [0, 0, 0]] (Φ = e^{Ah}, Γ₁ = ∫₀ʰ e^{As} ds,
    Γ₂ = ∫₀ʰ e^{As}(h − s) ds)."""
    from scipy.linalg import expm

    N = A.shape[0]
    Z = np.zeros((3 * N, 3 * N))
    Z[:N, :N] = A * h
    Z[:N, N : 2 * N] = np.eye(N) * h
    Z[N : 2 * N, 2 * N :] = np.eye(N)
    E = expm(Z)
    Phi, G1, G2 = E[:N, :N], E[:N, N : 2 * N], E[:N, 2 * N :] * h
    W0 = G1 @ Be - G2 @ Be / h - G1 @ Bv / h
    W1 = G2 @ Be / h + G1 @ Bv / h
    return Phi, W0, W1


def run_member(arrays: dict, wheel_speeds, h: float, t1: float):
    """Peaks (|ΔR|, |ΔR elastic|) of one member over `t1` seconds at step h: the step
    maps (scipy) and the compiled loop, both timed by the caller."""
    Phi, W0, W1 = step_maps(arrays["A"], arrays["Be"], arrays["Bv"], h)
    nsteps = int(round(t1 / h))
    w = np.asarray(wheel_speeds, float)
    a = arrays
    return foh_loop(Phi, W0, W1, a["C"], a["De"], a["Dv"], a["X0"], a["th0"], w, float(h),
                    nsteps, *a["consts"])  # fmt: skip


def run_batch(members: list[dict], wheel_speeds, h: float, t1: float) -> np.ndarray:
    """`run_member` for every member in turn on one core: (members, 2) peaks."""
    return np.array([run_member(a, wheel_speeds, h, t1) for a in members])
