"""Tests for the omnidirectional wheel shape (thesis §3.1.1, §4.1)."""

import math

import equinox as eqx
import hypothesis.strategies as st
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings

from atlasjax._profiles import profile_names, variant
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

# The thesis' standard wheel (chapter 3, docs/model.md F14): 14 rollers, η = 0.4485, r_b = 7.58 cm,
# on a sphere of radius 1.22 m.
N_ROLLERS = 14.0
ETA = 0.4485
R_B = 0.0758
R_SPHERE = 1.22
PITCH = 2.0 * math.pi / N_ROLLERS
GAP = ETA * PITCH
#: the standard-wheel profiles of the sine form (the printed eq. 3.11, the half sine), from
#: the profile registry
SINE_PROFILES = [n for n in profile_names("standard") if variant(n, "standard").form == "sine"]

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
    profile=st.sampled_from(SINE_PROFILES),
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


@pytest.mark.parametrize("profile", SINE_PROFILES)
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
    "thesis": lambda: WheelShape.standard(
        [14.0, 12.0, 20.0], [0.4485, 0.3, 1.0], R_B, profile="thesis"
    ),
    "geometric": lambda: WheelShape.standard([14.0, 12.0, 20.0], [0.4485, 0.3, 0.9], R_B),
    "geometric_fillet": lambda: WheelShape.standard(
        [14.0, 12.0, 20.0], [0.4485, 0.3, 0.6], R_B, fillet_radius=[4e-4, 1e-3, 2e-4]
    ),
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
    shape = WheelShape.standard([14.0, 14.0, 14.0], [ETA, 0.0, 1.0], R_B, profile="thesis")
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
    # the kinks themselves too: the geometric envelope's extremes sit on its cusp
    thetas = np.concatenate([_pitch_samples(shape)[:-2], np.asarray(_kinks(shape).angles).T])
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


@pytest.mark.parametrize("profile", SINE_PROFILES)
@pytest.mark.parametrize("eta", [0.0, 1.0, ETA])
@pytest.mark.parametrize("where", ["start", "end", "inside", "outside"])
def test_parameter_gradients_are_finite(profile, eta, where):
    gap = eta * PITCH
    local = {"start": 0.0, "end": gap, "inside": 0.3 * gap, "outside": gap + 0.5 * (PITCH - gap)}
    theta = np.full(3, local[where]) + np.array([0.0, PITCH, -2.0 * PITCH])
    grads = _all_grads(eta, R_B, R_SPHERE, theta, profile)
    assert all(np.all(np.isfinite(g)) for g in grads)


@pytest.mark.parametrize("profile", SINE_PROFILES)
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
            fillet_radius=jnp.zeros(3),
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
            fillet_radius=jnp.zeros(3),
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


@pytest.mark.parametrize("profile", SINE_PROFILES)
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


# --------------------------------------------------------------------- geometric envelope


def _roller_curves(n, eta, r_b, rho):
    """The wheel-plane cross-section of one barrel roller centred on the +y axis, as curves
    p(t), t ∈ [0, 1]: the rim arc (radius r_b about the wheel centre), the two fillets and
    the two flat end faces (perpendicular to the roller axis, down to the axis). Built from
    the geometry alone (no envelope formula)."""
    half = 0.5 * (1.0 - eta) * 2.0 * np.pi / n  # θ_b / 2
    x_e = r_b * np.sin(half)  # half chord: the end faces are x = ±x_e
    axis_y = 0.5 * r_b * np.cos(half)  # roller axis height (any value below the corners)
    if rho == 0.0:
        phi_c = half
        corner_y = r_b * np.cos(half)
    else:
        a = r_b - rho
        phi_c = np.arcsin((x_e - rho) / a)
        cx, cy = a * np.sin(phi_c), a * np.cos(phi_c)
        corner_y = cy
    curves = [lambda t: r_b * np.stack([np.sin((2 * t - 1) * phi_c), np.cos((2 * t - 1) * phi_c)])]
    for sgn in (1.0, -1.0):
        if rho > 0.0:
            # fillet from the rim tangent point (angle φ_c) to the end face (normal along +x)
            curves.append(
                lambda t, s=sgn: np.stack(
                    [
                        s * (cx + rho * np.sin(phi_c + t * (0.5 * np.pi - phi_c))),
                        cy + rho * np.cos(phi_c + t * (0.5 * np.pi - phi_c)),
                    ]
                )
            )
        curves.append(
            lambda t, s=sgn: np.stack([s * x_e + 0 * t, corner_y + t * (axis_y - corner_y)])
        )
    return curves


def _brute_force_radius(n, eta, r_b, rho, R, theta):
    """r_w(θ) by brute force: the sphere centre sits on the contact line at the largest
    height d where its distance to every roller curve is still ≥ R (found by bisection),
    distances by dense sampling plus bounded scalar minimisation of each curve parameter.
    Also returns the contact point and its unit normal (towards the sphere centre)."""
    from scipy.optimize import brentq, minimize_scalar

    pitch = 2.0 * np.pi / n
    gap = eta * pitch
    curves = _roller_curves(n, eta, r_b, rho)
    # roller j's middle sits at wheel angle θ_s + θ_b/2 + j·pitch, and the wheel angle θ
    # brings local angle φ = θ mod pitch onto the contact line: roller centre angle from the
    # contact line is (θ_s + θ_b/2 + j pitch) − θ
    mid = gap + 0.5 * (pitch - gap)
    rots = [mid + j * pitch - np.mod(theta, pitch) for j in range(-2, 3)]

    def dist(dh, want_point=False):
        best = (np.inf, None)
        for ang in rots:
            c, s_ = np.cos(ang), np.sin(ang)
            rot = np.array([[c, s_], [-s_, c]])  # roller frame → contact frame (clockwise)
            for curve in curves:
                ts = np.linspace(0.0, 1.0, 201)
                pts = rot @ curve(ts)
                dd = np.hypot(pts[0], pts[1] - dh)
                k = int(np.argmin(dd))
                lo, hi = ts[max(k - 1, 0)], ts[min(k + 1, 200)]
                res = minimize_scalar(
                    lambda t: float(np.hypot(*(rot @ curve(np.array([t])) - [[0.0], [dh]])).item()),
                    bounds=(lo, hi),
                    method="bounded",
                    options={"xatol": 1e-14},
                )
                if res.fun < best[0]:
                    best = (res.fun, (rot @ curve(np.array([res.x])))[:, 0])
        return best if want_point else best[0]

    d = brentq(lambda dh: dist(dh) - R, R + 0.5 * r_b, R + r_b + 1e-9, xtol=1e-14)
    _, p = dist(d, want_point=True)
    u = (np.array([0.0, d]) - p) / np.hypot(*(np.array([0.0, d]) - p))
    return d - R - r_b, p, u


_GEOMETRIC_CASES = [
    # (n, η, r_b, fillet ρ, R): the thesis wheel, a coarse wheel on a small sphere, fillets
    (14.0, 0.4485, 0.0758, 0.0, 1.22),
    (6.0, 0.6, 0.05, 0.0, 0.15),
    (14.0, 0.4485, 0.0758, 1.5e-3, 1.22),
    (8.0, 0.25, 0.04, 2e-3, 0.3),
]


@pytest.mark.parametrize("case", _GEOMETRIC_CASES)
def test_geometric_profile_matches_brute_force_contact(case):
    """The envelope against a brute-force minimum-distance computation over the roller
    cross-sections, to 1e-9 m, across the gap, the cusp, the fillets and the roller; and the
    rolling radius against P·u from the brute-force contact point (P) and normal (u)."""
    from atlasjax._wheel_shape import profile_constants, rolling_radius

    n, eta, r_b, rho, R = case
    shape = WheelShape.standard(n, eta, r_b, fillet_radius=rho, num_wheels=1)
    pitch = 2.0 * np.pi / n
    thetas = np.concatenate(
        [np.linspace(-0.3, 1.3, 23) * eta * pitch, [0.5 * eta * pitch, 0.6 * pitch + 3 * pitch]]
    )
    consts = profile_constants(shape, R)
    for th in thetas:
        e_ref, p, u = _brute_force_radius(n, eta, r_b, rho, R, th)
        r_w = float(radius_profile(shape, jnp.array([th]), R)[0][0])
        # bisection and bounded minimisation converge to ~1e-14 m; 1e-9 is the target
        assert abs((r_w - r_b) - e_ref) < 1e-9, (th, r_w - r_b, e_ref)
        r_eff = float(rolling_radius("geometric", consts, jnp.array([th]), shape.base_radius)[0])
        assert abs(r_eff - float(p @ u)) < 1e-9, (th, r_eff, float(p @ u))


def test_geometric_profile_depth_is_eq_3_6_and_never_above_r_b():
    shape = _thesis_shape("geometric")
    thetas = _pitch_samples(shape, 20_001)
    r, _, _ = _profile_batch(shape, thetas)
    assert np.all(r <= R_B)
    depth = float(_gap_depth(N_ROLLERS, ETA, R_B, R_SPHERE))
    np.testing.assert_allclose(np.min(r), R_B - depth, rtol=0, atol=1e-15)
    # on the rollers the sphere rests on the rim: exactly r_b
    on_roller = (thetas[:, 0] % PITCH) >= GAP
    assert np.all(r[on_roller] == R_B)
    # symmetric about the gap centre, with a cusp there (slopes ±, equal magnitude)
    e_left = _profile(shape, np.full(3, 0.5 * GAP - 1e-3), R_SPHERE)
    e_right = _profile(shape, np.full(3, 0.5 * GAP + 1e-3), R_SPHERE)
    np.testing.assert_allclose(e_left[0], e_right[0], rtol=1e-12)
    np.testing.assert_allclose(e_left[1], -e_right[1], rtol=1e-12)
    assert float(e_left[1][0]) < -1e-3


def test_geometric_profile_is_c1_at_the_roller_edges():
    for shape in (_thesis_shape("geometric"), _SHAPES["geometric_fillet"]()):
        from atlasjax._wheel_shape import profile_constants

        c = profile_constants(shape, R_SPHERE)
        edges = np.asarray(c.gap - c.offset)  # end of the excitation interval (φ frame)
        eps = 1e-7
        _, d_in, dd_in = _profile(shape, edges - eps, R_SPHERE)
        _, d_out, dd_out = _profile(shape, edges + eps, R_SPHERE)
        # slope continuous (→ 0 at the edge, linearly in eps); curvature jumps
        assert np.all(np.abs(np.asarray(d_in)) < 1e-6 * R_B)
        assert np.all(np.asarray(d_out) == 0.0)
        assert np.all(np.abs(np.asarray(dd_in)) > 0.5 * R_B)


def test_geometric_kinks_are_the_cusps():
    shape = WheelShape.standard([14.0, 14.0, 14.0], [ETA, 0.0, 0.3], R_B)
    kinks = _kinks(shape)
    np.testing.assert_array_equal(kinks.mask, [[True, False], [False, False], [True, False]])
    np.testing.assert_allclose(kinks.angles[:, 0], 0.5 * np.array([ETA, 0.0, 0.3]) * PITCH)
    # a fillet makes a dip (and a cusp) even without a gap
    filleted = WheelShape.standard(14.0, 0.0, R_B, fillet_radius=1e-3, num_wheels=1)
    assert bool(_kinks(filleted).mask[0, 0])
    e = float(excitation(filleted, jnp.zeros(1), R_SPHERE)[0])
    assert e < -1e-6


def test_geometric_gradients_are_finite_and_match_finite_differences():
    def total(eta, rho, theta):
        shape = WheelShape.standard(N_ROLLERS, eta, R_B, fillet_radius=rho, num_wheels=3)
        return jnp.sum(excitation(shape, theta, R_SPHERE))

    theta = jnp.array([0.3 * GAP, 0.7 * GAP, 0.5 * GAP + 1e-4])
    g = jax.jit(jax.grad(total, argnums=(0, 1)))
    ge, gr = g(ETA, 5e-4, theta)
    h = 1e-6
    fe = (total(ETA + h, 5e-4, theta) - total(ETA - h, 5e-4, theta)) / (2 * h)
    fr = (total(ETA, 5e-4 + h * 1e-3, theta) - total(ETA, 5e-4 - h * 1e-3, theta)) / (2e-3 * h)
    np.testing.assert_allclose(ge, fe, rtol=1e-6)
    np.testing.assert_allclose(gr, fr, rtol=1e-5)
    # at η = 0 with sharp ends (no gap at all) the gradient is finite
    g0 = g(0.0, 0.0, theta)
    assert all(bool(jnp.isfinite(x)) for x in g0)


def test_fillet_radius_is_validated():
    with pytest.raises(ValueError, match="fillet_radius"):
        WheelShape.standard(14.0, ETA, R_B, fillet_radius=-1e-3)
    with pytest.raises(ValueError, match="fillet_radius"):
        WheelShape.standard(14.0, ETA, R_B, fillet_radius=0.02)  # half chord is 9.4 mm
