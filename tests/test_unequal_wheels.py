"""Metrics, dynamics and wheel shape on layouts whose wheels differ.

The thesis derives its metrics for identical wheels; a fault that mixes up per-wheel values
(a mean for a max, one wheel's radius for all, a swapped index) is invisible there. Here
the wheels differ in radius, roller angle (eq. 2.113), race type, number of rollers,
roundness, friction and mass, and every quantity is recomputed in NumPy straight from the
thesis equations (cited at each function), never by calling the library function under
test.

Tolerances: 1e-10 relative (float64 round-off through 3×3 or 4×3 least-squares solves,
whose condition numbers here are below 10; the library solves by a closed-form LDLᵀ,
NumPy by LAPACK), unless stated.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import atlasjax as aj
from atlasjax import _simulate as sim
from atlasjax._montecarlo import model as mc

RTOL = 1e-10  # see the module docstring
R_SPHERE = 1.22
Q0 = jnp.array([1.0, 0.0, 0.0, 0.0])

LAYOUTS = {
    # three wheels: a square system (eqs. 2.19, 2.121)
    3: dict(
        az=[0.0, 125.0, 250.0],
        lat=[-40.0, -35.0, -45.0],
        tilt=[0.0, 10.0, -15.0],
        r=[0.0758, 0.060, 0.090],
        alpha=[90.0, 60.0, 75.0],
        race=("single", "dual", "triple"),
        d=[0.0, 0.02, 0.015],
        rr=[0.0, 0.01, 0.008],
    ),
    # four wheels: redundant, least squares (eq. 2.31) and a non-zero slip (eq. 2.36)
    4: dict(
        az=[5.0, 95.0, 190.0, 280.0],
        lat=[-30.0, -42.0, -36.0, -20.0],
        tilt=[0.0, 25.0, -10.0, 40.0],
        r=[0.05, 0.0758, 0.065, 0.11],
        alpha=[90.0, 45.0, 70.0, 120.0],
        race=("dual", "single", "triple", "single"),
        d=[0.02, 0.0, 0.015, 0.0],
        rr=[0.01, 0.0, 0.008, 0.0],
    ),
}
SPEEDS = {3: np.array([0.1, 1.2, 0.9]), 4: np.array([0.7, -1.1, 0.4, 1.6])}


def geometry(n):
    """R̂ᵢ, v̂ᵢ (Layout.from_angles: R̂ = (cos φ cos λ, cos φ sin λ, sin φ), v̂ = cos τ east +
    sin τ north), Ω̂ᵢ = R̂ᵢ × v̂ᵢ (eq. 2.11), radii and roller angles, NumPy."""
    g = LAYOUTS[n]
    az, lat, tau = (np.radians(g[k]) for k in ("az", "lat", "tilt"))
    Rh = np.stack([np.cos(lat) * np.cos(az), np.cos(lat) * np.sin(az), np.sin(lat)], -1)
    east = np.stack([-np.sin(az), np.cos(az), np.zeros(n)], -1)
    north = np.stack([-np.sin(lat) * np.cos(az), -np.sin(lat) * np.sin(az), np.cos(lat)], -1)
    vh = np.cos(tau)[:, None] * east + np.sin(tau)[:, None] * north
    return Rh, vh, np.cross(Rh, vh), np.array(g["r"]), np.radians(g["alpha"])


def layout(n):
    g = LAYOUTS[n]
    return aj.Layout.from_angles(
        np.radians(g["az"]),
        np.radians(g["lat"]),
        np.radians(g["tilt"]),
        sphere_radius=R_SPHERE,
        wheel_radii=np.array(g["r"]),
        roller_angles=np.radians(g["alpha"]),
        race_types=g["race"],
        race_offsets=np.array(g["d"]),
        roller_radii=np.array(g["rr"]),
    )


def rows_np(n):
    """aᵢ = Ω̂ᵢ + cot αᵢ v̂ᵢ (eq. 2.118)."""
    _, vh, Oh, _, al = geometry(n)
    return Oh + (np.cos(al) / np.sin(al))[:, None] * vh


def omega_np(n, w):
    """[A] Ω = [r] ω / R (eqs. 2.119, 2.17), least squares for n > 3 (eqs. 2.30-2.31)."""
    _, _, _, r, _ = geometry(n)
    return np.linalg.lstsq(rows_np(n), r * w / R_SPHERE, rcond=None)[0]


@jax.jit
def _kinematics_lib(lay, w, Om):
    """Every library quantity under test, in one compilation."""
    return dict(
        fk=aj.forward_kinematics(lay, w),
        iota=aj.transfer_ratio(lay, w),
        xi=aj.transmission_effectiveness(lay, w),
        J=aj.jacobian(lay),
        smin=mc.sigma_min(lay),
        sv=aj.no_slip_condition(lay).singular_values,
        dv=aj.slip_velocities(lay, w),
        S=aj.slip_indicator(lay, w),
        ik=aj.inverse_kinematics(lay, Om),
    )


@pytest.mark.parametrize("n", [3, 4])
def test_kinematic_metrics_on_unequal_wheels(n):
    lay = layout(n)
    w = SPEEDS[n]
    _, _, _, r, _ = geometry(n)
    assert len(set(r)) == n and len(set(LAYOUTS[n]["alpha"])) == n  # all wheels differ
    A = rows_np(n)
    Om = omega_np(n, w)
    lib = jax.tree_util.tree_map(np.asarray, _kinematics_lib(lay, jnp.asarray(w), jnp.asarray(Om)))
    np.testing.assert_allclose(lib["fk"], Om, rtol=RTOL)
    # ι = |Ω| / |ω| (eq. 4.7)
    iota = np.linalg.norm(Om) / np.linalg.norm(w)
    assert float(lib["iota"]) == pytest.approx(iota, rel=RTOL)
    # ξ = (R / r) ι (eq. 4.8); for unequal wheels r is the mean wheel radius (the library's
    # documented generalisation; eq. 4.8 is written for identical wheels)
    xi = R_SPHERE / np.mean(r) * iota
    assert float(lib["xi"]) == pytest.approx(xi, rel=RTOL)
    # J = ([A]ᵀ[A])⁻¹[A]ᵀ[r] / R (eqs. 2.19, 2.31); σ_min by NumPy's SVD
    J = np.linalg.solve(A.T @ A, A.T @ np.diag(r)) / R_SPHERE
    np.testing.assert_allclose(lib["J"], J, rtol=RTOL, atol=1e-14)
    sv = np.linalg.svd(J, compute_uv=False)
    assert float(lib["smin"]) == pytest.approx(sv[-1], rel=1e-9)  # eigvalsh of J Jᵀ
    np.testing.assert_allclose(lib["sv"], sv, rtol=1e-9)
    # slip: ΔVᵢ = rᵢωᵢ − R aᵢ·Ω (eq. 2.34 with eq. 2.118), Sᵢ = ΔVᵢ/(rᵢωᵢ) (eq. 2.35),
    # S = sqrt(Σ Sᵢ²) (eq. 2.36); a square system (n = 3) never slips
    dV = r * w - R_SPHERE * A @ Om
    S = np.sqrt(np.sum((dV / (r * w)) ** 2))
    np.testing.assert_allclose(lib["dv"], dV, rtol=1e-9, atol=1e-15)
    assert float(lib["S"]) == pytest.approx(S, rel=1e-9, abs=1e-13)
    if n == 4:
        assert S > 0.1  # a real slip, not round-off
    # inverse kinematics: ω = R [r]⁻¹ [A] Ω (eqs. 2.22, 2.27)
    np.testing.assert_allclose(lib["ik"], R_SPHERE * (A @ Om) / r, rtol=RTOL)


def platform(n, gravity=(0.0, 0.0, -9.81)):
    lay = layout(n)
    g = LAYOUTS[n]
    shape = aj.WheelShape.standard(
        np.linspace(12.0, 16.0, n), np.linspace(0.4, 0.5, n), np.array(g["r"]), "thesis"
    )
    return aj.make_params(
        lay,
        shape,
        sphere_mass=5.0,
        wheel_mass=np.linspace(0.2, 0.35, n),
        sphere_inertia=np.diag([2.0, 2.6, 3.1]),  # anisotropic: Ω × I Ω ≠ 0
        friction=np.linspace(0.7, 1.0, n),
        gravity=gravity,
    )


@pytest.mark.parametrize("n", [3, 4])
def test_monte_carlo_metrics_on_unequal_wheels(n):
    """The per-sample kinematic metrics of the Monte Carlo at the nominal (`evaluate`)."""
    p = platform(n)
    w = SPEEDS[n]
    m, status, _, _ = jax.jit(mc.evaluate)(p, mc.Scenario(jnp.asarray(w), simulate=False))
    m = dict(zip(mc.KINEMATIC_METRICS, np.asarray(m)))
    assert int(status) == 0
    Rh, _, _, r, _ = geometry(n)
    A = rows_np(n)
    Om = omega_np(n, w)
    dV = r * w - R_SPHERE * A @ Om
    S = np.sqrt(np.sum((dV / (r * w)) ** 2)) if n > 3 else 0.0
    J = np.linalg.solve(A.T @ A, A.T @ np.diag(r)) / R_SPHERE
    # Σ Nᵢ R̂ᵢ = M_s g (eq. 3.37 at rest), least norm for n > 3
    N0 = np.linalg.lstsq(Rh.T, 5.0 * np.array([0.0, 0.0, -9.81]), rcond=None)[0]
    assert m["slip_indicator"] == pytest.approx(S, rel=1e-9, abs=1e-13)
    xi = R_SPHERE / np.mean(r) * np.linalg.norm(Om) / np.linalg.norm(w)
    assert m["transmission_effectiveness"] == pytest.approx(xi, rel=RTOL)
    assert m["sigma_min"] == pytest.approx(np.linalg.svd(J, compute_uv=False)[-1], rel=1e-9)
    assert m["min_static_normal_force_n"] == pytest.approx(np.min(N0), rel=RTOL)


@jax.jit
def _dynamics_lib(p, Om, Omd, T, lam, required):
    z = jnp.zeros(3)
    return dict(
        E=aj.effective_inertia(p, Q0),
        acc=aj.torque_drive_acceleration(p, Q0, Om, T, z),
        lam=aj.traction_forces(p, Q0, Om, Omd, z),
        T=aj.wheel_torques(p, Q0, Om, Omd, z),
        Nmin=aj.minimum_normal_forces(p, lam),
        F=aj.preload_for_friction_limit(p, Q0, Om, Omd, z),
        P=sim.required_preload(p, required),
    )


@pytest.mark.parametrize("n", [3, 4])
def test_dynamics_and_required_preload_on_unequal_wheels(n):
    p = platform(n)
    Rh, vh, _, r, al = geometry(n)
    A = rows_np(n)
    I_s = np.diag([2.0, 2.6, 3.1])
    m_w = np.linspace(0.2, 0.35, n)
    I_w = 0.5 * m_w * r**2  # solid disc (make_params default)
    mu = np.linspace(0.7, 1.0, n)
    g = np.array([0.0, 0.0, -9.81])
    Om = np.array([0.3, -0.8, 0.5])
    Omd = np.array([0.4, 0.2, -0.6])
    T = np.linspace(0.2, -0.3, n)
    required_extra = np.linspace(3.0, 9.0, n)  # every wheel needs more than gravity gives
    # sphere plus reflected wheel inertia, I_O + R² Aᵀ diag(I_w / r²) A (eqs. 3.39-3.40)
    E = I_s + R_SPHERE**2 * A.T @ ((I_w / r**2)[:, None] * A)
    need = I_s @ Omd + np.cross(Om, I_s @ Om)
    lam = np.linalg.lstsq(R_SPHERE * A.T, need, rcond=None)[0]
    g_ = np.linalg.lstsq(Rh.T, 5.0 * g, rcond=None)[0]
    args = (Om, Omd, T, lam, g_ + required_extra)
    lib = jax.tree_util.tree_map(np.asarray, _dynamics_lib(p, *map(jnp.asarray, args)))
    np.testing.assert_allclose(lib["E"], E, rtol=RTOL)
    # forward dynamics: E Ω̇ = R Aᵀ [r]⁻¹ T − Ω × I Ω (eqs. 3.39-3.40, no resistance)
    acc = np.linalg.solve(E, R_SPHERE * A.T @ (T / r) - np.cross(Om, I_s @ Om))
    np.testing.assert_allclose(lib["acc"], acc, rtol=RTOL)
    # traction λ: R Aᵀ λ = I Ω̇ + Ω × I Ω (eq. 3.40), least norm for n > 3
    np.testing.assert_allclose(lib["lam"], lam, rtol=RTOL)
    # inverse dynamics: Tᵢ = rᵢ λᵢ + I_wᵢ ω̇ᵢ with ω̇ = (R/r) A Ω̇ (eq. 3.39)
    Tq = r * lam + I_w * (R_SPHERE / r) * (A @ Omd)
    np.testing.assert_allclose(lib["T"], Tq, rtol=RTOL)
    # friction-limit normal forces Nᵢ = |λᵢ| / (μᵢ sin αᵢ) (eq. 3.46 with |·|); the smooth
    # |·| of width 1e-9 N differs from |λ| by < 1e-9 N
    Nmin = np.abs(lam) / (mu * np.sin(al))
    np.testing.assert_allclose(lib["Nmin"], Nmin, rtol=RTOL, atol=2e-9)
    # preload that puts every contact at the limit (eq. 3.37 solved, intent of eq. 3.45):
    # F = M_s (a_l − g) − Σ λᵢ t̂ᵢ + Σ N_min,ᵢ R̂ᵢ, t̂ᵢ = v̂ᵢ + cot αᵢ (v̂ᵢ × R̂ᵢ)
    t_hat = vh + (np.cos(al) / np.sin(al))[:, None] * np.cross(vh, Rh)
    F = 5.0 * (0.0 - g) - t_hat.T @ lam + Rh.T @ Nmin
    np.testing.assert_allclose(lib["F"], F, rtol=1e-9, atol=1e-8)
    # the simulator's required preload for required normal forces: P along
    # û = Σ R̂ᵢ/|Σ R̂ᵢ| such that N_g + P n_c reaches them (eq. 3.37), max over n_c,ᵢ > 0
    u = Rh.sum(0) / np.linalg.norm(Rh.sum(0))
    Ng = np.linalg.lstsq(Rh.T, 5.0 * g, rcond=None)[0]
    nc = np.linalg.lstsq(Rh.T, u, rcond=None)[0]
    required = Ng + required_extra
    pos = nc > 1e-12
    P = max(0.0, np.max((required[pos] - Ng[pos]) / nc[pos]))
    assert P > 0
    assert float(lib["P"]) == pytest.approx(P, rel=1e-9)


def gap_depth_np(n_r, eta, r_b, R):
    """Δr = R (1 − cos(θ_R/2)) + r_b (1 − cos(θ_s/2)), sin(θ_R/2) = (r_b/R) sin(θ_s/2),
    θ_s = η 2π/n (eqs. 3.4, 3.6, 3.9-3.10)."""
    th_s = eta * 2.0 * np.pi / n_r
    th_R = 2.0 * np.arcsin(r_b / R * np.sin(th_s / 2))
    return R * (1 - np.cos(th_R / 2)) + r_b * (1 - np.cos(th_s / 2))


def test_wheel_shape_excitation_on_unequal_wheels():
    n_r = np.array([12.0, 14.0, 17.0])
    eta = np.array([0.3, 0.4485, 0.6])
    r_b = np.array([0.05, 0.0758, 0.11])
    shape = aj.WheelShape.standard(n_r, eta, r_b, "thesis")
    dr = gap_depth_np(n_r, eta, r_b, R_SPHERE)
    assert len(set(np.round(dr, 12))) == 3
    # 1e-9 relative: the printed form R(1 − cos) cancels to ~1e-16/Δr ~ 1e-10 relative
    np.testing.assert_allclose(np.asarray(aj.gap_depth(n_r, eta, r_b, R_SPHERE)), dr, rtol=1e-9)
    pitch = 2 * np.pi / n_r
    th_s = eta * pitch
    # angles in the gap, in the land, and several pitches on, per wheel
    frac = np.array([0.05, 0.2, 0.37, 0.5, 0.63, 0.81, 0.95])
    f = jax.jit(lambda th: aj.excitation(shape, th, R_SPHERE))
    for k in (0, 1, 5):
        for x in frac:
            theta = (k + x) * pitch  # local angle x·pitch on every wheel
            phi = x * pitch
            # eq. 3.11: r_w − r_b = −Δr sin(2π φ/θ_s) inside the gap (φ < θ_s), else 0
            e = np.where(phi < th_s, -dr * np.sin(2 * np.pi * phi / th_s), 0.0)
            np.testing.assert_allclose(np.asarray(f(theta)), e, rtol=1e-9, atol=1e-12 * dr.max())
    # peaks at unit wheel speed: Δr, k Δr, k² Δr with k = 2π/θ_s = n/η (eqs. 3.11, 3.2-3.3)
    pk = aj.peak_excitation(shape, R_SPHERE)
    kk = n_r / eta
    np.testing.assert_allclose(np.asarray(pk.position), dr, rtol=1e-9)
    np.testing.assert_allclose(np.asarray(pk.velocity), kk * dr, rtol=1e-9)
    np.testing.assert_allclose(np.asarray(pk.acceleration), kk**2 * dr, rtol=1e-9)
    # Mecanum (eqs. 4.4, 4.6): Δr = R + r_r − sqrt(R (R + 2 r_r)), e = −Δr sin(n θ)
    r_r = np.array([0.006, 0.009, 0.012])
    mec = aj.WheelShape.mecanum(n_r, r_r, r_b)
    dr_m = R_SPHERE + r_r - np.sqrt(R_SPHERE * (R_SPHERE + 2 * r_r))
    theta = np.array([0.1, 0.7, 2.3])
    # 1e-7: the printed form R + r_r − sqrt(...) cancels: ~1e-16 R / Δr ~ 1e-11 relative
    np.testing.assert_allclose(
        np.asarray(aj.excitation(mec, theta, R_SPHERE)),
        -dr_m * np.sin(n_r * theta),
        rtol=1e-7,
    )


def test_stopped_wheels_and_zero_vectors():
    """Gaps found by mutation testing (docs/testing.md): ι and ξ are 0 when every wheel is
    stopped (eq. 4.7 is 0/0 there; the documented value is 0), and the safe norm has a
    finite, zero gradient at the zero vector (double-where)."""
    lay = layout(4)
    z = jnp.zeros(4)
    assert float(aj.transfer_ratio(lay, z)) == 0.0
    assert float(aj.transmission_effectiveness(lay, z)) == 0.0
    g = jax.grad(lambda x: aj.safe_norm(x))(jnp.zeros(3))
    np.testing.assert_array_equal(np.asarray(g), 0.0)
    g = jax.grad(lambda w: aj.transfer_ratio(lay, w))(z)
    assert np.all(np.isfinite(np.asarray(g)))
    # with Ω given (a rolling rate, which may slip) the ratio at stopped wheels is still 0
    # and its gradient with respect to Ω finite: 0 (the second sample of docs/testing.md
    # found the denominator's guard unchecked, |Ω| / 0 in the unselected branch)
    Om = jnp.array([0.3, -0.2, 0.1])
    assert float(aj.transfer_ratio(lay, z, Om)) == 0.0
    for f in (aj.transfer_ratio, aj.transmission_effectiveness):
        g = jax.grad(lambda o, f=f: f(lay, z, o))(Om)
        np.testing.assert_array_equal(np.asarray(g), 0.0)
