"""Simulator (thesis chapter 3): the §3.2.1 verification cases, conservation, references,
gradients, batching and bad input."""

import math
import sys
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import atlasjax as aj
from atlasjax._vibration import build_linear_model, mechanical_energy, state_space

sys.path.insert(0, str(Path(__file__).parent))
import reference_scipy as ref  # noqa: E402

W_PROTOTYPE = (0.1, 1.2, 0.3)


def _sim(params, drive, t1, **kw):
    kw.setdefault("dt", 1e-3)
    kw.setdefault("substeps", 10)
    return aj.simulate(params, drive, t1, **kw)


# ------------------------------------------------------------------ perfect world (§3.2.1)
def test_perfect_world_torque_drive():
    p = aj.thesis_orthogonal_params(eta=0.0, rigid_contact=True, rigid_mount=True)
    T = np.array([0.1, 0.2, 0.3])
    P = np.array([0.1, 0.2, 0.3])
    res = _sim(p, aj.constant_torque_drive(T, platform_force=P), 3.0, dt=1e-3, substeps=20)
    tr = res.trajectory
    ts = np.asarray(tr.ts)
    # Closed form for the orthogonal layout: the rows of [A] are a signed permutation, so
    # (I_s + R² I_w/r² 𝟙) Ω̇ = R/r [A]ᵀ T with I_s = ⅔ M_s R².
    R, r, Ms, m = 1.22, 0.0758, 5.0, 0.25
    A = np.array([[0, -1, 0], [0, 0, -1], [-1, 0, 0]], float)
    alpha = (R / r) * A.T @ T / (2 / 3 * Ms * R**2 + R**2 * (0.5 * m * r**2) / r**2)
    np.testing.assert_allclose(tr.Omega, ts[:, None] * alpha[None], rtol=1e-10, atol=1e-13)
    # Quaternion: unit, and a rotation about the fixed axis α̂ by φ = |α| t² / 2.
    np.testing.assert_allclose(np.linalg.norm(tr.q, axis=1), 1.0, atol=1e-13)
    phi = 0.5 * np.linalg.norm(alpha) * ts**2
    np.testing.assert_allclose(tr.q[:, 0], np.cos(phi / 2), atol=1e-8)
    np.testing.assert_allclose(
        tr.q[:, 1:], np.sin(phi / 2)[:, None] * alpha / np.linalg.norm(alpha), atol=1e-8
    )
    # Platform: parabola with acceleration P / M_T.
    MT = 5.0 + 5.0 + 3 * 0.25
    np.testing.assert_allclose(
        tr.platform_position, 0.5 * ts[:, None] ** 2 * P / MT, rtol=1e-10, atol=1e-14
    )
    assert float(res.peak_displacement_m) == 0.0


def test_torque_drive_work_equals_kinetic_energy():
    lay = aj.presets.atlas(math.radians(35.0), sphere_radius=0.3, wheel_radius=0.04)
    Is = jnp.diag(jnp.array([0.20, 0.26, 0.31]))  # anisotropic
    p = aj.make_params(lay, sphere_inertia=Is, rigid_contact=True, rigid_mount=True)
    T = jnp.array([0.05, -0.02, 0.03])
    res = _sim(p, aj.constant_torque_drive(T), 2.0, dt=1e-3, substeps=10)
    work = float(jnp.sum(T * res.final_wheel_angles))  # ∫ Σ Tᵢ ωᵢ dt = Σ Tᵢ Δθᵢ
    ke = float(aj.kinetic_energy(p, res.final_q, res.final_Omega))
    assert ke > 0.01
    assert work == pytest.approx(ke, rel=1e-8)
    # The gyroscopic term makes Ω non-parallel to Ω̇(0) for anisotropic inertia.
    Om0dot = aj.torque_drive_acceleration(
        p, jnp.array([1.0, 0, 0, 0]), jnp.zeros(3), T, jnp.zeros(3)
    )
    cosang = jnp.dot(Om0dot, res.final_Omega) / (
        jnp.linalg.norm(Om0dot) * jnp.linalg.norm(res.final_Omega)
    )
    assert float(cosang) < 1 - 1e-6


# ------------------------------------------------------------------ imperfect, rigid
def test_rigid_displacement_equals_excitation_and_frequency():
    p = aj.thesis_orthogonal_params(rigid_contact=True, rigid_mount=True)
    w = jnp.array(W_PROTOTYPE) * 10  # faster, so a short run holds many roller passes
    res = _sim(p, aj.constant_speed_drive(w), 6.0, dt=1e-3, substeps=1)
    tr = res.trajectory
    e = jax.vmap(lambda th: aj.excitation(p.shape, th, 1.22))(tr.wheel_angles)
    # ΔR = Σ eᵢ nᵢ with nᵢ = −R̂ᵢ: for the orthogonal layout ΔR = −e.
    np.testing.assert_allclose(tr.displacement, -e, atol=1e-15)
    assert float(res.peak_displacement_m) == pytest.approx(
        float(np.max(np.linalg.norm(e, axis=1))), rel=1e-12
    )
    # Frequency content = rollers · ω / 2π on each axis: the spectrum is a line spectrum at
    # multiples of f₀ = 14 ωᵢ / 2π, with a strong fundamental. (The printed dip-then-bump
    # profile puts more energy in the 2nd harmonic than in the fundamental.)
    ts = np.asarray(tr.ts)
    for axis in range(3):
        sig = np.asarray(tr.displacement[:, axis])
        spec = np.abs(np.fft.rfft((sig - sig.mean()) * np.hanning(sig.size)))
        freqs = np.fft.rfftfreq(sig.size, ts[1] - ts[0])
        f0 = 14 * float(w[axis]) / (2 * math.pi)
        f_peak = freqs[np.argmax(spec)]
        assert f_peak / f0 == pytest.approx(round(f_peak / f0), abs=0.05)
        near_f0 = spec[np.abs(freqs - f0) < 0.3].max()
        assert near_f0 > 0.3 * spec.max()
        below = spec[(freqs > 0.3) & (freqs < 0.7 * f0)]
        assert below.size == 0 or below.max() < 0.1 * spec.max()


def test_rigid_peak_grows_with_roundness():
    peaks = []
    for eta in (0.3, 0.4, 0.4485, 0.6):
        p = aj.thesis_orthogonal_params(eta=eta, rigid_contact=True, rigid_mount=True)
        peaks.append(
            float(
                _sim(
                    p, aj.constant_speed_drive(W_PROTOTYPE), 3.0, save_history=False
                ).peak_displacement_m
            )
        )
    assert all(b > a for a, b in zip(peaks, peaks[1:]))
    # √3 Δr bounds the vector sum; the 3 s run reaches it within 1 % at η = 0.4485.
    bound = math.sqrt(3) * float(aj.gap_depth(14.0, 0.4485, 0.0758, 1.22))
    assert peaks[2] <= bound * (1 + 1e-12)


# ------------------------------------------------------------------ non-rigid sphere
@pytest.fixture(scope="module")
def prototype_runs():
    """The thesis case (docs/model.md F14), 2 s, C = 0, 8500, 20000 N s/m (one compile), with the
    printed eq. 3.11 profile that the prototype and the scipy reference use."""
    run = jax.jit(
        lambda p: aj.simulate(
            p, aj.constant_speed_drive(W_PROTOTYPE), 2.0, dt=1e-3, substeps=10, save_history=False
        )
    )
    out = {}
    for C in (0.0, 8500.0, 20000.0):
        out[C] = run(aj.thesis_orthogonal_params(contact_damping=C, profile="thesis"))
    rigid = aj.thesis_orthogonal_params(rigid_contact=True, rigid_mount=True, profile="thesis")
    out["rigid"] = _sim(rigid, aj.constant_speed_drive(W_PROTOTYPE), 2.0, save_history=False)
    return out


def test_non_rigid_elastic_part_and_damping(prototype_runs):
    rigid_peak = float(prototype_runs["rigid"].peak_displacement_m)
    el = {C: float(prototype_runs[C].peak_elastic_displacement_m) for C in (0.0, 8500.0, 20000.0)}
    for C in el:
        # The elastic part (Δ + δ) is far below the rigid excitation ...
        assert el[C] < 0.4 * rigid_peak
        # ... while the total sphere-centre displacement follows the wheel shape (docs/model.md F7).
        total = float(prototype_runs[C].peak_displacement_m)
        assert 0.95 * rigid_peak < total < 1.2 * rigid_peak
    assert el[8500.0] < 0.5 * el[0.0] and el[20000.0] < 0.5 * el[0.0]
    # Figures measured here (2 s): C=0: 0.254 mm, 8500: 0.076 mm, 20000: 0.079 mm elastic.
    assert el[8500.0] == pytest.approx(7.6e-5, rel=0.05)


def test_agrees_with_independent_scipy_reference(prototype_runs):
    """Full model vs tests/reference_scipy.py (numpy/scipy, written separately): ≤ 0.1 %."""
    for C in (0.0, 8500.0):
        r = ref.simulate_exact(
            ref.orthogonal_normals(),
            np.array(W_PROTOTYPE),
            2.0,
            model="thesis",
            M_s=5.0,
            m=0.25,
            K=188208.0,
            C=C,
            k=2e5,
            c=50.0,
        )
        ours = float(prototype_runs[C].peak_displacement_m)
        assert ours == pytest.approx(r["peak_abs_m"], rel=1e-3)
        assert float(prototype_runs[C].peak_elastic_displacement_m) == pytest.approx(
            r["peak_elastic_m"], rel=1e-2
        )


def test_agrees_with_scipy_rk45_short():
    p = aj.thesis_orthogonal_params(contact_damping=8500.0, profile="thesis")
    ours = float(
        _sim(
            p, aj.constant_speed_drive(W_PROTOTYPE), 0.6, dt=2.5e-4, substeps=40, save_history=False
        ).peak_displacement_m
    )
    r = ref.simulate_reference(
        ref.orthogonal_normals(),
        np.array(W_PROTOTYPE),
        0.6,
        model="thesis",
        M_s=5.0,
        m=0.25,
        K=188208.0,
        C=8500.0,
        k=2e5,
        c=50.0,
        method="LSODA",
        rtol=1e-9,
        atol=1e-12,
    )
    assert ours == pytest.approx(r["peak_abs_m"], rel=1e-3)


# ~25 s of compiles (the monolithic diffrax solve): the default run checks the fast path
# against the independent SciPy reference instead (test_agrees_with_independent_scipy_reference,
# tests/test_reference_scipy.py); this second, independent reference runs with -m slow
@pytest.mark.slow
def test_fast_path_vs_diffrax_reference():
    p = aj.thesis_orthogonal_params(contact_damping=8500.0)
    t1 = 0.4
    w = jnp.array(W_PROTOTYPE) * 3
    d = aj.constant_speed_drive(w)
    # Same sampling grid on both sides (the peak is a max over samples).
    fast = _sim(p, d, t1, dt=1e-4, substeps=100, save_history=False)
    refsol = aj.simulate_reference(
        p, d, t1, save_dt=1e-4, jump_ts=aj.constant_speed_kink_times(p, w, t1)
    )
    assert int(refsol.num_steps) > 0
    assert float(fast.peak_displacement_m) == pytest.approx(
        float(refsol.peak_displacement_m), rel=2e-5
    )
    assert float(fast.peak_elastic_displacement_m) == pytest.approx(
        float(refsol.peak_elastic_displacement_m), rel=2e-3
    )


def test_time_step_convergence():
    """The exact discretisation converges in dt: error against dt on log axes (order ≥ 1.5)."""
    p = aj.thesis_orthogonal_params(contact_damping=8500.0)
    d = aj.constant_speed_drive(jnp.array(W_PROTOTYPE) * 4)

    def final(dt, sub):
        r = aj.simulate(p, d, 0.5, dt=dt, substeps=sub, save_history=False)
        return np.asarray(r.final_state)

    ref_state = final(2.5e-5, 40)
    dts = [4e-4, 2e-4, 1e-4]
    errs = [np.linalg.norm(final(h, 10) - ref_state) for h in dts]
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    # FOH is second order for smooth inputs (theory 2); docs/model.md F15 accepts ±0.9, and
    # the kinks at the roller gaps keep the measured slope near 1.5 over this dt range.
    assert slope > 1.1


# ------------------------------------------------------------------ conservation
@pytest.mark.parametrize("model", ["thesis", "coupled"])
def test_energy_conserved_without_damping_and_drive(model):
    lay = aj.presets.atlas(math.radians(40.0), sphere_radius=1.22, wheel_radius=0.0758)
    p = aj.make_params(
        lay, contact_damping=0.0, mount_damping=0.0, closure_stiffness=3e4, vibration_model=model
    )
    lm = build_linear_model(p)
    X0 = jnp.concatenate([1e-4 * jnp.arange(1.0, lm.num_dof + 1), jnp.zeros(lm.num_dof)])
    E0 = float(mechanical_energy(lm, X0))
    d = aj.constant_speed_drive(jnp.zeros(3))
    for t1 in (0.05, 0.5):
        r = aj.simulate(p, d, t1, dt=1e-4, substeps=10, save_history=False, X0=X0)
        assert float(mechanical_energy(lm, r.final_state)) == pytest.approx(E0, rel=1e-9)


# ------------------------------------------------------------------ natural frequencies
def test_modal_frequencies_match_eq_4_9_and_free_response():
    K, k, Kp = 188208.0, 2e5, 5e4
    for sign in ("printed", "physical"):
        p = aj.thesis_orthogonal_params(
            contact_stiffness=K,
            mount_stiffness=k,
            closure_stiffness=Kp,
            closure_sign=sign,
            mount_damping=0.0,
        )
        f = np.asarray(aj.modal_analysis(p).frequencies_hz)
        lo, hi = aj.natural_frequencies_eq_4_9(K, k, Kp, 5.0, 0.25, closure_sign=sign)
        np.testing.assert_allclose(f[:3], float(lo), rtol=1e-10)
        np.testing.assert_allclose(f[3:], float(hi), rtol=1e-10)
    f_pr = aj.natural_frequencies_eq_4_9(K, k, Kp, 5.0, 0.25, "printed")[0]
    f_ph = aj.natural_frequencies_eq_4_9(K, k, Kp, 5.0, 0.25, "physical")[0]
    f_0 = aj.natural_frequencies_eq_4_9(K, k, 0.0, 5.0, 0.25)[0]
    assert float(f_pr) < float(f_0) < float(f_ph)  # docs/model.md F5: the printed sign lowers it
    # Free response: FFT peak of the undamped sphere displacement at the lower frequency.
    p = aj.thesis_orthogonal_params(mount_damping=0.0)
    lm = build_linear_model(p)
    modes = aj.modal_analysis(p)
    X0 = jnp.concatenate([modes.shapes[:, 0] * 1e-4, jnp.zeros(lm.num_dof)])
    r = aj.simulate(p, aj.constant_speed_drive(jnp.zeros(3)), 2.0, dt=2e-4, substeps=5, X0=X0)
    sig = np.asarray(jnp.linalg.norm(r.trajectory.displacement, axis=1))
    ts = np.asarray(r.trajectory.ts)
    spec = np.abs(np.fft.rfft(sig - sig.mean()))
    freqs = np.fft.rfftfreq(sig.size, ts[1] - ts[0])
    # |ΔR| of a single-mode response oscillates at twice the modal frequency.
    assert freqs[np.argmax(spec)] / 2 == pytest.approx(float(modes.frequencies_hz[0]), abs=0.5)


# ------------------------------------------------------------------ forces (eqs. 3.45-3.46)
def test_normal_forces_eq_3_46_and_preload_eq_3_45():
    p = aj.thesis_orthogonal_params()
    q = jnp.array([1.0, 0, 0, 0])
    T = jnp.array([0.1, -0.2, 0.3])
    a = jnp.zeros(3)
    Om_dot = aj.torque_drive_acceleration(p, q, jnp.zeros(3), T, a)
    lam = aj.traction_forces(p, q, jnp.zeros(3), Om_dot, a)
    # Signed eq. 3.46 equals λ/μ (isotropic inertia, no resistance, α = 90°).
    np.testing.assert_allclose(aj.normal_forces_eq_3_46(p, T), lam / p.friction, rtol=1e-10)
    # Wheel torques from inverse dynamics reproduce the drive torques.
    np.testing.assert_allclose(aj.wheel_torques(p, q, jnp.zeros(3), Om_dot, a), T, rtol=1e-10)
    # Derived eq. 3.45: with that external force a direct solve of the sphere's Newton
    # equation (eq. 3.37) puts every contact exactly at its friction limit.
    for lay in (aj.presets.orthogonal(), aj.presets.atlas(0.7, roller_angle=1.1)):
        pp = aj.make_params(lay, gravity=(0.0, 0.0, -9.81))
        acc = jnp.array([0.3, -0.1, 0.2])
        Om = jnp.array([0.2, 0.5, -0.3])
        Omd = jnp.array([1.0, -2.0, 0.5])
        F = aj.preload_for_friction_limit(pp, q, Om, Omd, acc)
        lam = aj.traction_forces(pp, q, Om, Omd, acc)
        N = aj.contact_forces_from_balance(pp, F, lam, acc)
        np.testing.assert_allclose(N, aj.minimum_normal_forces(pp, lam), rtol=1e-9)
        assert np.all(np.asarray(N) > 0)


def test_kinetic_slip_margin_and_required_preload():
    lay = aj.presets.atlas(math.radians(40.0), sphere_radius=1.22, wheel_radius=0.0758)
    # the printed profile, whose slope jumps at the gap edges (docs/model.md F4)
    printed = aj.WheelShape.standard(14.0, 0.4485, 0.0758, profile="thesis", num_wheels=3)
    base = dict(shape=printed, gravity=(0.0, 0.0, -9.81), contact_damping=8500.0)
    d = aj.constant_speed_drive([0.1, 1.2, 0.9])
    r_light = _sim(aj.make_params(lay, **base), d, 0.5, save_history=False)
    # the roller-level envelope has no slope jump at the edges (only at the gap centre): the
    # same weight keeps every contact within its friction limit on this run
    r_geo = _sim(aj.make_params(lay, **{**base, "shape": None}), d, 0.5, save_history=False)
    assert float(r_geo.min_slip_margin_n) > 0 > float(r_light.min_slip_margin_n)
    # Static normal forces carry the sphere weight: Σ Nᵢ R̂ᵢ = M_s g (eq. 3.37 at rest).
    N0 = np.asarray(r_light.static_normal_forces_n)
    np.testing.assert_allclose(N0, 5.0 * 9.81 / (3 * math.sin(math.radians(40))), rtol=1e-12)
    # The contact dampers see the velocity jumps at the roller-gap edges: with C = 8500 N s/m
    # the dynamic normal force swings by ~C·ė ≈ 130 N, more than the weight carries, so the
    # sphere's weight alone does not keep every contact at or below its friction limit.
    assert float(r_light.min_slip_margin_n) < 0
    req = float(r_light.required_preload_n)
    assert req > 0.0
    # Applying exactly the required preload (default direction Σ R̂ᵢ, pressing the sphere onto
    # the wheels) brings the worst instant to the friction limit: margin ≈ 0.
    u = np.sum(np.asarray(lay.contact_dirs), 0)
    u = u / np.linalg.norm(u)
    at_req = aj.make_params(lay, preload=tuple(req * u), **base)
    r_req = _sim(at_req, d, 0.5, save_history=False)
    assert abs(float(r_req.min_slip_margin_n)) < 1e-6 * req
    more = aj.make_params(lay, preload=tuple(2 * req * u), **base)
    assert float(_sim(more, d, 0.5, save_history=False).min_slip_margin_n) > 0


def test_torque_drive_friction_statistics_follow_the_traction():
    """Torque drive, rigid round wheels (ΔN ≡ 0), a linear torque ramp: λ varies within
    every macro step, and the statistics see it at every fine step, linearly interpolated
    between the macro-step values (the history's). Recomputed here from the history: min
    slip margin = min μ (N₀ − N_min(λ)) and required normal forces = max N_min(λ) (eq. 3.46)
    over the fine points s = j/K, j = 1..K, of every macro step."""
    p = aj.thesis_orthogonal_params(
        eta=0.0, rigid_contact=True, rigid_mount=True, preload=jnp.array([20.0, 20.0, 20.0])
    )
    ramp = aj.Schedule(
        jnp.array([0.0, 1.0]), jnp.array([[0.1, 0.2, 0.3], [-0.2, 0.4, 0.1]]), "linear"
    )
    d = eqx.tree_at(lambda x: x.wheel, aj.constant_torque_drive(jnp.zeros(3)), ramp)
    K = 20
    r = _sim(p, d, 1.0, dt=1e-3, substeps=K)
    tr = r.trajectory
    N0 = np.asarray(r.static_normal_forces_n)
    assert np.max(np.abs(np.asarray(tr.normal_forces) - N0)) == 0.0
    lam = np.asarray(tr.traction)
    assert np.ptp(lam[:, 0]) > 0.1 * np.max(np.abs(lam[:, 0]))  # λ does vary
    s = np.arange(1, K + 1)[:, None, None] / K
    lam_fine = ((1 - s) * lam[None, :-1] + s * lam[None, 1:]).reshape(-1, lam.shape[1])
    Nmin = np.asarray(jax.vmap(lambda x: aj.minimum_normal_forces(p, x))(lam_fine))
    mu = np.asarray(p.friction)
    np.testing.assert_allclose(r.required_normal_forces_n, Nmin.max(0), rtol=1e-12)
    np.testing.assert_allclose(r.min_slip_margin_n, np.min(mu * (N0 - Nmin)), rtol=1e-12)
    # the macro-step margins of the history are among those fine points
    assert float(r.min_slip_margin_n) <= np.min(tr.slip_margin[1:]) + 1e-12


@pytest.mark.parametrize("recurrence", ["sequential", "blocked"])
def test_peaks_and_smooth_peaks_are_their_definitions(recurrence):
    """With one fine step per macro step the history holds every fine step the statistics
    fold: peak = max_k |ΔR_k|, smooth peak = s (mean_k (|ΔR_k|/s)^p)^(1/p) with the scale
    s = √n max Δrᵢ (`excitation_scale`), for the total and the elastic displacement."""
    from atlasjax._simulate import excitation_scale

    p = aj.thesis_orthogonal_params(contact_damping=8500.0)
    d = aj.constant_speed_drive(jnp.array(W_PROTOTYPE) * 4)
    r = _sim(p, d, 0.3, dt=1e-3, substeps=1, smooth_p=8.0, recurrence=recurrence)
    tr = r.trajectory
    s = float(excitation_scale(p))
    assert s == pytest.approx(np.sqrt(3) * float(np.max(aj.gap_depth(14.0, 0.4485, 0.0758, 1.22))))
    for field, peak, smooth in (
        ("displacement", r.peak_displacement_m, r.smooth_peak_displacement_m),
        ("elastic_displacement", r.peak_elastic_displacement_m, r.smooth_peak_elastic_m),
    ):
        x = np.linalg.norm(np.asarray(getattr(tr, field))[1:], axis=1)  # t > 0
        assert x.shape == (r.num_steps,) and x.max() > 0
        np.testing.assert_allclose(peak, x.max(), rtol=1e-12)
        np.testing.assert_allclose(smooth, s * np.mean((x / s) ** 8) ** (1 / 8), rtol=1e-10)
        assert float(smooth) < float(peak)


# ------------------------------------------------------------------ gradients
def _peak_fn(field, t1=0.5):
    base = aj.thesis_orthogonal_params(contact_damping=8500.0)
    d = aj.constant_speed_drive(jnp.array(W_PROTOTYPE) * 4)

    def f(x):
        if field == "eta":
            shape = eqx.tree_at(lambda s: s.roundness, base.shape, x * jnp.ones(3))
            p = eqx.tree_at(lambda q: q.shape, base, shape)
        else:
            p = eqx.tree_at(lambda q: getattr(q, field), base, jnp.exp(x) * jnp.ones(3))
        r = aj.simulate(p, d, t1, dt=1e-3, substeps=10, save_history=False)
        return r.smooth_peak_displacement_m * 1e3 + r.smooth_peak_elastic_m * 1e4

    return f


@pytest.mark.parametrize(
    "field, x0",
    [
        ("contact_stiffness", math.log(188208.0)),
        ("contact_damping", math.log(8500.0)),
        ("mount_stiffness", math.log(2e5)),
        ("eta", 0.4485),
    ],
)
def test_gradient_matches_central_differences(field, x0):
    f = jax.jit(_peak_fn(field))
    g = float(jax.jit(jax.grad(_peak_fn(field)))(x0))
    h = 1e-4 * max(1.0, abs(x0))
    fd = (float(f(x0 + h)) - float(f(x0 - h))) / (2 * h)
    assert np.isfinite(g)
    assert g == pytest.approx(fd, rel=1e-4, abs=1e-9)


def test_gradient_finite_at_rest_and_t0():
    def f(el, speeds):
        lay = aj.Layout.from_angles(
            jnp.array([0.0, 2 * math.pi / 3, 4 * math.pi / 3]),
            -el * jnp.ones(3),
            jnp.zeros(3),
            sphere_radius=1.22,
            wheel_radii=0.0758,
        )
        p = aj.make_params(
            lay, vibration_model="coupled", contact_damping=8500.0, gravity=(0.0, 0.0, -9.81)
        )
        r = aj.simulate(
            p, aj.constant_speed_drive(speeds), 0.3, dt=1e-3, substeps=10, save_history=False
        )
        return (
            r.smooth_peak_displacement_m * 1e3
            + 1e-3 * r.min_slip_margin_n
            + 1e-3 * r.required_preload_n
        )

    # zero speeds: no excitation, ΔR ≡ 0 at every step (the NaN trap of docs/model.md F17)
    g0 = jax.jit(jax.grad(f, argnums=(0, 1)))(0.7, jnp.zeros(3))  # one compiled program
    assert all(np.all(np.isfinite(x)) for x in g0)
    # (finite-difference agreement w.r.t. placement at speed: tests/test_coupled.py)


def test_vmap_grad_equals_per_member_grad():
    f = _peak_fn("contact_stiffness", t1=0.3)
    xs = jnp.log(jnp.array([1.5e5, 1.9e5, 2.6e5]))
    batched = jax.jit(jax.vmap(jax.grad(f)))(xs)
    single = jnp.array([jax.jit(jax.grad(f))(x) for x in xs])
    np.testing.assert_allclose(batched, single, rtol=1e-10)


@pytest.mark.parametrize(
    "model",
    [
        # the checkpoint modes are the same code for both vibration models; the default run
        # checks them on the coupled model (~30 s of compiles saved in CI)
        pytest.param("thesis", marks=pytest.mark.slow),
        "coupled",
    ],
)
def test_checkpoint_modes_and_forward_mode_agree_with_reverse(model):
    """Sequential path (`recurrence="sequential"`, whose fine-step recurrence has the custom
    JVP): per-macro rematerialisation (checkpoint=True), stored residuals (False, the "auto"
    choice for short runs) and forward mode give the same derivative. (The blocked default:
    tests/test_blocked_recurrence.py, remat against stored residuals to 1e-12 there.)"""
    base = aj.thesis_orthogonal_params(contact_damping=8500.0, vibration_model=model)
    d = aj.constant_speed_drive(jnp.array(W_PROTOTYPE) * 4)

    def f(x, checkpoint):
        p = eqx.tree_at(lambda q: q.contact_stiffness, base, jnp.exp(x) * jnp.ones(3))
        r = aj.simulate(
            p, d, 0.3, dt=1e-3, substeps=10, save_history=False, checkpoint=checkpoint,
            recurrence="sequential",
        )  # fmt: skip
        return r.smooth_peak_elastic_m * 1e4 + 1e-3 * r.required_preload_n

    x0 = math.log(188208.0)
    g = {c: float(jax.jit(jax.grad(lambda x: f(x, c)))(x0)) for c in (True, False, "auto")}
    fwd = float(jax.jit(lambda y: jax.jvp(lambda x: f(x, "auto"), (y,), (1.0,))[1])(x0))
    assert np.isfinite(g[True]) and abs(g[True]) > 1e-6
    assert g[False] == pytest.approx(g[True], rel=1e-10)
    assert g["auto"] == pytest.approx(g[True], rel=1e-10)
    # forward and reverse mode accumulate the same derivative in different orders: measured
    # ~2e-12 absolute with both profiles, i.e. 2e-11 relative for the printed profile and
    # 2.4e-10 for the geometric default, whose gradient is 7x smaller; 1e-9 keeps a 4x margin
    assert fwd == pytest.approx(g[True], rel=1e-9)
    # the "auto" choice: residuals stored for this short run, remat for very long ones
    jaxpr = str(jax.make_jaxpr(jax.grad(lambda x: f(x, "auto")))(x0))
    assert "checkpoint" not in jaxpr and "remat" not in jaxpr
    jaxpr = str(jax.make_jaxpr(jax.grad(lambda x: f(x, True)))(x0))
    assert "checkpoint" in jaxpr or "remat" in jaxpr
    assert (
        aj.gradient_memory_estimate(10**5, 10, 6, 3)
        > 32e6
        > aj.gradient_memory_estimate(300, 10, 6, 3)
    )
    with pytest.raises(ValueError, match="`checkpoint`"):
        f(x0, "sometimes")


def test_gradient_memory_estimate_covers_xla_and_scales():
    """The estimate that `checkpoint="auto"` compares with 32 MB bounds XLA's own figure for
    the residuals of a gradient without checkpointing (`memory_analysis()` of the compiled
    program; the estimate was calibrated at about 2x it), and it grows linearly with the
    macro steps and with the fine steps per macro step."""
    p0 = aj.thesis_orthogonal_params(contact_damping=8500.0)
    d = aj.constant_speed_drive(jnp.array(W_PROTOTYPE))

    def f(k):
        p = eqx.tree_at(lambda q: q.contact_stiffness, p0, k * jnp.ones(3))
        r = aj.simulate(p, d, 1.0, dt=1e-3, substeps=10, save_history=False,
                        checkpoint=False, recurrence="sequential")  # fmt: skip
        return r.smooth_peak_elastic_m

    mem = jax.jit(jax.grad(f)).lower(188208.0).compile().memory_analysis().temp_size_in_bytes
    est = aj.gradient_memory_estimate(100, 10, 6, 3)
    assert mem < est < 4 * mem, (mem, est)
    e = aj.gradient_memory_estimate
    assert e(200, 10, 6, 3) == pytest.approx(2 * e(100, 10, 6, 3))
    # the fine-step part dominates: 20 fine steps per macro step cost almost twice 10
    assert 1.8 < e(100, 20, 6, 3) / e(100, 10, 6, 3) < 2.0


def test_output_maps_and_stacked_profile_match_their_definitions():
    from atlasjax._vibration import output_maps, outputs
    from atlasjax._wheel_shape import profile_constants, profile_derivatives, profile_value_rate

    rng = np.random.default_rng(3)
    for model in ("thesis", "coupled"):
        for rc, rm in ((False, False), (True, False), (False, True)):
            p = aj.thesis_orthogonal_params(
                contact_damping=8500.0, vibration_model=model, rigid_contact=rc, rigid_mount=rm
            )
            lm = build_linear_model(p)
            om = output_maps(lm)
            X = jnp.asarray(rng.normal(size=2 * lm.num_dof))
            e, ed = jnp.asarray(rng.normal(size=3)) * 1e-4, jnp.asarray(rng.normal(size=3)) * 1e-3
            y = jnp.concatenate(outputs(lm, X, e, ed))
            np.testing.assert_allclose(
                om.C @ X + om.D_e @ e + om.D_v @ ed, y, rtol=1e-12, atol=1e-18
            )
    for shape in (
        aj.thesis_orthogonal_params().shape,
        aj.thesis_atlas_params(40.0, wheel="mecanum").shape,
    ):
        consts = profile_constants(shape, 1.22)
        th = jnp.asarray(rng.uniform(-20, 20, size=(50, 3)))
        thd = jnp.asarray(rng.normal(size=(50, 3)))
        e, de, _ = profile_derivatives(shape.form, consts, th)
        ev = profile_value_rate(shape.form, consts, th, thd)
        np.testing.assert_allclose(ev[:, :3], e, rtol=0, atol=1e-15 * float(jnp.max(jnp.abs(e))))
        np.testing.assert_allclose(
            ev[:, 3:], de * thd, rtol=0, atol=1e-14 * float(jnp.max(jnp.abs(de * thd)))
        )
        np.testing.assert_array_equal(e, aj.excitation(shape, th, 1.22))


@pytest.mark.parametrize(
    "profile, trig",
    [
        # the members-last kernel is checked element by element for every profile in the
        # default run (tests/test_profiles.py); this end-to-end check (~45 s of compiles)
        # runs by default on the default profile only
        pytest.param("thesis", "f64[11,6]", marks=pytest.mark.slow),
        ("geometric", "f64[11,3]"),
    ],
)
def test_vmap_uses_the_members_last_profile_and_matches_per_member_runs(profile, trig):
    """Sequential fine-step scan (`recurrence="sequential"`; torque drives always take it):
    forward `vmap` over members that differ in η and K runs the profile members-last
    (no `sin`/`cos` left in the batched program) and gives the per-member results;
    forward-mode derivatives under `vmap` take the JVP rule and match too. (The blocked
    default has no `sin` even for one member: tests/test_blocked_recurrence.py.)"""
    base = aj.thesis_orthogonal_params(contact_damping=8500.0, profile=profile)
    d = aj.constant_speed_drive(jnp.array(W_PROTOTYPE) * 4)

    def run(x):
        p = eqx.tree_at(
            lambda q: (q.contact_stiffness, q.shape.roundness),
            base,
            (188208.0 * jnp.exp(x[0]) * jnp.ones(3), x[1] * jnp.ones(3)),
        )
        r = aj.simulate(
            p, d, 0.3, dt=1e-3, substeps=10, save_history=False, recurrence="sequential"
        )
        return jnp.stack(
            [r.peak_displacement_m, r.peak_elastic_displacement_m, r.smooth_peak_displacement_m]
        )

    xs = jnp.array([[0.0, 0.4485], [0.2, 0.3], [-0.1, 0.55], [0.05, 0.0]])
    batched = jax.jit(jax.vmap(run))(xs)
    single = jnp.stack([jax.jit(run)(x) for x in xs])
    np.testing.assert_allclose(batched, single, rtol=1e-12, atol=1e-18)
    # the fine points' sine per member: (K+1, 2 wheels) for the sine profiles (value and
    # slope), (K+1, wheels) for the geometric envelope; none of it left in the batch
    assert f":{trig} = sin" in str(jax.make_jaxpr(run)(xs[0]))
    batched_jaxpr = str(jax.make_jaxpr(jax.vmap(run))(xs))
    rows, cols = trig[4:-1].split(",")
    for fn in ("sin", "cos"):
        assert f":f64[4,{rows},{cols}] = {fn}" not in batched_jaxpr
        assert f":f64[{rows},{cols},4] = {fn}" not in batched_jaxpr
    jb = jax.jit(jax.vmap(jax.jacfwd(run)))(xs)
    js = jnp.stack([jax.jit(jax.jacfwd(run))(x) for x in xs])
    np.testing.assert_allclose(jb, js, rtol=1e-10, atol=1e-16)


@pytest.mark.parametrize("recurrence", ["sequential", "blocked"])
def test_progress_callback_reports_macro_steps_without_changing_results(recurrence):
    p = aj.thesis_orthogonal_params(contact_damping=8500.0)
    d = aj.constant_speed_drive(W_PROTOTYPE)
    calls = []
    kw = dict(save_history=False, recurrence=recurrence)
    r = _sim(p, d, 0.5, progress=lambda done, total: calls.append((done, total)), **kw)
    jax.block_until_ready(r.peak_displacement_m)
    jax.effects_barrier()
    r0 = _sim(p, d, 0.5, **kw)
    if recurrence == "sequential":
        assert float(r.peak_displacement_m) == float(r0.peak_displacement_m)
    else:
        # the callback is an operation of the compiled program: at XLA's default level the
        # blocked pass's products fuse differently around it, 2 ulp apart measured
        # (4.665257875763892e-4 against ...944); at -O0 and on the sequential scan, equal
        assert float(r.peak_displacement_m) == pytest.approx(float(r0.peak_displacement_m),
                                                             rel=2e-15, abs=0)  # fmt: skip
    if recurrence == "sequential":  # 50 macro steps: every step reported, ending at 50 of 50
        assert sorted(calls) == [(k, 50) for k in range(1, 51)]
    else:  # 500 fine steps make one chunk of the blocked pass: one report, at the end
        assert calls == [(50, 50)]
    calls.clear()
    jax.block_until_ready(_sim(p, d, 3.0, progress=lambda *a: calls.append(a), **kw))
    jax.effects_barrier()
    if recurrence == "sequential":
        assert 100 <= len(calls) <= 101 and max(calls) == (300, 300)
    else:  # 3000 fine steps: two chunks of 150 macro steps
        assert sorted(calls) == [(150, 300), (300, 300)]


# ------------------------------------------------------------------ batching and status
def test_bad_member_does_not_kill_batch():
    base = aj.thesis_orthogonal_params(contact_damping=8500.0)
    Ks = jnp.array([188208.0, jnp.nan, 1.5e5])
    d = aj.constant_speed_drive(W_PROTOTYPE)

    def run(K):
        p = eqx.tree_at(lambda q: q.contact_stiffness, base, K * jnp.ones(3))
        r = aj.simulate(p, d, 0.3, dt=1e-3, substeps=10, save_history=False)
        return r.peak_displacement_m, r.status

    peaks, status = jax.jit(jax.vmap(run))(Ks)
    assert list(np.asarray(status)) == [0, 1, 0]
    assert np.isfinite(peaks[0]) and np.isfinite(peaks[2])
    assert "non-finite" in aj.status_message(status[1])


def test_printed_closure_sign_can_be_unstable_and_is_reported():
    p = aj.thesis_orthogonal_params(closure_stiffness=5e6, closure_sign="printed")
    r = _sim(p, aj.constant_speed_drive(W_PROTOTYPE), 0.1, save_history=False)
    assert int(r.status) in (1, 2)
    p_ok = aj.thesis_orthogonal_params(closure_stiffness=5e6, closure_sign="physical")
    assert (
        int(_sim(p_ok, aj.constant_speed_drive(W_PROTOTYPE), 0.1, save_history=False).status) == 0
    )


def test_no_retrace_on_new_parameter_values():
    d = aj.constant_speed_drive(W_PROTOTYPE)

    @jax.jit
    @eqx.debug.assert_max_traces(max_traces=1)
    def run(p):
        return aj.simulate(p, d, 0.1, dt=1e-3, substeps=10, save_history=False).peak_displacement_m

    run(aj.thesis_orthogonal_params(contact_damping=10.0))
    run(aj.thesis_orthogonal_params(contact_damping=20.0, contact_stiffness=1e5))


# ------------------------------------------------------------------ bad input
def test_bad_input_errors_name_the_field():
    lay = aj.presets.orthogonal()
    with pytest.raises(ValueError, match="sphere_mass"):
        aj.make_params(lay, sphere_mass=-1.0)
    with pytest.raises(ValueError, match="contact_stiffness"):
        aj.make_params(lay, contact_stiffness=float("nan"))
    with pytest.raises(ValueError, match="contact_stiffness"):
        aj.make_params(lay, contact_stiffness=-5.0)
    with pytest.raises(ValueError, match="roundness"):
        aj.thesis_orthogonal_params(eta=1.5)
    with pytest.raises(ValueError, match="num_rollers"):
        aj.WheelShape.standard(0.0, 0.4, 0.07)
    p = aj.thesis_orthogonal_params()
    d = aj.constant_speed_drive(W_PROTOTYPE)
    with pytest.raises(ValueError, match="time span"):
        aj.simulate(p, d, 0.0)
    with pytest.raises(ValueError, match="time span"):
        aj.simulate(p, d, -1.0)
    with pytest.raises(ValueError, match="columns"):
        aj.simulate(p, aj.constant_speed_drive([1.0, 2.0]), 0.1)
    with pytest.raises(ValueError, match="values"):
        aj.Schedule(jnp.array([0.0, 1.0]), jnp.ones((3, 3)))
    with pytest.raises(ValueError, match="strictly increasing"):
        aj.Schedule(jnp.array([1.0, 0.0]), jnp.ones((2, 3)))
    with pytest.raises(ValueError, match="over-constrain"):
        lay6 = aj.presets.orthogonal6()
        pp = aj.make_params(lay6, rigid_contact=True, rigid_mount=True, vibration_model="coupled")
        build_linear_model(pp)


def test_state_space_is_stable_for_default_parameters():
    for p in (
        aj.thesis_orthogonal_params(contact_damping=8500.0),
        aj.thesis_atlas_params(vibration_model="coupled", contact_damping=8500.0),
    ):
        A = np.asarray(state_space(build_linear_model(p)).A)
        assert np.max(np.linalg.eigvals(A).real) < 0


# ------------------------------------------------------------------ printed forcing (eq. 3.3)
#: the printed forcing exists for the thesis' per-contact model only (not the default)
THESIS = {"vibration_model": "thesis"}


def test_printed_eq_3_3_forcing_reproduces_notes_prototype():
    """The prototype's peak (F14; 0.7172 mm, C = 8500) is the printed eq. 3.41 forcing −M_s r̈_w with
    r̈_w from eq. 3.3, which drops the impulses at the gap edges; the kinematic (default) form
    keeps them and gives 0.7140 mm with a 3× larger elastic part."""
    p33 = aj.thesis_orthogonal_params(
        contact_damping=8500.0, excitation_form="eq_3_3", profile="thesis", **THESIS
    )
    pk = aj.thesis_orthogonal_params(contact_damping=8500.0, profile="thesis", **THESIS)
    d = aj.constant_speed_drive(W_PROTOTYPE)
    r33 = _sim(p33, d, 10.0, dt=2.5e-4, substeps=40, save_history=False)
    rk = _sim(pk, d, 10.0, dt=2.5e-4, substeps=40, save_history=False)
    assert float(r33.peak_displacement_m) == pytest.approx(0.7172e-3, abs=5e-8)
    assert float(rk.peak_displacement_m) == pytest.approx(0.71398e-3, abs=5e-8)
    assert float(rk.peak_elastic_displacement_m) > 2.5 * float(r33.peak_elastic_displacement_m)


def test_printed_and_kinematic_forcing_agree_for_smooth_profile():
    """For the kink-free Mecanum profile (eq. 4.6) r̈_w has no impulses, so both forms agree.

    Both start at rest in static equilibrium; the start angle θ₀ = π/(2N) has ė(0) = 0 so that
    "at rest" means the same state in both coordinate systems (s vs Δ + δ).
    """
    lay = aj.presets.orthogonal(sphere_radius=1.22, wheel_radius=0.0758)
    shape = aj.WheelShape.mecanum(16.0, 9e-3, 0.0758)
    d = aj.constant_speed_drive(
        jnp.array(W_PROTOTYPE) * 4, wheel_angles0=jnp.full((3,), math.pi / 32)
    )
    peaks = []
    for form in ("kinematic", "eq_3_3"):
        p = aj.make_params(lay, shape, contact_damping=8500.0, excitation_form=form, **THESIS)
        peaks.append(_sim(p, d, 1.0, dt=2.5e-4, substeps=40, save_history=False))
    # Two discretisations of one ODE (FOH on e vs FOH on r̈_w): they differ by O((ω dt)²),
    # measured 1.1e-5 relative here.
    assert float(peaks[0].peak_displacement_m) == pytest.approx(
        float(peaks[1].peak_displacement_m), rel=5e-5
    )
    assert float(peaks[0].peak_elastic_displacement_m) == pytest.approx(
        float(peaks[1].peak_elastic_displacement_m), rel=1e-3
    )


def test_speed_drive_attitude_scan_equals_sequential_exponential_steps():
    """The rigid path's attitude is an associative scan of the exponential-midpoint steps;
    it must equal stepping q ← exp(½ H Ω_mid) ∘ q one macro step at a time."""
    from atlasjax._quaternion import quat_step

    p = aj.thesis_orthogonal_params(contact_damping=8500.0)
    ts = jnp.linspace(0.0, 3.0, 7)
    vals = jnp.stack([jnp.sin(ts) + 0.3, jnp.cos(2 * ts), 0.5 * ts], 1)
    q0 = jnp.array([0.9, 0.1, -0.3, 0.2])
    d = aj.Drive(
        wheel=aj.Schedule(ts, vals, "linear"),
        platform_force=aj.Schedule.constant([0.0, 0.0, 0.0]),
        wheel_angles0=jnp.zeros(3),
        q0=q0 / jnp.linalg.norm(q0),
        Omega0=jnp.zeros(3),
    )
    H = 1e-2
    r = jax.jit(lambda p, d: _sim(p, d, 3.0))(p, d)
    J = aj.jacobian(p.layout)

    @jax.jit
    def sequential(q):
        def step(q, k):
            q1 = quat_step(q, J @ d.wheel((k + 0.5) * H), H)
            return q1, q1

        return jnp.concatenate([q[None], jax.lax.scan(step, q, jnp.arange(300.0))[1]], 0)

    np.testing.assert_allclose(r.trajectory.q, sequential(d.q0), rtol=0, atol=1e-13)
    np.testing.assert_allclose(jnp.linalg.norm(r.trajectory.q, axis=1), 1.0, rtol=0, atol=1e-14)


@pytest.mark.parametrize(
    "recurrence",
    # blocked: -m slow (17 s); the default run covers its gradients against the per-step
    # scan's in test_blocked_recurrence.py and grad(vmap) of a custom JVP in [sequential]
    ["sequential", pytest.param("blocked", marks=pytest.mark.slow)],
)
def test_grad_of_vmap_equals_the_per_member_gradients(recurrence):
    """grad of a sum over a vmapped batch = the per-member gradients (a regression test:
    the fine-step recurrence's custom JVP once mislaid a batch axis under grad(vmap))."""
    base = aj.thesis_orthogonal_params(contact_damping=8500.0)
    d = aj.constant_speed_drive(jnp.array(W_PROTOTYPE))

    def f(logk):
        p = eqx.tree_at(
            lambda q: q.contact_stiffness, base, 188208.0 * jnp.exp(logk) * jnp.ones(3)
        )
        r = aj.simulate(p, d, 0.05, dt=1e-3, substeps=10, save_history=False,
                        recurrence=recurrence)  # fmt: skip
        return r.smooth_peak_elastic_m

    xs = jnp.array([0.0, 0.1, -0.1])
    g = jax.jit(jax.grad(lambda x: jnp.sum(jax.vmap(f)(x))))(xs)
    per_member = jax.vmap(jax.grad(f))(xs)
    # the blocked pass sums its block products in another order under the two transforms:
    # 1.8e-10 measured, inside the 1e-9 its gradients are held to (test_blocked_recurrence)
    np.testing.assert_allclose(g, per_member, rtol=1e-10 if recurrence == "sequential" else 1e-9)
