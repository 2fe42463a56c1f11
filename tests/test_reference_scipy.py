"""Tests of the independent scipy reference of the vibration model (``reference_scipy``)."""

import numpy as np
import pytest

try:  # works whether or not tests/ is a package
    from . import reference_scipy as ref
except ImportError:
    import reference_scipy as ref

PROTO = dict(M_s=5.0, m=0.25, K=188208.0, C=8500.0, k=2.0e5, c=50.0, Kp=0.0)
W_PROTO = (0.1, 1.2, 0.3)
DR = ref.gap_depth(14, 0.4485, 0.0758, 1.22)


# --------------------------------------------------------------------------- wheel shape


def test_gap_depth_matches_thesis_wheel():
    assert DR == pytest.approx(4.07e-4, rel=5e-3)
    # eq. 3.6 by hand
    th_s = 0.4485 * 2 * np.pi / 14
    th_R = 2 * np.arcsin(0.0758 / 1.22 * np.sin(th_s / 2))
    assert DR == pytest.approx(1.22 * (1 - np.cos(th_R / 2)) + 0.0758 * (1 - np.cos(th_s / 2)))


def test_excitation_profile_and_derivative():
    p = 2 * np.pi / 14
    th_s = ref.gap_angle(14, 0.4485)
    assert ref.excitation(0.0) == 0.0
    assert ref.excitation(th_s / 4) == pytest.approx(-DR, rel=1e-12)  # dip first
    assert ref.excitation(3 * th_s / 4) == pytest.approx(DR, rel=1e-12)  # then bump
    flat = np.linspace(th_s + 1e-9, p - 1e-9, 50)
    assert np.all(ref.excitation(flat) == 0.0)
    th = np.linspace(-3.0, 7.0, 20001)
    np.testing.assert_allclose(ref.excitation(th + 5 * p), ref.excitation(th), atol=1e-15)
    # analytic de/dθ against central differences away from the kinks
    h = 1e-6
    phi = np.mod(th, p)
    away = (np.abs(phi) > 1e-4) & (np.abs(phi - th_s) > 1e-4) & (np.abs(phi - p) > 1e-4)
    fd = (ref.excitation(th + h) - ref.excitation(th - h)) / (2 * h)
    np.testing.assert_allclose(ref.excitation_dtheta(th)[away], fd[away], atol=1e-9)
    np.testing.assert_allclose(ref.excitation_rate(th, 2.5), 2.5 * ref.excitation_dtheta(th))


def test_kink_times_constant_and_ramp():
    p = 2 * np.pi / 14
    th_s = ref.gap_angle(14, 0.4485)
    tk = ref.kink_times(W_PROTO, 1.0)
    th = np.asarray(ref.wheel_angles(tk, W_PROTO, 1.0)[0])
    phi = np.mod(th, p)
    on_edge = np.minimum.reduce([np.abs(phi), np.abs(phi - th_s), np.abs(phi - p)])
    assert np.all(on_edge.min(axis=1) < 1e-12)
    # ramp (speed changes sign): compare with a brute-force count of gap-edge crossings
    table = (np.array([0.0, 1.0, 2.0]), np.array([[2.0, -1.0, 0.0], [-2.0, 3.0, 1.0], [1, 0, 2]]))
    tk = ref.kink_times(table, 2.0)
    t = np.linspace(0, 2.0, 400001)
    th = ref.wheel_angles(t, table, 2.0)[0]
    crossings = []
    for off in (0.0, th_s):
        lev = np.floor((th - off) / p)
        i_t = np.nonzero(np.any(np.diff(lev, axis=0) != 0, axis=1))[0]
        crossings.extend(t[i_t[t[i_t] > 1e-9]])
    crossings = np.unique(np.concatenate([crossings, [1.0]]))  # + the table knot
    dist = np.abs(crossings[:, None] - tk[None, :])
    assert np.all(dist.min(axis=1) < 1e-5) and np.all(dist.min(axis=0) < 1e-5)
    assert len(tk) > 20
    # θ of the table is the integral of the interpolated speed
    om = ref.wheel_angles(t, table, 2.0)[1]
    integral = np.concatenate([np.zeros((1, 3)), np.cumsum(0.5 * (om[1:] + om[:-1]), 0)])
    np.testing.assert_allclose(th, integral * (t[1] - t[0]), atol=1e-9)


# --------------------------------------------------------------------------- rigid case


def test_fully_rigid_orthogonal_peak():
    N = ref.orthogonal_normals()
    peak = ref.rigid_excitation_peak(N, W_PROTO, 1.0, 1e-4)
    # all three wheels near a gap extremum together at t ≈ 0.5 s: close to √3 Δr
    assert 0.98 * np.sqrt(3) * DR < peak <= np.sqrt(3) * DR * (1 + 1e-12)
    assert ref.rigid_excitation_peak(N, W_PROTO, 1.0, 1e-4, "coupled") == pytest.approx(peak)
    for model in ("thesis", "coupled"):
        res = ref.simulate_reference(
            N, W_PROTO, 1.0, model=model, rigid_contact=True, rigid_mount=True
        )
        assert res["nfev"] == 0
        assert res["peak_abs_m"] == pytest.approx(peak, rel=1e-12)
        assert res["peak_elastic_m"] == 0.0
    print(f"rigid orthogonal peak over 1 s: {peak * 1e3:.4f} mm (sqrt(3) dr = {np.sqrt(3) * DR})")


@pytest.mark.parametrize(
    "elev, vec_sum_mm, exact_mm", [(40, 0.66, 0.73), (20, 0.77, 0.99), (60, 0.88, 1.08)]
)
def test_atlas_rigid_notes_item13(elev, vec_sum_mm, exact_mm):
    A = ref.atlas_normals(np.radians(elev))
    w = (0.1, 1.2, 0.9)
    vs = ref.rigid_excitation_peak(A, w, 10.0, 1e-4, "thesis") * 1e3
    ex = ref.rigid_excitation_peak(A, w, 10.0, 1e-4, "coupled") * 1e3
    assert vs == pytest.approx(vec_sum_mm, abs=0.006)
    assert ex == pytest.approx(exact_mm, abs=0.006)
    # the exact map satisfies n_i·ΔR = e_i at every contact
    t, dR, e = ref.rigid_excitation(A, w, 1.0, 1e-3, "coupled")
    np.testing.assert_allclose(dR @ A.T, e, atol=1e-18)


def test_layouts():
    A = ref.atlas_normals(0.3)
    np.testing.assert_allclose(np.linalg.norm(A, axis=1), 1.0)
    np.testing.assert_allclose(A[:, 2], np.sin(0.3))  # n = -R̂, R̂ points down
    np.testing.assert_allclose(ref.orthogonal_normals() @ ref.orthogonal_normals().T, np.eye(3))


# --------------------------------------------------------------------------- dynamics


@pytest.mark.parametrize(
    "model, rigid_contact, rigid_mount, sigma",
    [
        ("thesis", False, False, 1),
        ("thesis", False, False, -1),
        ("thesis", True, False, 1),
        ("thesis", False, True, -1),
        ("coupled", False, False, 1),
        ("coupled", False, True, -1),
    ],
)
def test_energy_conservation(model, rigid_contact, rigid_mount, sigma):
    N = ref.atlas_normals(np.radians(40)) if model == "coupled" else ref.orthogonal_normals()
    par = dict(M_s=5.0, m=0.25, K=188208.0, C=0.0, k=2.0e5, c=0.0, Kp=(2e4, 3e4, 4e4))
    dim = len(ref.state_layout(model, 3, rigid_contact, rigid_mount))
    rng = np.random.default_rng(1)
    y0 = np.concatenate(
        [1e-4 * rng.standard_normal(dim // 2), 1e-2 * rng.standard_normal(dim // 2)]
    )
    th_s = ref.gap_angle(14, 0.4485)
    res = ref.simulate_reference(
        N,
        (0.0, 0.0, 0.0),
        0.05,
        model=model,
        sigma=sigma,
        theta0=(th_s / 4, 0.6 * th_s, 0.5),  # wheels stopped with e = -Δr, e > 0, e = 0
        rigid_contact=rigid_contact,
        rigid_mount=rigid_mount,
        y0=y0,
        method="DOP853",
        rtol=1e-12,
        atol=1e-16,
        **par,
    )
    assert res["success"]
    energy = ref.mechanical_energy(res)
    drift = np.max(np.abs(energy - energy[0])) / energy[0]
    assert drift < 1e-8, drift
    # the solver-free path conserves it too
    ex = ref.simulate_exact(
        N,
        (0.0, 0.0, 0.0),
        0.05,
        model=model,
        sigma=sigma,
        theta0=(th_s / 4, 0.6 * th_s, 0.5),
        rigid_contact=rigid_contact,
        rigid_mount=rigid_mount,
        y0=y0,
        **par,
    )
    en2 = ref.mechanical_energy(ex)
    assert np.max(np.abs(en2 - en2[0])) / en2[0] < 1e-9


def test_thesis_and_coupled_agree_on_orthogonal_layout():
    N = ref.orthogonal_normals()
    out = {}
    for model in ("thesis", "coupled"):
        out[model] = ref.simulate_reference(N, W_PROTO, 0.2, model=model, method="LSODA", **PROTO)
    a, b = out["thesis"], out["coupled"]
    assert a["peak_abs_m"] == pytest.approx(b["peak_abs_m"], rel=1e-6)
    assert a["peak_elastic_m"] == pytest.approx(b["peak_elastic_m"], rel=1e-6)
    np.testing.assert_allclose(a["dR"], b["dR"], rtol=0, atol=1e-11)
    # same with the default explicit solver on a shorter window
    r1 = ref.simulate_reference(N, W_PROTO, 0.03, model="thesis", **PROTO)
    r2 = ref.simulate_reference(N, W_PROTO, 0.03, model="coupled", **PROTO)
    assert r1["peak_abs_m"] == pytest.approx(r2["peak_abs_m"], rel=1e-6)
    print(f"0.2 s thesis/coupled peak {a['peak_abs_m']:.6e} / {b['peak_abs_m']:.6e} m")


@pytest.mark.parametrize(
    "kw",
    [
        dict(),
        dict(rigid_contact=True),
        dict(rigid_mount=True),
        dict(Kp=3e4, sigma=-1),
        dict(model="coupled", elev=40.0),
        dict(model="coupled", elev=20.0, rigid_contact=True),
        dict(model="coupled", elev=60.0, rigid_mount=True, Kp=2e4),
        dict(a_l=(0.3, -0.2, 9.81)),
    ],
)
def test_solver_matches_exact_discretisation(kw):
    kw = dict(kw)
    elev = kw.pop("elev", None)
    N = ref.orthogonal_normals() if elev is None else ref.atlas_normals(np.radians(elev))
    par = {**PROTO, **kw}
    ex = ref.simulate_exact(N, (0.4, 1.2, 0.9), 0.3, **par)
    sim = ref.simulate_reference(
        N, (0.4, 1.2, 0.9), 0.3, method="LSODA", split_at_kinks=True, **par
    )
    assert sim["success"]
    np.testing.assert_allclose(sim["dR"], ex["dR"], rtol=0, atol=1e-10)
    np.testing.assert_allclose(sim["elastic"], ex["elastic"], rtol=0, atol=1e-10)
    assert sim["peak_abs_m"] == pytest.approx(ex["peak_abs_m"], rel=1e-7)


def test_harmonic_steady_state_matches_transfer_function():
    """η = 1 makes e a pure sine, -Δr sin(n_r θ); compare with the 2-DOF frequency response."""
    n_r, omega = 14, 2.0
    Om = n_r * omega
    par = dict(M_s=5.0, m=0.25, K=188208.0, C=8500.0, k=2e5, c=50.0, Kp=1e4, sigma=1)
    res = ref.simulate_exact(
        ref.orthogonal_normals(), (omega, 0.0, 0.0), 3.0, eta=1.0, n_r=n_r, **par
    )
    dr1 = ref.gap_depth(n_r, 1.0, 0.0758, 1.22)
    Z = par["K"] + 1j * Om * par["C"]
    A = np.array(
        [
            [-(Om**2) * par["M_s"] + Z + par["Kp"], -Z],
            [-Z, -(Om**2) * par["m"] + Z + par["k"] + 1j * Om * par["c"]],
        ]
    )
    S, D = np.linalg.solve(A, np.array([Z, -Z]))  # per unit complex amplitude of e
    tail = res["t"] > 2.0
    amp_s = 0.5 * np.ptp(res["s"][tail, 0])
    amp_D = 0.5 * np.ptp(res["Delta"][tail, 0])
    assert amp_s == pytest.approx(abs(S) * dr1, rel=2e-3)
    assert amp_D == pytest.approx(abs(D) * dr1, rel=2e-3)


def test_rigid_limits_are_limits_of_stiff_elastic_model():
    N = ref.orthogonal_normals()
    w = (0.4, 1.2, 0.9)
    base = dict(PROTO)
    rc = ref.simulate_exact(N, w, 0.5, rigid_contact=True, **base)
    stiff_c = ref.simulate_exact(N, w, 0.5, **{**base, "K": 1e10})
    assert stiff_c["peak_abs_m"] == pytest.approx(rc["peak_abs_m"], rel=1e-4)
    assert stiff_c["peak_elastic_m"] == pytest.approx(rc["peak_elastic_m"], rel=1e-2)
    rm = ref.simulate_exact(N, w, 0.5, rigid_mount=True, **base)
    stiff_m = ref.simulate_exact(N, w, 0.5, **{**base, "k": 1e10, "c": 2e4})
    assert stiff_m["peak_abs_m"] == pytest.approx(rm["peak_abs_m"], rel=1e-4)
    assert stiff_m["peak_elastic_m"] == pytest.approx(rm["peak_elastic_m"], rel=1e-2)
    # both rigid ↔ the closed form
    rr = ref.simulate_exact(N, w, 0.5, rigid_contact=True, rigid_mount=True, **base)
    assert rr["peak_abs_m"] == pytest.approx(ref.rigid_excitation_peak(N, w, 0.5), rel=1e-12)


def test_static_platform_acceleration():
    """Wheels stopped, constant a_l, heavy damping: settles to the static deflections."""
    a = np.array([0.5, -1.0, 9.81])
    N = ref.orthogonal_normals()
    par = dict(M_s=5.0, m=0.25, K=188208.0, C=8500.0, k=2e5, c=5000.0, Kp=0.0)
    res = ref.simulate_exact(N, (0.0, 0.0, 0.0), 2.0, a_l=a, theta0=0.5, **par)
    an = N @ a
    D_static = -(par["M_s"] + par["m"]) * an / par["k"]
    d_static = -par["M_s"] * an / par["K"]
    np.testing.assert_allclose(res["Delta"][-1], D_static, rtol=1e-6)
    np.testing.assert_allclose(res["delta"][-1], d_static, rtol=1e-6)


def test_schedule_table_equals_constant_speeds():
    N = ref.orthogonal_normals()
    table = (np.array([0.0, 0.05, 0.1]), np.tile(np.array(W_PROTO), (3, 1)))
    a = ref.simulate_reference(N, W_PROTO, 0.1, method="LSODA", split_at_kinks=True, **PROTO)
    b = ref.simulate_reference(N, table, 0.1, method="LSODA", split_at_kinks=True, **PROTO)
    np.testing.assert_allclose(a["dR"], b["dR"], rtol=0, atol=1e-12)
    # a ramp: plain and kink-split solves agree
    ramp = (np.array([0.0, 0.2]), np.array([[0.0, 0.0, 0.0], [2.0, 4.0, -3.0]]))
    c1 = ref.simulate_reference(N, ramp, 0.2, method="LSODA", **PROTO)
    c2 = ref.simulate_reference(N, ramp, 0.2, method="LSODA", split_at_kinks=True, **PROTO)
    assert c2["n_pieces"] > 1
    np.testing.assert_allclose(c1["dR"], c2["dR"], rtol=0, atol=1e-10)


def test_dense_output_and_layout():
    N = ref.orthogonal_normals()
    res = ref.simulate_reference(
        N, W_PROTO, 0.05, method="LSODA", split_at_kinks=True, dense=True, **PROTO
    )
    assert res["layout"][:3] == ["s1", "s2", "s3"]
    np.testing.assert_allclose(res["sol"](res["t"][::50]).T, res["y"][::50], atol=1e-9)


def test_prototype_case_one_second():
    """Thesis vibration case: total peak ≈ 0.7 mm (prototype 0.7172 mm, 10 s; docs/model.md F14)."""
    N = ref.orthogonal_normals()
    res = ref.simulate_reference(N, W_PROTO, 1.0, method="LSODA", **PROTO)
    assert res["success"]
    peak = res["peak_abs_m"]
    print(
        f"\nprototype 1 s LSODA: peak |dR| = {peak * 1e3:.5f} mm at t = {res['t_peak_abs_s']} s,"
        f" elastic peak = {res['peak_elastic_m'] * 1e3:.5f} mm, nfev = {res['nfev']},"
        f" wall = {res['wall_s']:.2f} s"
    )
    assert 0.5e-3 < peak < 0.75e-3
    ex = ref.simulate_exact(N, W_PROTO, 1.0, **PROTO)
    assert peak == pytest.approx(ex["peak_abs_m"], rel=1e-7)
    # the sphere centre follows the wheel shape; the elastic part is much smaller
    assert res["peak_elastic_m"] < 0.15 * peak


@pytest.mark.slow
@pytest.mark.parametrize("method", ["LSODA", "Radau", "RK45"])
def test_prototype_case_ten_seconds(method):
    N = ref.orthogonal_normals()
    # RK45 at the prototype's tolerances (F11); plain Radau at rtol 1e-9/atol 1e-12 stops at a kink
    # ("step size less than spacing between numbers") near t = 6.15 s, so split there.
    kw = {
        "LSODA": {},
        "Radau": dict(rtol=1e-7, atol=1e-10, split_at_kinks=True),
        "RK45": dict(rtol=1e-6, atol=1e-9),
    }[method]
    res = ref.simulate_reference(N, W_PROTO, 10.0, method=method, **kw, **PROTO)
    ex = ref.simulate_exact(N, W_PROTO, 10.0, **PROTO)
    print(
        f"\nprototype 10 s {method}: peak {res['peak_abs_m'] * 1e3:.5f} mm"
        f" (exact {ex['peak_abs_m'] * 1e3:.5f} mm), elastic {res['peak_elastic_m'] * 1e3:.5f} mm,"
        f" nfev {res['nfev']}, wall {res['wall_s']:.1f} s (exact {ex['wall_s']:.2f} s)"
    )
    assert res["success"]
    assert res["peak_abs_m"] == pytest.approx(ex["peak_abs_m"], rel=1e-4)
    assert res["peak_abs_m"] == pytest.approx(0.7172e-3, rel=0.02)
