"""Periodic steady state per wheel, superposition at any horizon and the worst roller phase
(atlasjax/_steady_state.py), against the simulator's recurrence and brute force."""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import atlasjax as aj
from atlasjax._reproduce._common import profile_kw

N_ROLLERS = 14
DT = 2e-4
M = 64
#: a speed whose roller pitch lasts exactly M steps of DT: the tables' nodes are then the
#: recurrence's own fine steps, and the two must agree to rounding
V = 2 * math.pi / N_ROLLERS / (M * DT)


def _atlas(model="coupled", **kw):
    return aj.thesis_atlas_params(contact_damping=8500.0, vibration_model=model, **kw)


def _rel(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize(
    "model",
    # the per-contact model repeats the coupled model's check at the same cost: slow set
    [pytest.param("thesis", marks=pytest.mark.slow), "coupled"],
)
def test_the_periodic_response_closes_and_equals_a_long_recurrence(model):
    p = _atlas(model)
    w = jnp.array([0.0, V, 0.0])
    pr = aj.periodic_response(p, w, wheel_angles0=jnp.zeros(3), samples_per_pitch=M)
    # x(P) = x(0): the second pass from the solved initial state returns to it
    assert float(jnp.max(pr.periodicity_residual)) < 1e-12
    # the recurrence from rest, after its transient has decayed (the slowest mode decays
    # at 15 s⁻¹: e^{-15 · 2.56} ≈ 2e-17)
    periods = 200
    res = aj.simulate(p, aj.constant_speed_drive(w), periods * M * DT, dt=DT, substeps=8)
    tr = res.trajectory
    last = slice(-(M // 8) - 1, None)  # the macro points of the last pitch
    y = pr.outputs_at(np.asarray(tr.wheel_angles)[last])
    assert _rel(tr.displacement[last], y[:, :3]) < 1e-9
    assert _rel(tr.elastic_displacement[last], y[:, 3:6]) < 1e-9
    dN = np.asarray(tr.normal_forces[last]) - np.asarray(res.static_normal_forces_n)
    assert _rel(dN, y[:, 6:]) < 1e-9


@pytest.mark.parametrize(
    "model",
    # the per-contact model repeats the coupled model's check at the same cost: slow set
    [pytest.param("thesis", marks=pytest.mark.slow), "coupled"],
)
def test_superposition_with_the_transient_equals_the_recurrence_from_rest(model):
    """Three moving wheels (one backwards) at arbitrary initial phases, from rest in static
    equilibrium: the transient is the modal part e^{At}(X(0) − X_ss(0))."""
    p = _atlas(model)
    w = jnp.array([V, -V, V])
    th0 = jnp.array([0.3, 1.1, -0.7])
    t1 = 0.3
    res = aj.simulate(p, aj.constant_speed_drive(w, wheel_angles0=th0), t1, dt=DT, substeps=10)
    sr = aj.superposition_run(
        p, w, t1, dt=DT, wheel_angles0=th0, samples_per_pitch=M, block=512, nodes_at="start"
    )
    assert sr.num_points == res.num_steps
    assert _rel(sr.peak_displacement_m, res.peak_displacement_m) < 1e-9
    assert _rel(sr.peak_elastic_displacement_m, res.peak_elastic_displacement_m) < 1e-9
    assert _rel(sr.smooth_peak_displacement_m, res.smooth_peak_displacement_m) < 1e-9
    assert _rel(sr.max_dynamic_normal_force_n, res.max_dynamic_normal_force_n) < 1e-9
    assert _rel(sr.final_state, res.final_state) < 1e-9
    # the tabulated form interpolates every output between nodes: on the nodes it is exact
    tab = aj.superposition_run(
        p,
        w,
        t1,
        dt=DT,
        wheel_angles0=th0,
        samples_per_pitch=M,
        block=512,
        nodes_at="start",
        direct="tabulated",
    )
    assert _rel(tab.peak_displacement_m, res.peak_displacement_m) < 1e-9
    assert _rel(tab.peak_elastic_displacement_m, res.peak_elastic_displacement_m) < 1e-9
    assert _rel(tab.max_dynamic_normal_force_n, res.max_dynamic_normal_force_n) < 1e-9
    # the transient matters here: the same run without it (started in steady state) differs
    pr = aj.periodic_response(p, w, wheel_angles0=th0, samples_per_pitch=M)
    ss = aj.superposition_run(
        p,
        w,
        t1,
        dt=DT,
        wheel_angles0=th0,
        X0=pr.state_at(th0),
        samples_per_pitch=M,
        nodes_at="start",
    )
    assert _rel(ss.max_dynamic_normal_force_n, res.max_dynamic_normal_force_n) > 1e-3


# heavy (~26 s); wheels at rest stay in the default run in the brute-force torus case
# with speeds (0, 1.2, 0)
@pytest.mark.slow
def test_a_wheel_at_rest_contributes_its_static_response():
    p = _atlas()
    th0 = jnp.array([0.3, 0.05, -0.7])
    w = jnp.array([V, 0.0, -V])
    res = aj.simulate(p, aj.constant_speed_drive(w, wheel_angles0=th0), 0.2, dt=DT, substeps=10)
    sr = aj.superposition_run(
        p, w, 0.2, dt=DT, wheel_angles0=th0, samples_per_pitch=M, nodes_at="start"
    )
    assert _rel(sr.peak_displacement_m, res.peak_displacement_m) < 1e-9
    assert _rel(sr.final_state, res.final_state) < 1e-9
    # alone, the resting wheel's output is the static response to its excitation, constant
    pr = aj.periodic_response(p, jnp.zeros(3), wheel_angles0=th0, samples_per_pitch=M)
    e = aj.excitation(p.shape, th0, p.layout.sphere_radius)
    static = aj.simulate(p, aj.constant_speed_drive(jnp.zeros(3), wheel_angles0=th0), 0.01)
    y = pr.outputs_at(jnp.stack([th0, th0]))
    np.testing.assert_allclose(y[0], y[1], rtol=0, atol=0)
    np.testing.assert_allclose(y[0, :3], static.trajectory.displacement[-1], rtol=1e-9)
    assert float(jnp.max(jnp.abs(e))) > 0  # the angles sit in gaps: a non-trivial check


def test_a_wheel_at_round_off_speed_is_quasi_static_not_nan():
    """Inverse kinematics leaves ~1e-15 rad/s on a wheel that should rest (pitch about y on
    the Atlas layout): its node step would be ~1e12 s. Such a wheel, and any wheel whose
    pitch outlasts every mode by `QUASI_STATIC_NORM`, takes its quasi-static response;
    the result is finite and equals the exact rest to the order of its speed."""
    from atlasjax._steady_state import QUASI_STATIC_NORM

    p = _atlas()
    w_rest = jnp.array([0.0, 9.0, -9.0])
    w_tiny = jnp.array([1e-15, 9.0, -9.0])
    a = aj.worst_phase_vibration(p, w_rest, samples_per_pitch=64, refine=2)
    b = aj.worst_phase_vibration(p, w_tiny, samples_per_pitch=64, refine=2)
    assert np.isfinite(float(b.peak_m)) and float(b.peak_m) > 0
    assert _rel(b.peak_m, a.peak_m) < 1e-12
    pr = aj.periodic_response(p, w_tiny, samples_per_pitch=64)
    assert np.all(np.isfinite(np.asarray(pr.node_outputs)))
    assert list(np.asarray(pr.moving)) == [False, True, True]
    # the threshold: below it quasi-static, above it the dynamic table (both finite)
    pitch = 2 * math.pi / float(p.shape.num_rollers[0])
    from atlasjax._vibration import build_linear_model, state_space

    A = np.asarray(state_space(build_linear_model(p)).A)
    w_edge = pitch * np.abs(A).sum(0).max() / (64 * QUASI_STATIC_NORM)
    for f, moving in ((0.5, False), (2.0, True)):
        q = aj.periodic_response(p, jnp.array([f * w_edge, 9.0, -9.0]), samples_per_pitch=64)
        assert bool(q.moving[0]) is moving
        assert np.all(np.isfinite(np.asarray(q.node_outputs)))
    # just above the edge the dynamic table is already the static curve (the pitch lasts
    # 10⁵ fast time scales): the two forms meet
    lo = aj.periodic_response(p, jnp.array([0.999 * w_edge, 9.0, -9.0]), samples_per_pitch=64)
    hi = aj.periodic_response(p, jnp.array([1.001 * w_edge, 9.0, -9.0]), samples_per_pitch=64)
    scale = float(jnp.max(jnp.abs(hi.node_outputs[0, :, :6])))
    assert (
        float(jnp.max(jnp.abs(lo.node_outputs[0, :, :6] - hi.node_outputs[0, :, :6])))
        < 1e-2 * scale
    )


# heavy (~24 s); the default run keeps superposition = recurrence to 1e-9 at fixed steps
@pytest.mark.slow
def test_superposition_and_recurrence_converge_to_each_other_at_second_order():
    """Incommensurate speeds: no common grid, so the two discretisations differ; both are
    second order (first-order hold), so the recurrence's gap to a fine table shrinks 4×
    per halving of its step (the printed profile: kinks, no cusp)."""
    p = aj.thesis_orthogonal_params(
        contact_damping=8500.0, vibration_model="coupled", **profile_kw(aj.thesis_orthogonal_params)
    )
    w = jnp.array([0.7, 1.2 * math.sqrt(2), -0.9])
    t1 = 0.5
    ref = aj.superposition_run(p, w, t1, dt=1e-4, samples_per_pitch=2048, refine=4)
    gaps = []
    for dt in (8e-4, 4e-4, 2e-4):
        res = aj.simulate(p, aj.constant_speed_drive(w), t1, dt=dt, substeps=5)
        gap = jnp.linalg.norm(res.final_state - ref.final_state) / jnp.linalg.norm(ref.final_state)
        gaps.append(float(gap))
    orders = np.log2(np.array(gaps[:-1]) / np.array(gaps[1:]))
    assert np.all(np.abs(orders - 2) < 0.2), (gaps, orders)  # measured 2.00, 1.99


def _torus_brute_force(curves, const):
    """max over every combination of points of |c + Σ yᵢ| for three curves (L, 3)."""
    a = curves[0][:, None] + curves[1][None, :] + const  # (L, L, 3)
    best = 0.0
    for y3 in curves[2]:
        best = max(best, float(np.max(np.sum((a + y3) ** 2, -1))))
    return math.sqrt(best)


@pytest.mark.parametrize(
    "speeds",
    # equal speeds: the same code path as the first case, slow set (CI time)
    [(0.1, 1.2, 0.9), pytest.param((1.0, 1.0, 1.0), marks=pytest.mark.slow), (0.0, 1.2, 0.0)],
)
def test_the_worst_phase_is_the_brute_force_torus_maximum(speeds):
    p = _atlas()
    w = jnp.asarray(speeds)
    refine = 2
    wp = aj.worst_phase_vibration(p, w, samples_per_pitch=M, refine=refine)
    pr = aj.periodic_response(p, w, samples_per_pitch=M)
    fine_pr = pr.refined(refine)
    curves, theta = np.asarray(fine_pr.node_outputs[..., :3]), fine_pr.node_angles()
    # brute force over every combination of the searched points (M·refine per wheel)
    brute = _torus_brute_force(curves, np.asarray(pr.constant[:3]))
    assert abs(float(wp.peak_m) / brute - 1) < 1e-12
    # its phases are among those points and reach it (a certificate)
    idx = [int(np.argmin(np.abs(np.asarray(theta[i]) - float(wp.phases[i])))) for i in range(3)]
    at = np.linalg.norm(sum(curves[i, idx[i]] for i in range(3)) + np.asarray(pr.constant[:3]))
    assert abs(at / float(wp.peak_m) - 1) < 1e-12
    # the response's maxima lie between the nodes (its cusps lag the excitation's): the
    # node torus alone finds less, a finer search a little more
    nodes = _torus_brute_force(np.asarray(pr.node_outputs[..., :3]), np.asarray(pr.constant[:3]))
    assert nodes <= float(wp.peak_m) * (1 + 1e-12)
    fine = aj.worst_phase_vibration(p, w, samples_per_pitch=4 * M, refine=4)
    assert abs(float(fine.peak_m) / float(wp.peak_m) - 1) < 5e-3
    assert float(wp.peak_elastic_m) > 0
    np.testing.assert_allclose(float(jnp.linalg.norm(wp.direction)), 1.0, rtol=1e-12)


def test_normal_force_extremes_are_sums_of_wheel_extremes():
    p = _atlas()
    w = jnp.array([0.1, 1.2, 0.9])
    wp = aj.worst_phase_vibration(p, w, samples_per_pitch=M, refine=2)
    pr = aj.periodic_response(p, w, samples_per_pitch=M)
    # separable: over every combination of the searched points the extremes of ΔNₖ are
    # the sums of the wheels' extremes
    ys = np.asarray(pr.refined(2).node_outputs[..., 6:])  # (wheel, L, k)
    tot = ys[0][:, None, None] + ys[1][None, :, None] + ys[2][None, None, :]
    tot = tot + np.asarray(pr.constant[6:])
    np.testing.assert_allclose(tot.max((0, 1, 2)), wp.max_normal_force_change_n, rtol=1e-12)
    np.testing.assert_allclose(tot.min((0, 1, 2)), wp.min_normal_force_change_n, rtol=1e-12)
    assert np.all(np.asarray(wp.max_normal_force_change_n) > 0)
    assert np.all(np.asarray(wp.min_normal_force_change_n) < 0)


def _steady_runs(p, w, t1, seeds, dt):
    f = jax.jit(
        lambda th0: (
            aj.superposition_run(
                p,
                w,
                t1,
                dt=dt,
                wheel_angles0=th0,
                X0="steady",
                samples_per_pitch=128,
            ).peak_displacement_m
        )
    )
    rng = np.random.default_rng(seeds)
    return [float(f(jnp.asarray(rng.uniform(0, 2 * np.pi, 3)))) for _ in range(8)]


@pytest.mark.slow  # heavy (~14 s); the default run keeps the exact brute-force torus maximum
def test_the_worst_phase_bounds_simulated_steady_peaks_from_random_phases():
    """`simulate` started in the steady state (no transient) at random phases: its peaks
    stay below the worst-phase peak. The margin 2e-4 is the discretisation difference of
    the recurrence at dt = 1e-4 against the 128-node tables (measured: < 5e-5)."""
    p = _atlas()
    w = jnp.array([0.5, 1.2, -0.9])
    wp = aj.worst_phase_vibration(p, w)
    rng = np.random.default_rng(7)
    peaks = []
    for _ in range(3):
        th0 = jnp.asarray(rng.uniform(0, 2 * np.pi, 3))
        X0 = aj.periodic_response(p, w, wheel_angles0=th0, samples_per_pitch=512).state_at(th0)
        drive = aj.constant_speed_drive(w, wheel_angles0=th0)
        res = aj.simulate(p, drive, 2.0, dt=1e-4, substeps=20, X0=X0, save_history=False)
        peaks.append(float(res.peak_displacement_m))
    assert max(peaks) <= float(wp.peak_m) * (1 + 2e-4)
    assert max(peaks) >= 0.8 * float(wp.peak_m)  # the bound is not vacuous


@pytest.mark.slow
def test_the_worst_phase_is_the_supremum_of_long_incommensurate_runs():
    """Eight 400-s runs with incommensurate speeds from random phases (steady state, the
    printed profile, whose maxima are smooth): their largest peak is within 0.5 % of the
    worst phase, and none exceeds it (measured: 0.9991)."""
    p = aj.thesis_orthogonal_params(
        contact_damping=8500.0, vibration_model="coupled", **profile_kw(aj.thesis_orthogonal_params)
    )
    w = jnp.array([1.0, math.sqrt(2), -math.sqrt(3)]) * 2
    wp = float(aj.worst_phase_vibration(p, w).peak_m)
    peaks = _steady_runs(p, w, 400.0, 1, 5e-4)
    assert max(peaks) <= wp * (1 + 1e-4)
    assert max(peaks) >= wp * (1 - 5e-3)


# long runs from many offsets (about 15 s on 2 cores): slow set; the worst phase itself is
# checked against the brute-force torus maximum in the default run
@pytest.mark.slow
def test_commensurate_speeds_reach_the_worst_phase_from_its_offsets():
    """Equal speeds visit one closed curve of the torus: the run started at the worst
    phases reaches the worst peak (at t = 0), a run from other offsets stays below it."""
    p = _atlas()
    w = jnp.full(3, 1.0)
    wp = aj.worst_phase_vibration(p, w, samples_per_pitch=M)
    run = aj.superposition_run(
        p, w, 0.01, dt=1e-6, wheel_angles0=wp.phases, X0="steady", samples_per_pitch=M
    )
    # the first output point is one step (1 µs, 1e-6 rad) after t = 0, near a cusp
    assert float(run.peak_displacement_m) >= float(wp.peak_m) * (1 - 1e-3)
    off = wp.phases + jnp.array([0.0, 0.11, 0.23])
    run_off = aj.superposition_run(
        p, w, 0.5, dt=1e-4, wheel_angles0=off, X0="steady", samples_per_pitch=M
    )
    assert float(run_off.peak_displacement_m) <= float(wp.peak_m) * (1 + 1e-6)


def test_worst_phase_gradients_match_finite_differences():
    p = _atlas()
    w = jnp.array([0.1, 1.2, 0.9])

    def both(K):
        q = eqx.tree_at(lambda q: q.contact_stiffness, p, jnp.full(3, K))
        r = aj.worst_phase_vibration(q, w, samples_per_pitch=M)
        return jnp.stack([r.smooth_peak_m, r.peak_m])

    value, jac = jax.jit(both), jax.jit(jax.jacrev(both))  # one compile each, not eager
    K0 = 188208.0
    h = 0.02 * K0
    gs, fds = jac(K0), (value(K0 + h) - value(K0 - h)) / (2 * h)
    for i, which in enumerate(("smooth", "peak")):
        g, fd = float(gs[i]), float(fds[i])
        assert np.isfinite(g) and g != 0
        assert abs(g / fd - 1) < 2e-2, (which, g, fd)
    # the smooth form tracks the true maximum
    r = aj.worst_phase_vibration(p, w, samples_per_pitch=M)
    assert abs(float(r.smooth_peak_m) / float(r.peak_m) - 1) < 2e-2


# heavy (~21 s); the worst-phase gradient test differentiates through the same table
@pytest.mark.slow
def test_periodic_response_gradient_matches_finite_differences():
    p = _atlas()
    w = jnp.array([V, 0.4, -V])

    def f(C):
        q = eqx.tree_at(lambda q: q.contact_damping, p, jnp.full(3, C))
        pr = aj.periodic_response(q, w, samples_per_pitch=M)
        return jnp.sum(pr.node_outputs[..., 3:6] ** 2)

    C0 = 8500.0
    g = float(jax.grad(f)(C0))
    h = 1e-3 * C0
    fd = (float(f(C0 + h)) - float(f(C0 - h))) / (2 * h)
    assert abs(g / fd - 1) < 1e-5


def test_worst_phase_does_not_retrace_for_new_values():
    p = _atlas()
    f = eqx.debug.assert_max_traces(
        lambda q, w: aj.worst_phase_vibration(q, w, samples_per_pitch=16), max_traces=1
    )
    g = jax.jit(f)
    g(p, jnp.array([0.1, 1.2, 0.9]))
    q = eqx.tree_at(lambda q: q.contact_stiffness, p, p.contact_stiffness * 1.5)
    g(q, jnp.array([0.3, -1.0, 0.2]))


def test_bad_inputs_are_refused_with_the_field_named():
    p = _atlas()
    with pytest.raises(ValueError, match="samples_per_pitch"):
        aj.periodic_response(p, jnp.ones(3), samples_per_pitch=7)
    with pytest.raises(ValueError, match="wheel_speeds"):
        aj.worst_phase_vibration(p, jnp.ones(4))
    printed = aj.thesis_atlas_params(excitation_form="eq_3_3", vibration_model="thesis")
    with pytest.raises(ValueError, match="excitation_form"):
        aj.periodic_response(printed, jnp.ones(3))


# ------------------------------------------------------------ simulate by superposition
_STATS = (
    "peak_displacement_m",
    "peak_elastic_displacement_m",
    "smooth_peak_displacement_m",
    "smooth_peak_elastic_m",
    "max_dynamic_normal_force_n",
    "required_normal_forces_n",
    "required_preload_n",
    "min_slip_margin_n",
    "final_state",
)


def test_simulate_by_superposition_converges_with_the_recurrence():
    """`simulate(recurrence="superposition")` for a constant-speed run from rest at
    arbitrary phases, incommensurate pitches, one wheel backwards, with a platform force (so
    the traction, the slip margin and the required normal forces are not trivial), against
    the sequential recurrence on the same output grid: the rigid part is the same, and the
    vibration statistics converge together as dt shrinks. They are not equal at the default
    step: the recurrence holds the excitation linearly between fine steps and so cuts every
    roller cusp, while the superposition's nodes start on the kinks (256 a pitch, 8 exact
    sub-steps each); the normal forces, which carry the damper's c ė, feel that most."""
    p = _atlas()
    w = jnp.array([1.3 * V, -0.7 * V, 0.9 * V])
    drive = aj.constant_speed_drive(
        w, wheel_angles0=jnp.array([0.3, 1.1, -0.7]), platform_force=(40.0, -25.0, 10.0)
    )
    diff = {}
    for f in (1, 16):
        kw = dict(dt=DT / f, substeps=10 * f, save_history=False)
        seq = aj.simulate(p, drive, 0.3, **kw)
        sup = aj.simulate(p, drive, 0.3, recurrence="superposition", **kw)
        assert int(sup.status) == 0 == int(seq.status)
        assert sup.num_steps == seq.num_steps and sup.trajectory is None
        for name in ("final_q", "final_Omega", "final_wheel_angles", "static_normal_forces_n"):
            np.testing.assert_array_equal(getattr(sup, name), getattr(seq, name))
        diff[f] = {n: _rel(getattr(sup, n), getattr(seq, n)) for n in _STATS}
    assert np.isnan(float(sup.mean_rate_error))  # no history: no rate statistics
    # measured at dt = 2e-4 s: displacement statistics 3e-5 to 3e-4, normal-force ones 0.26
    # to 0.42, the final state 0.058; at dt/16 below 4e-5, 0.024 and 0.0025 (the last is the
    # superposition's own node error: 256 against 1024 nodes a pitch differ by 2.5e-3)
    for n in _STATS[:4]:
        assert diff[1][n] < 1e-3 and diff[16][n] < 1e-4, n
    for n in _STATS[4:]:
        assert diff[16][n] < 0.2 * diff[1][n] and diff[16][n] < 0.05, n


def test_simulate_by_superposition_vmaps_and_differentiates():
    p = _atlas()
    drive = aj.constant_speed_drive(jnp.array([V, -V, 0.5 * V]))
    kw = dict(dt=DT, substeps=10, save_history=False, recurrence="superposition")

    def peak(k):
        q = eqx.tree_at(lambda q: q.contact_stiffness, p, k)
        return aj.simulate(q, drive, 0.1, **kw).smooth_peak_displacement_m

    k0 = p.contact_stiffness
    ks = jnp.stack([k0, 1.5 * k0])
    batch = jax.vmap(peak)(ks)
    one = [float(peak(k)) for k in ks]
    np.testing.assert_allclose(batch, one, rtol=1e-12)
    g = np.asarray(jax.jit(jax.grad(peak))(k0))  # (wheels,)
    h = 1e-4 * np.asarray(k0) * np.array([1.0, -0.5, 0.3])  # one direction, central FD
    fd = (float(peak(k0 + h)) - float(peak(k0 - h))) / 2
    assert np.all(np.isfinite(g)) and abs(float(g @ h) / fd - 1) < 1e-5


def test_simulate_by_superposition_refuses_what_it_cannot_run():
    p = _atlas()
    drive = aj.constant_speed_drive(jnp.array([V, V, V]))
    with pytest.raises(ValueError, match="save_history"):
        aj.simulate(p, drive, 0.05, dt=DT, recurrence="superposition")
    ramp = eqx.tree_at(
        lambda d: d.wheel, drive, aj.Schedule(jnp.array([0.0, 0.1]), jnp.ones((2, 3)))
    )
    with pytest.raises(ValueError, match="constant wheel speeds"):
        aj.simulate(p, ramp, 0.05, dt=DT, save_history=False, recurrence="superposition")
    torque = aj.constant_torque_drive(jnp.ones(3))
    with pytest.raises(ValueError, match="speed drive"):
        aj.simulate(p, torque, 0.05, dt=DT, save_history=False, recurrence="superposition")


def test_damped_contact_normal_force_maximum_is_a_spike_the_default_grid_undersamples():
    """docs/model.md F22, finding: with contact damping the normal force spikes at every
    roller cusp (c ė jumps there), so max |ΔN| sampled on the output grid rises as the
    grid is refined, while the peak of |ΔR| is converged at the default step (the
    chapter-4 Atlas with c = 8500 N s/m at 5× the README speeds; with a platform force and
    1 s, max |ΔN| went from 575 N at dt = 2.5e-4 s to 839 N at dt/16)."""
    p = aj.thesis_atlas_params(contact_damping=8500.0)
    w = 5.0 * jnp.array([0.1, 1.2, 0.9])
    runs = [aj.superposition_run(p, w, 0.25, dt=2.5e-4 / f) for f in (1, 16)]
    dn = [float(jnp.max(r.max_dynamic_normal_force_n)) for r in runs]
    assert dn[1] > 1.3 * dn[0]
    assert _rel(runs[0].peak_displacement_m, runs[1].peak_displacement_m) < 1e-3
    undamped = aj.thesis_atlas_params()  # c = 0: no spike, the maximum is converged
    assert float(jnp.max(undamped.contact_damping)) == 0.0
    flat = [aj.superposition_run(undamped, w, 0.25, dt=2.5e-4 / f) for f in (1, 16)]
    # a smooth maximum sampled on a grid: second order in dt (measured 1.8e-3), far from
    # the damped case's tens of per cent
    assert _rel(flat[0].max_dynamic_normal_force_n, flat[1].max_dynamic_normal_force_n) < 5e-3


@pytest.mark.parametrize("refine", [3, 4])
def test_sub_steps_from_the_node_steps_scaling_equal_the_separate_sub_steps(refine):
    """`periodic_response(..., refine=r)` takes its node step and the r sub-steps from one
    scaling and squaring (`phi_substeps`) and the profile from one evaluation on the
    sub-points; `refined(r)` of it equals `refined(r)` of the plain response, which takes a
    φ-step per sub-step and evaluates the profile again, to rounding (a wheel at rest and
    one turning backwards included). The kept tables do not leak into the refined one."""
    p = _atlas()
    w = jnp.array([0.0, 1.2, -0.9])
    # rounding of Φ (1e-15) is amplified by the periodic start's solve of (I − Φᴹ) X₀ = Z_M
    # (Φᴹ near I for the slow modes over one pitch): measured 2e-12 (r = 4) to 8e-12 (r = 3)
    tol = 1e-10
    plain = aj.periodic_response(p, w, samples_per_pitch=M)
    own = aj.periodic_response(p, w, samples_per_pitch=M, refine=refine)
    assert plain.sub_maps is None and own.sub_maps[0].shape[:2] == (3, refine)
    for field in ("excitation", "states", "node_outputs"):
        assert _rel(getattr(own, field), getattr(plain, field)) < tol, field
    a, b = own.refined(refine), plain.refined(refine)
    assert a.sub_maps is None and a.sub_profile is None
    for field in ("excitation", "states", "state_outputs", "node_outputs"):
        assert getattr(a, field).shape == getattr(b, field).shape
        assert _rel(getattr(a, field), getattr(b, field)) < tol, field
    # another refinement than the kept one computes its own sub-steps
    c, d = own.refined(2), plain.refined(2)
    assert _rel(c.node_outputs, d.node_outputs) < tol
    with pytest.raises(ValueError, match="refine"):
        aj.periodic_response(p, w, samples_per_pitch=M, refine=0)
