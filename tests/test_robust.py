"""Robust design: the risk measures against closed forms and their empirical limits; a
problem whose robust and nominal optima are known in closed form on the same samples; the
robust loss's gradient against finite differences; determinism across chunk sizes; resume
after an interruption; clear errors for bad settings."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.stats

import atlasjax as aj
from atlasjax._robust import risk
from atlasjax._robust.problem import ChanceConstraint, RobustProblem, RobustSpec

A, E0 = 20.0, math.radians(40.0)


# ------------------------------------------------------------------ risk measures
@pytest.fixture(scope="module")
def normal_samples():
    return np.random.default_rng(7).normal(3.0, 0.5, 40000)


def test_smooth_measures_match_the_normal_closed_forms(normal_samples):
    """N(3, 0.5²), 4·10⁴ samples: q_0.95 = μ + σ z, CVaR_0.95 = μ + σ φ(z)/(1 − β). The
    tolerance is 4 standard errors of the estimators plus the kernel's bias (width 0.02 σ)."""
    v = jnp.asarray(normal_samples)
    w = jnp.ones_like(v)
    beta, mu, sd = 0.95, 3.0, 0.5
    z = scipy.stats.norm.ppf(beta)
    h = risk.smoothing_width(v, w, 0.02)
    q = float(risk.smooth_quantile(v, w, beta, h))
    c = float(risk.smooth_cvar(v, w, beta, h))
    n = v.size
    se_q = math.sqrt(beta * (1 - beta) / n) / scipy.stats.norm.pdf(z) * sd
    cvar_true = mu + sd * scipy.stats.norm.pdf(z) / (1 - beta)
    se_c = sd * 2.5 / math.sqrt(n * (1 - beta))  # tail-mean std (≈ σ_tail/√(n(1−β)))
    assert abs(q - (mu + sd * z)) < 4 * se_q + 0.01 * sd
    assert abs(c - cvar_true) < 4 * se_c + 0.01 * sd
    m, s = risk.weighted_mean_std(v, w)
    assert float(risk.mean_plus_std(v, w, 2.0)) == pytest.approx(float(m) + 2 * float(s))
    assert float(m) == pytest.approx(mu, abs=4 * sd / math.sqrt(n))


def test_smooth_measures_tend_to_the_empirical_ones():
    """On one sample set the smooth quantile, CVaR and probability approach the empirical
    values as the kernel narrows (error shrinks at least ∝ width)."""
    v = np.random.default_rng(3).gamma(2.0, 1.0, 997)
    vj, w = jnp.asarray(v), jnp.ones(v.size)
    errs = []
    for width in (0.1, 0.01, 0.001):
        h = risk.smoothing_width(vj, w, width)
        errs.append(
            (
                abs(float(risk.smooth_cvar(vj, w, 0.9, h)) - risk.empirical_cvar(v, 0.9)),
                abs(float(risk.smooth_probability_below(vj, w, 1.0, h)))
                - risk.empirical_probability_below(v, 1.0),
            )
        )
    e = np.abs(np.array(errs))
    assert np.all(e[2] < 0.02 * e[0] + 1e-3)
    q_emp = risk.empirical_quantile(v, 0.9)
    h = risk.smoothing_width(vj, w, 1e-4)
    # the smooth quantile lies between the two order statistics that bracket β
    vs = np.sort(v)
    k = int(np.ceil(0.9 * v.size)) - 1
    assert vs[k - 1] - 1e-6 <= float(risk.smooth_quantile(vj, w, 0.9, h)) <= vs[k + 1] + 1e-6
    assert vs[k - 1] <= q_emp <= vs[k + 1]


def test_smooth_quantile_gradient_and_invariances():
    """Finite differences; translation (Σ ∂q/∂vᵢ = 1) and scale covariance; zero weight
    (padding) means no influence."""
    v = jnp.asarray(np.random.default_rng(5).normal(0.0, 1.0, 200))
    w = jnp.ones(200)

    def q(v):
        return risk.smooth_quantile(v, w, 0.9, risk.smoothing_width(v, w, 0.2))

    def c(v):
        return risk.smooth_cvar(v, w, 0.9, risk.smoothing_width(v, w, 0.2))

    for f in (q, c):
        g = np.asarray(jax.grad(f)(v))
        assert g.sum() == pytest.approx(1.0, abs=1e-9)
        d = jnp.asarray(np.random.default_rng(1).normal(size=200))
        eps = 1e-6
        fd = (float(f(v + eps * d)) - float(f(v - eps * d))) / (2 * eps)
        # the width moves with v in both; also check the measure at a frozen width
        assert float(g @ np.asarray(d)) == pytest.approx(fd, rel=1e-5, abs=1e-8)
        h = risk.smoothing_width(v, w, 0.2)
        g = np.asarray(
            jax.grad(
                lambda v: (risk.smooth_quantile if f is q else risk.smooth_cvar)(v, w, 0.9, h)
            )(v)
        )
        assert g.sum() == pytest.approx(1.0, abs=1e-9)
        if f is q:
            fd = (
                float(risk.smooth_quantile(v + eps * d, w, 0.9, h))
                - float(risk.smooth_quantile(v - eps * d, w, 0.9, h))
            ) / (2 * eps)
        else:
            fd = (
                float(risk.smooth_cvar(v + eps * d, w, 0.9, h))
                - float(risk.smooth_cvar(v - eps * d, w, 0.9, h))
            ) / (2 * eps)
        assert float(g @ np.asarray(d)) == pytest.approx(fd, rel=1e-5, abs=1e-8)
        assert float(f(3.0 * v + 2.0)) == pytest.approx(3.0 * float(f(v)) + 2.0, rel=1e-9)
    wp = w.at[-10:].set(0.0)
    vp = v.at[-10:].set(1e6)
    h = risk.smoothing_width(v[:-10], w[:-10], 0.2)
    assert float(risk.smooth_cvar(vp, wp, 0.9, h)) == pytest.approx(
        float(risk.smooth_cvar(v[:-10], w[:-10], 0.9, h)), rel=1e-12
    )


# ------------------------------------------------------------------ a closed-form problem
def _toy(params):
    """f = exp(a (e − e₀)) − 2 a (e − e₀) of wheel 0's actual elevation e: convex, with its
    nominal minimum at e₀ + ln 2 / a; under a spread δ of the latitude (e = x − δ) the
    sample-average minimum is e₀ + (ln 2 − ln mean exp(−a δ)) / a."""
    e = -jnp.arcsin(params.layout.contact_dirs[0, 2])
    return jnp.exp(A * (e - E0)) - 2.0 * A * (e - E0)


@pytest.fixture(scope="module")
def toy():
    base = aj.thesis_atlas_params(vibration_model="coupled")
    duty = aj.optimize.DutyCycle(
        omegas=jnp.array([[0.0, 0.0, 1.0]]),
        omega_dots=jnp.zeros((1, 3)),
        weights=jnp.ones(1),
        speed_errors=jnp.zeros((1, 3)),
        vibration_omegas=jnp.zeros((0, 3)),
        vibration_phases=jnp.zeros((1, 3)),
    )
    obj = aj.optimize.Objective({"toy": 1.0}, duty, custom_terms={"toy": _toy}, normalise=False)
    nominal = aj.optimize.Problem(aj.optimize.DesignSpace(base, {"elevation": "tied"}), obj, None)
    spread = aj.montecarlo.make_spread(
        base, "placement_latitude_deg", distribution="normal", absolute=2.0
    )
    return nominal, spread


def _elevation_deg(params):
    return math.degrees(-math.asin(float(params.layout.contact_dirs[0, 2])))


def test_robust_optimum_differs_from_the_nominal_one_as_in_closed_form(toy):
    nominal, spread = toy
    rp = RobustProblem(nominal, [spread], RobustSpec(samples=64, chunk_size=16, measure="mean"))
    # Adam (one compilation of the loss; L-BFGS's line search would compile it twice)
    cfg = aj.optimize.OptimizeConfig(method="adam", steps=300, learning_rate=0.05, num_starts=1)
    robust = aj.optimize.optimize(rp, cfg)
    # the latitude deviation δ lowers the elevation: e = x − δ, so the sample average of
    # exp(a (x − δ − e₀)) carries mean exp(−a δ)
    delta = np.radians([float(rp.model.deviations(u)[0][0]) for u in rp.variates(0)])
    e_rob = math.degrees(E0 + (math.log(2.0) - math.log(np.mean(np.exp(-A * delta)))) / A)
    e_nom = math.degrees(E0 + math.log(2.0) / A)
    assert _elevation_deg(robust.params) == pytest.approx(e_rob, abs=1e-4)
    # the nominal problem is stationary at its closed-form optimum, not at the robust one
    space = nominal.space
    lo, hi = (math.radians(b) for b in (5.0, 85.0))  # the default elevation bounds
    c = nominal.unit_coefficients()
    for e, stationary in ((e_nom, True), (e_rob, False)):
        f = (math.radians(e) - lo) / (hi - lo)
        x = jnp.asarray([[math.log(f / (1.0 - f))]])
        assert _elevation_deg(space.to_params(x[0])) == pytest.approx(e, abs=1e-9)
        (_, _), g = nominal.value_and_grad(x, c)
        assert (abs(float(g[0, 0])) < 1e-9) == stationary
    assert e_nom - e_rob > 1.0  # the two optima really differ (by about 1.3°)


def test_robust_gradient_against_finite_differences(toy):
    nominal, spread = toy
    rp = RobustProblem(nominal, [spread], RobustSpec(samples=32, chunk_size=8, measure="cvar"))
    c = rp.unit_coefficients()
    x = jnp.asarray([0.1])
    (f, _), g = rp.value_and_grad(x[None], c)
    eps = 1e-5
    fp = float(rp.loss(x + eps, c)[0])
    fm = float(rp.loss(x - eps, c)[0])
    # central difference, step 1e-5: truncation error ~ f''' eps² ≈ 1e-7 relative
    assert float(g[0, 0]) == pytest.approx((fp - fm) / (2 * eps), rel=1e-6)


def test_chunk_size_does_not_change_the_result(toy):
    nominal, spread = toy
    x = jnp.asarray([[0.05]])
    out = []
    for C in (12, 32):  # 12 does not divide 32: the last chunk is padded
        rp = RobustProblem(nominal, [spread], RobustSpec(samples=32, chunk_size=C))
        (f, aux), g = rp.value_and_grad(x, rp.unit_coefficients())
        out.append((float(f[0]), float(g[0, 0])))
    np.testing.assert_allclose(out[0], out[1], rtol=1e-12)


def test_resume_after_an_interruption_gives_the_uninterrupted_result(toy, tmp_path):
    nominal, spread = toy
    spec = RobustSpec(samples=16, chunk_size=16, measure="quantile", resample_every=2)
    cfg = aj.optimize.OptimizeConfig(method="adam", steps=6, learning_rate=0.05, num_starts=1)
    rp = RobustProblem(nominal, [spread], spec)  # one instance: one compilation
    full = aj.optimize.optimize(rp, cfg)
    part = aj.optimize.optimize(rp, cfg, out_dir=tmp_path, max_steps=3)
    assert part.num_steps == 3
    rest = aj.optimize.optimize(rp, cfg, out_dir=tmp_path, resume=True)
    assert rest.num_steps == 6
    np.testing.assert_allclose(rest.history["value"], full.history["value"], rtol=1e-12)
    np.testing.assert_allclose(rest.x, full.x, rtol=1e-12)
    # resampling: the sample set changes every 2 steps (epochs 0, 0, 1, 1, 2, 2)
    assert [float(rp.step_coefficients(rp.unit_coefficients(), s)[-1]) for s in range(6)] == [
        0.0,
        0.0,
        1.0,
        1.0,
        2.0,
        2.0,
    ]
    assert not np.allclose(np.asarray(rp.variates(0)), np.asarray(rp.variates(1)))


def test_chance_constraint_probability_and_penalty(toy):
    """P(toy < c) ≤ α: the smooth probability is close to the sample share, and the penalty
    is zero when the constraint holds and positive when it does not."""
    nominal, spread = toy
    x = jnp.asarray([[0.0]])
    vals = []
    for thr in (0.0, 5.0):
        spec = RobustSpec(
            samples=64, chunk_size=64, width=0.01, chance=(ChanceConstraint("toy", thr, 0.05),)
        )
        rp = RobustProblem(nominal, [spread], spec)
        _, aux = rp.loss(x[0], rp.unit_coefficients())
        d = aux["diagnostics"]
        vals.append(
            (
                float(d["chance_toy_smooth_probability"]),
                float(d["chance_toy_sample_probability"]),
                float(aux["penalty"]),
            )
        )
    (p0, s0, pen0), (p1, s1, pen1) = vals
    assert s0 == 0.0 and p0 < 0.05 and pen0 == 0.0  # f ≥ 1 > 0 always
    assert s1 > 0.5 and abs(p1 - s1) < 0.05 and pen1 > 0.0


def test_bad_settings_name_the_field(toy):
    nominal, spread = toy
    with pytest.raises(ValueError, match="measure"):
        RobustSpec(measure="worst")
    with pytest.raises(ValueError, match="beta"):
        RobustSpec(measure="cvar", beta=1.0)
    with pytest.raises(ValueError, match="samples"):
        RobustSpec(samples=1)
    with pytest.raises(ValueError, match="max_probability"):
        ChanceConstraint("toy", 0.0, 0.0)
    with pytest.raises(ValueError, match="slip_margin"):
        RobustProblem(nominal, [spread], RobustSpec(chance=(ChanceConstraint("slip_margin"),)))
    with pytest.raises(ValueError, match="terms.xi"):
        RobustProblem(nominal, [spread], RobustSpec(terms={"xi": {"measure": "mean"}}))
    with pytest.raises(ValueError, match="spread"):
        RobustProblem(nominal, [], RobustSpec())


def test_paired_quantile_difference_and_its_interval():
    """A design that is the other plus a constant c shifts every quantile by exactly c, with
    a zero-width paired interval; independent noise widens it to about the normal-theory
    standard error of a quantile difference."""
    from atlasjax._robust.study import paired_quantile_difference

    rng = np.random.default_rng(3)
    b = rng.normal(size=4000)
    d, lo, hi = paired_quantile_difference(b + 0.25, b, 0.95, num_boot=400)
    assert d == pytest.approx(0.25, abs=1e-12)
    assert lo == pytest.approx(0.25, abs=1e-12) and hi == pytest.approx(0.25, abs=1e-12)
    a = b + rng.normal(scale=0.1, size=b.shape)
    d, lo, hi = paired_quantile_difference(a, b, 0.95, num_boot=400)
    assert lo < d < hi and lo < 0.0 < hi  # no real shift: the interval holds 0
    # the interval is far narrower than an unpaired one (std of q95 of N(0,1) from 4000
    # samples: sqrt(.95*.05/4000)/phi(1.645) = 0.034, so unpaired 95 % ~ +-0.095)
    assert hi - lo < 0.08
    with pytest.raises(ValueError, match="same parts"):
        paired_quantile_difference(a[:10], b, 0.95)


def test_objective_scores_weigh_the_bad_tails():
    from atlasjax._robust.study import objective_scores

    cmp = {
        "r": {"terms": {
            "v": {"sense": "minimised", "bad_tail_cvar95": 2.0, "nominal": 1.0},
            "x": {"sense": "maximised", "bad_tail_cvar95": 0.5, "nominal": 0.9},
        }},
    }
    s = objective_scores(cmp, {"v": 3.0, "x": 1.0}, {"v": 2.0, "x": 0.5})
    assert s["r"]["tail"] == pytest.approx(3.0 / 2.0 * 2.0 - 1.0 / 0.5 * 0.5)
    assert s["r"]["nominal"] == pytest.approx(3.0 / 2.0 * 1.0 - 1.0 / 0.5 * 0.9)


def test_robust_terms_are_weighed_like_the_nominal_ones(toy):
    """The robust objective normalises each term by its *nominal* value at the start (so
    nominal and robust objectives weigh the terms alike and differ only in the measure),
    and `optimize(..., scales=)` carries one run's weighting into a continued run."""
    nominal, spread = toy
    obj = aj.optimize.Objective(
        {"toy": 1.0}, nominal.objective.duty, custom_terms={"toy": _toy}, normalise=True
    )
    nom = aj.optimize.Problem(nominal.space, obj, None)
    rp = RobustProblem(nom, [spread], RobustSpec(samples=16, chunk_size=16, measure="mean"))
    cfg = aj.optimize.OptimizeConfig(method="adam", steps=2, learning_rate=0.05, num_starts=1)
    x0 = jnp.asarray([[0.3]])
    r_nom = aj.optimize.optimize(nom, cfg, x0=x0)
    r_rob = aj.optimize.optimize(rp, cfg, x0=x0)
    nominal_value = float(_toy(nom.space.to_params(x0[0])))
    (_, aux), _ = rp.value_and_grad(x0, rp.unit_coefficients())
    robust_value = float(aux["terms"][0, 0])
    assert abs(robust_value - nominal_value) > 1e-3 * abs(nominal_value)  # they differ
    np.testing.assert_allclose(r_rob.scales, [abs(nominal_value)], rtol=1e-12)
    np.testing.assert_allclose(r_rob.scales, r_nom.scales, rtol=1e-12)
    r_cont = aj.optimize.optimize(rp, cfg, x0=np.asarray(r_nom.x)[None], scales=[2.5])
    np.testing.assert_allclose(r_cont.scales, [2.5])
    with pytest.raises(ValueError, match="scales"):
        aj.optimize.optimize(rp, cfg, x0=x0, scales=[-1.0])


def test_paired_score_difference():
    from atlasjax._robust.study import objective_scores, paired_score_difference, term_statistics

    rng = np.random.default_rng(5)
    b = np.column_stack([rng.normal(1.0, 0.1, 3000), rng.normal(0.9, 0.02, 3000)])
    names, senses = ["v", "x"], {"v": 1.0, "x": -1.0}
    w, sc = {"v": 2.0, "x": 1.0}, {"v": 0.5, "x": 0.9}
    assert paired_score_difference(b, b, names, senses, w, sc, num_boot=200) == (0.0, 0.0, 0.0)
    a = b + np.array([0.01, 0.0])  # a worse minimised term, shifted on every part
    d, lo, hi = paired_score_difference(a, b, names, senses, w, sc, num_boot=200)
    assert d == pytest.approx(2.0 / 0.5 * 0.01, rel=1e-9) and lo == pytest.approx(d, rel=1e-9)
    # the difference equals that of objective_scores' tail scores on the full sample
    cmp = {
        n: {"terms": {k: {**term_statistics(V[:, j], senses[k]), "nominal": 0.0}
                      for j, k in enumerate(names)}}
        for n, V in (("a", a), ("b", b))
    }
    s = objective_scores(cmp, w, sc)
    assert d == pytest.approx(s["a"]["tail"] - s["b"]["tail"], rel=1e-9)


def _fake_summary(std_robust=1.0, score_ci=(-0.2, -0.1)):
    from atlasjax._robust.study import term_statistics

    rng = np.random.default_rng(0)
    base = rng.normal(size=2000)
    designs = {"nominal": 1.0 + 0.1 * base, "robust": 0.9 + 0.1 * std_robust * base}
    cmp = {
        d: {
            "terms": {"vibration": {**term_statistics(v, 1.0), "nominal": float(v.mean())}},
            "chance": {},
            "design": {},
        }
        for d, v in designs.items()
    }
    return {
        "study": "s", "spreads": ["a"], "robust_objective": "r", "optimisation_samples": 4,
        "optimisation_seed": 0, "evaluation_samples": 2000, "evaluation_seed": 1, "wall_s": 1.0,
        "headline_terms": ["vibration"], "comparison": cmp, "design_variables": {},
        "scores": {
            "nominal": {"tail": 1.0, "nominal": 0.5}, "robust": {"tail": 0.9, "nominal": 0.6},
            "difference": {"difference": -0.1, "low": score_ci[0], "high": score_ci[1]},
        },
        "paired_differences": {"vibration": {"difference": -0.1, "low": -0.12, "high": -0.08}},
    }


def test_the_report_wording_follows_its_numbers():
    from atlasjax._robust.study import report_markdown

    r = report_markdown(_fake_summary())
    assert "0.9 for the robust design against 1 for the nominal one (-10.00 %), the robust " \
        "design is better" in r
    assert "+20.00 %: the price of robustness" in r
    assert "the interval excludes 0" in r
    assert "+0.0 % (`vibration`)" in r and "the gain is small" in r
    r = report_markdown(_fake_summary(std_robust=1.3, score_ci=(-0.2, 0.05)))
    assert "no significant difference" in r and "not significant on this sample" in r
    assert "+30.0 % (`vibration`)" in r and "the design changes the spread" in r
