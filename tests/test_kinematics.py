"""Kinematics core (thesis chapter 2): closed forms, invariants, gradients, bad input."""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from atlasjax import _kinematics as K
from atlasjax._dual_race import (
    dual_race_inverse_jacobian,
    dual_race_inverse_jacobian_closed_form,
    race_contact_dirs,
    race_tracking,
)
from atlasjax._layout import Layout, contact_frame, layout_angles, rotate_layout
from atlasjax._metrics import transfer_ratio, transmission_effectiveness
from atlasjax._presets import atlas, atlas_demonstrator, collinear, orthogonal, orthogonal6
from atlasjax._triple_race import all_phase_motions, triple_race_condition

DEG = math.pi / 180


def test_orthogonal_closed_form_eq_2_43():
    lay = orthogonal(sphere_radius=1.22, wheel_radius=0.0758)
    J = K.jacobian(lay)
    expected = 0.0758 / 1.22 * np.array([[0, 0, -1], [-1, 0, 0], [0, -1, 0]])
    np.testing.assert_allclose(J, expected, atol=1e-14)
    Om = K.constraint_rows(lay)
    np.testing.assert_allclose(Om, [[0, -1, 0], [0, 0, -1], [-1, 0, 0]], atol=1e-15)  # eq. 2.41


@pytest.mark.parametrize("theta_deg", [10.0, 25.0, 40.0, 63.0, 85.0])
def test_atlas_closed_forms_eq_2_49_and_2_98(theta_deg):
    th = theta_deg * DEG
    r, R = 0.025, 0.15
    s, c = math.sin(th), math.cos(th)
    # Convention 2.44-2.47.
    lay = atlas(th, sphere_radius=R, wheel_radius=r)
    M247 = np.array(
        [[s, 0, c], [-s / 2, math.sqrt(3) / 2 * s, c], [-s / 2, -math.sqrt(3) / 2 * s, c]]
    )
    np.testing.assert_allclose(K.constraint_rows(lay), M247, atol=1e-14)
    np.testing.assert_allclose(K.jacobian(lay), r / R * np.linalg.inv(M247), rtol=1e-12, atol=1e-14)
    # Convention 2.94-2.98, closed-form inverse (eq. 2.98).
    lay2 = atlas(th, convention="2.94", sphere_radius=R, wheel_radius=r)
    cs, sc = 1 / s, 1 / c
    J298 = (
        r
        / (3 * R)
        * np.array([[-2 * cs, cs, cs], [0, math.sqrt(3) * cs, -math.sqrt(3) * cs], [-sc, -sc, -sc]])
    )
    np.testing.assert_allclose(K.jacobian(lay2), J298, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("alpha_deg", [30.0, 60.0, 75.0, 120.0])
def test_orthogonal_mecanum_eq_2_128(alpha_deg):
    a = alpha_deg * DEG
    t = math.tan(a)
    lay = orthogonal(roller_angle=a, sphere_radius=1.0, wheel_radius=0.1)
    expected = 0.1 / (1 - t**3) * np.array([[t**2, t, t**3], [t**3, t**2, t], [t, t**3, t**2]])
    np.testing.assert_allclose(K.jacobian(lay), expected, rtol=1e-10, atol=1e-13)


def test_determinant_closed_forms_on_grid():
    thetas = np.linspace(5, 85, 9) * DEG
    alphas = np.array([20, 35, 45, 60, 75, 90, 110]) * DEG
    for th in thetas:
        lay = atlas(th)
        det = float(K.no_slip_condition(lay).determinant)
        assert det == pytest.approx(
            3 * math.sqrt(3) / 2 * math.sin(th) ** 2 * math.cos(th), rel=1e-12
        )  # 2.48
        for al in alphas:
            lay = atlas(th, roller_angle=al)
            det = float(K.no_slip_condition(lay).determinant)
            expect = (
                3 * math.sqrt(3) / 2 * math.cos(th) * (math.sin(th) ** 2 + 1 / math.tan(al) ** 2)
            )
            assert det == pytest.approx(expect, rel=1e-10, abs=1e-14)  # eq. 2.132
    for al in alphas:
        det = float(K.no_slip_condition(orthogonal(roller_angle=al)).determinant)
        assert det == pytest.approx(1 / math.tan(al) ** 3 - 1, rel=1e-10, abs=1e-13)  # eq. 2.127


def test_mecanum_orthogonal_is_singular_without_nan():
    lay = orthogonal(roller_angle=45 * DEG)
    cond = K.no_slip_condition(lay)
    assert not bool(cond.no_slip)
    assert int(cond.status) == K.STATUS_SINGULAR
    assert "singular" in K.status_message(cond.status)
    J = K.jacobian(lay)
    assert np.all(np.isfinite(J))
    Om = K.forward_kinematics(lay, jnp.array([1.0, 2.0, 3.0]))
    assert np.all(np.isfinite(Om))
    g = jax.grad(lambda a: jnp.sum(K.jacobian(eqx.tree_at(lambda l: l.roller_angles, lay, a))))(
        lay.roller_angles
    )
    assert np.all(np.isfinite(g))


def test_six_wheel_slip_eq_2_110_and_master_slave():
    lay = orthogonal6()
    w = jnp.array([1.0, 1, 1, 1.5, 1.5, 1.5])
    J = K.jacobian(lay) * lay.sphere_radius / lay.wheel_radii[0]
    expected = np.array(
        [[0, 0, -0.5, 0, 0, -0.5], [-0.5, 0, 0, -0.5, 0, 0], [0, -0.5, 0, 0, -0.5, 0]]
    )
    np.testing.assert_allclose(J, expected, atol=1e-14)  # eq. 2.107
    S = float(K.slip_indicator(lay, w))
    assert S == pytest.approx(0.52, abs=5e-3)
    assert S == pytest.approx(math.sqrt(3 * 0.25**2 + 3 * (1 / 6) ** 2), rel=1e-12)  # eq. 2.108
    speeds, Om = K.master_slave_speeds(lay, jnp.array([1.0, 2.0, -0.5]))
    assert float(K.slip_indicator(lay, speeds)) < 1e-12
    np.testing.assert_allclose(speeds[3:], speeds[:3], atol=1e-12)  # eq. 2.109


@pytest.mark.parametrize("convention", ["2.44", "2.94"])
def test_dual_race_closed_form_eq_2_78(convention):
    lay = atlas_demonstrator(convention=convention)
    for idx in ([0, 0, 0], [0, 1, 0], [1, 1, 0], [1, 0, 1]):
        idx = jnp.array(idx)
        np.testing.assert_allclose(
            dual_race_inverse_jacobian(lay, idx),
            dual_race_inverse_jacobian_closed_form(lay, idx),
            rtol=1e-12,
            atol=1e-12,
        )
    # Contact points stay on the sphere and perpendicular to v (eq. 2.63).
    d = race_contact_dirs(lay)
    np.testing.assert_allclose(jnp.linalg.norm(d, axis=-1), 1.0, atol=1e-14)
    np.testing.assert_allclose(jnp.einsum("ijk,ik->ij", d, lay.actuation_dirs), 0.0, atol=1e-14)


@pytest.mark.parametrize(
    "interp, mag, ang",
    # docs/model.md F3: steps ≈3.9 % / 3.1°, ramps ≈3.6 % / 3.1°; the thesis states 3.8 % / 3.2°.
    [("step", 3.94, 3.13), ("linear", 3.59, 3.14)],
)
def test_dual_race_table_2_1(interp, mag, ang):
    res = race_tracking(atlas_demonstrator(), interpolation=interp, dt=1e-3)
    pm, pa = float(res.peak_magnitude_error_pct), float(res.peak_direction_error_deg)
    assert pm == pytest.approx(mag, abs=0.05)
    assert pa == pytest.approx(ang, abs=0.05)
    # "agree with the thesis to within a few tenths"
    assert abs(pm - 3.8) < 0.3 and abs(pa - 3.2) < 0.3


def test_race_tracking_jits_with_traced_layout_and_speeds():
    from atlasjax._dual_race import TABLE_2_1

    times, speeds = TABLE_2_1[:, 0], jnp.asarray(TABLE_2_1[:, 1:])
    lay = atlas_demonstrator()
    eager = race_tracking(lay, times, speeds, dt=2e-3)
    fn = jax.jit(lambda la, sp: race_tracking(la, times, sp, dt=2e-3).peak_magnitude_error_pct)
    assert float(fn(lay, speeds)) == pytest.approx(float(eager.peak_magnitude_error_pct), rel=1e-12)
    # differentiable in the speeds: scaling all speeds leaves the relative error unchanged
    g = jax.grad(lambda c: fn(lay, c * speeds))(1.0)
    assert np.isfinite(float(g)) and abs(float(g)) < 1e-6
    with pytest.raises(ValueError, match="`times`"):
        jax.jit(lambda t: race_tracking(lay, t, speeds).peak_magnitude_error_pct)(
            jnp.asarray(times)
        )
    with pytest.raises(ValueError, match="increasing"):
        race_tracking(lay, times[::-1], speeds)


def test_collinear_triple_race_condition():
    lay = collinear()
    cond = triple_race_condition(lay)
    assert bool(cond.contacts_dependent) and bool(cond.induced_independent) and bool(cond.no_slip)
    assert abs(float(cond.det_contact_dirs)) < 1e-12
    atl = atlas(40 * DEG, race_type="triple", race_offsets=0.02, roller_radii=0.005)
    assert not bool(triple_race_condition(atl).no_slip)
    # Centre races only (3 contacts) -> zero slip; outer pairs -> generally slip on the atlas.
    combos, mot = all_phase_motions(atl, jnp.array([1.0, 2.0, 0.5]))
    assert int(mot.num_contacts[0]) == 3 and int(mot.num_contacts[-1]) == 6
    assert float(mot.slip_indicator[0]) < 1e-12
    assert float(mot.slip_indicator[-1]) > 1e-4
    # On the collinear layout a pure rotation about the plane normal is slip-free with all
    # six contacts.
    w = K.inverse_kinematics(lay, jnp.array([0.0, 0.0, 1.0]))
    _, mot = all_phase_motions(lay, w)
    assert float(jnp.max(mot.slip_indicator)) < 1e-10


# ---------------------------------------------------------------- property tests
def random_layout(seed, n=3, mecanum=False):
    rng = np.random.default_rng(seed)
    az = rng.uniform(0, 2 * np.pi, n)
    lat = rng.uniform(-1.3, 1.3, n)
    tilt = rng.uniform(0, 2 * np.pi, n)
    alpha = rng.uniform(30, 150, n) * DEG if mecanum else np.full(n, np.pi / 2)
    return Layout.from_angles(
        az,
        lat,
        tilt,
        sphere_radius=rng.uniform(0.1, 2.0),
        wheel_radii=rng.uniform(0.01, 0.1, n),
        roller_angles=alpha,
    )


def _ok(lay):
    return float(K.no_slip_condition(lay).measure) > 1e-3


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000), st.booleans())
def test_property_J_Jinv_identity(seed, mecanum):
    lay = random_layout(seed, mecanum=mecanum)
    assume(_ok(lay))  # a singular draw is discarded, not counted as a pass
    np.testing.assert_allclose(K.jacobian(lay) @ K.inverse_jacobian(lay), np.eye(3), atol=1e-8)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.integers(4, 7))
def test_property_ls_equals_exact_for_n3_and_left_inverse(seed, n):
    lay, lay_n = random_layout(seed), random_layout(seed, n=n)
    assume(_ok(lay) and _ok(lay_n))
    A = K.constraint_rows(lay)
    J_exact = np.linalg.inv(np.asarray(A)) @ np.diag(lay.wheel_radii) / float(lay.sphere_radius)
    np.testing.assert_allclose(K.jacobian(lay), J_exact, rtol=1e-8, atol=1e-12)
    # J_ls is a left inverse of J^-1 for any n >= 3 (eq. 2.31).
    np.testing.assert_allclose(K.jacobian(lay_n) @ K.inverse_jacobian(lay_n), np.eye(3), atol=1e-8)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000))
def test_property_rotation_equivariance(seed):
    lay = random_layout(seed, mecanum=True)
    assume(_ok(lay))
    rng = np.random.default_rng(seed + 1)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q * np.sign(np.linalg.det(Q))
    w = jnp.asarray(rng.normal(size=3))
    Om = K.forward_kinematics(lay, w)
    Om_rot = K.forward_kinematics(rotate_layout(lay, jnp.asarray(Q)), w)
    np.testing.assert_allclose(Om_rot, Q @ np.asarray(Om), rtol=1e-8, atol=1e-10)


def test_angles_roundtrip():
    lay = random_layout(3)
    az, lat, tilt = layout_angles(lay)
    Rh, vh = contact_frame(az, lat, tilt)
    np.testing.assert_allclose(Rh, lay.contact_dirs, atol=1e-12)
    np.testing.assert_allclose(vh, lay.actuation_dirs, atol=1e-12)


def test_gradients_match_finite_differences():
    w = jnp.array([0.3, -1.1, 0.7])

    def objective(params):
        az, lat, tilt, alpha, r = params
        lay = Layout.from_angles(
            az, lat, tilt, sphere_radius=0.3, wheel_radii=r, roller_angles=alpha
        )
        Om = K.forward_kinematics(lay, w)
        cond = K.no_slip_condition(lay)
        return (
            jnp.sum(Om**2)
            + transmission_effectiveness(lay, w)
            + cond.isotropy
            + cond.sigma_min_lower
        )

    p0 = (
        jnp.array([0.1, 2.2, 4.1]),
        jnp.array([-0.6, -0.7, -0.5]),
        jnp.array([0.1, -0.2, 0.3]),
        jnp.array([1.4, 1.2, 1.5]),
        jnp.array([0.03, 0.025, 0.035]),
    )
    g = jax.grad(objective)(p0)
    leaves, tree = jax.tree_util.tree_flatten(p0)
    gl = jax.tree_util.tree_leaves(g)
    h = 1e-6
    for li, (x, gx) in enumerate(zip(leaves, gl)):
        for j in range(x.shape[0]):
            e = jnp.zeros_like(x).at[j].set(h)
            lp = list(leaves)
            lm = list(leaves)
            lp[li] = x + e
            lm[li] = x - e
            fd = (
                objective(jax.tree_util.tree_unflatten(tree, lp))
                - objective(jax.tree_util.tree_unflatten(tree, lm))
            ) / (2 * h)
            assert float(gx[j]) == pytest.approx(float(fd), rel=1e-5, abs=1e-7)


def test_gradients_finite_at_zero_speed_and_orthogonal_layout():
    lay = orthogonal()

    def f(w, R):
        l2 = eqx.tree_at(lambda l: l.sphere_radius, lay, R)
        return (
            K.slip_indicator(l2, w)
            + transfer_ratio(l2, w)
            + transmission_effectiveness(l2, w)
            + K.no_slip_condition(l2).isotropy
        )

    g = jax.grad(f, argnums=(0, 1))(jnp.zeros(3), jnp.asarray(1.22))
    assert all(np.all(np.isfinite(x)) for x in g)
    g6 = jax.grad(lambda w: K.slip_indicator(orthogonal6(), w))(jnp.ones(6))  # S = 0 exactly
    assert np.all(np.isfinite(g6))


def test_vmap_over_layouts_and_speeds():
    lays = [random_layout(s) for s in range(5)]
    stacked = jax.tree_util.tree_map(lambda *x: jnp.stack(x), *lays)
    w = jnp.array([0.5, -0.2, 1.0])
    batch = jax.vmap(lambda l: K.forward_kinematics(l, w))(stacked)
    for i, l in enumerate(lays):
        np.testing.assert_allclose(batch[i], K.forward_kinematics(l, w), rtol=1e-12)
    ws = jnp.asarray(np.random.default_rng(0).normal(size=(7, 3)))
    bw = jax.vmap(lambda wi: K.forward_kinematics(lays[0], wi))(ws)
    np.testing.assert_allclose(bw, ws @ K.jacobian(lays[0]).T, rtol=1e-10)
    status = jax.vmap(lambda l: K.no_slip_condition(l).status)(stacked)
    assert status.shape == (5,)


def test_no_retrace_on_new_values():
    @jax.jit
    @eqx.debug.assert_max_traces(max_traces=1)
    def f(lay, w):
        return K.forward_kinematics(lay, w), K.no_slip_condition(lay).status

    f(random_layout(1), jnp.ones(3))
    f(random_layout(2), jnp.array([0.1, 0.2, 0.3]))
    f(atlas(0.5), jnp.ones(3))


# ---------------------------------------------------------------- bad input
def test_bad_input_errors_name_the_field():
    I = jnp.eye(3)
    v = jnp.array([[0.0, 0, 1], [1, 0, 0], [0, 1, 0]])
    with pytest.raises(ValueError, match=r"contact_dirs\[0\].*unit"):
        Layout.from_vectors(I.at[0, 0].set(2.0), v)
    with pytest.raises(ValueError, match=r"contact_dirs\[1\].*zero"):
        Layout.from_vectors(I.at[1].set(0.0), v)
    with pytest.raises(ValueError, match=r"actuation_dirs\[0\].*perpendicular"):
        Layout.from_vectors(I, v.at[0].set(jnp.array([1.0, 0, 0])))
    with pytest.raises(ValueError, match="NaN"):
        Layout.from_vectors(I.at[2, 2].set(jnp.nan), v)
    with pytest.raises(ValueError, match="contact_dirs.*shape"):
        Layout.from_vectors(jnp.ones((3, 2)), v)
    with pytest.raises(ValueError, match="wheel_radii"):
        Layout.from_vectors(I, v, wheel_radii=-1.0)
    with pytest.raises(ValueError, match="race_types"):
        Layout.from_vectors(I, v, race_types="quadruple")
    with pytest.raises(ValueError, match="roller_angles"):
        Layout.from_vectors(I, v, roller_angles=0.0)
    from atlasjax._presets import preset

    with pytest.raises(ValueError, match="unknown preset"):
        preset("hexapod")


def test_closed_form_gram_solve_is_as_accurate_as_lu():
    """The least-squares solve uses a closed-form LDLᵀ of the 3×3 Gram matrix (elementwise
    under vmap): its error against the exact solution is that of LAPACK's LU, from
    condition 1 to 1e12 (beyond, the singularity test regularises)."""
    from atlasjax._kinematics import _solve_sym3

    rng = np.random.default_rng(0)
    for cond in (1.0, 1e3, 1e6, 1e9, 1e12):
        worst, worst_lu = 0.0, 0.0
        for _ in range(30):
            Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
            G = Q @ np.diag([1.0, cond**-0.5, 1.0 / cond]) @ Q.T * 1e-3
            x = rng.normal(size=(3, 4))
            b = G @ x
            got = np.asarray(_solve_sym3(jnp.asarray(G), jnp.asarray(b)))
            lu = np.linalg.solve(G, b)
            worst = max(worst, np.max(np.abs(got - x)) / np.max(np.abs(x)))
            worst_lu = max(worst_lu, np.max(np.abs(lu - x)) / np.max(np.abs(x)))
        # within a small factor of LU's own error (plus rounding at cond 1)
        assert worst <= 3.0 * worst_lu + 1e-15, (cond, worst, worst_lu)
    # vector and matrix right-hand sides
    G = jnp.asarray([[2.0, 0.5, 0.1], [0.5, 1.0, 0.2], [0.1, 0.2, 3.0]])
    b = jnp.asarray([1.0, -2.0, 0.5])
    np.testing.assert_allclose(_solve_sym3(G, b), np.linalg.solve(G, b), rtol=1e-14)
