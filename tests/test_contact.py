"""Tests for the sphere-wheel contact model (thesis §3.1.2, eqs. 3.12-3.31)."""

import math

import hypothesis.strategies as st
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings

from atlasjax._contact import (
    ContactMaterial,
    effective_modulus,
    effective_radius,
    hertz_contact_radius,
    hertz_deflection,
    hertz_peak_pressure,
    hertz_tangent_stiffness,
    rolling_resistance_torque,
    smooth_abs,
    smooth_sign,
    spin_lever,
    spin_resistance_torque,
    total_rolling_resistance_torque,
    total_spin_resistance_torque,
)

E_EFF = 1.0 / ((1.0 - 0.3**2) / 20e9 + (1.0 - 0.45**2) / 0.1e9)  # the default materials
R_EFF = 1.22 * 0.02 / (1.22 + 0.02)
FORCES = np.array([1e-3, 0.5, 10.0, 250.0, 3e4])
_HERTZ = (hertz_contact_radius, hertz_peak_pressure, hertz_deflection, hertz_tangent_stiffness)

# Jitted once at import: eager evaluation would compile every primitive separately.
_jit = {
    fn: jax.jit(fn)
    for fn in _HERTZ
    + (
        spin_lever,
        smooth_sign,
        smooth_abs,
        effective_modulus,
        effective_radius,
        spin_resistance_torque,
        rolling_resistance_torque,
        total_spin_resistance_torque,
        total_rolling_resistance_torque,
    )
}


def _hertz_force(delta, R_eff, E_eff):
    """The inverse of eq. 3.15: N = (4/3) E′ √R′ δ^(3/2)."""
    return 4.0 / 3.0 * E_eff * jnp.sqrt(R_eff) * delta**1.5


# --------------------------------------------------------------------- smooth sign / abs


def test_smooth_sign_tends_to_sign():
    x = np.array([-3.0, -0.2, -1e-3, 1e-3, 0.05, 2.0])
    sign = _jit[smooth_sign]
    errors = [float(np.max(np.abs(sign(x, s) - np.sign(x)))) for s in (1.0, 1e-2, 1e-6)]
    assert errors[0] > errors[1] > errors[2]
    assert errors[2] < 1e-12
    assert float(sign(0.0, 1e-3)) == 0.0
    assert float(jax.jit(jax.grad(smooth_sign))(0.0, 1e-3)) == pytest.approx(1e3)


def test_smooth_abs_is_close_to_abs_with_finite_gradient_at_zero():
    x = np.linspace(-2.0, 2.0, 401)
    for s in (0.5, 1e-3):
        y = np.asarray(_jit[smooth_abs](x, s))
        assert np.all(y >= 0.0) and np.all(np.abs(x) - y <= s + 1e-15)
        assert np.all(np.abs(x) - y >= 0.0)
    np.testing.assert_allclose(_jit[smooth_abs](x, 0.3), np.sqrt(x**2 + 0.09) - 0.3, atol=1e-15)
    grad = jax.jit(jax.vmap(jax.grad(smooth_abs), (0, None)))(np.array([0.0, 1e3]), 1e-3)
    assert float(grad[0]) == 0.0
    assert float(grad[1]) == pytest.approx(1.0, abs=1e-9)


# --------------------------------------------------------------------- effective properties


def test_effective_modulus_and_radius():
    E = _jit[effective_modulus](20e9, 0.3, 0.1e9, 0.45)
    assert float(E) == pytest.approx(1.0 / ((1 - 0.3**2) / 20e9 + (1 - 0.45**2) / 0.1e9), rel=1e-14)
    # Identical materials: E' = E / (2 (1 - ν²)).
    assert float(_jit[effective_modulus](2e11, 0.3, 2e11, 0.3)) == pytest.approx(
        2e11 / (2.0 * (1.0 - 0.09)), rel=1e-14
    )
    assert float(_jit[effective_radius](1.22, 0.02)) == pytest.approx(1.0 / (1 / 1.22 + 1 / 0.02))
    assert float(_jit[effective_radius](0.5, 0.5)) == pytest.approx(0.25)


def test_default_material():
    material = ContactMaterial.default(num_wheels=4)
    assert material.E_sphere.shape == (4,)
    np.testing.assert_allclose(material.effective_modulus(), np.full(4, E_EFF), rtol=1e-14)


def test_material_validation():
    ones = np.ones(3)
    with pytest.raises(ValueError, match="E_wheel"):
        ContactMaterial(E_sphere=ones, nu_sphere=0.3 * ones, E_wheel=-ones, nu_wheel=0.3 * ones)
    with pytest.raises(ValueError, match="nu_sphere"):
        ContactMaterial(E_sphere=ones, nu_sphere=0.7 * ones, E_wheel=ones, nu_wheel=0.3 * ones)
    with pytest.raises(ValueError, match="nu_wheel"):
        ContactMaterial(E_sphere=ones, nu_sphere=0.3 * ones, E_wheel=ones, nu_wheel=np.ones(2))
    with pytest.raises(ValueError, match="E_sphere"):
        ContactMaterial(
            E_sphere=np.array([1.0, np.nan, 1.0]),
            nu_sphere=0.3 * ones,
            E_wheel=ones,
            nu_wheel=0.3 * ones,
        )


# --------------------------------------------------------------------- Hertz


def test_hertz_contact_radius_eq_3_13():
    a = np.asarray(_jit[hertz_contact_radius](FORCES, R_EFF, E_EFF))
    np.testing.assert_allclose(a**3, 3.0 * FORCES * R_EFF / (4.0 * E_EFF), rtol=1e-13)


def test_hertz_deflection_is_a_squared_over_R():
    a = np.asarray(_jit[hertz_contact_radius](FORCES, R_EFF, E_EFF))
    delta = np.asarray(_jit[hertz_deflection](FORCES, R_EFF, E_EFF))
    np.testing.assert_allclose(delta, a**2 / R_EFF, rtol=1e-13)
    np.testing.assert_allclose(4.0 / 3.0 * E_EFF * np.sqrt(R_EFF) * delta**1.5, FORCES, rtol=1e-12)


def test_hertz_peak_pressure_eq_3_14():
    a = np.asarray(_jit[hertz_contact_radius](FORCES, R_EFF, E_EFF))
    p0 = np.asarray(_jit[hertz_peak_pressure](FORCES, R_EFF, E_EFF))
    np.testing.assert_allclose(p0, 3.0 * FORCES / (2.0 * math.pi * a**2), rtol=1e-13)
    # The pressure of eq. 3.12 integrates to the normal force: ∫ p 2πr dr = (2π/3) p0 a².
    np.testing.assert_allclose(2.0 * math.pi / 3.0 * p0 * a**2, FORCES, rtol=1e-13)


def test_hertz_tangent_stiffness_is_dN_ddelta():
    k = np.asarray(_jit[hertz_tangent_stiffness](FORCES, R_EFF, E_EFF))
    delta = np.asarray(_jit[hertz_deflection](FORCES, R_EFF, E_EFF))
    np.testing.assert_allclose(k, 1.5 * FORCES / delta, rtol=1e-12)
    h = 1e-4 * delta
    force = lambda d: 4.0 / 3.0 * E_EFF * np.sqrt(R_EFF) * d**1.5
    np.testing.assert_allclose(k, (force(delta + h) - force(delta - h)) / (2.0 * h), rtol=1e-7)
    # And autodiff of the inverse relation agrees.
    dN = jax.jit(jax.vmap(jax.grad(_hertz_force), (0, None, None)))(delta, R_EFF, E_EFF)
    np.testing.assert_allclose(k, dN, rtol=1e-12)


@pytest.mark.parametrize("fn", _HERTZ + (spin_lever,))
def test_hertz_zero_and_negative_force(fn):
    value_and_grads = jax.jit(jax.vmap(jax.value_and_grad(fn, argnums=(0, 1, 2)), (0, None, None)))
    values, grads = value_and_grads(np.array([0.0, -5.0, 1e-12]), R_EFF, E_EFF)
    assert np.all(np.asarray(values[:2]) == 0.0)
    for g in grads:
        assert np.all(np.isfinite(g)) and np.all(np.asarray(g[:2]) == 0.0)
    # Just above zero the function is positive and its gradient finite (and nonzero).
    assert float(values[2]) > 0.0 and float(grads[0][2]) > 0.0


def test_hertz_vmap_matches_loop():
    R = np.array([0.01, 0.02, 0.5])
    E = np.array([1e8, 5e8, 2e10])
    for fn in _HERTZ:
        batched = jax.jit(jax.vmap(fn))(FORCES[:3], R, E)
        looped = np.stack([_jit[fn](FORCES[i], R[i], E[i]) for i in range(3)])
        np.testing.assert_allclose(batched, looped, rtol=1e-15)


# --------------------------------------------------------------------- resisting torques

_e3 = np.array([0.0, 0.0, 1.0])
_e1 = np.array([1.0, 0.0, 0.0])


def test_spin_torque_with_hertz_lever_is_eq_3_28():
    N, mu = 120.0, 0.6
    lever = float(_jit[spin_lever](N, R_EFF, E_EFF))
    a = float(_jit[hertz_contact_radius](N, R_EFF, E_EFF))
    assert lever == pytest.approx(3.0 * math.pi / 16.0 * a, rel=1e-14)
    omega = np.array([0.3, -0.2, 2.0])
    torque = _jit[spin_resistance_torque](omega, _e3, N, mu, lever, 1e-9)
    eq_3_28 = 3.0 * math.pi / 16.0 * mu * N * (3.0 * N * R_EFF / (4.0 * E_EFF)) ** (1.0 / 3.0)
    np.testing.assert_allclose(torque, -eq_3_28 * _e3, rtol=1e-12)


def test_spin_and_rolling_torques_are_orthogonal_eq_3_26():
    omega = np.array([0.7, -1.1, 0.4])
    t_s = np.asarray(_jit[spin_resistance_torque](omega, _e3, 50.0, 0.5, 1e-3, 1e-2))
    t_r = np.asarray(_jit[rolling_resistance_torque](omega, _e1, 50.0, 2e-3, 1e-2))
    assert np.linalg.norm(t_s) > 0.0 and np.linalg.norm(t_r) > 0.0
    assert float(np.dot(t_s, t_r)) == pytest.approx(0.0, abs=1e-18)


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


_R_HAT = _unit(np.array([[0.0, 0.8, -0.6], [0.7, -0.4, -0.6], [-0.7, -0.4, -0.6]]))
_OMEGA_HAT = _unit(np.cross(_R_HAT, np.array([0.0, 0.0, 1.0])))


@jax.jit
def _torques(omega, sharpness):
    N = jnp.array([80.0, 100.0, 120.0])
    t_s = spin_resistance_torque(omega, _R_HAT, N, 0.5, jnp.full(3, 1e-3), sharpness)
    t_r = rolling_resistance_torque(omega, _OMEGA_HAT, N, jnp.full(3, 2e-3), sharpness)
    total = total_spin_resistance_torque(omega, _R_HAT, N, 0.5, 1e-3, sharpness)
    total = total + total_rolling_resistance_torque(omega, _OMEGA_HAT, N, 2e-3, sharpness)
    return t_s, t_r, total


@settings(deadline=None, max_examples=40)
@given(
    omega=st.lists(st.floats(-5.0, 5.0, allow_nan=False), min_size=3, max_size=3),
    sharpness=st.sampled_from([1e-3, 0.1, 1.0]),
)
def test_torques_oppose_the_motion(omega, sharpness):
    omega = np.array(omega)
    t_s, t_r, total = (np.asarray(x) for x in _torques(omega, sharpness))
    assert t_s.shape == (3, 3) and t_r.shape == (3, 3) and total.shape == (3,)
    assert np.all(t_s @ omega <= 0.0) and np.all(t_r @ omega <= 0.0)
    assert float(np.dot(total, omega)) <= 0.0
    if np.linalg.norm(omega) > 1e-2:
        assert float(np.dot(total, omega)) < 0.0


def test_totals_are_sums_and_vmap_matches_per_wheel():
    omega = np.array([0.1, 1.2, 0.9])
    R_hat = _unit(np.array([[1.0, 0.0, -1.0], [0.0, 1.0, -1.0], [-1.0, -1.0, -1.0]]))
    N = np.array([30.0, 60.0, 90.0])
    mu = np.array([0.4, 0.5, 0.6])
    lever = np.asarray(_jit[spin_lever](N, R_EFF, E_EFF))
    per_wheel = np.asarray(_jit[spin_resistance_torque](omega, R_hat, N, mu, lever, 0.05))
    single = jax.jit(jax.vmap(spin_resistance_torque, in_axes=(None, 0, 0, 0, 0, None)))(
        omega, R_hat, N, mu, lever, 0.05
    )
    np.testing.assert_allclose(per_wheel, single, rtol=1e-15)
    total = _jit[total_spin_resistance_torque](omega, R_hat, N, mu, lever, 0.05)
    np.testing.assert_allclose(total, per_wheel.sum(axis=0), rtol=1e-15)
    rolling = np.asarray(_jit[rolling_resistance_torque](omega, R_hat, N, lever, 0.05))
    total = _jit[total_rolling_resistance_torque](omega, R_hat, N, lever, 0.05)
    np.testing.assert_allclose(total, rolling.sum(0), rtol=1e-15)


def test_unloaded_contacts_carry_no_torque():
    omega = np.array([0.3, 0.2, 1.0])
    assert np.all(np.asarray(_jit[spin_resistance_torque](omega, _e3, -10.0, 0.5, 1e-3, 0.1)) == 0)
    assert np.all(np.asarray(_jit[rolling_resistance_torque](omega, _e3, 0.0, 1e-3, 0.1)) == 0)


def _resisting_power(omega, N):
    lever = spin_lever(N, R_EFF, E_EFF)
    arm = hertz_contact_radius(N, R_EFF, E_EFF)
    t_s = spin_resistance_torque(omega, _e3, N, 0.5, lever, 1e-2)
    t_r = rolling_resistance_torque(omega, _e1, N, arm, 1e-2)
    return jnp.dot(t_s + t_r, omega)


def test_torque_gradients_finite_at_zero_speed_and_zero_force():
    grad = jax.jit(jax.grad(_resisting_power, argnums=(0, 1)))
    cases = [(np.zeros(3), 100.0), (np.array([0.1, 0.2, 0.3]), 0.0), (np.zeros(3), 0.0)]
    for omega, N in cases:
        g_omega, g_N = grad(omega, N)
        assert np.all(np.isfinite(g_omega)) and np.isfinite(float(g_N))
    # At zero speed the smooth torque vanishes and its slope is -μ N l_s / sharpness.
    jac = jax.jit(jax.jacfwd(spin_resistance_torque))(np.zeros(3), _e3, 100.0, 0.5, 1e-3, 1e-2)
    np.testing.assert_allclose(jac[2, 2], -0.5 * 100.0 * 1e-3 / 1e-2, rtol=1e-14)
