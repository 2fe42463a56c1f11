"""Resistance torque totals (eqs. 3.20, 3.31, 3.40) over a leading batch of contact sets:
the sum runs over the wheels (axis −2), never over the batch, checked against NumPy."""

import jax.numpy as jnp
import numpy as np

from atlasjax._contact import total_rolling_resistance_torque, total_spin_resistance_torque


def _unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


RNG = np.random.default_rng(5)
OMEGA = np.array([0.8, -0.3, 1.1])
AXES = _unit(RNG.normal(size=(2, 3, 3)))  # 2 contact sets of 3 wheels
N = np.array([20.0, 35.0, 12.0])
EPS = 0.05


def test_total_rolling_resistance_torque_sums_over_wheels_per_batch():
    arm = np.array([1e-3, 2e-3, 3e-3])
    out = total_rolling_resistance_torque(
        jnp.asarray(OMEGA), jnp.asarray(AXES), jnp.asarray(N), jnp.asarray(arm), EPS
    )
    rate = AXES @ OMEGA  # (2, 3)
    ref = -np.sum((N * arm * np.tanh(rate / EPS))[..., None] * AXES, axis=1)  # eq. 3.20
    assert out.shape == (2, 3)
    np.testing.assert_allclose(out, ref, rtol=1e-12, atol=1e-15)
    # each batch entry equals the unbatched total
    for b in range(2):
        single = total_rolling_resistance_torque(
            jnp.asarray(OMEGA), jnp.asarray(AXES[b]), jnp.asarray(N), jnp.asarray(arm), EPS
        )
        np.testing.assert_allclose(single, ref[b], rtol=1e-12, atol=1e-15)


def test_total_spin_resistance_torque_sums_over_wheels_per_batch():
    mu = np.array([0.9, 0.8, 0.7])
    lever = np.array([4e-4, 5e-4, 6e-4])
    out = total_spin_resistance_torque(
        jnp.asarray(OMEGA),
        jnp.asarray(AXES),
        jnp.asarray(N),
        jnp.asarray(mu),
        jnp.asarray(lever),
        EPS,
    )
    rate = AXES @ OMEGA
    ref = -np.sum((mu * N * lever * np.tanh(rate / EPS))[..., None] * AXES, axis=1)  # eq. 3.31
    assert out.shape == (2, 3)
    np.testing.assert_allclose(out, ref, rtol=1e-12, atol=1e-15)
