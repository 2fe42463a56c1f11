"""Kinematics against independent NumPy references: roller-angle rolling directions, the
no-slip condition report, slip at zero, master-slave speeds, least squares on singular
systems and ratios of badly scaled denominators (thesis §2.1, §2.2.4)."""

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

from atlasjax import _kinematics as K
from atlasjax._layout import Layout
from atlasjax._presets import atlas, orthogonal, orthogonal6

DEG = math.pi / 180
# one compilation per layout shape instead of one per operation (the file stays fast)
_no_slip_condition = eqx.filter_jit(K.no_slip_condition)


def _np_rows(lay):
    """aᵢ = R̂ᵢ × v̂ᵢ + cot αᵢ v̂ᵢ (eq. 2.118), in NumPy."""
    Rh = np.asarray(lay.contact_dirs)
    vh = np.asarray(lay.actuation_dirs)
    al = np.asarray(lay.roller_angles)
    return np.cross(Rh, vh) + (np.cos(al) / np.sin(al))[:, None] * vh


def _skewed_layout(alpha_deg):
    """Atlas at θ = 25° with unequal wheel radii and one roller angle α (not axis aligned)."""
    return atlas(
        25.0 * DEG,
        sphere_radius=0.37,
        wheel_radius=jnp.array([0.03, 0.045, 0.061]),
        roller_angle=alpha_deg * DEG,
    )


def _six_wheels():
    """Orthogonal six-wheel layout (eqs. 2.101-2.105) with unequal wheel radii."""
    base = orthogonal6()
    return Layout.from_vectors(
        base.contact_dirs,
        base.actuation_dirs,
        sphere_radius=0.8,
        wheel_radii=jnp.array([0.05, 0.06, 0.07, 0.04, 0.08, 0.055]),
    )


# --------------------------------------------------------------------- rolling directions
@pytest.mark.parametrize("alpha_deg", [60.0, 45.0, 120.0])
def test_rolling_directions_identity_for_roller_wheels(alpha_deg):
    lay = _skewed_layout(alpha_deg)
    R = float(lay.sphere_radius)
    Rh = np.asarray(lay.contact_dirs)
    vh = np.asarray(lay.actuation_dirs)
    cot = 1.0 / math.tan(alpha_deg * DEG)
    d = np.asarray(K.rolling_directions(lay))
    # closed form dᵢ = v̂ᵢ − cot αᵢ (R̂ᵢ × v̂ᵢ), tangent to the sphere
    np.testing.assert_allclose(d, vh - cot * np.cross(Rh, vh), rtol=0, atol=1e-14)
    np.testing.assert_allclose(np.sum(d * Rh, axis=1), 0.0, atol=1e-14)
    # R aᵢ·Ω = (Ω × R R̂ᵢ)·dᵢ for arbitrary Ω (docstring identity, eq. 2.118)
    A = _np_rows(lay)
    rng = np.random.default_rng(3)
    for Om in rng.normal(size=(4, 3)):
        lhs = R * A @ Om
        rhs = np.sum(np.cross(Om, R * Rh) * d, axis=1)
        np.testing.assert_allclose(rhs, lhs, rtol=1e-12, atol=1e-14)


# ----------------------------------------------------------------- no-slip condition report
def _np_jacobian(lay):
    A = _np_rows(lay)
    r = np.asarray(lay.wheel_radii)
    return np.linalg.solve(A.T @ A, A.T @ np.diag(r)) / float(lay.sphere_radius)


@pytest.mark.parametrize(
    "lay",
    [_skewed_layout(60.0), _skewed_layout(120.0), _six_wheels()],
    ids=["atlas-alpha60", "atlas-alpha120", "orthogonal6"],
)
def test_no_slip_condition_against_numpy(lay):
    cond = _no_slip_condition(lay)
    A = _np_rows(lay)
    s_J = np.linalg.svd(_np_jacobian(lay), compute_uv=False)
    np.testing.assert_allclose(cond.singular_values, s_J, rtol=1e-12)
    np.testing.assert_allclose(cond.condition_number, s_J[0] / s_J[-1], rtol=1e-12)
    assert float(cond.condition_number) > 1.0  # not isotropic: the test separates σ_max, σ_min
    tr_inv = np.trace(np.linalg.inv(A.T @ A))
    bound = 1.0 / np.sqrt(tr_inv)
    np.testing.assert_allclose(cond.sigma_min_lower, bound, rtol=1e-12)
    # it is a lower bound on σ_min of [A] (σ_min⁻² <= Σ σ⁻² = tr (AᵀA)⁻¹)
    s_A = np.linalg.svd(A, compute_uv=False)
    assert float(cond.sigma_min_lower) <= s_A[-1] * (1 + 1e-12)
    assert int(cond.status) == K.STATUS_OK


def test_sigma_min_lower_orthogonal_closed_form():
    # [A]ᵀ[A] = 𝟙 (eq. 2.41), so the bound is 1/sqrt(3) < σ_min = 1.
    cond = _no_slip_condition(orthogonal())
    np.testing.assert_allclose(cond.sigma_min_lower, 1.0 / math.sqrt(3.0), rtol=1e-12)


# --------------------------------------------------------------------------- slip indicator
def test_slip_indicator_is_exactly_zero_without_slip():
    lay = orthogonal(sphere_radius=1.0, wheel_radius=0.5)
    # at rest: no speeds, no slip
    assert float(K.slip_indicator(lay, jnp.zeros(3))) == 0.0
    assert float(K.slip_indicator(lay, jnp.zeros(3), jnp.zeros(3))) == 0.0
    # moving without slip, with wheel speeds built so that rᵢωᵢ = R aᵢ·Ω exactly
    # (powers of two: the products are exact)
    A = K.constraint_rows(lay)
    Om = jnp.array([1.0, 2.0, 4.0])
    w = (lay.sphere_radius / lay.wheel_radii) * (A @ Om)
    assert np.all(np.asarray(K.slip_velocities(lay, w, Om)) == 0.0)
    assert float(K.slip_indicator(lay, w, Om)) == 0.0


def test_slip_indicator_with_slip_matches_eq_2_36():
    lay = _skewed_layout(60.0)
    w = np.array([3.0, -1.5, 2.0])
    Om = np.array([0.1, -0.2, 0.05])
    A = _np_rows(lay)
    r = np.asarray(lay.wheel_radii)
    S = (r * w - float(lay.sphere_radius) * A @ Om) / (r * w)
    np.testing.assert_allclose(K.slip_indicator(lay, w, Om), np.sqrt(np.sum(S**2)), rtol=1e-12)


# ------------------------------------------------------------------------ master-slave speeds
def test_master_slave_speeds_non_unit_master_speeds():
    lay = _six_wheels()
    masters = (0, 2, 4)
    wm = np.array([2.0, -3.0, 0.5])
    w, Om = K.master_slave_speeds(lay, wm, masters)
    A = _np_rows(lay)
    r = np.asarray(lay.wheel_radii)
    R = 0.8
    Om_ref = np.linalg.solve(A[list(masters)], r[list(masters)] * wm / R)
    np.testing.assert_allclose(Om, Om_ref, rtol=1e-12)
    np.testing.assert_allclose(w, R * A @ Om_ref / r, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(w)[list(masters)], wm, rtol=1e-12)


# --------------------------------------------------------------------- singular least squares
def test_least_squares_on_singular_layout_matches_lstsq():
    # Mecanum wheels on the orthogonal layout are singular (eq. 2.127).
    lay = orthogonal(roller_angle=45.0 * DEG)
    A = _np_rows(lay)
    b = np.array([0.3, -0.7, 0.2])
    Om, singular = K.least_squares_solve(jnp.asarray(A), jnp.asarray(b))
    assert bool(singular)
    ref, *_ = np.linalg.lstsq(A, b, rcond=None)
    # cot 45° is not exactly 1 in floating point, so the null component of Aᵀb is a rounding
    # error (~1e-16) that the regularisation ε = 1e-12 tr G amplifies to ~1e-5: hence 1e-4.
    np.testing.assert_allclose(Om, ref, rtol=1e-4, atol=1e-4)


def test_least_squares_singular_is_tikhonov_regularised():
    # Rank-2 rows whose second singular value is small (1e-5): flagged singular, and the
    # documented Tikhonov solve (G + ε𝟙) x = Aᵀb, ε = 1e-12 tr G, is what comes back.
    rng = np.random.default_rng(11)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    A = np.diag([1.0, 1e-5, 0.0]) @ Q
    b = np.array([0.4, 0.9, -0.3])
    Om, singular = K.least_squares_solve(jnp.asarray(A), jnp.asarray(b))
    assert bool(singular)
    G = A.T @ A
    ref = np.linalg.solve(G + 1e-12 * np.trace(G) * np.eye(3), A.T @ b)
    np.testing.assert_allclose(Om, ref, rtol=1e-5)


def test_solve_sym3_zero_matrix_and_zero_weights_are_finite():
    x = K._solve_sym3(jnp.zeros((3, 3)), jnp.zeros(3))
    assert np.all(np.asarray(x) == 0.0)
    A = _np_rows(_skewed_layout(60.0))
    Om, _ = K.least_squares_solve(jnp.asarray(A), jnp.ones(3), weights=jnp.zeros(3))
    assert np.all(np.isfinite(np.asarray(Om)))
    np.testing.assert_array_equal(Om, 0.0)


# ------------------------------------------------------------------------------ safe ratio
def _np_safe_ratio(num, den):
    small = np.abs(den) <= 1e-9 * np.max(np.abs(den))
    return np.where(small, 0.0, num / np.where(small, 1.0, den))


@pytest.mark.parametrize(
    ("den", "kept"),
    [
        # milli scale: the threshold is 2e-12, so 1e-8 counts and only 1e-13 is dropped
        (np.array([1e-3, -2e-3, 1e-13, 1e-8]), 3),
        # kilo scale: the threshold is 3e-5, so 1e-7 and 2e-5 are dropped
        (np.array([1e4, -3e4, 1e-7, 2e-5]), 2),
    ],
    ids=["milli", "kilo"],
)
def test_safe_ratio_threshold_is_relative(den, kept):
    num = np.array([1.0, 2.0, -3.0, 4.0])
    ref = _np_safe_ratio(num, den)
    assert np.count_nonzero(ref) == kept
    np.testing.assert_allclose(K.safe_ratio(jnp.asarray(num), jnp.asarray(den)), ref, rtol=1e-15)


def test_a_zero_gram_matrix_is_singular():
    """No rows (or zero weights) give no information about Ω: singular, not NaN / ok."""
    from atlasjax._kinematics import _gram_measure, least_squares_solve

    assert float(_gram_measure(jnp.zeros((3, 3)))) == 0.0
    _, singular = least_squares_solve(jnp.zeros((3, 3)), jnp.ones(3))
    assert bool(singular)
    _, singular = least_squares_solve(jnp.eye(3), jnp.ones(3), weights=jnp.zeros(3))
    assert bool(singular)
