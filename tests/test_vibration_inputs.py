"""The vibration model's input maps and closures (atlasjax/_vibration.py), by statics and
closed forms: a constant platform acceleration a is, in the platform frame, a body force
−M a on every mass (eq. 3.38's platform term), so the static deflection S x = E_a a must
satisfy each mass's equilibrium; the closure axis is a direction (its length must not
matter); and eq. 4.9's two natural frequencies are the roots of its quadratic in ω².
Written after mutation testing found these maps unchecked (docs/testing.md)."""

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

import atlasjax as aj
from atlasjax._vibration import build_linear_model, closure_sign_value, natural_frequencies_eq_4_9

A = jnp.array([0.7, -1.3, 2.1])  # platform acceleration [m/s²], no special direction


def _static(params, a):
    m = build_linear_model(params)
    z = np.linalg.solve(np.asarray(m.S), np.asarray(m.E_a @ a))
    return np.asarray(m.T) @ z  # full coordinates (no rigid limits here: P e = 0 at e = 0)


def _unequal(params):
    """Unequal wheel masses and stiffnesses, so that no sum hides a wrong index."""
    return eqx.tree_at(
        lambda p: (p.wheel_masses, p.contact_stiffness, p.mount_stiffness),
        params,
        (jnp.array([0.2, 0.3, 0.45]), jnp.array([1.5e5, 2.0e5, 2.6e5]),
         jnp.array([1.8e5, 2.4e5, 3.0e5])),
    )  # fmt: skip


def test_coupled_static_deflection_under_platform_acceleration():
    p = _unequal(aj.thesis_atlas_params(vibration_model="coupled"))
    nrm = -np.asarray(p.layout.contact_dirs)  # wheel centre → sphere centre
    x = _static(p, A)
    u, d = x[:3], x[3:]
    K, k = np.asarray(p.contact_stiffness), np.asarray(p.mount_stiffness)
    m, Ms = np.asarray(p.wheel_masses), float(p.sphere_mass)
    delta = nrm @ u - d  # contact compressions
    # the sphere: the contact forces supply its inertial force, and it lags the platform
    np.testing.assert_allclose((K * delta) @ nrm, -Ms * np.asarray(A), rtol=1e-10)
    assert float(u @ np.asarray(A)) < 0
    # each wheel: mount force = contact force + the wheel's own inertial force
    np.testing.assert_allclose(k * d - K * delta, -m * (nrm @ np.asarray(A)), rtol=1e-10)


def test_per_contact_static_deflection_under_platform_acceleration():
    p = _unequal(aj.thesis_orthogonal_params(vibration_model="thesis"))
    nrm = -np.asarray(p.layout.contact_dirs)
    n = nrm.shape[0]
    x = _static(p, A)
    s, d = x[:n], x[n:]
    K, k = np.asarray(p.contact_stiffness), np.asarray(p.mount_stiffness)
    m, Ms = np.asarray(p.wheel_masses), float(p.sphere_mass)
    an = nrm @ np.asarray(A)
    # each 1-D chain (sphere Ms on contact spring K on wheel m on mount spring k):
    np.testing.assert_allclose(K * (s - d), -Ms * an, rtol=1e-10)
    np.testing.assert_allclose(k * d, -(Ms + m) * an, rtol=1e-10)


def test_closure_axis_is_a_direction():
    p = aj.thesis_atlas_params(vibration_model="coupled")
    p1 = eqx.tree_at(
        lambda q: (q.closure_axis, q.closure_axis_stiffness),
        p, (jnp.array([0.3, -0.2, 0.9]), jnp.asarray(4.0e4)),
    )  # fmt: skip
    p3 = eqx.tree_at(lambda q: q.closure_axis, p1, 3.0 * p1.closure_axis)
    S1, S3 = (np.asarray(build_linear_model(q).S) for q in (p1, p3))
    np.testing.assert_allclose(S1, S3, rtol=1e-12)
    # and it adds k_a â âᵀ to the sphere block (physical sign, docs/model.md F5)
    S0 = np.asarray(build_linear_model(eqx.tree_at(
        lambda q: q.closure_axis_stiffness, p1, jnp.asarray(0.0))).S)  # fmt: skip
    ax = np.asarray(p1.closure_axis) / np.linalg.norm(np.asarray(p1.closure_axis))
    sig = float(closure_sign_value(p1))  # the configured closure sign (docs/model.md F5)
    assert sig in (1.0, -1.0)
    np.testing.assert_allclose(S1[:3, :3] - S0[:3, :3], sig * 4.0e4 * np.outer(ax, ax),
                               rtol=1e-9, atol=1e-6)  # fmt: skip


@pytest.mark.parametrize("sign", ["printed", "physical"])
def test_eq_4_9_frequencies_are_the_roots_of_its_quadratic(sign):
    K, k, Kp, Ms, m = 188208.0, 2.0e5, 1.5e4, 5.0, 0.25
    lo, hi = natural_frequencies_eq_4_9(K, k, Kp, Ms, m, closure_sign=sign)
    Kpe = Kp if sign == "printed" else -Kp
    lam = np.sort(np.roots([Ms * m, -(Ms * (K + k) + m * (K - Kpe)), (K - Kpe) * k - K * Kpe]))
    w = np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi)
    np.testing.assert_allclose([float(lo), float(hi)], w, rtol=1e-10)
    assert 0 < float(lo) < float(hi)


@pytest.mark.parametrize("vibration_model", ["thesis", "coupled"])
def test_contact_force_fluctuation_is_the_contact_spring_and_damper(vibration_model):
    """ΔN = −(K δ + C δ̇) with δ = s − Δ − e (per contact) or nᵢ·u − Δ − e (coupled), both in
    `outputs` and in the stacked maps the simulator uses (C X + D_e e + D_v ė), with unequal
    K and C so that no index or coefficient hides (docs/model.md, vibration model; a
    mutation of the damping term, C δ̇ → C ** δ̇, survived the tests before this one)."""
    from atlasjax._vibration import output_maps, outputs

    if vibration_model == "thesis":
        p = aj.thesis_orthogonal_params(vibration_model="thesis")
    else:
        p = aj.thesis_atlas_params(vibration_model="coupled")
    p = eqx.tree_at(lambda q: q.contact_damping, _unequal(p), jnp.array([6.0e3, 8.5e3, 1.2e4]))
    m = build_linear_model(p)
    n = 3
    rng = np.random.default_rng(4)
    X = rng.normal(size=2 * m.num_dof) * 1e-4  # reduced = full coordinates here (compliant)
    e, ed = rng.normal(size=n) * 1e-4, rng.normal(size=n) * 1e-3
    x, xd = X[: m.num_dof], X[m.num_dof :]
    nrm = -np.asarray(p.layout.contact_dirs)
    if vibration_model == "thesis":
        sphere, sphere_d = x[:n], xd[:n]
    else:
        sphere, sphere_d = nrm @ x[:3], nrm @ xd[:3]
    delta = sphere - x[-n:] - e
    delta_d = sphere_d - xd[-n:] - ed
    K, C = np.asarray(p.contact_stiffness), np.asarray(p.contact_damping)
    want = -(K * delta + C * delta_d)
    _, _, dN = outputs(m, jnp.asarray(X), jnp.asarray(e), jnp.asarray(ed))
    np.testing.assert_allclose(dN, want, rtol=1e-12, atol=1e-12 * np.max(np.abs(want)))
    maps = output_maps(m)
    y = np.asarray(maps.C @ X + maps.D_e @ e + maps.D_v @ ed)
    np.testing.assert_allclose(y[6:], want, rtol=1e-12, atol=1e-12 * np.max(np.abs(want)))
