"""Resisting torques in the sphere's equation of motion (thesis §3.1.2, eqs. 3.18-3.31, 3.40).

The dynamics (`_dynamics`) applies a rolling (eq. 3.20) and a spin (eq. 3.29) resistance;
the contact module (`_contact`) has the same torques per contact. These tests check that
the torque the dynamics puts into the sphere's moment balance is the sum of the contact
module's per-contact torques (and a NumPy transcription of eqs. 3.20/3.29 with the smooth
sign of docs/model.md F10), and that each resistance on its own dissipates: Ω·τ <= 0 for any Ω,
strictly < 0 in a motion that excites it alone (spin only: Ω along a contact normal;
rolling only: Ω along a wheel's rolling axis), also as the rate of the kinetic energy.

Tolerances: 1e-12 relative for equal formulas evaluated in a different order (float64
round-off of sums of a few terms, amplified by at most the condition of the 3×3 solves,
< 10 here).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import atlasjax as aj
from atlasjax import _contact as ct
from atlasjax import _dynamics as dyn

RTOL = 1e-12  # see the module docstring
EPS = 1e-3  # smooth-sign width [rad/s] (the default sign_sharpness)
Q0 = jnp.array([1.0, 0.0, 0.0, 0.0])
A0 = jnp.zeros(3)  # platform acceleration

AZ = np.radians([10.0, 130.0, 245.0])
LAT = np.radians([-38.0, -42.0, -33.0])
TILT = np.radians([0.0, 12.0, -20.0])
RADII = np.array([0.0758, 0.06, 0.09])
ALPHA = np.radians([90.0, 70.0, 80.0])
MU = np.array([0.8, 0.9, 1.05])
ARM = np.array([1.0e-3, 2.0e-3, 1.5e-3])  # rolling arms l_r [m]
LEVER = np.array([2.0e-3, 1.0e-3, 3.0e-3])  # spin levers l_s [m]
R_SPHERE = 1.22
M_SPHERE = 5.0
GRAVITY = np.array([0.0, 0.0, -9.81])


def platform(rolling_arm=ARM, spin_lever=LEVER):
    lay = aj.Layout.from_angles(
        AZ,
        LAT,
        TILT,
        sphere_radius=R_SPHERE,
        wheel_radii=RADII,
        roller_angles=ALPHA,
        race_types=("single", "dual", "triple"),
        race_offsets=[0.0, 0.02, 0.015],
        roller_radii=[0.0, 0.01, 0.008],
    )
    shape = aj.WheelShape.standard([12.0, 14.0, 16.0], [0.4, 0.45, 0.5], RADII, num_wheels=3)
    return aj.make_params(
        lay,
        shape,
        sphere_mass=M_SPHERE,
        wheel_mass=[0.2, 0.25, 0.3],
        friction=MU,
        rolling_arm=rolling_arm,
        spin_lever=spin_lever,
        gravity=GRAVITY,
        sign_sharpness=EPS,
    )


def frames():
    """R̂ᵢ and Ω̂ᵢ = R̂ᵢ × v̂ᵢ (eq. 2.11) from the angles, in NumPy (Layout.from_angles)."""
    Rh = np.stack([np.cos(LAT) * np.cos(AZ), np.cos(LAT) * np.sin(AZ), np.sin(LAT)], -1)
    east = np.stack([-np.sin(AZ), np.cos(AZ), np.zeros(3)], -1)
    north = np.stack([-np.sin(LAT) * np.cos(AZ), -np.sin(LAT) * np.sin(AZ), np.cos(LAT)], -1)
    vh = np.cos(TILT)[:, None] * east + np.sin(TILT)[:, None] * north
    return Rh, vh, np.cross(Rh, vh)


def numpy_resisting(Omega, N, arm=ARM, lever=LEVER):
    """Eqs. 3.20 and 3.29 (resisting signs, docs/model.md; smooth sign tanh(x/ε)), NumPy:
    T = −Σᵢ [μᵢ Nᵢ l_s,ᵢ tanh(Ω·R̂ᵢ/ε) R̂ᵢ + Nᵢ l_r,ᵢ tanh(Ω·Ω̂ᵢ/ε) Ω̂ᵢ], Nᵢ clamped at 0."""
    Rh, _, Oh = frames()
    N = np.maximum(N, 0.0)
    spin = (MU * N * lever * np.tanh(Rh @ Omega / EPS))[:, None] * Rh
    roll = (N * arm * np.tanh(Oh @ Omega / EPS))[:, None] * Oh
    return -spin.sum(0), -roll.sum(0)


def static_normal_forces_np():
    """Σ Nᵢ R̂ᵢ = M_s g (eq. 3.37 at rest)."""
    Rh, _, _ = frames()
    return np.linalg.solve(Rh.T, M_SPHERE * GRAVITY)


def omegas(n=40, seed=3):
    """Angular velocities: random directions at 0.01-3 rad/s, and a few below the
    smooth-sign width, where tanh is in its linear range."""
    rng = np.random.default_rng(seed)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    mag = np.concatenate([np.geomspace(1e-2, 3.0, n - 4), [1e-4, 5e-4, 1e-3, 2e-3]])
    return d * mag[:, None]


def test_dynamics_resisting_torque_is_the_sum_of_the_contact_torques():
    p = platform()
    Rh, _, Oh = frames()
    np.testing.assert_allclose(np.asarray(p.layout.induced_dirs), Oh, rtol=0, atol=1e-15)
    N = np.array([12.0, -3.0, 25.0])  # a lifted contact (N < 0) carries no torque
    f = jax.jit(dyn.resisting_torque)
    spin_c = jax.jit(ct.spin_resistance_torque)
    roll_c = jax.jit(ct.rolling_resistance_torque)
    p_spin, p_roll = platform(rolling_arm=0.0), platform(spin_lever=0.0)
    for Om in omegas(16):
        tau = np.asarray(f(p, jnp.asarray(Om), jnp.asarray(N)))
        spin_i = spin_c(Om, Rh, N, MU, LEVER, EPS)
        roll_i = roll_c(Om, Oh, N, ARM, EPS)
        assert spin_i.shape == roll_i.shape == (3, 3)
        assert np.all(np.asarray(spin_i[1]) == 0) and np.all(np.asarray(roll_i[1]) == 0)
        from_contacts = np.asarray(spin_i.sum(0) + roll_i.sum(0))
        np.testing.assert_allclose(
            np.asarray(ct.total_spin_resistance_torque(Om, Rh, N, MU, LEVER, EPS)),
            np.asarray(spin_i.sum(0)),
            rtol=RTOL,
            atol=1e-18,
        )
        scale = np.max(N) * (np.max(MU * LEVER) + np.max(ARM))  # torque scale [N m]
        np.testing.assert_allclose(tau, from_contacts, rtol=RTOL, atol=RTOL * scale)
        spin, roll = numpy_resisting(Om, N)
        np.testing.assert_allclose(tau, spin + roll, rtol=RTOL, atol=RTOL * scale)
        # each part on its own, through the dynamics (the other resistance switched off)
        tau_s = np.asarray(f(p_spin, jnp.asarray(Om), jnp.asarray(N)))
        tau_r = np.asarray(f(p_roll, jnp.asarray(Om), jnp.asarray(N)))
        np.testing.assert_allclose(tau_s, spin, rtol=RTOL, atol=RTOL * scale)
        np.testing.assert_allclose(tau_r, roll, rtol=RTOL, atol=RTOL * scale)


def numpy_rows():
    """aᵢ = Ω̂ᵢ + cot αᵢ v̂ᵢ (eq. 2.118)."""
    _, vh, Oh = frames()
    return Oh + (np.cos(ALPHA) / np.sin(ALPHA))[:, None] * vh


def numpy_effective_inertia():
    """I_O + R² Aᵀ diag(I_w / r²) A with I_O = ⅔ M_s R² 𝟙 and I_w = ½ m r² (make_params)."""
    A = numpy_rows()
    Iw = 0.5 * np.array([0.2, 0.25, 0.3]) * RADII**2
    I_O = (2.0 / 3.0) * M_SPHERE * R_SPHERE**2 * np.eye(3)
    return I_O + R_SPHERE**2 * A.T @ ((Iw / RADII**2)[:, None] * A)


def test_equation_of_motion_carries_the_contact_torques():
    """Ω̇ with resistances minus Ω̇ without, times the effective inertia, is the resisting
    torque on the sphere at the static normal forces plus the sphere-side reaction of the
    wheels' own rolling resistance (eq. 3.39: T − N l_r sgn ωᵢ enters through R Aᵀ T/r)."""
    p, p0 = platform(), platform(rolling_arm=0.0, spin_lever=0.0)
    Rh, _, Oh = frames()
    A = numpy_rows()
    N0 = static_normal_forces_np()
    assert np.all(N0 > 0)
    np.testing.assert_allclose(np.asarray(aj.static_normal_forces(p)), N0, rtol=RTOL)
    E = numpy_effective_inertia()
    np.testing.assert_allclose(np.asarray(aj.effective_inertia(p, Q0)), E, rtol=RTOL)
    T = jnp.array([0.3, -0.2, 0.5])
    acc = jax.jit(aj.torque_drive_acceleration)
    lam = jax.jit(lambda p, Om, Omd: aj.traction_forces(p, Q0, Om, Omd, A0))
    inv = jax.jit(lambda p, Om, Omd: aj.wheel_torques(p, Q0, Om, Omd, A0))
    spin_c = jax.jit(ct.total_spin_resistance_torque)
    roll_c = jax.jit(ct.total_rolling_resistance_torque)
    for Om in omegas(6, seed=5):
        Omj = jnp.asarray(Om)
        d_acc = np.asarray(acc(p, Q0, Omj, T, A0) - acc(p0, Q0, Omj, T, A0))
        spin = spin_c(Om, Rh, N0, MU, LEVER, EPS)
        roll = roll_c(Om, Oh, N0, ARM, EPS)
        w = (R_SPHERE / RADII) * (A @ Om)  # wheel speeds slaved to Ω (eq. 2.118)
        wheel_roll = N0 * ARM * np.tanh(w / EPS)  # eq. 3.39, on each wheel
        expected = np.asarray(spin + roll) - R_SPHERE * A.T @ (wheel_roll / RADII)
        scale = np.max(N0) * (np.max(MU * LEVER) + np.max(ARM))
        np.testing.assert_allclose(E @ d_acc, expected, rtol=1e-10, atol=1e-10 * scale)
        # inverse dynamics: the traction needed for a motion lacks the resisting torque,
        # λ_res − λ_0 = −(R Aᵀ)⁻¹ τ_res (eq. 3.40 solved for λ)
        Omd = jnp.array([0.1, -0.3, 0.2])
        d_lam = np.asarray(lam(p, Omj, Omd) - lam(p0, Omj, Omd))
        expected_lam = -np.linalg.solve(R_SPHERE * A.T, np.asarray(spin + roll))
        np.testing.assert_allclose(d_lam, expected_lam, rtol=1e-10, atol=1e-10 * scale)
        # forward and inverse dynamics agree with the resistances on
        Tq = inv(p, Omj, Omd)
        np.testing.assert_allclose(
            np.asarray(acc(p, Q0, Omj, Tq, A0)), np.asarray(Omd), rtol=1e-10, atol=1e-12
        )


def power(p, Om, N):
    return float(jnp.dot(jnp.asarray(Om), dyn.resisting_torque(p, jnp.asarray(Om), N)))


@pytest.mark.parametrize("k", [0, 1, 2])
def test_spin_only_dissipates(k):
    """Ω along contact normal k, spin lever only at wheel k: the spin resistance alone is
    excited and takes power −μ N l_s |Ω| tanh(|Ω|/ε) < 0 (eq. 3.29); with no wheel torque
    the kinetic energy falls at that rate (the gyroscopic term does no work)."""
    Rh, _, _ = frames()
    lever = np.where(np.arange(3) == k, LEVER, 0.0)
    p = platform(rolling_arm=0.0, spin_lever=lever)
    N0 = static_normal_forces_np()
    for mag in (2e-3, 0.05, 1.5):  # from the smooth-sign range to the saturated one
        Om = mag * Rh[k]
        P = power(p, Om, jnp.asarray(N0))
        expected = -MU[k] * N0[k] * LEVER[k] * mag * np.tanh(mag / EPS)
        assert P < 0
        assert P == pytest.approx(expected, rel=RTOL)
        # the same power through the equation of motion (E constant: isotropic sphere)
        Omd = np.asarray(aj.torque_drive_acceleration(p, Q0, jnp.asarray(Om), jnp.zeros(3), A0))
        dKE = Om @ numpy_effective_inertia() @ Omd
        assert dKE == pytest.approx(expected, rel=1e-10)


@pytest.mark.parametrize("k", [0, 1, 2])
def test_rolling_only_dissipates(k):
    """Ω along wheel k's rolling axis Ω̂ₖ, rolling arm only at wheel k: the sphere-side
    rolling resistance takes −N l_r |Ω| tanh(|Ω|/ε) < 0 (eq. 3.20), the wheel's own
    (eq. 3.39) −N l_r ωₖ tanh(ωₖ/ε) < 0, and the kinetic energy falls by their sum."""
    _, _, Oh = frames()
    arm = np.where(np.arange(3) == k, ARM, 0.0)
    p = platform(rolling_arm=arm, spin_lever=0.0)
    N0 = static_normal_forces_np()
    A = numpy_rows()
    for mag in (2e-3, 0.05, 1.5):
        Om = mag * Oh[k]
        P = power(p, Om, jnp.asarray(N0))
        expected = -N0[k] * ARM[k] * mag * np.tanh(mag / EPS)
        assert P < 0
        assert P == pytest.approx(expected, rel=RTOL)
        w = (R_SPHERE / RADII[k]) * (A[k] @ Om)
        wheel = -N0[k] * ARM[k] * w * np.tanh(w / EPS)
        assert wheel < 0
        Omd = np.asarray(aj.torque_drive_acceleration(p, Q0, jnp.asarray(Om), jnp.zeros(3), A0))
        dKE = Om @ numpy_effective_inertia() @ Omd
        assert dKE == pytest.approx(expected + wheel, rel=1e-10)


def test_each_resistance_never_does_positive_work():
    """Ω·τ <= 0 for any Ω and for each resistance alone (every wheel loaded)."""
    N0 = jnp.asarray(static_normal_forces_np())
    for kw in ({"rolling_arm": 0.0}, {"spin_lever": 0.0}):
        p = platform(**kw)
        f = jax.jit(jax.vmap(lambda Om: jnp.dot(Om, dyn.resisting_torque(p, Om, N0))))
        P = np.asarray(f(jnp.asarray(omegas(400, seed=9))))
        assert np.all(P <= 0.0), kw
        assert np.all(P[:-4] < 0.0), kw  # every random direction excites every contact
