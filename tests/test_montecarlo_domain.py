"""Parts that can exist: every Monte Carlo parameter has a physical domain, a tolerance law
that draws outside it is refused before the run with the exact share of such draws, and the
bounded laws (truncated normal, lognormal) keep every part inside (docs/montecarlo.md,
"Parts that can exist").

The expected shares are computed here with SciPy from the numbers of each case (never from
the sampler); the messages print them to 4 significant digits, so they are compared at a
relative 1e-3.
"""

from __future__ import annotations

import copy
import math
import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.stats as st

import atlasjax as aj
from atlasjax import montecarlo as mcfg
from atlasjax._errors import ConfigError
from atlasjax._montecarlo import model as mc
from atlasjax._montecarlo import run as mr

K0 = 188208.0  # the default study's contact stiffness [N/m] (the `atlas` preset)
ETA0 = 0.4485  # its roundness η


def study(**parameters) -> dict:
    """The built-in default study, kinematics only, with `parameters` replacing its tables."""
    d = copy.deepcopy(mcfg.default_config_dict())
    d["montecarlo"].update(samples=8, chunk_size=8, sensitivities=False, simulate=False)
    d["montecarlo"]["parameters"].update(parameters)
    return d


def shares(message: str) -> tuple[float, float]:
    """(share of one coordinate's draws, share of the parts) as the message prints them."""
    m = re.search(r"([0-9.e-]+) of the draws of `[^`]+` and ([0-9.e-]+) of the parts", message)
    assert m, message
    return float(m.group(1)), float(m.group(2))


def refused(**parameters) -> str:
    with pytest.raises(ConfigError) as e:
        mcfg.config_from_dict(study(**parameters))
    return str(e.value)


def test_every_path_has_a_domain_that_holds_the_nominal_platforms():
    assert set(mc.PARAMETER_DOMAINS) == set(mc.PARAMETER_PATHS)
    # the closed/open ends are those the constructors accept for a nominal
    assert mc.PARAMETER_DOMAINS["roundness"].text() == "[0, 1]"
    assert mc.PARAMETER_DOMAINS["sphere_mass"].text() == "(0, ∞)"
    assert mc.PARAMETER_DOMAINS["contact_stiffness"].text() == "[0, ∞)"
    assert mc.PARAMETER_DOMAINS["roller_angles"].text() == "(0, π)"
    assert mc.PARAMETER_DOMAINS["placement_tilt_deg"].free
    for params in (
        mcfg.default_config().model.nominal,
        aj.thesis_orthogonal_params(),
        aj.thesis_atlas_params(),
    ):
        for path, dom in mc.PARAMETER_DOMAINS.items():
            assert np.all(dom.contains(np.asarray(mc.nominal_value(params, path)))), path


def test_normal_stiffness_spread_of_80_pct_is_refused_with_the_key_and_the_share():
    """80 % normal on K, which drew K < 0 in 74 of 256 parts before it was refused. The
    share of such draws is Φ(−1/0.8) per wheel, and a part (three independent wheels) is
    impossible with probability 1 − (1 − Φ(−1.25))³."""
    msg = refused(contact_stiffness={"distribution": "normal", "relative_pct": 80.0})
    assert msg.startswith("[montecarlo.parameters.contact_stiffness] `contact_stiffness`")
    p = st.norm.cdf(-1.0 / 0.8)  # 0.10565
    per_draw, per_part = shares(msg)
    assert per_draw == pytest.approx(p, rel=1e-3)
    assert per_part == pytest.approx(1.0 - (1.0 - p) ** 3, rel=1e-3)  # 0.2846
    assert "[0, ∞) N/m" in msg
    assert '"lognormal"' in msg and '"truncated_normal" with truncate ≤ 1.25' in msg
    # those 74 of 256 parts: within 2 binomial standard errors of that share
    q = 1.0 - (1.0 - p) ** 3
    assert abs(74 / 256 - q) <= 2 * math.sqrt(q * (1 - q) / 256)
    # the key as the user spelled it (an alias) is the key named
    msg = refused(contact_stiffness_n_per_m={"distribution": "normal", "relative_pct": 80.0})
    assert msg.startswith("[montecarlo.parameters.contact_stiffness_n_per_m]")
    # the core API names the field
    p0 = mcfg.default_config().model.nominal
    with pytest.raises(ValueError, match=r"^`contact_stiffness`: the normal law .* 0\.1056 of"):
        mc.make_spread(p0, "contact_stiffness", relative_pct=80.0)


def test_the_threshold_is_one_impossible_part_in_a_billion():
    """One coordinate (the sphere mass): a normal law whose bound at 0 lies z tolerances
    from the nominal draws Φ(−z) impossible parts; refused above 1e-9 (z < 5.998)."""
    p0 = mcfg.default_config().model.nominal
    assert st.norm.cdf(-5.9) > mc.MAX_IMPOSSIBLE_SHARE > st.norm.cdf(-6.1)
    with pytest.raises(ValueError, match="sphere_mass") as e:
        mc.make_spread(p0, "sphere_mass", relative_pct=100 / 5.9)
    m = re.search(r"([0-9.e-]+) of the parts", str(e.value))
    assert float(m.group(1)) == pytest.approx(st.norm.cdf(-5.9), rel=1e-3)  # 1.82e-9
    s = mc.make_spread(p0, "sphere_mass", relative_pct=100 / 6.1)
    share, per, _ = mc.impossible_share(s, mc.nominal_value(p0, "sphere_mass"))
    assert share == pytest.approx(st.norm.cdf(-6.1), rel=1e-10)
    # a shared draw moves all wheels together: the part share is the one coordinate's
    s = mc.make_spread(p0, "contact_stiffness", relative_pct=16.0, shared=True)
    share, per, _ = mc.impossible_share(s, mc.nominal_value(p0, "contact_stiffness"))
    assert share == pytest.approx(st.norm.cdf(-1 / 0.16), rel=1e-10)


def test_bounded_laws_inside_the_domain_are_accepted_and_outside_refused():
    # truncated at ±1.25 σ with σ = 80 %: the support ends exactly at K = 0, no impossible part
    ok = mcfg.config_from_dict(
        study(
            contact_stiffness={
                "distribution": "truncated_normal",
                "relative_pct": 80.0,
                "truncate": 1.25,
            }
        )
    )
    spread = next(s for s in ok.model.spreads if s.path == "contact_stiffness")
    nom = np.asarray(mc.nominal_value(ok.model.nominal, "contact_stiffness"))
    assert mc.impossible_share(spread, nom)[0] == 0.0
    # at ±1.3 σ the support reaches K < 0: the truncated normal's own CDF gives the share
    msg = refused(
        contact_stiffness={
            "distribution": "truncated_normal",
            "relative_pct": 80.0,
            "truncate": 1.3,
        }
    )
    per_draw, _ = shares(msg)
    assert per_draw == pytest.approx(st.truncnorm(-1.3, 1.3).cdf(-1.25), rel=1e-3)  # 0.0234
    # a uniform half-width of 100 % stays in (0, 2K); of 101 % it reaches K < 0
    mcfg.config_from_dict(
        study(contact_stiffness={"distribution": "uniform", "relative_pct": 100.0})
    )
    msg = refused(contact_stiffness={"distribution": "uniform", "relative_pct": 101.0})
    assert shares(msg)[0] == pytest.approx((1 - 1 / 1.01) / 2, rel=1e-3)  # 0.00495


def test_roundness_spread_that_leaves_0_1_is_refused():
    """η ∈ [0, 1] (eq. 3.10): a normal law of 1σ = 0.2 around η = 0.4485 leaves it on both
    sides; the lognormal law stays above 0 but not below 1; a truncated normal inside is
    accepted."""
    msg = refused(roundness={"distribution": "normal", "absolute": 0.2})
    assert msg.startswith("[montecarlo.parameters.roundness] `roundness`")
    assert "[0, 1]" in msg
    expected = st.norm.cdf(-ETA0 / 0.2) + st.norm.sf((1.0 - ETA0) / 0.2)
    assert shares(msg)[0] == pytest.approx(expected, rel=1e-3)  # 0.01538
    assert "truncate ≤ 2.242" in msg  # the nearest bound: 0.4485/0.2 = 2.2425 σ
    # lognormal of mean η and std 0.2: P(η > 1) from SciPy's lognormal
    msg = refused(roundness={"distribution": "lognormal", "absolute": 0.2})
    r = 0.2 / ETA0
    sig = math.sqrt(math.log1p(r * r))
    law = st.lognorm(s=sig, scale=ETA0 * math.exp(-0.5 * sig * sig))
    assert law.mean() == pytest.approx(ETA0, rel=1e-12) and law.std() == pytest.approx(0.2)
    assert shares(msg)[0] == pytest.approx(law.sf(1.0), rel=1e-3)  # 0.01805
    mcfg.config_from_dict(
        study(roundness={"distribution": "truncated_normal", "absolute": 0.2, "truncate": 2.2})
    )


def test_lognormal_needs_a_positive_nominal_and_one_factor_when_shared():
    p0 = mcfg.default_config().model.nominal
    with pytest.raises(ValueError, match="`gravity`: the lognormal law"):
        mc.make_spread(p0, "gravity", distribution="lognormal", absolute=[0.0, 0.0, 0.1])
    with pytest.raises(ValueError, match="relative spreads must be equal"):
        mc.make_spread(
            p0, "contact_stiffness", distribution="lognormal", absolute=[1e4, 2e4, 1e4], shared=True
        )
    s = mc.make_spread(p0, "contact_stiffness", distribution="lognormal", relative_pct=30.0)
    np.testing.assert_allclose(np.asarray(s.relative), 0.3, rtol=1e-15)


def test_lognormal_part_values_have_the_nominal_mean_and_the_tolerance_as_std():
    """80 % lognormal on K: mean K₀ and std 0.8 K₀ exactly (σ_ln² = ln(1 + 0.8²), median
    K₀/√1.64); ln(K/K₀) is normal with mean −σ_ln²/2 and std σ_ln; no K ≤ 0.

    Sampling tolerances, n = 3 × 4000 independent draws, 5 standard errors each:
    mean: 0.8 K₀/√n; std of K: 0.8 K₀ √((κ − 1)/(4n)) with the lognormal kurtosis
    κ = e^{4s²} + 2e^{3s²} + 3e^{2s²} − 3 (= 21.1 here: heavy tails, a loose bound);
    ln K: mean σ_ln/√n, std σ_ln/√(2n); Kolmogorov-Smirnov against SciPy at p > 1e-4.
    """
    n = 4000
    p0 = mcfg.default_config().model.nominal
    s = mc.make_spread(p0, "contact_stiffness", distribution="lognormal", relative_pct=80.0)
    model = mc.UncertaintyModel(p0, (s,))
    key = jax.random.key(3)
    u = jax.jit(jax.vmap(lambda i: model.draw(key, i)))(jnp.arange(n))
    K = np.asarray(jax.vmap(model.values)(u)).ravel()
    m = K.size
    assert np.all(K > 0)
    sig2 = math.log1p(0.8**2)
    sig = math.sqrt(sig2)
    kurt = math.exp(4 * sig2) + 2 * math.exp(3 * sig2) + 3 * math.exp(2 * sig2) - 3.0
    assert abs(K.mean() - K0) <= 5 * 0.8 * K0 / math.sqrt(m)
    assert abs(K.std(ddof=1) - 0.8 * K0) <= 5 * 0.8 * K0 * math.sqrt((kurt - 1) / (4 * m))
    y = np.log(K / K0)
    assert abs(y.mean() + 0.5 * sig2) <= 5 * sig / math.sqrt(m)
    assert abs(y.std(ddof=1) - sig) <= 5 * sig / math.sqrt(2 * m)
    law = st.lognorm(s=sig, scale=K0 * math.exp(-0.5 * sig2))
    assert st.kstest(K, law.cdf).pvalue > 1e-4
    # the standard variates: mean 0, std 1 (variate_std), bounded below by −1/r
    uu = np.asarray(u).ravel()
    assert float(s.variate_std()) == 1.0
    assert abs(uu.mean()) <= 5 / math.sqrt(m) and np.min(uu) > -1 / 0.8
    # a median-matched law would have mean K₀ e^{s²/2} = 1.19 K₀ (with s = ln 1.8): excluded
    assert abs(K.mean() / K0 - math.exp(0.5 * math.log(1.8) ** 2)) > 0.1


def test_lognormal_gradient_contribution_is_the_slope_times_the_tolerance():
    """N_min is linear in M_s (eq. 3.37 at rest): with a lognormal M_s of 20 %, the gradient
    contribution is N_min · 20 % exactly (std(u) = 1 by construction), and the sampled std
    matches it within 5 standard errors of a lognormal sample std."""
    n = 400
    d = study(sphere_mass={"distribution": "lognormal", "relative_pct": 20.0})
    d["montecarlo"]["parameters"] = {"sphere_mass": d["montecarlo"]["parameters"]["sphere_mass"]}
    d["montecarlo"].update(samples=n, chunk_size=200, sensitivities=True)
    res = mr.run_montecarlo(mcfg.config_from_dict(d), None, progress=False)
    s = res.summary
    name = "min_static_normal_force_n"
    N0 = s["nominal"]["metrics"][name]
    assert N0 > 0 and np.all(res.status == 0)
    assert s["gradient_predicted_std"][name] == pytest.approx(0.2 * N0, rel=1e-10)
    sig2 = math.log1p(0.2**2)
    kurt = math.exp(4 * sig2) + 2 * math.exp(3 * sig2) + 3 * math.exp(2 * sig2) - 3.0
    se = 0.2 * N0 * math.sqrt((kurt - 1) / (4 * n))
    assert abs(s["metrics"][name]["std"] - 0.2 * N0) <= 5 * se


def test_schema_offers_every_law():
    from atlasjax._config.schema import SpreadTable

    field = SpreadTable.model_fields["distribution"]
    assert set(field.annotation.__args__) == set(mc.DISTRIBUTIONS)


def test_the_furthest_parameter_is_outside_the_domain_or_of_largest_z():
    """z in σ of each coordinate's own law: a uniform law of half-width h has σ = h/√3, so
    +0.9 h is z = 1.559, further out than +1.5 σ of a normal law; a value outside its
    domain outranks every value inside, however far."""
    p0 = mcfg.default_config().model.nominal
    model = mc.UncertaintyModel(
        p0,
        (
            mc.make_spread(p0, "contact_stiffness", relative_pct=10.0),
            mc.make_spread(p0, "friction", distribution="uniform", relative_pct=10.0),
        ),
    )
    names = model.parameter_names()
    nom = np.asarray(model.nominal_values())
    v = np.tile(nom, (3, 1))
    v[0, 1] = nom[1] * 1.15  # K[1]: +1.5 σ
    v[0, 4] = nom[4] * 1.09  # μ[1]: +0.9 half-widths = +1.559 σ
    v[1, 1] = nom[1] * 1.15
    v[1, 5] = -0.01  # μ[2] < 0: outside (0, ∞), at z = −17.5
    v[1, 2] = nom[2] * 4.0  # K[2]: +30 σ, further but inside: outranked by the impossible μ[2]
    z, outside = mc.standard_scores(model, v)
    assert z[0, 1] == pytest.approx(1.5, rel=1e-12)
    assert z[0, 4] == pytest.approx(0.9 * math.sqrt(3.0), rel=1e-12)
    assert outside[1].tolist() == [False] * 5 + [True]
    assert abs(z[1, 2]) > abs(z[1, 5])
    idx, zz = mc.furthest_parameters(model, v)
    assert [names[k] for k in idx[:2]] == ["friction[1]", "friction[2]"]
    assert idx[2] == -1 and zz[2] == 0.0  # the nominal itself: nothing moved
    d = mc.describe_parameter(model, v[1], int(idx[1]))
    assert d["outside_domain"] and d["value"] == -0.01
    assert d["message"] == "friction[2] = -0.01 lies outside its physical domain (0, ∞)"
    d = mc.describe_parameter(model, v[0], int(idx[0]))
    assert d["message"].startswith("the drawn parameter furthest from its nominal: friction[1]")
    assert "+1.56 σ" in d["message"]
