"""Dual- and triple-race wheels in the vibration model (docs/model.md F23): the upper envelope
of the races' roller envelopes against brute-force contact over sampled roller surfaces, its
kinks at the switching angles, periodicity, the d → 0 limit, the one switching rule shared with
the kinematics, the evaluators' agreement and parameter gradients."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import atlasjax as aj
from atlasjax import _races
from atlasjax._dual_race import race_indices
from atlasjax._triple_race import triple_race_phase
from atlasjax._wheel_shape import (
    WheelShape,
    _race_plane_reach,
    kink_angles,
    peak_excitation,
    profile_constants,
    profile_derivatives,
    profile_value_rate,
    profile_value_rate_fast,
    profile_value_rate_members_last,
)

R = 0.15  # the Atlas demonstrator (§2.2.2): R = 15 cm, r_r = 4.85 mm, d = 12.5 mm, r = 25 mm
R_B, R_R, D, N = 0.025, 0.00485, 0.0125, 8.0

_derivs = jax.jit(profile_derivatives, static_argnums=0)


def _shape(races=2, eta=0.4, d=D, fillet=0.0, r_r=R_R, n=N):
    return WheelShape.multi_race(races, n, eta, R_B, r_r, d, fillet_radius=fillet, num_wheels=1)


def _eval(shape, theta, sphere_radius=R):
    """(e, de/dθ, d²e/dθ²) of a one-wheel races shape at the angles `theta`, padded to 8192
    points so that every call shares one compiled program."""
    theta = np.asarray(theta, dtype=float).ravel()
    pad = np.zeros((8192, 1))
    pad[: theta.size, 0] = theta
    out = _derivs("races", profile_constants(shape, sphere_radius), jnp.asarray(pad))
    return tuple(np.asarray(x[: theta.size, 0]) for x in out)


def _e(shape, theta, sphere_radius=R):
    return _eval(shape, theta, sphere_radius)[0]


# ------------------------------------------------------------------------------------------
# Brute force: the support max over sampled roller surfaces (NumPy), refined by zooming.


def _support(x, b, sphere_radius=R):
    """λ(X) = X·b + √(R² − |X|² + (X·b)²): where a sphere moving in along b first touches X."""
    xb = x @ b
    return xb + np.sqrt(np.maximum(sphere_radius**2 - np.sum(x * x, -1) + xb * xb, 0.0))


def _max_2d(f, lo, hi, n=24, levels=12):
    """max of f over the box [lo, hi]: a 96² grid, then zooming on the best point (the window
    shrinks 5× a level, clipped to the box, so a maximum on the boundary is found too)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    p, g = np.meshgrid(np.linspace(lo[0], hi[0], 96), np.linspace(lo[1], hi[1], 96))
    v = f(p, g)
    k = np.argmax(v)
    c = np.array([p.ravel()[k], g.ravel()[k]])
    w = 2.0 * (hi - lo) / 95
    best = float(v.ravel()[k])
    for _ in range(levels):
        a, b = np.maximum(c - w, lo), np.minimum(c + w, hi)
        pp, gg = np.meshgrid(np.linspace(a[0], b[0], n), np.linspace(a[1], b[1], n))
        vv = f(pp, gg)
        k = np.argmax(vv)
        c = np.array([pp.ravel()[k], gg.ravel()[k]])
        best = max(best, float(vv.ravel()[k]))
        w = w / 5
    return best


def _race_brute(theta, n, eta, r_b, r_r, z, first, fillet=0.0, sphere_radius=R):
    """Reach λ(θ) of the sphere centre (in the mid-plane z = 0) on one race of barrel rollers
    in the plane z, roller k's middle at ψ_k = first + k 2π/N: the rim arc of radius r_b about
    the wheel axis in every meridian plane of the roller, sharp ends or fillets of radius ρ
    tangent to the arc and the end face; the nearest three rollers."""
    pitch = 2 * math.pi / n
    half = 0.5 * (1 - eta) * pitch  # θ_b / 2
    a0 = r_b - r_r
    if fillet > 0:
        a = r_b - fillet
        phic = math.asin((r_b * math.sin(half) - fillet) / a)  # the fillet centre's angle
        gmax = math.pi / 2
    else:
        phic = gmax = half

    def profile(g):  # meridian curve (u along the roller axis, h from it), g ∈ [−gmax, gmax]
        ag = np.abs(g)
        u_arc, h_arc = r_b * np.sin(ag), r_b * np.cos(ag) - a0
        if fillet > 0:
            fu, fh = a * math.sin(phic), a * math.cos(phic) - a0
            u_f, h_f = fu + fillet * np.sin(ag), fh + fillet * np.cos(ag)
            u_arc = np.where(ag <= phic, u_arc, u_f)
            h_arc = np.where(ag <= phic, h_arc, h_f)
        return np.sign(g) * u_arc, h_arc

    b = np.array([math.cos(theta), math.sin(theta), 0.0])
    k0 = round((theta - first) / pitch)
    best = -np.inf
    for k in (k0 - 1, k0, k0 + 1):
        psi = first + k * pitch
        e1 = np.array([math.cos(psi), math.sin(psi), 0.0])
        t = np.array([-math.sin(psi), math.cos(psi), 0.0])
        centre = a0 * e1 + np.array([0.0, 0.0, z])

        def f(g, beta):
            u, h = profile(g)
            x = (
                centre
                + u[..., None] * t
                + h[..., None]
                * (np.cos(beta)[..., None] * e1 + np.sin(beta)[..., None] * [0, 0, 1])
            )
            return _support(x, b, sphere_radius)

        best = max(best, _max_2d(f, (-gmax, -0.5 * math.pi), (gmax, 0.5 * math.pi)))
    return best


def _brute(shape_kw, thetas, sphere_radius=R):
    """The races' upper envelope by brute force, e measured from the reference middle."""
    races, eta, d = shape_kw["races"], shape_kw["eta"], shape_kw["d"]
    fillet, r_r, n = shape_kw.get("fillet", 0.0), shape_kw.get("r_r", R_R), N
    z1, z2 = (0.5 * d, 0.5 * d) if races == 2 else (0.0, 0.5 * d)
    m1, m2 = 0.5 * math.pi / n, 1.5 * math.pi / n

    def reach(th, z, first):
        return _race_brute(th, n, eta, R_B, r_r, z, first, fillet, sphere_radius)

    ref = reach(m1, z1, m1)
    lift = 0.0 if races == 2 else reach(0.0, z1, m1) - reach(0.0, z2, m2)
    out = [max(reach(th, z1, m1), reach(th, z2, m2) + lift) - ref for th in thetas]
    return np.array(out)


BRUTE_CASES = {
    "dual_demonstrator": dict(races=2, eta=0.4, d=D),
    "dual_gappy": dict(races=2, eta=0.7, d=D),
    "triple": dict(races=3, eta=0.7, d=D),
    "dual_wide_fillet": dict(races=2, eta=0.7, d=0.1, fillet=1e-3),
}


@pytest.mark.parametrize(
    "case",
    [
        "dual_demonstrator",
        "triple",
        pytest.param("dual_gappy", marks=pytest.mark.slow),
        pytest.param("dual_wide_fillet", marks=pytest.mark.slow),
    ],
)
def test_upper_envelope_matches_brute_force_support(case):
    """The races envelope equals the brute-force support maximum over sampled roller surfaces
    of both races (three nearest rollers each) to 1e-9 m, over one race pitch: the offset
    race's reach is exact, not a small-offset approximation (d = 0.1 m tilts the contact by
    19°)."""
    kw = BRUTE_CASES[case]
    sh = _shape(kw["races"], kw["eta"], kw["d"], kw.get("fillet", 0.0))
    pitch = 2 * math.pi / N
    thetas = np.concatenate([np.linspace(0.0, pitch, 13)[:-1] + 0.011, [1e-7, pitch / 2 - 1e-7]])
    got = _e(sh, thetas)
    want = _brute(kw, thetas)
    err = np.max(np.abs(got - want))
    assert err < 1e-9, (err, got, want)
    assert np.ptp(want) > 1e-7  # a real excitation, not a flat line


def test_envelope_is_the_pointwise_max_of_the_races_and_the_kinematics_race():
    """Sampling each race's own envelope densely (`race_reach` at the angle from that race's
    nearest roller middle): the races form equals their pointwise maximum, and the race that
    reaches farther is the one the kinematics put in contact (`race_indices`,
    `triple_race_phase`, eqs. 2.56-2.58), away from exact ties."""
    theta = np.linspace(-1.0, 2.0, 6001)
    for races in (2, 3):
        for eta in (0.4, 0.7):
            sh = _shape(races, eta)
            c = profile_constants(sh, R)
            c0 = type(c)(*[x[0] for x in c])
            per = []
            for j, z, lift in ((0, c0.axial1, 0.0), (1, c0.axial2, c0.lift2)):
                middle = (j + 0.5) * math.pi / N
                local = np.mod(theta - middle + math.pi / N, 2 * math.pi / N) - math.pi / N
                lam = _races.race_reach(lambda x: _race_plane_reach(c0, x), local, c0.axis, z)
                per.append(np.asarray(lam) - float(c0.inner + c0.outer) + float(lift - c0.ref))
            per = np.stack(per)
            got = _e(sh, theta)
            np.testing.assert_allclose(got, per.max(0), rtol=0, atol=1e-15)
            clear = np.abs(per[0] - per[1]) > 1e-14
            farther = np.argmax(per, 0)
            if races == 2:
                lay = aj.presets.atlas_demonstrator()
                kin = np.asarray(
                    jax.vmap(lambda t: race_indices(lay, t))(theta[:, None] * np.ones(3))
                )
            else:
                lay = aj.presets.collinear(rollers_per_race=N)
                kin = np.asarray(
                    jax.vmap(lambda t: triple_race_phase(lay, t))(theta[:, None] * np.ones(3))
                )
            assert np.all(kin == kin[:, :1])
            assert np.array_equal(farther[clear], kin[clear, 0])
            assert np.array_equal(np.asarray(_races.active_race(theta, N)), kin[:, 0])


def test_kinks_sit_at_the_switching_angles():
    """The slope jumps at θ = kπ/N (where the race changes, `kink_angles`) and nowhere else:
    one-sided slopes at a switch are equal and opposite for a dual race (mirror symmetry),
    and elsewhere the slope is continuous (finite differences of e against de/dθ)."""
    for races, eta in ((2, 0.4), (2, 0.7), (3, 0.4)):
        sh = _shape(races, eta)
        k = kink_angles(sh)
        np.testing.assert_allclose(np.asarray(k.angles[0]), [0.0, math.pi / N], atol=1e-15)
        assert bool(np.all(k.mask))
        eps = 1e-9
        for sw in (math.pi / N, 2 * math.pi / N, 5 * math.pi / N):
            _, (left, right), _ = _eval(sh, [sw - eps, sw + eps])
            # the envelope falls into every switch and rises out (a triple-race wheel's
            # centre race is flat there when its rollers cover the switch, η < 1/2)
            assert left <= 0 <= right and right - left > 1e-8
            if races == 2:
                assert right == pytest.approx(-left, rel=1e-6)
        # smooth elsewhere: central differences match the analytic slope
        th = np.linspace(0.01, 2 * math.pi / N - 0.01, 301)
        th = th[np.abs(th - math.pi / N) > 0.01]
        h = 1e-4  # e carries ~3e-17 m of rounding (a difference of reaches ~0.17 m)
        _, de, _ = _eval(sh, th)
        fd = (_e(sh, th + h) - _e(sh, th - h)) / (2 * h)
        assert np.max(np.abs(fd - de)) < 1e-4 * np.max(np.abs(de))


def test_periodicity_and_symmetry():
    """e(θ + 2π/N) = e(θ); a dual race repeats every half pitch; both are even about each
    roller middle of the race in contact."""
    theta = np.linspace(-0.3, 0.9, 401)
    for races in (2, 3):
        sh = _shape(races, 0.7)
        e = _e(sh, theta)
        np.testing.assert_allclose(_e(sh, theta + 2 * math.pi / N), e, atol=1e-15)
        np.testing.assert_allclose(_e(sh, theta - 6 * math.pi / N), e, atol=1e-15)
        m = 0.5 * math.pi / N
        np.testing.assert_allclose(_e(sh, m - theta / 20), _e(sh, m + theta / 20), atol=1e-15)
        if races == 2:
            np.testing.assert_allclose(_e(sh, theta + math.pi / N), e, atol=1e-15)


def test_dual_to_single_limit():
    """At d = 0 the races lie in one plane: with η ≤ ½ each race's rollers cover the other's
    gaps and the wheel is round (e ≡ 0); with η > ½ it is F19's single-race wheel of 2N
    rollers and roundness 2η − 1, its gap centres at the switches. A small d moves e by
    O(d²) and the set-down (R + r_r)(1 − cos Δθ) tends to 0."""
    theta = np.linspace(0.0, 1.0, 501)
    assert np.max(np.abs(_e(_shape(2, 0.4, d=0.0), theta))) < 1e-15
    eta = 0.7
    single = WheelShape.standard(2 * N, 2 * eta - 1, R_B, num_wheels=1)
    gap = (2 * eta - 1) * math.pi / N
    want = np.asarray(aj.excitation(single, jnp.asarray(theta + 0.5 * gap)[:, None], R))[:, 0]
    np.testing.assert_allclose(_e(_shape(2, eta, d=0.0), theta), want, rtol=0, atol=1e-15)
    small = _e(_shape(2, eta, d=1e-4), theta)
    assert 0 < np.max(np.abs(small - want)) < 1e-11
    assert float(_races.middle_setdown(R, R_R, 0.0)) == 0.0


def test_middle_set_down_is_eq_2_59():
    """On a roller middle the sphere centre lies at a₀ + (R + r_r) cos Δθ from the wheel axis,
    sin Δθ = d/(2(R + r_r)) (eq. 2.59), the hub distance of the MJCF export; e = 0 there."""
    sh = _shape(2, 0.4)
    c = profile_constants(sh, R)
    dth = math.asin(D / (2 * (R + R_R)))
    lam0 = (R_B - R_R) + (R + R_R) * math.cos(dth)
    assert float(c.ref[0]) == pytest.approx(lam0 - (R + R_B), rel=1e-13)
    assert abs(_e(sh, [0.5 * math.pi / N, 1.5 * math.pi / N])).max() < 1e-16


def test_evaluators_agree():
    """The generic, hot-loop, members-last and fast evaluators give the same [e, ė]."""
    sh = WheelShape.multi_race(2, [8.0, 8.0, 10.0], [0.4, 0.7, 0.55], R_B, R_R, [D, 0.05, D])
    c = profile_constants(sh, R)
    th = jnp.asarray(np.random.default_rng(1).uniform(-3.0, 9.0, (7, 3)))
    thd = jnp.asarray(np.random.default_rng(2).uniform(-2.0, 2.0, (7, 3)))
    e, de, _ = _derivs("races", c, th)
    ev = jax.jit(profile_value_rate, static_argnums=0)("races", c, th, thd)
    np.testing.assert_allclose(ev, jnp.concatenate([e, de * thd], -1), rtol=0, atol=1e-15)
    ef, edf = jax.jit(profile_value_rate_fast, static_argnums=0)("races", c, th, thd)
    np.testing.assert_allclose(ef, e, rtol=0, atol=1e-15)
    np.testing.assert_allclose(edf, de * thd, rtol=0, atol=1e-15)
    last = type(c)(*[x[:, None] for x in c])
    evl = jax.jit(profile_value_rate_members_last, static_argnums=0)(
        "races", last, th[..., None], thd[..., None]
    )[..., 0]
    np.testing.assert_allclose(evl, ev, rtol=0, atol=1e-15)
    assert sh.form == "races" and aj.WheelShape.standard(8.0, 0.4, R_B).form == "geometric"


def _rigid_demonstrator():
    lay = aj.presets.atlas_demonstrator()
    p = aj.make_params(lay, WheelShape.from_races(lay, 0.7), rigid_contact=True, rigid_mount=True)
    w = jnp.array([1.1, 2.3, 1.7])
    # from race 1's roller middles: the deepest point (all wheels at a switch) is not t = 0,
    # which the fast path's peak (over t > 0) leaves out
    d = aj.constant_speed_drive(w, wheel_angles0=jnp.full(3, 0.5 * math.pi / N))
    return p, w, d


def test_simulate_sees_the_races():
    """Rigid demonstrator at constant speeds: `simulate`'s peak |ΔR| is the maximum over its
    fine steps of |[R̂]⁻ᵀ(−e(θ))| (F13) with the races envelope."""
    from atlasjax._vibration import build_linear_model

    p, w, d = _rigid_demonstrator()
    t1, dt = 0.3, 2e-4
    fast = aj.simulate(p, d, t1, dt=dt, save_history=False)
    assert int(fast.status) == 0
    m = build_linear_model(p)
    th = d.wheel_angles0 + jnp.arange(1.0, round(t1 / dt) + 1.0)[:, None] * dt * w
    e = jax.vmap(lambda t: aj.excitation(p.shape, t, R))(th)
    want = jnp.max(jnp.linalg.norm(jax.vmap(lambda x: m.H @ (m.P @ x))(e), axis=1))
    assert float(fast.peak_displacement_m) == pytest.approx(float(want), rel=1e-10)


@pytest.mark.slow
def test_batched_and_reference_solvers_see_the_races():
    """A vmapped batch (the members-last kernel) and `simulate_reference` (diffrax) give the
    single run's peak on the same sampling grid, far below the single-contact envelope's."""
    p, w, d = _rigid_demonstrator()
    t1, dt = 0.3, 2e-4
    peak = float(aj.simulate(p, d, t1, dt=dt, save_history=False).peak_displacement_m)

    def run(s):
        drive = aj.constant_speed_drive(s * w, wheel_angles0=d.wheel_angles0)
        return aj.simulate(p, drive, t1, dt=dt, save_history=False).peak_displacement_m

    both = jax.vmap(run)(jnp.array([1.0, 1.0]))
    np.testing.assert_allclose(np.asarray(both), peak, rtol=1e-12)
    ref = aj.simulate_reference(p, d, t1, save_dt=dt)
    assert float(ref.peak_displacement_m) == pytest.approx(peak, rel=1e-9)
    old = aj.make_params(p.layout, rigid_contact=True, rigid_mount=True)
    old_peak = aj.simulate(old, d, t1, dt=dt, save_history=False).peak_displacement_m
    assert peak < 0.8 * float(old_peak)


def test_gradients_match_finite_differences():
    """de/d(η, r_b, r_r, d, R) at fixed θ away from the switches, on a roller and in a
    pivot interval of either race, against central differences."""

    @jax.jit
    def e_of(params):
        eta, r_b, r_r, d, sph = params
        sh = WheelShape.multi_race(2, N, eta, r_b, r_r, d, num_wheels=1)
        c = profile_constants(sh, sph)
        theta = jnp.array([0.05, 0.3, 0.45, 0.62])[:, None]  # race 1: pivot, roller; race 2
        return profile_derivatives("races", c, theta)[0][:, 0]

    x0 = jnp.array([0.7, R_B, R_R, D, R])
    g = np.asarray(jax.jit(jax.jacrev(e_of))(x0))  # (θ, parameter)
    assert np.all(np.isfinite(g))
    for i in range(5):
        # relative step 1e-4: truncation ~5e-6 relative, rounding (3e-17 m / h) below
        h = 1e-4 * float(x0[i])
        fd = (e_of(x0.at[i].add(h)) - e_of(x0.at[i].add(-h))) / (2 * h)
        np.testing.assert_allclose(g[:, i], np.asarray(fd), rtol=1e-4, atol=1e-12)


def test_demonstrator_peaks_old_and_new():
    """The figures docs/model.md F23 quotes: the Atlas demonstrator's dual-race wheel
    (N = 8, r_b = 25 mm, r_r = 4.85 mm, d = 12.5 mm, R = 15 cm; races covering 60 % of their
    pitch, the export's default): 0.3225 µm, against 147.5 µm for `make_params`' default
    single-contact wheel and 358.8 µm for one race of that wheel alone."""
    lay = aj.presets.atlas_demonstrator()
    new = peak_excitation(WheelShape.from_races(lay), R)
    old = peak_excitation(aj.make_params(lay).shape, R)
    one = peak_excitation(WheelShape.standard(N, 0.4, R_B, num_wheels=3), R)
    np.testing.assert_allclose(new.position, 3.2252e-7, rtol=1e-4)
    np.testing.assert_allclose(old.position, 1.4754e-4, rtol=1e-4)
    np.testing.assert_allclose(one.position, 3.5878e-4, rtol=1e-4)
    np.testing.assert_allclose(new.velocity, 3.3472e-6, rtol=1e-4)


def test_bad_inputs_name_the_field():
    with pytest.raises(ValueError, match="races"):
        WheelShape.multi_race(4, N, 0.4, R_B, R_R, D)
    with pytest.raises(ValueError, match="race_offset"):
        WheelShape.multi_race(2, N, 0.4, R_B, R_R, -1e-3)
    with pytest.raises(ValueError, match="roller_radius"):
        WheelShape.multi_race(2, N, 0.1, R_B, 1e-4, D)
    with pytest.raises(ValueError, match="roller_radius"):
        WheelShape.multi_race(2, N, 0.4, R_B, R_B, D)
    with pytest.raises(ValueError, match="race_offset"):
        WheelShape(
            kind="standard", profile="geometric", num_rollers=[8.0], roundness=[0.4],
            base_radius=[R_B], roller_radius=[R_R], fillet_radius=[0.0], race_offset=[D],
        )  # fmt: skip
    with pytest.raises(ValueError, match="profile"):
        WheelShape(
            kind="standard", profile="thesis", num_rollers=[8.0], roundness=[0.4],
            base_radius=[R_B], roller_radius=[R_R], fillet_radius=[0.0], races=2,
            race_offset=[D],
        )  # fmt: skip
    with pytest.raises(ValueError, match="race_types"):
        WheelShape.from_races(aj.presets.atlas())


def test_exported_dual_race_wheel_settles_on_the_envelope():
    """MuJoCo, the exported dual-race wheel (`to_mjcf`: both races' barrel rollers, planes
    ±d/2, race 1 centred at π/(2N)), a wide wheel (d = 0.1 m on the demonstrator, so the
    excitation is 21 µm, above the mesh and contact resolution; the demonstrator's own
    0.32 µm is not): the sphere settled with all hubs at θ sinks, relative to the same race's
    roller middle, by ΔC solving (R̂ᵢ ∓ tan Δθ Ω̂ᵢ)·ΔC = −eᵢ(θ), the new envelope through the
    active race's tilted contact normal (eq. 2.59), within 2 %. The vibration model's rows
    R̂ᵢ (F13) are 30-70 % off for this wheel: a finding of F23, not modelled."""
    mujoco = pytest.importorskip("mujoco")
    from atlasjax._dual_race import race_offset_angle
    from atlasjax._export.mjcf import to_mjcf_with_info

    lay = aj.presets.atlas(
        math.radians(40.0), sphere_radius=R, wheel_radius=R_B, race_type="dual",
        race_offsets=0.1, roller_radii=R_R, rollers_per_race=N,
    )  # fmt: skip
    sh = WheelShape.from_races(lay, 0.4)  # the export's dual_race_gap
    xml, _ = to_mjcf_with_info(aj.make_params(lay, sh), facet_tolerance=0.001)
    model = mujoco.MjModel.from_xml_string(xml)
    hinge = [model.jnt_qposadr[model.joint(f"wheel{i}_hinge").id] for i in range(3)]
    Rh, Om = np.asarray(lay.contact_dirs), np.asarray(lay.induced_dirs)
    tilt = np.tan(np.asarray(race_offset_angle(lay)))[:, None]

    def settle(theta):
        data = mujoco.MjData(model)
        data.qpos[hinge] = theta
        for _ in range(1500):
            mujoco.mj_step(model, data)
        th = data.qpos[hinge].copy()  # the hubs' servos hold them to ~1e-6 rad
        e = _e(sh, th)  # one wheel's shape serves all three (identical wheels)
        race = np.asarray(race_indices(lay, jnp.asarray(th)))
        rows = Rh + np.where(race[:, None] == 0, -tilt, tilt) * Om
        return data.qpos[:3].copy(), np.linalg.solve(rows, -e), np.linalg.solve(Rh, -e)

    q = math.pi / N
    for middle, points in (
        (0.5 * q, (0.25 * q, 0.75 * q, 0.95 * q)),
        (1.5 * q, (1.25 * q, 1.75 * q)),
    ):
        x0, _, _ = settle(middle)  # the race's own contact penetration, subtracted
        for theta in points:
            x, tilted, plain = settle(theta)
            got = x - x0
            assert np.linalg.norm(tilted) > 5e-6
            assert np.linalg.norm(got - tilted) < 0.02 * np.linalg.norm(tilted), (
                theta,
                got,
                tilted,
            )
            assert np.linalg.norm(got - plain) > 0.25 * np.linalg.norm(plain)


def test_config_profile_races_builds_the_upper_envelope(tmp_path):
    """`[wheel_shape] profile = "races"` on a dual-race layout: the races' count, rollers,
    roller radius and offset come from the layout, and a written-out config keeps it."""
    f = tmp_path / "dual.toml"
    f.write_text('[layout]\npreset = "atlas_demonstrator"\n\n[wheel_shape]\nprofile = "races"\n')
    cfg = aj.config.load_config(f)
    shape, lay = cfg.params.shape, cfg.params.layout
    assert shape.form == "races" and shape.races == 2
    np.testing.assert_allclose(shape.race_offset, lay.race_offsets, rtol=0, atol=0)
    # a written-out config (design.toml, config_used.toml) names the races profile again
    from atlasjax._config.platform import params_to_dict

    assert params_to_dict(cfg.params)["wheel_shape"]["profile"] == "races"
