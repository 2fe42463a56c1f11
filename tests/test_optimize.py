"""Layout optimisation: design space, objective terms, constraints, optimiser loop.

Must-show items covered here: gradients of every objective term w.r.t. every design-variable
kind against central finite differences; a closed-form optimum (isotropic Atlas elevation)
found by the optimiser; improvement of the (reduced) flagship study over the demonstrator;
determinism; resume equals the uninterrupted run; bad input errors. Heavier variants are
marked slow.
"""

import functools
import json
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import atlasjax as aj
from atlasjax._optimize.constraints import (
    Constraints,
    check_feasible,
    min_separation_angle,
    violations,
)
from atlasjax._optimize.design import KINDS, DesignSpace
from atlasjax._optimize.objectives import (
    DutyCycle,
    Objective,
    frobenius_condition,
    isotropy_term,
    xi_term,
)
from atlasjax._optimize.run import (
    NonFiniteObjectiveError,
    OptimizeConfig,
    Problem,
    load_checkpoint,
    optimize,
)

THETA_ISO = math.atan(math.sqrt(2.0))  # isotropic Atlas elevation, standard wheels


def atlas(**kw):
    kw.setdefault("vibration_model", "coupled")
    kw.setdefault("contact_damping", 8500.0)
    kw.setdefault("gravity", (0.0, 0.0, -9.81))
    return aj.thesis_atlas_params(**kw)


def fd_check(problem, x, coeffs, h):
    """Analytic gradient and central finite differences of loss(x, coeffs). The differences
    reuse the batch-1 compilation of the loss (compiling is the expensive part)."""
    (_, _), g = problem.value_and_grad(x[None], coeffs)
    d = x.shape[0]
    E = np.eye(d) * h
    fd = np.zeros(d)
    for j in range(d):
        (fp, _), _ = problem.value_and_grad((x + E[j])[None], coeffs)
        (fm, _), _ = problem.value_and_grad((x - E[j])[None], coeffs)
        fd[j] = (float(fp[0]) - float(fm[0])) / (2 * h)
    return np.asarray(g[0]), fd


def assert_grad_matches(problem, g, fd, term, rtol, kinds=KINDS):
    """Per design-variable kind: |g − fd| ≤ rtol · max|g| over the kind, or both ~0."""
    scale = np.max(np.abs(g))
    assert scale > 0, f"{term}: zero gradient everywhere"
    for kind in kinds:
        idx = [i for i, n in enumerate(problem.space.names) if n.startswith(kind + "[")]
        if not idx:
            continue
        gk, fk = g[idx], fd[idx]
        ref = np.max(np.abs(gk))
        if ref <= 1e-9 * scale:  # the term does not depend on this kind (or by symmetry)
            assert np.max(np.abs(fk)) <= 1e-7 * scale, (term, kind, gk, fk)
            continue
        err = np.max(np.abs(gk - fk)) / ref
        assert err < rtol, f"{term} w.r.t. {kind}: rel. error {err:.2e} (g={gk}, fd={fk})"


# ---------------------------------------------------------------------------- design space
def test_design_roundtrip_and_bounds():
    p = atlas()
    sp = DesignSpace(p, free={k: "all" for k in KINDS})
    q = sp.to_params(sp.initial_vector())
    np.testing.assert_allclose(q.layout.contact_dirs, p.layout.contact_dirs, atol=1e-12)
    np.testing.assert_allclose(q.layout.actuation_dirs, p.layout.actuation_dirs, atol=1e-12)
    for f in ("contact_stiffness", "contact_damping", "mount_stiffness", "mount_damping"):
        np.testing.assert_allclose(getattr(q, f), getattr(p, f), rtol=1e-12)
    np.testing.assert_allclose(q.shape.roundness, p.shape.roundness, rtol=1e-12)
    np.testing.assert_allclose(q.shape.base_radius, p.layout.wheel_radii, rtol=1e-12)
    # extreme design vectors stay strictly inside the bounds (parameterisation)
    v = sp.values(jnp.full(sp.size, 40.0))
    assert np.all(np.asarray(v["elevation"]) <= math.radians(85.0))
    assert np.all(np.asarray(v["roundness"]) <= 0.95)
    v = sp.values(jnp.full(sp.size, -40.0))
    assert np.all(np.asarray(v["elevation"]) >= math.radians(5.0))
    assert np.all(np.asarray(v["contact_stiffness"]) >= 0.1 * 188208.0 * (1 - 1e-12))


def test_design_ties_symmetry():
    p = atlas()
    sp = DesignSpace(p, free={"elevation": "tied", "azimuth": "tied", "tilt": "all"})
    assert sp.names == ("azimuth[0,1,2]", "elevation[0,1,2]", "tilt[0]", "tilt[1]", "tilt[2]")
    x = sp.initial_vector() + jnp.array([0.3, 0.2, 0.0, 0.1, -0.1])
    v = sp.values(x)
    az = np.asarray(v["azimuth"])
    # tied azimuths rotate rigidly: spacing stays 120 degrees
    np.testing.assert_allclose(np.mod(np.diff(az), 2 * np.pi), 2 * np.pi / 3, atol=1e-12)
    np.testing.assert_allclose(az[0], 0.3, atol=1e-12)
    el = np.asarray(v["elevation"])
    assert np.ptp(el) == 0.0 and el[0] != math.radians(40)
    # differentiable, vmappable
    X = jnp.stack([x, 2 * x])
    Rh = jax.vmap(lambda y: sp.to_params(y).layout.contact_dirs)(X)
    assert Rh.shape == (2, 3, 3)
    g = jax.grad(lambda y: jnp.sum(sp.to_params(y).layout.contact_dirs[:, 2]))(x)
    assert np.all(np.isfinite(g)) and abs(float(g[1])) > 0


def test_unknown_variable_name():
    with pytest.raises(ValueError, match="unknown design variable 'elevtion'"):
        DesignSpace(atlas(), free={"elevtion": "all"})
    with pytest.raises(ValueError, match="unknown design variable 'stiffness'"):
        DesignSpace(atlas(), free={"elevation": "all"}, bounds={"stiffness": (1, 2)})
    with pytest.raises(ValueError, match="unknown objective term 'vibrations'"):
        Objective({"vibrations": 1.0}, DutyCycle.default(3))


def test_everything_frozen():
    with pytest.raises(ValueError, match="nothing to optimise: every design variable is frozen"):
        DesignSpace(atlas(), free={"elevation": False, "tilt": []})
    with pytest.raises(ValueError, match="nothing to optimise"):
        DesignSpace(atlas(), free={})


def test_design_bad_inputs():
    with pytest.raises(ValueError, match="contradictory bounds for `elevation"):
        DesignSpace(atlas(), free={"elevation": "all"}, bounds={"elevation": (1.0, 0.5)})
    with pytest.raises(ValueError, match="not strictly inside its bounds"):
        DesignSpace(atlas(), free={"elevation": "all"}, bounds={"elevation": (0.1, 0.5)})
    with pytest.raises(ValueError, match="out of range"):
        DesignSpace(atlas(), free={"tilt": [0, 3]})
    with pytest.raises(ValueError, match="Mecanum"):
        DesignSpace(atlas(wheel="mecanum"), free={"roundness": "all"})
    with pytest.raises(ValueError, match="positive start value"):
        DesignSpace(atlas(contact_damping=0.0), free={"contact_damping": "all"})


# ---------------------------------------------------------------------------- constraints
def test_infeasible_constraint_sets():
    # sigma_min above the attainable sqrt(3)/3 for standard wheels
    with pytest.raises(ValueError, match="sigma_min: the bound 0.9 exceeds") as e:
        Problem(
            DesignSpace(atlas(), free={"elevation": "tied"}),
            Objective({"isotropy": 1.0}, DutyCycle.default(3)),
            Constraints(sigma_min=0.9),
        )
    assert "infeasible or contradictory constraint set" in str(e.value)
    # the sphere cannot rest on wheels that are all above the equator
    up = atlas(elevation_deg=-40.0)
    sp = DesignSpace(up, free={"elevation": "tied"}, bounds={"elevation": (-1.4, -0.1)})
    with pytest.raises(ValueError, match="rest: the sphere must rest on its wheels"):
        check_feasible(sp, Constraints())
    # three 0.6 m wheels sharing an elevation in [70, 85] deg cannot be placed apart
    big = aj.make_params(
        aj.presets.atlas(math.radians(75.0), sphere_radius=1.22, wheel_radius=0.6),
        vibration_model="coupled",
    )
    sp = DesignSpace(big, free={"elevation": "tied"}, bounds={"elevation": (1.22, 1.48)})
    with pytest.raises(ValueError, match=r"separation \(ring\)"):
        check_feasible(sp, Constraints(sigma_min=None))
    # violated at the start with none of its variables free; both problems are listed
    steep = atlas(elevation_deg=85.0)
    sp = DesignSpace(steep, free={"contact_stiffness": "all"}, bounds={"elevation": None})
    with pytest.raises(ValueError, match=r"sigma_min \(frozen\)") as e:
        check_feasible(sp, Constraints(sigma_min=0.2, min_normal_fraction=2.0))
    assert "rest (frozen)" in str(e.value)
    with pytest.raises(ValueError, match="must be a finite number >= 0"):
        Constraints(sigma_min=-1.0)


def test_separation_angle_closed_form():
    R, r = 1.22, 0.0758
    g = min_separation_angle(R, r)
    assert g == pytest.approx(2 * math.asin(r / (R + r)), rel=1e-14)
    # two wheels at the closed-form angle touch: the violation changes sign there
    for factor, sign in ((0.99, 1), (1.01, -1)):
        lay = aj.Layout.from_angles(
            jnp.array([0.0, factor * g, math.pi]),
            jnp.zeros(3),
            jnp.zeros(3),
            sphere_radius=R,
            wheel_radii=r,
        )
        p = aj.make_params(lay)
        v = violations(p, Constraints(min_normal_fraction=None, sigma_min=None))
        assert np.sign(float(v["separation"][0])) == sign


def test_rest_constraint_matches_static_normal_forces():
    p = atlas(elevation_deg=30.0, preload=(1.0, -2.0, -30.0))
    N = np.asarray(aj.static_normal_forces(p))
    W = np.linalg.norm(np.asarray(p.preload) + 5.0 * np.asarray(p.gravity))
    v = violations(p, Constraints(min_normal_fraction=0.1, sigma_min=None, separation=False))
    np.testing.assert_allclose(np.asarray(v["rest"]), 0.1 - N / (W / 3), rtol=1e-12)
    # Atlas ring: N_i = W / (3 sin θ) without preload
    q = atlas(elevation_deg=30.0)
    np.testing.assert_allclose(aj.static_normal_forces(q), 5 * 9.81 / (3 * 0.5), rtol=1e-12)


# ---------------------------------------------------------------------------- closed forms
def test_isotropic_elevation_closed_form():
    """Atlas, standard wheels: rows (sinθ cosλ, sinθ sinλ, cosθ) give AᵀA = diag(3/2 sin²θ,
    3/2 sin²θ, 3 cos²θ): isotropic iff tanθ = √2. With roller angle α the rows gain cot α v̂
    and AᵀA = diag(3/2 (sin²θ + cot²α), ·, 3 cos²θ): isotropic iff cos θ = 1/(√3 sin α)."""
    duty = DutyCycle.default(3, directions=26)
    kappa = jax.jit(lambda p: isotropy_term(p)[0])
    iso_A = jax.jit(lambda lay: aj.no_slip_condition(lay).isotropy)
    for alpha, theta in ((90.0, THETA_ISO), (60.0, math.acos(2.0 / 3.0))):
        lay = aj.presets.atlas(theta, roller_angle=math.radians(alpha))
        A = np.asarray(aj.constraint_rows(lay))
        G = A.T @ A
        np.testing.assert_allclose(G, G[0, 0] * np.eye(3), atol=1e-12)
        assert float(kappa(aj.make_params(lay))) == pytest.approx(1.0, abs=1e-12)
        assert float(1 / iso_A(lay)) == pytest.approx(1.0, abs=1e-12)
        for dth in (-0.05, 0.05):
            off = aj.make_params(aj.presets.atlas(theta + dth, roller_angle=math.radians(alpha)))
            assert float(kappa(off)) > 1.0 + 1e-4
    # at isotropy (unit rows) every direction has ξ = 1/|AΩ̂| = 1
    d = jax.jit(lambda p: xi_term(p, duty)[1])(aj.make_params(aj.presets.atlas(THETA_ISO)))
    assert float(d["xi_min"]) == pytest.approx(1.0, abs=1e-12)
    assert float(d["xi_mean"]) == pytest.approx(1.0, abs=1e-12)
    # κ_F equals 1/isotropy of [A] for equal wheel radii
    lay = aj.presets.atlas(0.5)
    M = np.asarray(aj.inverse_jacobian(lay))
    assert float(jax.jit(frobenius_condition)(M)) == pytest.approx(1 / float(iso_A(lay)), rel=1e-12)


@pytest.mark.parametrize("alpha_deg", [90.0, 60.0])
def test_optimizer_finds_isotropic_elevation(alpha_deg):
    """The optimiser finds the closed-form isotropic elevation cos θ = 1/(√3 sin α) (the roller
    angle frozen), to 1e-4 rad, from the demonstrator's 40°."""
    p = aj.make_params(
        aj.presets.atlas(math.radians(40.0), roller_angle=math.radians(alpha_deg)),
        vibration_model="coupled",
        gravity=(0.0, 0.0, -9.81),
    )
    theta = math.acos(1 / (math.sqrt(3) * math.sin(math.radians(alpha_deg))))
    if alpha_deg == 90.0:
        assert theta == pytest.approx(THETA_ISO, abs=1e-15)
    prob = Problem(
        DesignSpace(p, free={"elevation": "tied"}),
        Objective({"isotropy": 1.0}, DutyCycle.default(3, directions=6)),
        Constraints(),
    )
    res = optimize(prob, OptimizeConfig(steps=200, learning_rate=0.1))
    el = prob.space.describe(res.x)["elevation[0,1,2]"]
    assert abs(el - theta) < 1e-4
    assert res.terms_after["isotropy"] == pytest.approx(1.0, abs=1e-8)
    assert res.terms_before["isotropy"] > 1.02


@pytest.mark.slow
def test_lbfgs_finds_isotropic_elevation_and_resumes(tmp_path):
    prob = Problem(
        DesignSpace(atlas(), free={"elevation": "tied"}),
        Objective({"isotropy": 1.0}, DutyCycle.default(3, directions=6)),
        Constraints(),
    )
    cfg = OptimizeConfig(method="lbfgs", steps=12, gtol=0.0, checkpoint_every=2)
    full = optimize(prob, cfg)
    el = prob.space.describe(full.x)["elevation[0,1,2]"]
    assert abs(el - THETA_ISO) < 1e-8
    optimize(prob, cfg, out_dir=tmp_path, max_steps=3)
    res = optimize(prob, cfg, out_dir=tmp_path, resume=True)
    np.testing.assert_allclose(res.x, full.x, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(res.history["value"], full.history["value"], rtol=1e-12)


# ---------------------------------------------------------------------------- gradients
def test_gradients_kinematic_and_load_terms():
    """isotropy, ξ, preload, slip margin and the constraint penalty (active constraints) vs
    central differences, every kind free on every wheel, at a generic (perturbed) design."""
    p = atlas(elevation_deg=40.0)
    duty = DutyCycle.default(3, directions=14)
    cons = Constraints(sigma_min=0.55, min_normal_fraction=1.7, clearance_m=2.2)
    terms = ("isotropy", "xi", "preload", "slip_margin")
    prob = Problem(
        DesignSpace(p, free={k: "all" for k in KINDS}),
        Objective({t: 1.0 for t in terms}, duty, options={"xi": {"temperature": 0.05}}),
        cons,
    )
    x = prob.space.initial_vector() + 0.05 * jnp.sin(1.7 * jnp.arange(prob.space.size, dtype=float))
    for t in terms:
        g, fd = fd_check(prob, x, prob.unit_coefficients(t), 1e-5)
        assert_grad_matches(prob, g, fd, t, 1e-6)
    c = np.zeros(len(terms) + 1)
    c[-1] = 1.0
    (_, aux), _ = prob.value_and_grad(x[None], jnp.asarray(c))
    assert {"separation", "rest", "sigma_min"} <= set(aux["violations"])
    assert all(float(v[0]) > 0 for v in aux["violations"].values())  # all three active
    g, fd = fd_check(prob, x, jnp.asarray(c), 1e-6)
    assert_grad_matches(prob, g, fd, "penalty", 1e-5)


def test_gradients_slip_race_and_triple_terms():
    # n = 4 Atlas-like ring: slip under wheel-speed errors
    az = jnp.arange(4, dtype=float) * (jnp.pi / 2)
    lay4 = aj.Layout.from_angles(
        az, jnp.full(4, -0.7), jnp.zeros(4), sphere_radius=1.22, wheel_radii=0.0758
    )
    cases = [
        (aj.make_params(lay4, contact_damping=100.0), "slip", {}, 4),
        (
            aj.make_params(aj.presets.atlas_demonstrator(), contact_damping=100.0),
            "race_error",
            {},
            3,
        ),
        (
            aj.make_params(aj.presets.collinear(), contact_damping=100.0),
            "triple_slip",
            {"elevation": (-0.5, 0.5)},
            3,
        ),
    ]
    for params, term, bounds, n in cases:
        prob = Problem(
            DesignSpace(params, free={k: "all" for k in KINDS}, bounds=bounds),
            Objective({term: 1.0}, DutyCycle.default(n, directions=6, num_speed_errors=3)),
            Constraints(separation=False, min_normal_fraction=None, sigma_min=None),
        )
        x = prob.space.initial_vector() + 0.05 * jnp.cos(
            1.3 * jnp.arange(prob.space.size, dtype=float)
        )
        g, fd = fd_check(prob, x, prob.unit_coefficients(term), 1e-5)
        assert_grad_matches(prob, g, fd, term, 1e-5)
        (f, _), _ = prob.value_and_grad(x[None], prob.unit_coefficients(term))
        assert float(f[0]) > 1e-6  # a non-trivial value


# the flagship's terms on the simulator's own runs (metric "runs", the time-stepped
# recurrence: its gradients are what this file checks; the worst-phase metric the flagship
# uses has its own tests in test_worst_phase_objective.py), one start, Adam
REDUCED_FLAGSHIP = {
    "study": "reduced flagship (test)",
    "duty_cycle": {
        "directions": 6, "num_phases": 2, "t_end_s": 0.05, "trace_t_end_s": 0.05,
        "vibration_omegas_rad_s": [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]], "check_phases": 0,
    },
    "objective": {
        "isotropy": 1.0, "xi": 1.0, "vibration": 1.0, "slip_margin": 0.25, "preload": 0.0,
        "options": {"xi": {"mode": "worst", "temperature": 0.02}},
    },
    "optimizer": {
        "method": "adam", "num_starts": 1, "steps": 40, "learning_rate": 0.1,
        "checkpoint_every": 10,
    },
}
FLAGSHIP_VARIABLES = (
    "elevation[0,1,2]",
    "tilt[0,1,2]",
    "contact_stiffness[0,1,2]",
    "contact_damping[0,1,2]",
)


@functools.cache
def _reduced_flagship_all_kinds():
    """The flagship study reduced (6 directions, 2 phases, 0.05 s runs) with every kind free
    and tied: its one compiled loss serves the gradient checks of the simulator term and,
    masked to the flagship's own variables, the improvement test."""
    from atlasjax._config.optimize import FLAGSHIP
    from atlasjax._optimize_case import build_study

    study = {**REDUCED_FLAGSHIP, "variables": {k: "tied" for k in KINDS}}
    problem, opt, _ = build_study({**FLAGSHIP, "optimize": study})
    return problem, opt


def test_gradient_vibration_and_flagship_terms_every_kind():
    """The simulator's smooth peak (coupled model) and the other flagship terms w.r.t. all
    eleven kinds (each tied across the wheels), short runs. h = 1e-4 balances truncation (∝ h²)
    against the ~1e-11 relative noise of the simulated peak."""
    prob, _ = _reduced_flagship_all_kinds()
    assert len(prob.space.names) == len(KINDS)
    dx = 0.05 * jnp.sin(1.7 * jnp.arange(prob.space.size, dtype=float))
    # the roller count (the last kind) stays at its start value, so the other kinds are
    # checked at the same point as before it became a design variable
    dx = dx.at[prob.space.names.index("num_rollers[0,1,2]")].set(0.0)
    x = prob.space.initial_vector() + dx
    g, fd = fd_check(prob, x, prob.unit_coefficients("vibration"), 1e-4)
    assert np.all(np.abs(g) > 0)  # the peak depends on every kind
    assert_grad_matches(prob, g, fd, "vibration", 1e-4)
    for term in ("xi", "isotropy", "slip_margin", "preload"):
        g, fd = fd_check(prob, x, prob.unit_coefficients(term), 1e-5)
        assert_grad_matches(prob, g, fd, term, 1e-6)


# a reduced flagship study (about 25 s on 2 cores): slow set; the default run keeps the
# optimiser's convergence to a known optimum (tests/test_optimize_convergence.py) and a
# 2-step `atlasjax optimize` of the Atlas example (tests/test_config.py)
@pytest.mark.slow
def test_reduced_flagship_improves_over_the_demonstrator():
    """The flagship study reduced (short runs, fewer motions and steps): optimising the
    flagship's own variables (the others masked, i.e. frozen at the demonstrator's values)
    lowers the objective clearly; every term and the true peak are reported."""
    prob, cfg = _reduced_flagship_all_kinds()
    res = optimize(prob, cfg, mask=FLAGSHIP_VARIABLES)
    f0 = float(res.history["value"][0, 0])
    assert res.value < 0.8 * f0
    x0 = np.asarray(prob.space.initial_vector())
    moved = [n for n, a, b in zip(prob.space.names, x0, res.x) if a != b]
    assert set(moved) == set(FLAGSHIP_VARIABLES)
    assert res.terms_after["isotropy"] < res.terms_before["isotropy"]
    assert res.terms_after["xi"] > res.terms_before["xi"]
    assert res.diagnostics_before["vibration_true_peak"] > 0
    assert res.diagnostics_after["vibration_true_peak"] > 0
    assert res.penalty_after == 0.0
    with pytest.raises(ValueError, match="unknown design variables"):
        optimize(prob, cfg, mask=["elevation"])


# ---------------------------------------------------------------------------- optimiser loop
@functools.cache
def _iso_problem(terms=(("isotropy", 1.0), ("xi", 0.5))):
    """A cheap kinematic problem, shared between tests so that its loss compiles once."""
    duty = DutyCycle.default(3, directions=6)
    return Problem(
        DesignSpace(atlas(), free={"elevation": "tied", "tilt": "tied"}),
        Objective(dict(terms), duty),
        Constraints(),
    )


def test_determinism_and_multistart():
    prob = _iso_problem()
    cfg = OptimizeConfig(steps=20, learning_rate=0.05, num_starts=4, seed=3)
    a = optimize(prob, cfg)
    b = optimize(prob, cfg)
    np.testing.assert_array_equal(a.x_starts, b.x_starts)
    np.testing.assert_array_equal(a.history["value"], b.history["value"])
    assert a.history["value"].shape == (20, 4)
    # the starts differ (seeded perturbations), start 0 is the given design
    first = a.history["terms"][0]
    assert len({round(float(v), 12) for v in first[:, 0]}) == 4
    assert first[0, 0] == pytest.approx(a.terms_before["isotropy"], rel=1e-14)
    # another seed gives other starts
    c = optimize(prob, OptimizeConfig(steps=20, learning_rate=0.05, num_starts=4, seed=4))
    assert not np.array_equal(c.history["value"][0, 1:], a.history["value"][0, 1:])
    # start 0 of the vmapped run follows the single-start run
    s = optimize(prob, OptimizeConfig(steps=20, learning_rate=0.05, num_starts=1, seed=3))
    np.testing.assert_allclose(s.history["value"][:, 0], a.history["value"][:, 0], rtol=1e-10)


def test_resume_equals_uninterrupted(tmp_path):
    prob = _iso_problem()
    cfg = OptimizeConfig(steps=30, learning_rate=0.05, num_starts=2, checkpoint_every=5)
    full = optimize(prob, cfg, out_dir=tmp_path / "full")
    part = optimize(prob, cfg, out_dir=tmp_path / "cut", max_steps=12)
    assert part.num_steps == 12 and part.reason == "interrupted"
    assert load_checkpoint(tmp_path / "cut")["meta"]["step"] == 12
    res = optimize(prob, cfg, out_dir=tmp_path / "cut", resume=True)
    assert res.num_steps == 30
    np.testing.assert_allclose(res.x_starts, full.x_starts, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(res.history["value"], full.history["value"], rtol=1e-12)
    assert res.terms_after == pytest.approx(full.terms_after, rel=1e-12)
    # a different configuration refuses the checkpoint
    other = OptimizeConfig(steps=31, learning_rate=0.05, num_starts=2, checkpoint_every=5)
    with pytest.raises(ValueError, match="different problem or configuration"):
        optimize(prob, other, out_dir=tmp_path / "cut", resume=True)
    with pytest.raises(ValueError, match="no checkpoint to resume from"):
        optimize(prob, cfg, out_dir=tmp_path / "none", resume=True)


def test_convergence_criterion_stops_early():
    prob = _iso_problem((("isotropy", 1.0),))
    res = optimize(
        prob, OptimizeConfig(steps=500, learning_rate=0.05, gtol=0.0, ftol=1e-9, window=3)
    )
    assert res.reason == "converged: loss change" and res.num_steps < 500
    assert res.converged.all()


def test_nonfinite_objective_names_term_and_keeps_checkpoint(tmp_path):
    """A custom term that turns NaN once the elevation passes 0.8 rad (45.8°) while the
    isotropy term pulls the elevation towards 54.7°."""

    def fragile(params):
        el = -jnp.arcsin(params.layout.contact_dirs[0, 2])
        return jnp.sqrt(0.8 - el)

    prob = Problem(
        DesignSpace(atlas(), free={"elevation": "tied"}),
        Objective(
            {"isotropy": 1.0, "fragile": 0.01},
            DutyCycle.default(3, directions=6),
            custom_terms={"fragile": fragile},
        ),
        Constraints(),
    )
    cfg = OptimizeConfig(steps=300, learning_rate=0.05, schedule="constant", checkpoint_every=4)
    with pytest.raises(NonFiniteObjectiveError) as e:
        optimize(prob, cfg, out_dir=tmp_path)
    msg = str(e.value)
    assert "term(s) fragile" in msg and "elevation[0,1,2] =" in msg
    assert "last good checkpoint kept" in msg
    ck = load_checkpoint(tmp_path)
    step = int(ck["meta"]["step"])
    assert step > 0 and step % 4 == 0 and f"(step {step})" in msg
    x = ck["x"]
    assert np.all(np.isfinite(x))
    el = prob.space.describe(x[0])["elevation[0,1,2]"]
    assert 0.6981 < el < 0.8  # moved from 40° but still where the term is finite


def test_term_structural_errors():
    duty = DutyCycle.default(3, directions=6)
    with pytest.raises(ValueError, match="needs more than 3 wheels"):
        Problem(
            DesignSpace(atlas(), free={"elevation": "tied"}), Objective({"slip": 1.0}, duty), None
        )
    with pytest.raises(ValueError, match="at least one dual-race wheel"):
        Problem(
            DesignSpace(atlas(), free={"elevation": "tied"}),
            Objective({"race_error": 1.0}, duty),
            None,
        )
    with pytest.raises(ValueError, match="duty cycle was built for 4 wheels"):
        Problem(
            DesignSpace(atlas(), free={"elevation": "tied"}),
            Objective({"isotropy": 1.0}, DutyCycle.default(4)),
            None,
        )
    with pytest.raises(ValueError, match="no term with a positive weight"):
        Objective({"isotropy": 0.0}, duty)
    with pytest.raises(ValueError, match="unknown option"):
        Objective({"xi": 1.0}, duty, options={"xi": {"tau": 1.0}})


# ---------------------------------------------------------------------------- flagship / CLI
def test_example_config_is_the_flagship():
    from pathlib import Path

    from atlasjax._config.layout import load_toml
    from atlasjax._config.optimize import FLAGSHIP, FLAGSHIP_STUDY, merge_study

    path = Path(__file__).parents[1] / "examples" / "optimize_flagship.toml"
    file = load_toml(path)
    # the example spells out every key of the flagship (defaults included, each with its
    # reason); merged over the flagship it is the flagship, key for key
    assert {k: v for k, v in file.items() if k != "optimize"} == {
        k: v for k, v in FLAGSHIP.items() if k != "optimize"
    }
    full = merge_study(None)
    assert merge_study(file["optimize"]) == full
    assert full["duty_cycle"]["num_phases"] == 8 and full["optimizer"]["steps"] == 300
    for k, v in FLAGSHIP_STUDY.items():  # what the flagship sets beyond the defaults
        assert full[k] == v if not isinstance(v, dict) else {**full[k], **v} == full[k]


def test_cli_bad_config(tmp_path, capsys):
    from atlasjax.cli import main

    bad = tmp_path / "bad.toml"
    bad.write_text('[optimize.variables]\nelevashun = "tied"\n')
    assert main(["optimize", "--config", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "unknown design variable 'elevashun'" in capsys.readouterr().err
    bad.write_text("[optimize.optimizer]\nstepz = 3\n")
    assert main(["optimize", "--config", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "unknown key(s) 'stepz' in [optimize.optimizer]" in capsys.readouterr().err
    bad.write_text('preset = "atlas"\n[optimize.variables]\nelevation = false\n')
    assert main(["optimize", "--config", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "nothing to optimise" in capsys.readouterr().err
    bad.write_text('preset = "atlas"\n[optimize.constraints]\nsigma_min = 0.95\n')
    assert main(["optimize", "--config", str(bad), "--out", str(tmp_path / "o")]) == 2
    assert "infeasible or contradictory constraint set" in capsys.readouterr().err


PLATFORM = """
preset = "atlas"
[platform]
gravity_m_per_s2 = [0.0, 0.0, -9.81]
"""
REDUCED = (
    PLATFORM
    + """
[optimize]
study = "reduced flagship (test)"
[optimize.duty_cycle]
directions = 6
num_phases = 2
t_end_s = 0.05
trace_t_end_s = 0.05
[optimize.optimizer]
steps = 40
learning_rate = 0.1
checkpoint_every = 10
"""
)
CHEAP = (
    PLATFORM
    + """
[optimize]
study = "kinematic study (test)"
[optimize.objective]
isotropy = 1.0
xi = 1.0
[optimize.duty_cycle]
directions = 6
[optimize.optimizer]
method = "adam"
num_starts = 1
steps = 20
checkpoint_every = 10
"""
)


def test_cli_outputs_and_resume(tmp_path, capsys):
    """`atlasjax optimize` end to end on a cheap (kinematic) study: outputs, --json and bad
    resumes (interrupt + resume through the CLI, with the simulator term: the slow test)."""
    from atlasjax.cli import main

    cfg = tmp_path / "cheap.toml"
    cfg.write_text(CHEAP)
    a, b = tmp_path / "a", tmp_path / "b"
    base = ["optimize", "--config", str(cfg), "--json", "--no-plots"]
    assert main(base + ["--out", str(a)]) == 0
    printed = json.loads(capsys.readouterr().out)
    r = json.loads((a / "result.json").read_text())
    assert printed["objective"] == r["objective"]
    files = ("history.csv", "report.md", "checkpoint.npz", "checkpoint.json", "config_used.toml")
    for f in files + ("design.toml",):
        assert (a / f).is_file(), f
    assert r["objective"]["after"] < r["objective"]["before"]
    assert set(r["terms"]) == {"isotropy", "xi"}
    assert r["terms"]["isotropy"]["improved"] and r["terms"]["xi"]["improved"]
    assert r["variables"]["elevation[0,1,2]"]["before"] == pytest.approx(40.0, rel=1e-12)
    assert (
        r["parameters"]["after"]["elevation_deg"][0] == r["variables"]["elevation[0,1,2]"]["after"]
    )
    lines = (a / "history.csv").read_text().splitlines()
    head = "step,start,objective,grad_norm,pg_norm,lr,penalty,isotropy,xi"
    assert len(lines) == 21 and lines[0] == head
    assert "| isotropy [-] |" in (a / "report.md").read_text()
    capsys.readouterr()
    # a resume with another configuration is refused before anything is compiled
    assert main(base + ["--out", str(a), "--resume", "--steps", "25"]) == 2
    assert "different problem or configuration" in capsys.readouterr().err
    assert main(base + ["--out", str(b), "--resume"]) == 2
    assert "no checkpoint to resume from" in capsys.readouterr().err


@pytest.mark.slow
def test_cli_flagship_reduced_with_plots_and_resume(tmp_path):
    """The reduced flagship through the CLI, with plots (the simulator traces), and
    interrupted + resumed: the same design as the uninterrupted run."""
    from atlasjax.cli import main

    cfg = tmp_path / "reduced.toml"
    cfg.write_text(REDUCED)
    a, b = tmp_path / "a", tmp_path / "b"
    base = ["optimize", "--config", str(cfg), "--json"]
    assert main(base + ["--out", str(a)]) == 0
    assert main(base + ["--out", str(b), "--stop-after", "13", "--no-plots"]) == 0
    assert main(base + ["--out", str(b), "--resume", "--no-plots"]) == 0
    ra = json.loads((a / "result.json").read_text())
    rb = json.loads((b / "result.json").read_text())
    np.testing.assert_allclose(
        rb["design_vector"]["after"], ra["design_vector"]["after"], rtol=1e-12
    )
    assert rb["num_steps"] == ra["num_steps"] == 40
    assert ra["objective"]["after"] < 0.8 * ra["objective"]["before"]
    for f in ("convergence.png", "layout.png", "vibration.png"):
        assert (a / f).is_file(), f
    assert ra["true_peak_trace_m"]["after"] > 0
    assert set(ra["terms"]) == {"isotropy", "xi", "vibration", "slip_margin", "preload"}


def test_plots_and_report_from_synthetic_traces(tmp_path):
    from atlasjax._optimize.report import report_markdown, result_dict, write_plots

    prob = _iso_problem()
    res = optimize(prob, OptimizeConfig(steps=5))
    ts = np.linspace(0.0, 0.1, 11)
    traces = {
        k: (np.stack([ts, ts]), np.stack([ts, 2 * ts]), np.array([0.1, 0.2]))
        for k in ("before", "after")
    }
    Oms = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    files = write_plots(tmp_path, prob, res, traces, (Oms, np.zeros(3)))
    assert files == ["convergence.png", "layout.png", "vibration.png"]
    for f in files:
        assert (tmp_path / f).stat().st_size > 10_000
    r = result_dict(
        prob, res, {"optimize": {"study": "synthetic"}}, {"total": 1.0, "first_call": 0.5}
    )
    text = report_markdown(r, files)
    assert "| isotropy [-] | minimise |" in text and "elevation[0,1,2] [deg]" in text


def test_loss_traced_once_per_batch_shape():
    """The loss is compiled once per batch shape: repeated runs, the calibration call, the
    final evaluations and a weight sweep reuse it (weights are an argument, not a constant)."""
    traces = []

    def counted(params):
        traces.append(1)  # runs only while tracing
        return jnp.sum(params.layout.contact_dirs[:, 2] ** 2)

    prob = Problem(
        DesignSpace(atlas(), free={"elevation": "tied"}),
        Objective(
            {"isotropy": 1.0, "counted": 0.1},
            DutyCycle.default(3, directions=6),
            custom_terms={"counted": counted},
        ),
        Constraints(),
    )
    n0 = len(traces)  # the structural check at construction traces once
    cfg = OptimizeConfig(steps=5)
    optimize(prob, cfg)
    optimize(prob, cfg)
    optimize(prob, cfg, weights={"counted": 0.5})
    assert len(traces) - n0 == 1
