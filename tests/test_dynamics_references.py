"""Dynamics against NumPy references written from the thesis equations: tractions from wheel
torques (eqs. 3.39-3.40), the kinetic slip margin (§3.2) and the printed eq. 3.46."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

from atlasjax import _dynamics as D
from atlasjax._params import make_params
from atlasjax._presets import atlas

DEG = math.pi / 180


def _rotation(axis, angle):
    """Rodrigues' formula and the matching unit quaternion (w, x, y, z)."""
    u = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]])
    Rm = np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K
    q = np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * u])
    return Rm, q


def _params(alpha_deg=60.0, **kw):
    lay = atlas(
        35.0 * DEG,
        sphere_radius=0.4,
        wheel_radius=jnp.array([0.03, 0.04, 0.05]),
        roller_angle=alpha_deg * DEG,
    )
    base = dict(
        sphere_mass=4.0,
        wheel_inertia=jnp.array([2e-4, 3e-4, 5e-4]),
        sphere_inertia=jnp.diag(jnp.array([0.40, 0.45, 0.52])),
        com_offset=(0.004, -0.002, 0.003),
        friction=jnp.array([0.8, 0.9, 0.7]),
        rolling_arm=jnp.array([1e-3, 2e-3, 1.5e-3]),
        spin_lever=jnp.array([4e-4, 3e-4, 5e-4]),
        gravity=(0.0, 0.0, -9.81),
        preload=(0.0, 0.0, -20.0),
        sign_sharpness=1e-3,
    )
    base.update(kw)
    return make_params(lay, **base)


def _np_traction(p, Rm, Omega, T, a_l):
    """λ from eq. 3.39 with Ω̇ from eqs. 3.39-3.40 and the no-slip rows (eq. 2.118), NumPy."""
    lay = p.layout
    Rh = np.asarray(lay.contact_dirs)
    vh = np.asarray(lay.actuation_dirs)
    al = np.asarray(lay.roller_angles)
    R = float(lay.sphere_radius)
    r = np.asarray(lay.wheel_radii)
    Iw = np.asarray(p.wheel_inertias)
    mu = np.asarray(p.friction)
    lr = np.asarray(p.rolling_arm)
    ls = np.asarray(p.spin_lever)
    eps = float(p.sign_sharpness)
    Ms = float(p.sphere_mass)
    g = np.asarray(p.gravity)
    Om_hat = np.cross(Rh, vh)
    A = Om_hat + (np.cos(al) / np.sin(al))[:, None] * vh
    N0 = np.linalg.solve(Rh.T, np.asarray(p.preload) + Ms * g)  # eq. 3.37 at rest
    N = np.maximum(N0, 0.0)
    w = R / r * (A @ Omega)
    T_eff = T - N * lr * np.tanh(w / eps)  # wheel rolling resistance (eq. 3.39)
    I_O = Rm @ np.asarray(p.sphere_inertia) @ Rm.T
    tau_res = -np.sum(
        (N * lr * np.tanh(Om_hat @ Omega / eps))[:, None] * Om_hat
        + (mu * N * ls * np.tanh(Rh @ Omega / eps))[:, None] * Rh,
        axis=0,
    )
    c = Rm @ np.asarray(p.com_offset)
    tau_com = Ms * np.cross(c, g - a_l)
    M = I_O + R**2 * A.T @ np.diag(Iw / r**2) @ A
    rhs = R * A.T @ (T_eff / r) - np.cross(Omega, I_O @ Omega) + tau_res + tau_com
    Om_dot = np.linalg.solve(M, rhs)
    w_dot = R / r * (A @ Om_dot)
    return (T_eff - Iw * w_dot) / r, Om_dot, I_O, A, tau_res, tau_com


@pytest.mark.parametrize("speed", [2e-4, 0.7], ids=["near-stop", "rolling"])
def test_traction_from_torques_against_numpy(speed):
    p = _params()
    Rm, q = _rotation([0.3, -0.5, 0.8], 0.9)
    Omega = speed * np.array([0.6, -1.0, 0.4])
    T = np.array([0.35, -0.2, 0.5])
    a_l = np.array([0.3, -0.1, 0.2])
    lam = D.traction_from_torques(p, jnp.asarray(q), jnp.asarray(Omega), jnp.asarray(T), a_l)
    ref, Om_dot, I_O, A, tau_res, tau_com = _np_traction(p, Rm, Omega, T, a_l)
    np.testing.assert_allclose(lam, ref, rtol=1e-10, atol=1e-12)
    # the sphere's equation (eq. 3.40) closes with these tractions
    R = float(p.layout.sphere_radius)
    lhs = I_O @ Om_dot + np.cross(Omega, I_O @ Omega)
    np.testing.assert_allclose(
        lhs, R * A.T @ np.asarray(lam) + tau_res + tau_com, rtol=1e-9, atol=1e-12
    )


def test_kinetic_slip_margin_against_numpy():
    p = _params(alpha_deg=60.0)
    N = np.array([30.0, 12.0, 4.0])
    lam = np.array([-10.0, 5.0, 3.5])
    margin = D.kinetic_slip_margin(p, jnp.asarray(N), jnp.asarray(lam))
    ref = np.asarray(p.friction) * N - np.abs(lam) / math.sin(60.0 * DEG)
    np.testing.assert_allclose(margin, ref, rtol=1e-12, atol=1e-8)
    assert np.array_equal(np.asarray(margin) > 0, [True, True, False])


def _np_eq_3_46(p, T):
    """{N} = ([I_w] R² [r_w]⁻¹ [Ω]ᵀ[I_s]⁻¹[Ω] [μ] + [r_w][μ])⁻¹ {T}, elementwise in NumPy."""
    lay = p.layout
    Om_hat = np.cross(np.asarray(lay.contact_dirs), np.asarray(lay.actuation_dirs))
    R = float(lay.sphere_radius)
    r = np.asarray(lay.wheel_radii)
    Iw = np.asarray(p.wheel_inertias)
    mu = np.asarray(p.friction)
    Is_inv = np.linalg.inv(np.asarray(p.sphere_inertia))
    n = len(r)
    M = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            M[i, j] = Iw[i] * R**2 / r[i] * (Om_hat[i] @ Is_inv @ Om_hat[j]) * mu[j]
        M[i, i] += r[i] * mu[i]
    return np.linalg.solve(M, T)


def test_normal_forces_eq_3_46_against_numpy_and_friction_limit():
    # the conditions of its derivation: standard wheels, isotropic sphere, no resistance
    p = _params(
        alpha_deg=90.0,
        sphere_inertia=0.47 * jnp.eye(3),
        com_offset=(0.0, 0.0, 0.0),
        rolling_arm=0.0,
        spin_lever=0.0,
        gravity=(0.0, 0.0, 0.0),
        preload=(0.0, 0.0, 0.0),
    )
    T = np.array([0.4, -0.25, 0.15])
    N = D.normal_forces_eq_3_46(p, jnp.asarray(T))
    np.testing.assert_allclose(N, _np_eq_3_46(p, T), rtol=1e-12)
    # at the friction limit λ = μ N: the tractions that T produces from rest (eq. 3.39)
    lam, *_ = _np_traction(p, np.eye(3), np.zeros(3), T, np.zeros(3))
    np.testing.assert_allclose(np.asarray(p.friction) * np.asarray(N), lam, rtol=1e-10)


@pytest.mark.parametrize("num_wheels", [3, 4])
def test_preload_response_is_linear_in_the_preload_along_its_direction(num_wheels):
    """eq. 3.37 at rest is linear in the preload: N⁰(P û) = N_g + P n_c, with û the
    configured preload's direction (here one along no axis) and N_g the gravity-only forces;
    checked against `static_normal_forces` at two magnitudes, and, without a configured
    preload, n_c along Σ R̂ᵢ. Four wheels: the least-norm solution. (A mutation d/|d| →
    d // |d| survived the tests before this one.)"""
    import equinox as eqx

    if num_wheels == 3:
        p = _params(preload=(3.0, -1.0, -7.0))
    else:
        R = np.array([[1.0, 0.2, -0.6], [-0.5, 0.9, -0.5], [-0.4, -0.8, -0.6], [0.1, 0.1, -1.0]])
        R /= np.linalg.norm(R, axis=1, keepdims=True)
        p = _params()
        lay = p.layout
        tang = np.cross(R, [0.3, -0.2, 1.0])
        tang /= np.linalg.norm(tang, axis=1, keepdims=True)
        lay = type(lay).from_vectors(jnp.asarray(R), jnp.asarray(tang), sphere_radius=0.4,
                                     wheel_radii=0.04)  # fmt: skip
        p = make_params(lay, sphere_mass=4.0, gravity=(0.0, 0.0, -9.81), preload=(3.0, -1.0, -7.0))
    d = np.asarray(p.preload)
    u = d / np.linalg.norm(d)
    Ng, nc = D.preload_response(p)
    unloaded = eqx.tree_at(lambda q: q.preload, p, jnp.zeros(3))
    np.testing.assert_allclose(Ng, D.static_normal_forces(unloaded), rtol=1e-12)
    for P in (5.0, 37.0):
        loaded = eqx.tree_at(lambda q: q.preload, p, jnp.asarray(P * u))
        np.testing.assert_allclose(
            np.asarray(Ng) + P * np.asarray(nc), D.static_normal_forces(loaded), rtol=1e-12
        )
    # no configured preload: the direction Σ R̂ᵢ, which presses every contact equally
    Ng0, nc0 = D.preload_response(unloaded)
    s = np.sum(np.asarray(p.layout.contact_dirs), 0)
    along = eqx.tree_at(lambda q: q.preload, p, jnp.asarray(10.0 * s / np.linalg.norm(s)))
    np.testing.assert_allclose(
        np.asarray(Ng0) + 10.0 * np.asarray(nc0), D.static_normal_forces(along), rtol=1e-12
    )


def test_preload_response_has_a_finite_gradient_at_zero_preload():
    """Without a configured preload (the default) the direction is Σ R̂ᵢ, and the gradient
    with respect to the preload vector must stay finite there (the optimiser differentiates
    through it): d/|d| is guarded by a second `where` so that the unselected branch never
    divides by zero (a mutation of that guard, dn > 0 → dn >= 0, survived the tests before
    this one)."""
    import equinox as eqx
    import jax

    p = _params(preload=(0.0, 0.0, 0.0))

    def f(pre):
        Ng, nc = D.preload_response(eqx.tree_at(lambda q: q.preload, p, pre))
        return jnp.sum(Ng * nc) + jnp.sum(nc**2)

    g = jax.grad(f)(jnp.zeros(3))
    assert np.all(np.isfinite(np.asarray(g))), g
    # and away from zero it is the derivative of the configured direction (finite differences)
    pre = jnp.array([3.0, -1.0, -7.0])
    h = 1e-6
    fd = [(f(pre.at[i].add(h)) - f(pre.at[i].add(-h))) / (2 * h) for i in range(3)]
    np.testing.assert_allclose(jax.grad(f)(pre), fd, rtol=1e-6, atol=1e-12)
