"""Kinematics case: Jacobian, slip indicator and ξ for many random layouts.

Random 4-wheel layouts (redundant, so the least-squares Jacobian of eq. 2.31 and a non-zero
slip indicator, eq. 2.36, are exercised) with random wheel speeds. Three implementations
of the same maths: atlasjax under `jit(vmap)`, a per-layout NumPy loop, and vectorised
NumPy with batched `np.linalg.solve`. The three results are checked against each other.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

import atlasjax as aj

from ._common import Case, compile_and_time, fmt_s, time_host
from .targets import TARGETS

WHEELS = 4
R = 1.22
r = 0.0758


def random_layouts(n: int, seed: int = 0):
    """Unit contact and actuation vectors (n, 4, 3) from random angles, and speeds (n, 4)."""
    rng = np.random.default_rng(seed)
    az = rng.uniform(0, 2 * np.pi, (n, WHEELS))
    lat = rng.uniform(-1.2, 0.2, (n, WHEELS))
    tilt = rng.uniform(0, 2 * np.pi, (n, WHEELS))
    ca, sa, cl, sl = np.cos(az), np.sin(az), np.cos(lat), np.sin(lat)
    Rh = np.stack([cl * ca, cl * sa, sl], -1)
    east = np.stack([-sa, ca, np.zeros_like(sa)], -1)
    north = np.stack([-sl * ca, -sl * sa, cl], -1)
    vh = np.cos(tilt)[..., None] * east + np.sin(tilt)[..., None] * north
    w = rng.uniform(-2, 2, (n, WHEELS))
    return Rh, vh, w


def jax_kinematics(Rh, vh, w):
    """atlasjax: J (eq. 2.31), S (eq. 2.36), ξ (eq. 4.8) per layout, vmapped."""

    def one(Rh, vh, w):
        lay = aj.Layout.from_vectors(Rh, vh, sphere_radius=R, wheel_radii=r)
        J = aj.jacobian(lay)
        Om = J @ w
        return J, aj.slip_indicator(lay, w, Om), aj.transmission_effectiveness(lay, w, Om)

    return jax.vmap(one)(Rh, vh, w)


def _cot(x):
    return np.cos(x) / np.sin(x)


def numpy_loop(Rh, vh, w):
    """The same maths, one layout at a time (plain NumPy)."""
    n = Rh.shape[0]
    J = np.empty((n, 3, WHEELS))
    S = np.empty(n)
    xi = np.empty(n)
    rr = np.full(WHEELS, r)
    c = _cot(np.pi / 2)
    for i in range(n):
        A = np.cross(Rh[i], vh[i]) + c * vh[i]
        Ji = np.linalg.solve(A.T @ A, A.T @ np.diag(rr) / R)
        Om = Ji @ w[i]
        V = rr * w[i]
        s = (V - R * (A @ Om)) / V
        J[i] = Ji
        S[i] = math.sqrt(float(s @ s))
        xi[i] = R / r * math.sqrt(float(Om @ Om)) / math.sqrt(float(w[i] @ w[i]))
    return J, S, xi


def numpy_vectorised(Rh, vh, w):
    """The same maths on the whole batch with batched `np.linalg.solve`."""
    A = np.cross(Rh, vh) + _cot(np.pi / 2) * vh  # (n, 4, 3)
    At = np.swapaxes(A, 1, 2)
    G = At @ A
    J = np.linalg.solve(G, At * (r / R))  # (n, 3, 4): Aᵀ diag(r) / R
    Om = np.einsum("nij,nj->ni", J, w)
    V = r * w
    s = (V - R * np.einsum("nij,nj->ni", A, Om)) / V
    S = np.sqrt(np.sum(s * s, 1))
    xi = R / r * np.linalg.norm(Om, axis=1) / np.linalg.norm(w, axis=1)
    return J, S, xi


def run(quick: bool) -> list[Case]:
    n = 100_000 if quick else 1_000_000
    n_loop = 2_000 if quick else 10_000
    Rh, vh, w = random_layouts(n)
    args = tuple(jnp.asarray(x) for x in (Rh, vh, w))
    t_jax, (J, S, xi) = compile_and_time(jax_kinematics, *args, repeat=3)
    t_vec, (Jv, Sv, xiv) = time_host(numpy_vectorised, Rh, vh, w, repeat=2)
    t_loop_sub, (Jl, Sl, xil) = time_host(numpy_loop, Rh[:n_loop], vh[:n_loop], w[:n_loop])
    t_loop = t_loop_sub * n / n_loop
    J, S, xi = (np.asarray(x) for x in (J, S, xi))
    err = max(
        float(np.max(np.abs(J[:n_loop] - Jl)) / np.max(np.abs(Jl))),
        float(np.max(np.abs(J - Jv)) / np.max(np.abs(Jv))),
        float(np.max(np.abs(S[:n_loop] - Sl) / (1 + np.abs(Sl)))),
        float(np.max(np.abs(xi - xiv) / xiv)),
    )
    size = f"{n:.0e} layouts, 4 wheels".replace("e+0", "e")
    note = f"results agree to {err:.1e}"
    return [
        Case(
            "kinematics",
            "J+slip+xi vs NumPy loop (loop extrapolated)",
            size,
            f"jax {fmt_s(t_jax.run_s)}",
            f"loop {fmt_s(t_loop)} extrapolated (measured {fmt_s(t_loop_sub)} on {n_loop} "
            f"layouts, x{n // n_loop})",
            t_loop / t_jax.run_s,
            **TARGETS["kinematics_vs_loop"].fields(),
            note=note + "; loop time extrapolated linearly",
            extra=dict(jax_s=t_jax.run_s, compile_s=t_jax.compile_s, loop_s=t_loop, n=n),
        ),
        Case(
            "kinematics",
            "J+slip+xi vs vectorised NumPy",
            size,
            f"jax {fmt_s(t_jax.run_s)}",
            f"numpy {fmt_s(t_vec)}",
            t_vec / t_jax.run_s,
            **TARGETS["kinematics_vs_numpy"].fields(),
            note=note + "; batched np.linalg.solve",
            extra=dict(jax_s=t_jax.run_s, numpy_s=t_vec, n=n),
        ),
    ]
