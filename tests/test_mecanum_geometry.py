"""Mecanum rollers from geometry (`atlasjax._mecanum`): the ideal roller profile and the
sphere's 3-D contact envelope, against brute-force contact computations in NumPy."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

import atlasjax as aj
from atlasjax import _mecanum as mec
from atlasjax._export.mjcf import to_mjcf_with_info

R = 1.22  # the thesis sphere (§3.2.1, chapter 4)
R_B = 0.0758
RHO = 9e-3

_excite = jax.jit(mec.envelope_excitation)


# ------------------------------------------------------------------------------------------
# Brute force: the support max over densely sampled roller surfaces, refined near the optimum.


def _support(x, b):
    """λ(X) = X·b + √(R² − |X|² + (X·b)²): the sphere-centre offset along b at which a sphere
    of radius R, moving in along b, first touches the point X."""
    xb = x @ b
    return xb + np.sqrt(np.maximum(R * R - np.sum(x * x, -1) + xb * xb, 0.0))


def _max_2d(f, lo, hi, n=32, levels=10, starts=3):
    """max of f(p, γ) over the box [lo, hi] (2-vectors): a 128² grid, then the best `starts`
    points refined by zooming (n² points over a window shrinking 6× per level, clipped to
    the box; the grid step 2w/(n − 1) stays below the next half-width w/6, so the optimum
    stays inside). After 10 levels the step is ~1e-9 of the box: the value is then exact to
    ~step² × curvature, far below 1e-9 m."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    p, g = np.meshgrid(np.linspace(lo[0], hi[0], 128), np.linspace(lo[1], hi[1], 128))
    v = f(p, g)
    order = np.argsort(v.ravel())[::-1][:starts]
    best = -np.inf
    for idx in order:
        c = np.array([p.ravel()[idx], g.ravel()[idx]])
        w = 2.0 * (hi - lo) / 127
        for _ in range(levels):
            a, b_ = np.maximum(c - w, lo), np.minimum(c + w, hi)
            pp, gg = np.meshgrid(np.linspace(a[0], b_[0], n), np.linspace(a[1], b_[1], n))
            vv = f(pp, gg)
            k = np.argmax(vv)
            c = np.array([pp.ravel()[k], gg.ravel()[k]])
            w = w / 6
        best = max(best, float(np.max(vv)))
    return best


def _surface(centre, axis, curve):
    """X(p, γ) on the surface of revolution about `axis` through `centre` whose meridian is
    `curve(p) -> (s, ρ)`."""
    e1 = np.cross(axis, [0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.cross(axis, [1.0, 0, 0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)

    def x(p, g):
        s, rho = curve(p)
        return (
            centre
            + s[..., None] * axis
            + rho[..., None] * (np.cos(g)[..., None] * e1 + np.sin(g)[..., None] * e2)
        )

    return x


def _roller_pieces(s_fn, u_end, rho_f):
    """Meridian pieces of one roller [(curve, p_lo, p_hi)]: the lateral profile (s_fn(u) ->
    (s, ρ)) up to the fillet's tangent point, the two fillet arcs, the two end faces. The
    fillet is found here independently of the library: centred at s_e − ρ_f and at the height
    where its circle is tangent to the profile (bisection on the minimum distance)."""
    s_e, rho_e = (float(v) for v in s_fn(np.array(u_end)))

    def lateral(p):
        return s_fn(p)

    if rho_f == 0.0:
        u_t, edge, arcs = u_end, rho_e, []
    else:
        s_c = s_e - rho_f

        def gap(r_c):
            d = minimize_scalar(
                lambda u: np.hypot(*(np.array(s_fn(np.array(u))) - [s_c, r_c])),
                bounds=(0.0, u_end),
                method="bounded",
                options={"xatol": 1e-14},
            )
            return d.fun - rho_f, d.x

        r_c = brentq(lambda r: gap(r)[0], 0.0, rho_e, xtol=1e-15)
        u_t = gap(r_c)[1]
        st, rt = (float(v) for v in s_fn(np.array(u_t)))
        w_t = math.atan2(st - s_c, rt - r_c)
        edge = r_c

        def arc(sign):
            def curve(w):
                return sign * (s_c + rho_f * np.sin(w)), r_c + rho_f * np.cos(w)

            return curve, w_t, 0.5 * math.pi

        arcs = [arc(1.0), arc(-1.0)]
    faces = [((lambda r, sg=sg: (sg * s_e + 0.0 * r, r)), 0.0, edge) for sg in (1.0, -1.0)]
    return [(lateral, -u_t, u_t)] + arcs + faces


def _brute_excitation(rollers, theta, s_fn, u_end, rho_f):
    """r_w − r_b from the support max over the surfaces of the three rollers nearest θ, in
    the wheel frame of `atlasjax._mecanum` (roller k's middle at 3π/(2N) + k 2π/N, axis
    cos α h + sin α t)."""
    n = int(round(float(rollers.num_rollers)))
    alpha = float(rollers.roller_angle)
    d = float(rollers.axis_distance)
    pitch = 2 * math.pi / n
    b = np.array([math.cos(theta), math.sin(theta), 0.0])
    k0 = round((theta - 1.5 * math.pi / n) / pitch)
    best = -np.inf
    pieces = _roller_pieces(s_fn, u_end, rho_f)
    for k in (k0 - 1, k0, k0 + 1):
        psi = 1.5 * math.pi / n + k * pitch
        er = np.array([math.cos(psi), math.sin(psi), 0.0])
        et = np.array([-math.sin(psi), math.cos(psi), 0.0])
        axis = math.cos(alpha) * np.array([0.0, 0.0, 1.0]) + math.sin(alpha) * et
        for curve, lo, hi in pieces:
            x = _surface(d * er, axis, curve)
            best = max(best, _max_2d(lambda p, g: _support(x(p, g), b), [lo, -np.pi], [hi, np.pi]))
    return best - R - float(rollers.base_radius)


def _profile_fn(rollers):
    # jitted: the brute force evaluates the meridian on thousands of grids, and an eager
    # call dispatches its operations one by one (the same arithmetic, compiled once per
    # grid shape)
    prof = jax.jit(lambda u: mec.roller_profile(rollers, u))

    def s_fn(u):
        s, rho = prof(jnp.asarray(u, dtype=float))
        return np.asarray(s), np.asarray(rho)

    return s_fn


CASES = {
    "alpha30_N16_seamless": dict(n=16, alpha=30.0, coverage=1.0, fillet=0.0, kappa=0.0),
    "alpha45_N12_gaps_fillet": dict(n=12, alpha=45.0, coverage=0.8, fillet=1.5e-3, kappa=0.0),
    "alpha60_N20_gaps_sharp": dict(n=20, alpha=60.0, coverage=0.85, fillet=0.0, kappa=0.0),
    "alpha45_N16_conforming_fillet": dict(
        n=16, alpha=45.0, coverage=0.9, fillet=1e-3, kappa=1.0 / R
    ),
}


def _ideal(case):
    return mec.MecanumRollers.ideal(
        float(case["n"]),
        R_B,
        RHO,
        math.radians(case["alpha"]),
        coverage=case["coverage"],
        fillet_radius=case["fillet"],
        envelope_curvature=case["kappa"],
    )


# all four cases run by default: with the meridian jitted (`_profile_fn`) the brute force
# of a case takes 1-6 s on one core, where it took 8-22 s evaluated eagerly
@pytest.mark.parametrize("name", list(CASES))
def test_envelope_matches_brute_force_contact(name):
    case = CASES[name]
    rollers = _ideal(case)
    n = case["n"]
    # local angles from a roller middle to past the hand-over (π/N), through any gap
    frac = np.array([0.0, 0.37, 0.88, 0.97, 1.0, 1.13])
    theta = 1.5 * math.pi / n + frac * math.pi / n + 3 * 2 * math.pi / n
    got = np.asarray(_excite(rollers, jnp.asarray(theta), R))
    s_fn = _profile_fn(rollers)
    want = [
        _brute_excitation(rollers, t, s_fn, float(rollers.end_parameter), case["fillet"])
        for t in theta
    ]
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
    assert np.all(got <= 1e-15)  # ideal rollers lie inside their envelope
    assert got[-2] < got[1] < 0.0 or case["kappa"] > 0.0  # the hand-over is the deepest


def test_cylinder_rollers_match_the_mjcf_export():
    """The exported MuJoCo Mecanum wheel (cylinders, half-length r_r tan α, axes at
    r_b + Δr − r_r, eq. 4.4) in world coordinates against `MecanumRollers.cylinder`."""
    params = aj.thesis_atlas_params(wheel="mecanum")
    _, info = to_mjcf_with_info(params)
    lay = params.layout
    i = 0
    Rh, vh = np.asarray(lay.contact_dirs)[i], np.asarray(lay.actuation_dirs)[i]
    hub = info.hub_positions[i]
    alpha = float(lay.roller_angles[i])
    rho = float(info.roller_rho[i])
    half = rho * math.tan(alpha)
    centres = info.roller_centres[i] - hub
    d = float(np.linalg.norm(centres[0]))
    rollers = mec.MecanumRollers.cylinder(16.0, R_B, rho, half, alpha, axis_distance=d)
    np.testing.assert_allclose(d, R_B + float(info.depth[i]) - rho, rtol=1e-14)

    def cyl(p):
        return p, rho + 0.0 * p

    faces = [((lambda r, sg=sg: (sg * half + 0.0 * r, r)), 0.0, rho) for sg in (1.0, -1.0)]
    pieces = [(cyl, -half, half)] + faces
    theta = np.array([0.05, 0.2, 0.31, 0.345, 0.39]) + 1.5 * math.pi / 16
    got = np.asarray(_excite(rollers, jnp.asarray(theta), R))
    for th, g in zip(theta, got):
        b = -math.cos(th) * Rh - math.sin(th) * vh  # the material direction at the contact
        best = -np.inf
        for c, a in zip(centres, info.roller_axes[i]):
            for curve, lo, hi in pieces:
                x = _surface(c, a, curve)
                best = max(
                    best, _max_2d(lambda p, gg: _support(x(p, gg), b), [lo, -np.pi], [hi, np.pi])
                )
        assert abs((best - R - R_B) - g) < 1e-9
    # over a roller middle the sphere sits at r_b + Δr (the export's placement)
    mid = float(_excite(rollers, 1.5 * math.pi / 16, R))
    # d + ρ − r_b = Δr: equal up to the rounding of lengths of ~0.08 m (eps · 0.08 ≈ 2e-17)
    np.testing.assert_allclose(mid, float(info.depth[i]), rtol=0, atol=1e-15)


# ------------------------------------------------------------------------------------------
# The profile


@pytest.mark.parametrize("kappa", [0.0, 1.0 / R])
@pytest.mark.parametrize("alpha_deg", [30.0, 45.0, 60.0])
def test_profile_touches_its_envelope_and_stays_inside(alpha_deg, kappa):
    """Each cross-section circle of the roller reaches the envelope exactly once and never
    crosses it: max over the circle of the signed penetration is 0 (the defining property
    of the largest roller of revolution inside the envelope)."""
    alpha = math.radians(alpha_deg)
    rollers = mec.MecanumRollers.ideal(16.0, R_B, RHO, alpha, envelope_curvature=kappa)
    u = np.linspace(-1.0, 1.0, 9) * float(rollers.end_parameter)
    s, rho = (np.asarray(v) for v in mec.roller_profile(rollers, jnp.asarray(u)))
    d = R_B - RHO
    a = np.array([0.0, math.sin(alpha), math.cos(alpha)])
    e1, e2 = np.array([1.0, 0.0, 0.0]), np.array([0.0, math.cos(alpha), -math.sin(alpha)])
    g = np.linspace(-np.pi, np.pi, 200_001)
    worst = []
    for si, ri in zip(s, rho):
        x = d * e1 + si * a + ri * (np.cos(g)[:, None] * e1 + np.sin(g)[:, None] * e2)
        r_h = np.hypot(x[:, 0], x[:, 1])
        if kappa == 0.0:
            pen = r_h - R_B
        else:
            re = 1.0 / kappa
            pen = re - np.hypot(R_B + re - r_h, x[:, 2])
        worst.append(pen.max())
    # the grid step 3e-5 rad leaves at most ρ (3e-5)²/2 ≈ 4e-12 m below the touching point
    np.testing.assert_allclose(worst, 0.0, atol=1e-11)


def test_profile_reduces_to_barrel_and_cylinder():
    """α = π/2: the standard wheel's barrel (the rim arc about the chord axis,
    s = r_b sin φ, ρ = r_b cos φ − d); α → 0: a cylinder of radius ρ₀."""
    d = R_B - RHO
    barrel = mec.MecanumRollers.ideal(14.0, R_B, RHO, 0.5 * math.pi)
    u = jnp.linspace(-0.02, 0.02, 11)
    s, rho = mec.roller_profile(barrel, u)
    phi = np.arctan(np.asarray(u) / d)
    np.testing.assert_allclose(s, R_B * np.sin(phi), atol=1e-16)
    np.testing.assert_allclose(rho, R_B * np.cos(phi) - d, atol=1e-16)
    flat = mec.MecanumRollers.ideal(14.0, R_B, RHO, 1e-9)
    s, rho = mec.roller_profile(flat, u)
    np.testing.assert_allclose(s, u, atol=1e-15)
    np.testing.assert_allclose(rho, RHO, atol=1e-15)


# ------------------------------------------------------------------------------------------
# Properties of the envelope


@pytest.mark.parametrize("alpha_deg", [30.0, 45.0, 60.0, 90.0])
def test_conforming_envelope_with_full_coverage_is_round(alpha_deg):
    rollers = mec.MecanumRollers.ideal(
        16.0, R_B, RHO, math.radians(alpha_deg), envelope_curvature=1.0 / R
    )
    theta = jnp.linspace(0.0, 2 * math.pi, 1001)
    e = np.asarray(_excite(rollers, theta, R))
    assert np.max(np.abs(e)) < 1e-12


@pytest.mark.parametrize("eta,fillet", [(0.4485, 0.0), (0.3, 2e-3)])
def test_standard_wheel_limit_is_the_geometric_profile(eta, fillet):
    """α = π/2 with coverage 1 − η is the standard wheel's barrel-roller envelope
    (`profile="geometric"`, eq. 3.6 at the gap centre), shifted to its phase (roller middle at
    η + (1 − η)/2 of the pitch there, 3/4 of it here)."""
    n = 14.0
    rollers = mec.MecanumRollers.ideal(
        n, R_B, RHO, 0.5 * math.pi, coverage=1.0 - eta, fillet_radius=fillet
    )
    shape = aj.WheelShape.standard(n, eta, R_B, fillet_radius=fillet, num_wheels=1)
    pitch = 2 * math.pi / n
    theta = jnp.linspace(0.0, pitch, 57)
    shift = (eta + 0.5 * (1.0 - eta) - 0.75) * pitch
    want = jax.vmap(lambda t: aj.radius_profile(shape, t[None], R)[0][0])(theta) - R_B
    got = _excite(rollers, theta - shift, R)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-13)


def test_period_and_mirror_symmetry():
    rollers = _ideal(CASES["alpha45_N12_gaps_fillet"])
    n = 12
    pitch = 2 * math.pi / n
    theta = jnp.linspace(0.0, pitch, 23) + 0.01
    e = _excite(rollers, theta, R)
    np.testing.assert_allclose(_excite(rollers, theta + 5 * pitch, R), e, rtol=0, atol=1e-15)
    mid = 1.5 * math.pi / n  # mirror about a roller middle
    np.testing.assert_allclose(_excite(rollers, 2 * mid - theta, R), e, rtol=0, atol=1e-15)
    # the cusps sit at the hand-over angles
    kink = float(mec.handover_angles(rollers))
    np.testing.assert_allclose(kink, 0.5 * math.pi / n)
    slope = jax.jit(jax.vmap(jax.grad(lambda t: mec.envelope_excitation(rollers, t, R))))
    left, right = np.asarray(slope(jnp.array([kink - 1e-7, kink + 1e-7])))
    assert left < 0.0 < right


def test_slope_matches_finite_differences():
    """de/dθ against central differences on the lateral surface, the fillet and the edge
    (the fast check; the parameter derivatives and the curvature are the slow test below)."""
    rollers = _ideal(CASES["alpha45_N12_gaps_fillet"])
    n = 12
    theta = 1.5 * math.pi / n + np.array([0.4, 0.83, 0.93]) * math.pi / n
    slope = jax.jit(jax.vmap(jax.grad(lambda t: mec.envelope_excitation(rollers, t, R))))
    h = 1e-6
    e = np.asarray(_excite(rollers, jnp.asarray(np.concatenate([theta + h, theta - h])), R))
    fd = (e[:3] - e[3:]) / (2 * h)
    # central differences of a function known to ~1e-17 m: |error| ≲ 1e-17/h + h² e‴
    np.testing.assert_array_less(np.abs(np.asarray(slope(jnp.asarray(theta))) - fd), 1e-9)
    assert np.all(np.abs(fd) > 1e-5)  # a real slope, not a flat region


@pytest.mark.slow
def test_gradients_match_finite_differences():
    """de/dθ and the derivatives in ρ₀, α and ρ_f (the design variables) against central
    differences, on the lateral surface, on the fillet and on the edge in a gap (away from
    the cusp), and the second derivative (the hot loop's r̈_w, eq. 3.3) against differences
    of the slope."""
    case = CASES["alpha45_N12_gaps_fillet"]
    n = case["n"]

    def e_of(x):
        r = mec.MecanumRollers.ideal(
            float(n), R_B, x[1], x[2], coverage=case["coverage"], fillet_radius=x[3]
        )
        return mec.envelope_excitation(r, x[0], R)

    f = jax.jit(jax.vmap(e_of))
    e_theta = jnp.array([1.0, 0.0, 0.0, 0.0])
    # the gradient and its derivative along θ (a column of the Hessian) in one program
    grad_curv = jax.jit(jax.vmap(lambda x: jax.jvp(jax.grad(e_of), (x,), (e_theta,))))
    steps = np.array([1e-6, 1e-7, 1e-6, 1e-7])
    theta = 1.5 * math.pi / n + np.array([0.4, 0.83, 0.93]) * math.pi / n
    x0 = np.array([[t, RHO, math.radians(45.0), case["fillet"]] for t in theta])
    g, hess = (np.asarray(v) for v in grad_curv(jnp.asarray(x0)))
    shifts = np.eye(4) * steps
    up = np.asarray(f(jnp.asarray((x0[:, None, :] + shifts).reshape(-1, 4)))).reshape(3, 4)
    dn = np.asarray(f(jnp.asarray((x0[:, None, :] - shifts).reshape(-1, 4)))).reshape(3, 4)
    fd = (up - dn) / (2 * steps)
    # central differences of a function known to ~1e-17 m: |error| ≲ 1e-17/h + h² e‴
    np.testing.assert_array_less(np.abs(g - fd), 1e-7 * np.abs(fd) + 1e-9)
    assert np.all(np.abs(fd[:, 0]) > 1e-5)  # a real slope, not a flat region
    h = 1e-5
    xs = np.concatenate([x0 + [h, 0, 0, 0], x0 - [h, 0, 0, 0]])
    slopes = np.asarray(grad_curv(jnp.asarray(xs))[0])[:, 0]
    fd2 = (slopes[:3] - slopes[3:]) / (2 * h)
    np.testing.assert_array_less(np.abs(hess[:, 0] - fd2), 1e-5 * np.abs(fd2) + 1e-9)


def test_validation_errors_name_the_field():
    with pytest.raises(ValueError, match="coverage"):
        mec.MecanumRollers.ideal(16.0, R_B, RHO, coverage=1.2)
    with pytest.raises(ValueError, match="roller_angle"):
        mec.MecanumRollers.ideal(16.0, R_B, RHO, 2.0)
    with pytest.raises(ValueError, match="fillet_radius"):
        mec.MecanumRollers.ideal(16.0, R_B, RHO, fillet_radius=RHO)
    with pytest.raises(ValueError, match="kind"):
        mec.MecanumRollers("barrel", *(jnp.ones(()),) * 8)


# ------------------------------------------------------------------------------------------
# The thesis' chapter-4 wheel and the registry hook


def test_thesis_wheel_depth_against_eq_4_4():
    """The chapter-4 Mecanum wheel (N = 16, r_b = 7.58 cm, r_r = 9 mm, α = 45°, R = 1.22 m)
    with ideal rollers on a cylindrical envelope: zero depth over each roller middle, the
    deepest point at the hand-over, and that depth bounded by the sphere's sag over the
    contact curve's end, which lies on the envelope at height z_e = d tan(π/N) cot α above
    the wheel plane (the sphere rests at least as high as that point: depth ≤ R − √(R² − z_e²)).
    It is deeper than eq. 4.4's planar Δr: the 3-D contact is not the ellipse chain."""
    rollers = mec.MecanumRollers.ideal(16.0, R_B, RHO)
    n = 16
    theta = 1.5 * math.pi / n + jnp.linspace(0.0, 2.0, 81) * math.pi / n
    depth = -np.asarray(_excite(rollers, theta, R))
    assert abs(depth[0]) < 1e-15 and abs(depth[-1]) < 1e-15
    assert np.argmax(depth) == 40  # the hand-over, π/N from the middle
    z_e = (R_B - RHO) * math.tan(math.pi / n) / math.tan(math.pi / 4)
    assert depth[40] <= z_e**2 / (R + math.sqrt(R * R - z_e**2))
    assert depth[40] > float(aj.mecanum_depth(RHO, R))
    assert np.all(np.diff(depth[:41]) > 0.0)  # monotonic from the middle to the cusp


def test_registry_keeps_eq_4_6_and_selects_the_geometric_envelope():
    from atlasjax._wheel_shape import (
        kink_angles,
        profile_constants,
        profile_value_rate,
        profile_value_rate_members_last,
    )

    thesis = aj.WheelShape.mecanum(16.0, RHO, R_B, num_wheels=3)
    assert thesis.profile == "thesis" and thesis.form == "mecanum"  # the default is eq. 4.6
    shape = aj.WheelShape.mecanum(16.0, RHO, R_B, profile="geometric", num_wheels=3)
    assert shape.form == "mecanum_geometric"
    kinks = kink_angles(shape)
    np.testing.assert_allclose(kinks.angles[:, 0], 0.5 * math.pi / 16)
    assert kinks.mask.tolist() == [[True, False]] * 3

    consts = jax.jit(profile_constants)(shape, R)
    rollers = mec.MecanumRollers.ideal(16.0, R_B, RHO)
    np.testing.assert_allclose(consts.depth, -float(_excite(rollers, 0.5 * math.pi / 16, R)))
    theta = jnp.array([[0.11, 0.52, 1.9], [0.2, 0.3, 0.4]])
    theta_dot = jnp.array([[1.0, -2.0, 0.5], [0.3, 0.2, -1.0]])
    ev = jax.jit(lambda c, t, w: profile_value_rate("mecanum_geometric", c, t, w))(
        consts, theta, theta_dot
    )
    want = _excite(rollers, theta, R)
    slope = jax.jit(jax.vmap(jax.vmap(jax.grad(lambda t: mec.envelope_excitation(rollers, t, R)))))
    # e = λ − R − r_b is computed at the scale of R: 1e-16 is below half an ulp of R
    # (1.1e-16); the suite's fast emitters round the subtraction 1.6e-17 apart (conftest)
    np.testing.assert_allclose(ev[:, :3], want, rtol=0, atol=1e-16)
    np.testing.assert_allclose(ev[:, 3:], slope(theta) * theta_dot, rtol=1e-12, atol=1e-20)
    # members last: constants (wheels, B), angles (…, wheels, B)
    last = jax.jit(lambda c, t, w: profile_value_rate_members_last("mecanum_geometric", c, t, w))
    cl = type(consts)(*[jnp.stack([x, x], -1) for x in consts])
    out = last(cl, jnp.stack([theta, theta], -1), jnp.stack([theta_dot, theta_dot], -1))
    np.testing.assert_allclose(out[..., 0], ev, rtol=0, atol=1e-17)
    with pytest.raises(ValueError, match="profile"):
        aj.WheelShape.mecanum(16.0, RHO, R_B, profile="half_sine")
    with pytest.raises(ValueError, match="fillet_radius"):
        aj.WheelShape.mecanum(16.0, RHO, R_B, fillet_radius=1e-3)
