"""The sphere's rolling rate: the no-slip condition with the gap's effective rolling radius and
the sphere-centre motion (eqs. 2.8-2.9, 2.118), beside the thesis' rigid kinematics Ω = J ω."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import atlasjax as aj
from atlasjax._kinematics import rolling_directions
from atlasjax._profiles import profile_names, variant
from atlasjax._wheel_shape import profile_constants, rolling_radius

SPEEDS = np.array([1.0, math.sqrt(2.0), 0.5 * math.pi]) * 6.0  # rad/s, irrational ratios


def _rigid(profile="geometric", elevation=40.0, **kw):
    return aj.thesis_atlas_params(
        elevation,
        profile=profile,
        vibration_model="coupled",
        rigid_contact=True,
        rigid_mount=True,
        **kw,
    )


@pytest.fixture(scope="module")
def rigid_run():
    p = _rigid()
    res = aj.simulate(p, aj.constant_speed_drive(SPEEDS), 1.0, dt=2e-5, substeps=1)
    return p, res


def test_rolling_rate_is_the_no_slip_condition_with_the_centre_motion(rigid_run):
    """Ω_rolling from the trajectory alone, independently: the centre velocity by central
    differences of the saved displacement, r_eff from the wheel angles; then
    R aᵢ·Ω = r_eff,ᵢ ωᵢ − dᵢ·Ṙ_c must hold row by row (no Jacobian involved)."""
    p, res = rigid_run
    tr = res.trajectory
    lay = p.layout
    t = np.asarray(tr.ts)
    dR = np.asarray(tr.displacement)
    v_c = (dR[2:] - dR[:-2]) / (t[2:] - t[:-2])[:, None]
    th = np.asarray(tr.wheel_angles)[1:-1]
    w = np.asarray(tr.wheel_speeds)[1:-1]
    consts = profile_constants(p.shape, lay.sphere_radius)
    r_eff = np.asarray(rolling_radius("geometric", consts, jnp.asarray(th), p.shape.base_radius))
    A = np.asarray(aj.constraint_rows(lay))
    D = np.asarray(rolling_directions(lay))
    R = float(lay.sphere_radius)
    lhs = R * np.asarray(tr.Omega_rolling)[1:-1] @ A.T
    rhs = r_eff * w - v_c @ D.T
    # central differences are O(dt²) on smooth pieces but wrong across the cusp (the rigid
    # centre velocity jumps there) and first order across the roller edges (the curvature
    # jumps): keep the samples with no wheel within 1.5 steps of either
    pitch = 2 * math.pi / 14.0
    smooth = np.ones(len(th), dtype=bool)
    for mark in (0.0, 0.5 * 0.4485 * pitch, 0.4485 * pitch):
        dist = np.abs(np.mod(th - mark + 0.5 * pitch, pitch) - 0.5 * pitch)
        smooth &= np.all(dist > 1.5 * np.abs(w) * (t[1] - t[0]), axis=1)
    assert smooth.mean() > 0.9
    scale = np.max(np.abs(r_eff * w))
    err = np.max(np.abs(lhs - rhs)[smooth]) / scale
    # dt = 2e-5 s: the O(dt²) difference error is ~1e-7 of the surface speed here
    assert err < 1e-5, err
    # and the centre-motion term is not negligible: without it the rows miss by percents
    miss = np.max(np.abs(lhs - r_eff * w)[smooth]) / scale
    assert miss > 1e-2


def test_round_wheels_roll_at_the_kinematic_rate():
    p = _rigid(eta=0.0)
    res = aj.simulate(p, aj.constant_speed_drive(SPEEDS), 0.2, dt=1e-4, substeps=4)
    np.testing.assert_array_equal(res.trajectory.Omega_rolling, res.trajectory.Omega)
    assert float(res.rate_ripple_peak) == 0.0 and float(res.mean_rate_error) == 0.0


def test_mean_rate_loss_is_the_pitch_mean_of_the_rolling_radius():
    """Orthogonal layout (orthonormal normals): each axis is driven by one wheel, so over a
    long run its mean rate is J ω times the pitch mean of r_eff/r_b (the centre-motion term
    averages out: its mean is ΔR(T) − ΔR(0) over T)."""
    lay = aj.presets.orthogonal(sphere_radius=1.22, wheel_radius=0.0758)
    shape = aj.WheelShape.standard(14.0, 0.4485, 0.0758, num_wheels=3)
    p = aj.make_params(lay, shape, vibration_model="coupled", rigid_contact=True, rigid_mount=True)
    T = 20.0
    res = aj.simulate(p, aj.constant_speed_drive(SPEEDS), T, dt=5e-4, substeps=1)
    consts = profile_constants(shape, 1.22)
    phi = jnp.linspace(0.0, 2 * math.pi / 14.0, 200_001)[:-1]
    r_eff = rolling_radius("geometric", consts, jnp.stack([phi] * 3, -1), shape.base_radius)
    mean_ratio = np.asarray(jnp.mean(r_eff, 0)) / 0.0758
    expected = np.asarray(res.mean_kinematic_rate) * mean_ratio
    # bound on the centre-motion term's mean: |ΔR| ≤ 2·depth·‖[R̂]⁻ᵀ‖ over T, per rad/s of Ω
    depth = float(aj.gap_depth(14.0, 0.4485, 0.0758, 1.22))
    tol = 2 * 2 * depth / T / 1.22 + 1e-4 * np.max(np.abs(expected))  # + sampling of r_eff
    np.testing.assert_allclose(res.mean_rolling_rate, expected, atol=tol)
    loss = 1.0 - float(np.min(mean_ratio))
    assert 3e-4 < loss < 3e-3  # a small loss: ~0.08 % at the thesis wheel
    np.testing.assert_allclose(float(res.mean_rate_error), loss, rtol=0.1)


def test_rolling_radius_of_the_sine_profiles_is_the_contact_radius():
    sine = [n for n in profile_names("standard") if variant(n, "standard").form == "sine"]
    for profile in sine:
        sh = aj.WheelShape.standard(14.0, 0.4485, 0.0758, profile=profile, num_wheels=3)
        c = profile_constants(sh, 1.22)
        th = jnp.linspace(0.0, 1.0, 300)[:, None] * jnp.ones(3)
        r = rolling_radius(sh.form, c, th, sh.base_radius)
        np.testing.assert_array_equal(r, aj.radius_profile(sh, th, 1.22)[0])


def test_rolling_rate_is_differentiable():
    def ripple(eta):
        p = _rigid(eta=eta)
        res = aj.simulate(p, aj.constant_speed_drive(SPEEDS), 0.1, dt=1e-4, substeps=5)
        return res.mean_rate_error

    g = jax.jit(jax.grad(ripple))(0.4485)
    assert bool(jnp.isfinite(g)) and float(g) != 0.0


def test_rate_statistics_need_the_history():
    """Without the history the rolling rate is not evaluated (it would cost the hot loop
    small per-step work): the fields are NaN, not a plausible 0."""
    res = aj.simulate(_rigid(), aj.constant_speed_drive(SPEEDS), 0.05, save_history=False)
    assert np.isnan(float(res.mean_rate_error)) and np.all(np.isnan(res.mean_rolling_rate))
