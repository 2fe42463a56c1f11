"""Tests for the omnidirectional wheel shape (thesis §3.1.1, §4.1)."""

import math

import equinox as eqx
import hypothesis.strategies as st
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings

from atlasjax._wheel_shape import (
    WheelShape,
    excitation,
    gap_depth,
    kink_angles,
    mecanum_depth,
    peak_excitation,
    radius_profile,
    radius_rates,
)

# The thesis' standard wheel (chapter 3 and NOTES): 14 rollers, η = 0.4485, r_b = 7.58 cm,
# on a sphere of radius 1.22 m.
N_ROLLERS = 14.0
ETA = 0.4485
R_B = 0.0758
R_SPHERE = 1.22
PITCH = 2.0 * math.pi / N_ROLLERS
GAP = ETA * PITCH

# Jitted once at import: eager evaluation would compile every primitive separately.
_profile = jax.jit(radius_profile)
_gap_depth = jax.jit(gap_depth)
_mecanum_depth = jax.jit(mecanum_depth)
_kinks = jax.jit(kink_angles)
_peaks = jax.jit(peak_excitation)


def _thesis_shape(profile="thesis", eta=ETA):
    return WheelShape.standard(N_ROLLERS, eta, R_B, profile=profile)


def _printed_gap_depth(n, eta, rb, R):
    """Eqs. 3.4-3.6 exactly as printed, in NumPy float64."""
    theta_s = eta * 2.0 * np.pi / n
    theta_R = 2.0 * np.arcsin(rb / R * np.sin(theta_s / 2.0))
    return R * (1.0 - np.cos(theta_R / 2.0)) + rb * (1.0 - np.cos(theta_s / 2.0))


def _pitch_samples(shape, num=200_001):  # = _ROWS
    """Angles covering one pitch of every wheel, shape (num, wheels)."""
    pitch = 2.0 * np.pi / np.asarray(shape.num_rollers)
    return np.linspace(0.0, 1.0, num)[:, None] * pitch[None, :]


_profile_batch_jit = jax.jit(jax.vmap(radius_profile, in_axes=(None, 0, None)))
_excitation_batch_jit = jax.jit(jax.vmap(excitation, in_axes=(None, 0, None)))


_ROWS = 200_001


def _padded(thetas):
    """Pad to a fixed row count so every batch call reuses one compiled program."""
    thetas = np.asarray(thetas)
    return np.concatenate([thetas, np.zeros((_ROWS - len(thetas), thetas.shape[1]))])


def _profile_batch(shape, thetas):
    """radius_profile at many angle vectors, thetas of shape (samples, wheels), as NumPy."""
    out = _profile_batch_jit(shape, _padded(thetas), R_SPHERE)
    return tuple(np.asarray(x)[: len(thetas)] for x in out)


def _excitation_batch(shape, thetas):
    return np.asarray(_excitation_batch_jit(shape, _padded(thetas), R_SPHERE))[: len(thetas)]


# --------------------------------------------------------------------- gap depth


def test_gap_depth_thesis_value():
    depth = float(_gap_depth(N_ROLLERS, ETA, R_B, R_SPHERE))
    reference = _printed_gap_depth(N_ROLLERS, ETA, R_B, R_SPHERE)
    assert depth == pytest.approx(reference, rel=1e-6)
    assert depth == pytest.approx(4.07e-4, rel=1e-3)
    assert math.sqrt(3.0) * depth == pytest.approx(0.705e-3, rel=5e-3)


@pytest.mark.parametrize("eta", [1e-3, 0.1, 0.4485, 0.8, 1.0])
@pytest.mark.parametrize("n", [3.0, 14.0, 40.0])
def test_gap_depth_matches_printed_form(eta, n):
    depth = float(_gap_depth(n, eta, R_B, R_SPHERE))
    assert depth == pytest.approx(_printed_gap_depth(n, eta, R_B, R_SPHERE), rel=1e-9)


def test_gap_depth_zero_and_small_gap_asymptote():
    assert float(_gap_depth(N_ROLLERS, 0.0, R_B, R_SPHERE)) == 0.0
    # Small gaps: Δr ≈ (θ_s/2)²/2 (r_b + r_b²/R); the printed form loses all digits here.
    eta = 1e-7
    half = eta * math.pi / N_ROLLERS
    asymptote = 0.5 * half**2 * (R_B + R_B**2 / R_SPHERE)
    assert float(_gap_depth(N_ROLLERS, eta, R_B, R_SPHERE)) == pytest.approx(asymptote, rel=1e-9)


# --------------------------------------------------------------------- profiles


@settings(deadline=None, max_examples=60)
@given(
    theta=st.floats(-60.0, 60.0, allow_nan=False),
    periods=st.integers(-6, 6),
    profile=st.sampled_from(["thesis", "half_sine"]),
)
def test_profile_is_periodic_in_the_roller_pitch(theta, periods, profile):
    shape = _thesis_shape(profile)
    th = np.full(3, theta)
    r0, d0, dd0 = _profile(shape, th, R_SPHERE)
    r1, d1, dd1 = _profile(shape, th + periods * PITCH, R_SPHERE)
    np.testing.assert_allclose(r1, r0, rtol=0.0, atol=1e-12)
    phi = theta % PITCH
    if min(phi, abs(phi - GAP), PITCH - phi) > 1e-8:  # derivatives jump at the kinks
        np.testing.assert_allclose(d1, d0, rtol=1e-8, atol=1e-12)
        np.testing.assert_allclose(dd1, dd0, rtol=1e-8, atol=1e-10)


@settings(deadline=None, max_examples=20)
@given(theta=st.floats(-60.0, 60.0, allow_nan=False))
def test_mecanum_profile_is_periodic(theta):
    shape = WheelShape.mecanum(16.0, 0.01, R_B)
    th = np.full(3, theta)
    a = _profile(shape, th, R_SPHERE)
    b = _profile(shape, th + 3.0 * 2.0 * math.pi / 16.0, R_SPHERE)
    for x, y in zip(a, b):
        np.testing.assert_allclose(y, x, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("profile", ["thesis", "half_sine"])
def test_round_wheel_is_exactly_round(profile):
    shape = WheelShape.standard(N_ROLLERS, 0.0, R_B, profile=profile)
    thetas = np.linspace(-3.0, 3.0, 1001)[:, None] * np.ones(3)
    r, d, dd = _profile_batch(shape, thetas)
    assert np.all(r == R_B)
    assert np.all(d == 0.0) and np.all(dd == 0.0)


def test_thesis_profile_matches_eq_3_11_inside_the_gap():
    theta = np.array([0.1, 0.5, 0.9]) * GAP
    r, _, _ = _profile(_thesis_shape(), theta, R_SPHERE)
    depth = float(_gap_depth(N_ROLLERS, ETA, R_B, R_SPHERE))
    np.testing.assert_allclose(r, R_B - depth * np.sin(N_ROLLERS * theta / ETA), rtol=1e-14)
    # Outside the gap, on the roller: r_w = r_b.
    r_out, _, _ = _profile(_thesis_shape(), GAP + np.array([0.01, 0.2, 0.5]) * (PITCH - GAP), 1.22)
    assert np.all(np.asarray(r_out) == R_B)


def test_thesis_profile_extremes_and_zero_mean():
    shape = _thesis_shape()
    depth = float(_gap_depth(N_ROLLERS, ETA, R_B, R_SPHERE))
    thetas = _pitch_samples(shape)
    r, _, _ = _profile_batch(shape, thetas)
    assert float(r.min()) == pytest.approx(R_B - depth, abs=1e-12)
    assert float(r.max()) == pytest.approx(R_B + depth, abs=1e-12)
    e = _excitation_batch(shape, thetas)
    mean = np.trapezoid(e, thetas, axis=0) / PITCH
    np.testing.assert_allclose(mean, 0.0, atol=1e-6 * depth)


def test_half_sine_profile_is_a_single_dip():
    shape = _thesis_shape("half_sine")
    depth = float(_gap_depth(N_ROLLERS, ETA, R_B, R_SPHERE))
    thetas = _pitch_samples(shape)
    r, _, _ = _profile_batch(shape, thetas)
    assert np.all(r <= R_B)
    assert float(r.min()) == pytest.approx(R_B - depth, abs=1e-12)
    e = _excitation_batch(shape, thetas)
    mean = np.trapezoid(e, thetas, axis=0) / PITCH
    np.testing.assert_allclose(mean, -2.0 / math.pi * ETA * depth, rtol=1e-6)


# --------------------------------------------------------------------- derivatives

_SHAPES = {
    "thesis": lambda: WheelShape.standard([14.0, 12.0, 20.0], [0.4485, 0.3, 1.0], R_B),
    "half_sine": lambda: WheelShape.standard(
        [14.0, 12.0, 20.0], [0.4485, 0.3, 0.9], R_B, profile="half_sine"
    ),
    "mecanum": lambda: WheelShape.mecanum([16.0, 16.0, 24.0], [0.012, 0.02, 0.008], R_B),
}


def _smooth_points(shape):
    """Local angles well inside each smooth piece: inside the gap and on the roller."""
    pitch = 2.0 * np.pi / np.asarray(shape.num_rollers)
    gap = np.asarray(shape.roundness) * pitch
    fractions = np.array([0.13, 0.37, 0.61, 0.88])
    inside = fractions[:, None] * gap[None, :]
    outside = gap[None, :] + fractions[:, None] * (pitch - gap)[None, :]
    offset = 3.0 * pitch[None, :]  # also away from the first pitch
    return np.concatenate([inside, outside, inside - offset, inside + offset])


@pytest.mark.parametrize("name", list(_SHAPES))
def test_analytic_derivatives_match_finite_differences(name):
    shape = _SHAPES[name]()
    thetas = _smooth_points(shape)
    _, d, dd = _profile_batch(shape, thetas)
    h1, h2 = 1e-6, 1e-5
    steps = np.array([h1, -h1, h2, 0.0, -h2])
    e = _excitation_batch(shape, np.concatenate([thetas + h for h in steps]))
    e = e.reshape(len(steps), *thetas.shape)
    fd1 = (e[0] - e[1]) / (2.0 * h1)
    fd2 = (e[2] - 2.0 * e[3] + e[4]) / h2**2
    scale1 = np.max(np.abs(d))
    scale2 = np.max(np.abs(dd))
    np.testing.assert_allclose(fd1, d, rtol=1e-6, atol=1e-6 * scale1)
    np.testing.assert_allclose(fd2, dd, rtol=1e-6, atol=1e-6 * scale2)
    assert scale1 > 0.0 and scale2 > 0.0


@pytest.mark.parametrize("name", list(_SHAPES))
def test_autodiff_slope_matches_analytic_slope(name):
    shape = _SHAPES[name]()
    thetas = _smooth_points(shape)
    grad_r = jax.jit(jax.vmap(jax.grad(lambda th: jnp.sum(radius_profile(shape, th, 1.22)[0]))))
    _, d, _ = _profile_batch(shape, thetas)
    np.testing.assert_allclose(grad_r(thetas), d, rtol=1e-12, atol=1e-15)


def test_radius_rates_are_the_chain_rule():
    shape = _SHAPES["thesis"]()
    theta0 = _smooth_points(shape)[1]
    theta_dot = np.array([0.1, 1.2, 0.9])
    theta_ddot = np.array([0.5, -0.3, 2.0])

    def r_of_t(t):
        theta = theta0 + theta_dot * t + 0.5 * theta_ddot * t**2
        return radius_profile(shape, theta, R_SPHERE)[0]

    _, d, dd = _profile(shape, theta0, R_SPHERE)
    r_dot, r_ddot = jax.jit(radius_rates)(d, dd, theta_dot, theta_ddot)
    derivatives = jax.jit(lambda t: (jax.jacfwd(r_of_t)(t), jax.jacfwd(jax.jacfwd(r_of_t))(t)))
    first, second = derivatives(0.0)
    np.testing.assert_allclose(first, r_dot, rtol=1e-12)
    np.testing.assert_allclose(second, r_ddot, rtol=1e-12)


def test_kink_angles_are_where_the_slope_jumps():
    shape = WheelShape.standard([14.0, 14.0, 14.0], [ETA, 0.0, 1.0], R_B)
    kinks = _kinks(shape)
    assert kinks.angles.shape == (3, 2) and kinks.mask.shape == (3, 2)
    assert np.all(np.isfinite(kinks.angles))
    # η = 0.4485: both edges; η = 0: none; η = 1 (thesis profile): a plain sine, none.
    np.testing.assert_array_equal(kinks.mask, [[True, True], [False, False], [False, False]])
    np.testing.assert_allclose(kinks.angles[0], [0.0, GAP], rtol=1e-15)
    # The right-sided slope at each kink differs from the left-sided one.
    eps = 1e-9
    one = _thesis_shape()
    for angle in (0.0, GAP):
        _, right, _ = _profile(one, np.full(3, angle), R_SPHERE)
        _, left, _ = _profile(one, np.full(3, angle - eps), R_SPHERE)
        assert abs(float(right[0]) - float(left[0])) > 1e-3
    # The one-sided (right) value is returned exactly at the gap start.
    _, at_start, _ = _profile(one, np.zeros(3), R_SPHERE)
    depth = float(_gap_depth(N_ROLLERS, ETA, R_B, R_SPHERE))
    np.testing.assert_allclose(at_start, -depth * 2.0 * np.pi / GAP, rtol=1e-14)
    # Half sine at η = 1 keeps the kink at the gap start; Mecanum wheels have none.
    half = _kinks(WheelShape.standard(14.0, 1.0, R_B, profile="half_sine"))
    assert np.all(half.mask[:, 0]) and not np.any(half.mask[:, 1])
    assert not np.any(_kinks(WheelShape.mecanum(16.0, 0.01, R_B)).mask)


@pytest.mark.parametrize("name", list(_SHAPES))
def test_peak_excitation_matches_dense_sampling(name):
    shape = _SHAPES[name]()
    thetas = _pitch_samples(shape)
    r, d, dd = _profile_batch(shape, thetas)
    peaks = _peaks(shape, R_SPHERE)
    e = r - np.asarray(shape.base_radius)
    np.testing.assert_allclose(np.max(np.abs(e), axis=0), peaks.position, rtol=1e-6)
    np.testing.assert_allclose(np.max(np.abs(d), axis=0), peaks.velocity, rtol=1e-6)
    np.testing.assert_allclose(np.max(np.abs(dd), axis=0), peaks.acceleration, rtol=1e-6)


def test_peak_excitation_is_zero_for_a_round_wheel_with_finite_gradient():
    def total(eta):
        peaks = peak_excitation(WheelShape.standard(N_ROLLERS, eta, R_B), R_SPHERE)
        return sum(jnp.sum(p) for p in peaks)

    value, grad = jax.jit(jax.value_and_grad(total))(0.0)
    assert float(value) == 0.0
    assert bool(jnp.isfinite(grad))


# --------------------------------------------------------------------- parameter gradients


def _excitation_sum(eta, rb, R, theta, profile):
    shape = WheelShape.standard(N_ROLLERS, eta, rb, profile=profile)
    return jnp.sum(excitation(shape, theta, R))


_excitation_sum_jit = jax.jit(_excitation_sum, static_argnums=4)


_all_grads = jax.jit(jax.grad(_excitation_sum, argnums=(0, 1, 2, 3)), static_argnums=4)


@pytest.mark.parametrize("profile", ["thesis", "half_sine"])
@pytest.mark.parametrize("eta", [0.0, 1.0, ETA])
@pytest.mark.parametrize("where", ["start", "end", "inside", "outside"])
def test_parameter_gradients_are_finite(profile, eta, where):
    gap = eta * PITCH
    local = {"start": 0.0, "end": gap, "inside": 0.3 * gap, "outside": gap + 0.5 * (PITCH - gap)}
    theta = np.full(3, local[where]) + np.array([0.0, PITCH, -2.0 * PITCH])
    grads = _all_grads(eta, R_B, R_SPHERE, theta, profile)
    assert all(np.all(np.isfinite(g)) for g in grads)


@pytest.mark.parametrize("profile", ["thesis", "half_sine"])
def test_roundness_gradient_matches_finite_difference(profile):
    theta = np.array([0.21, 0.55, 0.8]) * GAP + np.array([0.0, PITCH, 5.0 * PITCH])
    args = (R_B, R_SPHERE, theta, profile)
    grad = _all_grads(ETA, *args)
    h = 1e-6
    f = _excitation_sum_jit
    fd_eta = (f(ETA + h, *args) - f(ETA - h, *args)) / (2.0 * h)
    assert float(grad[0]) == pytest.approx(float(fd_eta), rel=1e-6)
    fd_rb = (
        f(ETA, R_B + h, R_SPHERE, theta, profile) - f(ETA, R_B - h, R_SPHERE, theta, profile)
    ) / (2.0 * h)
    assert float(grad[1]) == pytest.approx(float(fd_rb), rel=1e-6)
    fd_R = (
        f(ETA, R_B, R_SPHERE + h, theta, profile) - f(ETA, R_B, R_SPHERE - h, theta, profile)
    ) / (2.0 * h)
    assert float(grad[2]) == pytest.approx(float(fd_R), rel=1e-5)


def test_mecanum_gradients_are_finite():
    def total(rr, R):
        shape = WheelShape.mecanum(16.0, rr, R_B)
        return jnp.sum(excitation(shape, jnp.array([0.0, 0.1, 2.0]), R))

    grads = jax.jit(jax.grad(total, argnums=(0, 1)))(0.01, R_SPHERE)
    assert all(np.isfinite(float(g)) and float(g) != 0.0 for g in grads)


# --------------------------------------------------------------------- Mecanum depth


@pytest.mark.parametrize("rr, R", [(0.02, 1.22), (0.05, 0.3), (0.1, 0.1), (0.3, 0.2)])
def test_mecanum_depth_equals_printed_eq_4_4(rr, R):
    printed = R + rr - math.sqrt(R * (R + 2.0 * rr))
    assert float(_mecanum_depth(rr, R)) == pytest.approx(printed, rel=1e-12)


def test_mecanum_depth_small_roller_asymptote():
    R = R_SPHERE
    for rr in (1e-4, 1e-6, 1e-9):
        assert float(_mecanum_depth(rr, R)) == pytest.approx(rr**2 / (2.0 * R), rel=2.0 * rr / R)
    # The printed form cancels catastrophically here; ours does not.
    rr = 1e-9
    printed = R + rr - math.sqrt(R * (R + 2.0 * rr))
    assert abs(printed - rr**2 / (2.0 * R)) > 1e-3 * rr**2 / (2.0 * R)


def test_mecanum_profile_is_eq_4_6():
    shape = WheelShape.mecanum(16.0, 0.01, R_B)
    theta = np.array([0.0, 0.03, 1.7])
    r, _, _ = _profile(shape, theta, R_SPHERE)
    expected = R_B - float(_mecanum_depth(0.01, R_SPHERE)) * np.sin(16.0 * theta)
    np.testing.assert_allclose(r, expected, rtol=1e-15)
    assert float(shape.roundness[0]) == 1.0


# --------------------------------------------------------------------- validation


def test_invalid_roundness_raises():
    with pytest.raises(ValueError, match="roundness"):
        WheelShape.standard(14.0, 1.5, R_B)
    with pytest.raises(ValueError, match="roundness"):
        WheelShape.standard(14.0, -0.1, R_B)


def test_invalid_num_rollers_raises():
    with pytest.raises(ValueError, match="num_rollers"):
        WheelShape.standard(0.0, 0.4, R_B)
    with pytest.raises(ValueError, match="num_rollers"):
        WheelShape.mecanum(0, 0.01, R_B)


def test_nan_raises_naming_the_field():
    with pytest.raises(ValueError, match="base_radius"):
        WheelShape.standard(14.0, 0.4, [R_B, float("nan"), R_B])
    with pytest.raises(ValueError, match="roundness"):
        WheelShape.standard(14.0, float("nan"), R_B)


def test_other_invalid_inputs_raise():
    with pytest.raises(ValueError, match="base_radius"):
        WheelShape.standard(14.0, 0.4, 0.0)
    with pytest.raises(ValueError, match="roller_radius"):
        WheelShape.mecanum(16.0, 0.0, R_B)
    with pytest.raises(ValueError, match="kind"):
        WheelShape(
            kind="swedish",
            profile="thesis",
            num_rollers=jnp.ones(3),
            roundness=jnp.ones(3),
            base_radius=jnp.ones(3),
            roller_radius=jnp.ones(3),
        )
    with pytest.raises(ValueError, match="profile"):
        WheelShape.standard(14.0, 0.4, R_B, profile="square")
    with pytest.raises(ValueError, match="roundness"):
        WheelShape(
            kind="standard",
            profile="thesis",
            num_rollers=jnp.ones(3),
            roundness=jnp.ones(2),
            base_radius=jnp.ones(3),
            roller_radius=jnp.ones(3),
        )
    with pytest.raises(ValueError, match="base_radius"):
        WheelShape.standard([14.0, 14.0, 14.0], 0.4, [R_B, R_B])
    with pytest.raises(ValueError, match="num_rollers"):
        WheelShape.standard([14.0, 14.0], 0.4, R_B, num_wheels=3)


def test_construction_broadcasts_and_converts():
    shape = WheelShape.standard(14, 0.4, R_B, num_wheels=4)
    assert shape.num_rollers.shape == (4,) and shape.num_wheels == 4
    assert jnp.issubdtype(shape.num_rollers.dtype, jnp.floating)
    assert WheelShape.mecanum([16.0, 16.0], 0.01, R_B).num_wheels == 2
    assert WheelShape.standard(14.0, 0.4, R_B).num_wheels == 3


def test_construction_under_jit_skips_value_checks():
    @jax.jit
    def build(eta):
        return excitation(WheelShape.standard(14.0, eta, R_B), jnp.full((3,), 0.3 * GAP), 1.22)

    assert np.all(np.isfinite(build(ETA)))


# --------------------------------------------------------------------- transformations


@pytest.mark.parametrize("profile", ["thesis", "half_sine"])
def test_vmap_over_a_batch_of_shapes(profile):
    members = [
        WheelShape.standard(14.0, ETA, R_B, profile=profile),
        WheelShape.standard([12.0, 10.0, 8.0], [0.2, 0.5, 1.0], 0.05, profile=profile),
        WheelShape.standard(20.0, 0.0, [0.1, 0.08, 0.06], profile=profile),
    ]
    batch = jax.tree.map(lambda *xs: jnp.stack(xs), *members)
    theta = np.array([0.01, 0.27, 1.9])
    batched = jax.jit(jax.vmap(radius_profile, in_axes=(0, None, None)))(batch, theta, R_SPHERE)
    for i, member in enumerate(members):
        single = _profile(member, theta, R_SPHERE)
        for b, s in zip(batched, single):
            np.testing.assert_allclose(b[i], s, rtol=1e-15, atol=0.0)


def test_jit_does_not_retrace_on_new_values():
    @jax.jit
    @eqx.debug.assert_max_traces(max_traces=1)
    def f(shape, theta, R):
        return radius_profile(shape, theta, R)

    f(WheelShape.standard(14.0, ETA, R_B), jnp.array([0.1, 0.2, 0.3]), 1.22)
    f(
        WheelShape.standard(jnp.array([12.0, 13.0, 14.0]), 0.3, jnp.array([0.05, 0.06, 0.07])),
        jnp.array([1.1, -0.2, 4.3]),
        0.9,
    )
    with pytest.raises(Exception):  # a different static kind needs (and forbids) a new trace
        f(WheelShape.mecanum(16.0, 0.01, R_B), jnp.array([0.1, 0.2, 0.3]), 1.22)
