"""Monte Carlo tolerance model: what a tolerance in the config does to the sampled platforms.

A study is written as TOML text, read through the same reader `atlasjax montecarlo` uses
(`load_toml` + `config_from_dict`), and each sample's `PlatformParams` is rebuilt exactly
as the run builds it (`model.apply(model.draw(key(seed), i))`; the `run_montecarlo` of the
sensitivity test checks that its variates and values are these). The deviations are then
read back from the platform objects themselves (angles through `layout_angles` in radians,
stiffnesses in N/m, radii in m, masses in kg, ...) and compared with the configured law,
spread and unit, with the expected values computed here from the TOML numbers (never from
the sampler).

Statistical tolerances (n independent draws of a law with std σ and kurtosis κ):

- mean: |mean| <= 5 σ/√n (5 standard errors of the sample mean);
- std: |s − σ| <= 5 σ √((κ − 1)/(4n)) (5 asymptotic standard errors of the sample std);
- bounds: every draw inside the support (plus 1e-9 relative for the trigonometric
  read-back), and the extreme draw within t of the bound, where t makes the probability of
  all n draws missing the last band e^-10;
- shape: Kolmogorov-Smirnov against the law's CDF at significance 1e-4 per test (with
  ~50 such tests the family-wise false-alarm rate is below 0.5 % for an arbitrary seed; the
  seed is fixed, so the test is deterministic).
"""

from __future__ import annotations

import copy
import math
import tomllib

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.stats as st

import atlasjax as aj
from atlasjax import montecarlo as mcfg
from atlasjax._config.layout import load_toml
from atlasjax._montecarlo import model as mc
from atlasjax._montecarlo import run as mr

SEED = 11
N = 3000  # samples per study: 3000-9000 draws per parameter
Z = 5.0  # standard errors allowed on the mean and the std
KS_ALPHA = 1e-4  # significance of each Kolmogorov-Smirnov test
TRUNCATE = 2.0  # truncated-normal bound (σ): far from 3 σ, so a dropped truncation shows
# the laws of a deviation symmetric about the nominal: the studies below spread angles and
# vectors around zero or negative nominals, which the lognormal law (positive parts, its own
# tests in test_montecarlo_domain.py) refuses
SYMMETRIC_LAWS = tuple(d for d in mc.DISTRIBUTIONS if d != "lognormal")

# An asymmetric three-wheel platform: wheels differing in placement, radius, roller angle,
# race type, mass, stiffness and friction, so a per-wheel mix-up shows.
WHEELS = [
    dict(az=0.0, lat=-40.0, tilt=0.0, r=0.0758, alpha=90.0, race="single", d=0.0, rr=0.0),
    dict(az=125.0, lat=-35.0, tilt=10.0, r=0.060, alpha=70.0, race="dual", d=0.02, rr=0.01),
    dict(az=250.0, lat=-45.0, tilt=-15.0, r=0.090, alpha=80.0, race="triple", d=0.015, rr=0.008),
]
SPHERE_RADIUS = 1.22
SPHERE_MASS = 5.0
CONTACT_K = [150000.0, 188208.0, 220000.0]
MOUNT_K = [180000.0, 200000.0, 240000.0]
WHEEL_MASS = [0.2, 0.25, 0.3]
FRICTION = [0.8, 0.9, 1.0]
ROUNDNESS = [0.40, 0.45, 0.50]
PRELOAD = [0.0, 0.0, -10.0]
GRAVITY = [0.0, 0.0, -9.81]

# path -> (TOML spread table without the distribution, expected absolute scale per
# coordinate in the model's unit, computed here from the numbers above)
DEG = math.pi / 180.0
SPREADS = {
    # placement: degrees in the config, radians in the model
    "placement_azimuth_deg": ({"absolute": 0.5}, [0.5 * DEG] * 3),
    "placement_latitude_deg": ({"absolute": 0.3}, [0.3 * DEG] * 3),
    "placement_tilt_deg": ({"absolute": 0.8}, [0.8 * DEG] * 3),
    # relative, per wheel, N/m: the scale follows each wheel's own nominal
    "contact_stiffness_n_per_m": ({"relative_pct": 10.0}, [0.1 * k for k in CONTACT_K]),
    # absolute, per wheel, N/m
    "mount_stiffness": ({"absolute": 15000.0}, [15000.0] * 3),
    # absolute, per wheel, m (layout) and one shared draw for all wheels, m (shape)
    "wheel_radii": ({"absolute": 2e-4}, [2e-4] * 3),
    "base_radius_m": ({"absolute": 3e-4, "shared": True}, [3e-4] * 3),
    # per wheel, rad (the roller angle is a layout field in radians)
    "roller_angles": ({"absolute": 0.01}, [0.01] * 3),
    # per wheel, kg, relative; scalar, kg, relative
    "wheel_mass_kg": ({"relative_pct": 4.0}, [0.04 * m for m in WHEEL_MASS]),
    "sphere_mass": ({"relative_pct": 5.0}, [0.05 * SPHERE_MASS]),
    # dimensionless, per wheel, relative (alias "mu") and absolute (alias "eta")
    "mu": ({"relative_pct": 8.0}, [0.08 * f for f in FRICTION]),
    "eta": ({"absolute": 0.02}, [0.02] * 3),
    # multiplier of the inertia tensor (nominal 1) and a vector in m, one draw per axis
    "sphere_inertia_scale": ({"relative_pct": 5.0}, [0.05]),
    "com_offset_m": ({"absolute": [1e-3, 2e-3, 5e-4]}, [1e-3, 2e-3, 5e-4]),
    # a vector in N with a zero-tolerance axis
    "preload_n": ({"absolute": [0.0, 1.5, 2.5]}, [0.0, 1.5, 2.5]),
}


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(float(v))


def study_toml(distribution: str, spreads=SPREADS, samples=N, preload=PRELOAD) -> str:
    """The study as the TOML text a user writes (schema: docs/montecarlo.md, docs/config.md)."""
    lines = [
        "[montecarlo]",
        f"samples = {samples}",
        f"seed = {SEED}",
        "chunk_size = 500",
        "sensitivities = false",
        "simulate = false",
        "",
        "[layout]",
        f"sphere_radius_m = {SPHERE_RADIUS}",
    ]
    for w in WHEELS:
        lines += [
            "",
            "[[wheel]]",
            f"azimuth_deg = {w['az']}",
            f"latitude_deg = {w['lat']}",
            f"tilt_deg = {w['tilt']}",
            f"radius_m = {w['r']}",
            f"roller_angle_deg = {w['alpha']}",
            f'race = "{w["race"]}"',
            f"race_offset_m = {w['d']}",
            f"roller_radius_m = {w['rr']}",
        ]
    lines += [
        "",
        "[wheel_shape]",
        'kind = "standard"',
        'profile = "thesis"',
        "num_rollers = [12.0, 14.0, 16.0]",
        f"roundness = {_toml_value(ROUNDNESS)}",
        "",
        "[platform]",
        f"sphere_mass_kg = {SPHERE_MASS}",
        f"wheel_mass_kg = {_toml_value(WHEEL_MASS)}",
        f"contact_stiffness_n_per_m = {_toml_value(CONTACT_K)}",
        f"mount_stiffness_n_per_m = {_toml_value(MOUNT_K)}",
        f"friction = {_toml_value(FRICTION)}",
        f"gravity_m_per_s2 = {_toml_value(GRAVITY)}",
        f"preload_n = {_toml_value(preload)}",
        "",
        "[drive]",
        "constant = [0.1, 1.2, 0.9]",
    ]
    for path, (spec, _) in spreads.items():
        lines += ["", f"[montecarlo.parameters.{path}]", f'distribution = "{distribution}"']
        if distribution == "truncated_normal":
            lines.append(f"truncate = {TRUNCATE}")
        lines += [f"{k} = {_toml_value(v)}" for k, v in spec.items()]
    return "\n".join(lines) + "\n"


def load_study(tmp_path, distribution, **kw) -> mr.MonteCarloConfig:
    """Write the TOML file and read it back as `atlasjax montecarlo --config` does."""
    f = tmp_path / f"study_{distribution}.toml"
    f.write_text(study_toml(distribution, **kw))
    return mcfg.config_from_dict(load_toml(f))


def law(distribution):
    """The standard variate's law in scipy (independent of atlasjax): u = deviation/scale."""
    if distribution == "normal":
        return st.norm()
    if distribution == "uniform":
        return st.uniform(loc=-1.0, scale=2.0)  # the tolerance is the half-width
    return st.truncnorm(-TRUNCATE, TRUNCATE)


def wrap(x):
    """Angle differences into (−π, π]."""
    return np.angle(np.exp(1j * x))


def read_back(model: mc.UncertaintyModel, seed: int, n: int) -> dict:
    """Build the platform of every sample as the run does and read its parameters back from
    the `PlatformParams` fields (radians for the placement angles)."""
    key = jax.random.key(seed)

    def one(i):
        u = model.draw(key, i)
        p = model.apply(u)
        az, lat, tilt = aj.layout_angles(p.layout)
        lay, sh = p.layout, p.shape
        return {
            "u": u,
            "values": model.values(u),
            "placement_azimuth_deg": az,
            "placement_latitude_deg": lat,
            "placement_tilt_deg": tilt,
            "contact_stiffness_n_per_m": p.contact_stiffness,
            "mount_stiffness": p.mount_stiffness,
            "wheel_radii": lay.wheel_radii,
            "base_radius_m": sh.base_radius,
            "roller_angles": lay.roller_angles,
            "wheel_mass_kg": p.wheel_masses,
            "sphere_mass": p.sphere_mass[None],
            "mu": p.friction,
            "eta": sh.roundness,
            "sphere_inertia_scale": p.sphere_inertia,
            "com_offset_m": p.com_offset,
            "preload_n": p.preload,
            # fields no spread addresses must stay at their nominal
            "untouched": jnp.concatenate(
                [p.contact_damping, p.closure_stiffness, lay.race_offsets, sh.num_rollers]
            ),
            "unit_R": jnp.linalg.norm(lay.contact_dirs, axis=-1),
            "unit_v": jnp.linalg.norm(lay.actuation_dirs, axis=-1),
            "R_dot_v": jnp.sum(lay.contact_dirs * lay.actuation_dirs, -1),
        }

    out = jax.jit(jax.vmap(one))(jnp.arange(n))
    return jax.tree_util.tree_map(np.asarray, out)


def nominal_expected():
    """Nominal value of every path in the model's unit, from the numbers above."""
    return {
        "placement_azimuth_deg": np.radians([w["az"] for w in WHEELS]),
        "placement_latitude_deg": np.radians([w["lat"] for w in WHEELS]),
        "placement_tilt_deg": np.radians([w["tilt"] for w in WHEELS]),
        "contact_stiffness_n_per_m": np.array(CONTACT_K),
        "mount_stiffness": np.array(MOUNT_K),
        "wheel_radii": np.array([w["r"] for w in WHEELS]),
        "base_radius_m": np.array([w["r"] for w in WHEELS]),  # defaults to the wheel radii
        "roller_angles": np.radians([w["alpha"] for w in WHEELS]),
        "wheel_mass_kg": np.array(WHEEL_MASS),
        "sphere_mass": np.array([SPHERE_MASS]),
        "mu": np.array(FRICTION),
        "eta": np.array(ROUNDNESS),
        "sphere_inertia_scale": np.array([1.0]),
        "com_offset_m": np.zeros(3),
        "preload_n": np.array(PRELOAD),
    }


def deviations(sampled: dict, path: str) -> np.ndarray:
    """(samples, coordinates) deviations from the nominal, in the model's unit."""
    nom = nominal_expected()[path]
    x = sampled[path]
    if path == "sphere_inertia_scale":
        I0 = (2.0 / 3.0) * SPHERE_MASS * SPHERE_RADIUS**2  # thin shell, docs/model.md
        # the scale multiplies the whole tensor: read it from every diagonal entry
        diag = np.diagonal(x, axis1=1, axis2=2)
        np.testing.assert_allclose(diag, diag[:, :1].repeat(3, 1), rtol=1e-14)
        return diag[:, :1] / I0 - 1.0
    if path.startswith("placement"):
        return wrap(x - nom)
    return x - nom


def check_law(z: np.ndarray, distribution: str, what: str):
    """z: iid draws that should follow the standard law of `distribution`."""
    n = z.size
    d = law(distribution)
    sigma = float(d.std())
    kurt = float(d.stats(moments="k")) + 3.0  # scipy returns the excess kurtosis
    assert abs(z.mean()) <= Z * sigma / math.sqrt(n), f"{what}: mean {z.mean():.4g}"
    s = z.std(ddof=1)
    se_s = sigma * math.sqrt((kurt - 1.0) / (4.0 * n))
    assert abs(s - sigma) <= Z * se_s, f"{what}: std {s:.5g}, expected {sigma:.5g}"
    ks = st.kstest(z, d.cdf)
    assert ks.pvalue > KS_ALPHA, f"{what}: KS p = {ks.pvalue:.2g} ({distribution})"
    bound = {"uniform": 1.0, "truncated_normal": TRUNCATE}.get(distribution)
    if bound is not None:
        # inside the support up to the 1e-9 relative read-back round-off
        assert np.max(np.abs(z)) <= bound * (1 + 1e-9), f"{what}: outside ±{bound}"
        # the extreme draw reaches the last band [b − t, b]: P(miss) = (1 − p_t)^n = e^-10
        p_band_per_t = 2.0 * float(d.pdf(bound))  # density of |u| just inside the bound
        t = 10.0 / (n * p_band_per_t)
        assert np.max(np.abs(z)) >= bound - t, f"{what}: never reaches ±{bound}"


@pytest.fixture(scope="module", params=SYMMETRIC_LAWS)
def sampled_study(request, tmp_path_factory):
    dist = request.param
    config = load_study(tmp_path_factory.mktemp(dist), dist)
    return dist, config, read_back(config.model, config.seed, config.samples)


def test_every_spread_reaches_the_model_with_its_law_spread_and_unit(sampled_study):
    dist, config, s = sampled_study
    assert config.samples == N and config.seed == SEED
    assert len(config.model.spreads) == len(SPREADS)  # every table became a spread
    for path, (spec, scale) in SPREADS.items():
        dev = deviations(s, path)
        scale = np.asarray(scale)
        assert dev.shape == (N, scale.size), path
        live = scale > 0
        # a zero tolerance leaves the coordinate exactly at its nominal
        assert np.all(dev[:, ~live] == 0.0), path
        z = dev[:, live] / scale[live]
        if spec.get("shared"):
            # one draw moves every wheel by the same amount
            np.testing.assert_allclose(z, z[:, :1].repeat(z.shape[1], 1), rtol=0, atol=1e-9)
            z = z[:, :1]
        else:
            # independent draws per coordinate: no correlation between wheels / axes
            # (|r| <= 5/√n, 5 standard errors of a correlation coefficient at r = 0)
            if z.shape[1] > 1:
                r = np.corrcoef(z.T)[np.triu_indices(z.shape[1], 1)]
                assert np.all(np.abs(r) <= Z / math.sqrt(N)), (path, r)
        check_law(z.ravel(), dist, f"{path} [{dist}]")
    # the sampled layouts stay valid frames (placement errors are applied exactly):
    # 1e-12 = float64 round-off of the trigonometric frame
    np.testing.assert_allclose(s["unit_R"], 1.0, atol=1e-12)
    np.testing.assert_allclose(s["unit_v"], 1.0, atol=1e-12)
    np.testing.assert_allclose(s["R_dot_v"], 0.0, atol=1e-12)
    nominal = config.model.nominal
    untouched = np.concatenate(
        [
            np.asarray(nominal.contact_damping),
            np.asarray(nominal.closure_stiffness),
            np.asarray(nominal.layout.race_offsets),
            np.asarray(nominal.shape.num_rollers),
        ]
    )
    assert np.all(s["untouched"] == untouched[None, :])


def test_reported_values_are_the_model_values(sampled_study):
    """The `values` the run reports (samples.csv, degrees for placement) are the parameters
    the model was built with: placement in degrees = the model's radians converted."""
    dist, config, s = sampled_study
    names = config.model.parameter_names()
    vals = s["values"]
    nom = nominal_expected()
    for path in SPREADS:
        canon = mc.canonical_path(path)
        cols = [k for k, nm in enumerate(names) if nm == canon or nm.startswith(canon + "[")]
        rep = vals[:, cols]
        if path.startswith("placement"):
            # reported in degrees; the model's angle in radians, converted here.
            # 1e-9 deg: round-off of the angle read-back through atan2/asin
            model_deg = np.degrees(nom[path] + deviations(s, path))
            np.testing.assert_allclose(wrap(np.radians(rep - model_deg)), 0.0, atol=1e-11)
        elif path == "sphere_inertia_scale":
            np.testing.assert_allclose(rep, 1.0 + deviations(s, path), rtol=1e-13)
        else:
            np.testing.assert_allclose(rep, nom[path] + deviations(s, path), rtol=1e-13)


def test_unit_of_placement_tolerance_in_a_single_wheel_move():
    """One wheel, one coordinate: a +1 σ azimuth variate of 0.5 deg turns the contact
    direction by exactly 0.5 deg (arccos of R̂₀·R̂₁ / cos φ for a move along the parallel)."""
    lay = aj.Layout.from_angles(
        np.radians([0.0, 120.0, 240.0]), np.radians([-40.0] * 3), np.zeros(3), sphere_radius=1.0
    )
    p = aj.make_params(lay, aj.WheelShape.standard(14.0, 0.4, 0.05, num_wheels=3))
    for path, tol in (("placement_azimuth_deg", 0.5), ("placement_latitude_deg", 0.7)):
        spread = mc.make_spread(p, path, distribution="uniform", absolute=[tol, 0.0, 0.0])
        model = mc.UncertaintyModel(p, (spread,))
        q = model.apply(jnp.array([1.0, 0.3, -0.4]))  # only wheel 0 has a tolerance
        R0, R1 = np.asarray(lay.contact_dirs), np.asarray(q.layout.contact_dirs)
        # angle subtended at the centre: along the meridian it is the latitude change; along
        # the parallel the chord spans 2 asin(cos φ sin(δ/2))
        ang = np.arccos(np.clip(R0[0] @ R1[0], -1, 1))
        lat0 = np.radians(-40.0)
        expected = (
            2 * np.arcsin(np.cos(lat0) * np.sin(np.radians(tol) / 2))
            if path == "placement_azimuth_deg"
            else np.radians(tol)
        )
        assert ang == pytest.approx(expected, rel=1e-9)  # 1e-9: arccos near 1 loses digits
        np.testing.assert_array_equal(R1[1:], R0[1:])


# --------------------------------------------------------------------------- sensitivities

# N_min = min_k N⁰_k with Σ N⁰ᵢ R̂ᵢ = F_ext + M_s g (eq. 3.37 at rest) is linear in the
# sphere mass and the preload vector (separately; M_s·g is bilinear, so g stays fixed), as
# long as the same wheel is the minimum in every sample (checked).
# A lateral nominal preload makes wheel 0 the least loaded by a wide margin (about 20 N
# against a metric spread of about 1 N).
LINEAR_PRELOAD = [-12.0, 0.0, -10.0]
LINEAR_SPREADS = {
    "sphere_mass": ({"relative_pct": 6.0}, None),
    "preload_n": ({"absolute": [0.5, 1.0, 1.5]}, None),
}


def _analytic_slopes(config):
    """∂N⁰/∂M_s and ∂N⁰/∂F_ext (wheels × 4) of the nominal layout, in NumPy."""
    lay = config.model.nominal.layout
    Rh = np.asarray(lay.contact_dirs)
    RT_inv = np.linalg.inv(Rh.T)
    dN_dM = RT_inv @ np.array(GRAVITY)
    N0 = RT_inv @ (np.array(LINEAR_PRELOAD) + SPHERE_MASS * np.array(GRAVITY))
    return N0, np.column_stack([dN_dM, RT_inv])


@pytest.mark.parametrize("distribution", SYMMETRIC_LAWS)
def test_gradient_contributions_add_up_to_the_sampled_std(tmp_path, distribution):
    n = 4000
    f = tmp_path / "linear.toml"
    text = study_toml(distribution, spreads=LINEAR_SPREADS, samples=n, preload=LINEAR_PRELOAD)
    cfg = tomllib.loads(text)
    cfg["montecarlo"]["sensitivities"] = True
    cfg["montecarlo"]["chunk_size"] = 1000
    f.write_text(text)
    assert load_toml(f) == tomllib.loads(text)  # the command's reader, same dict
    config = mcfg.config_from_dict(copy.deepcopy(cfg))
    res = mr.run_montecarlo(config, None, progress=False)
    s = res.summary
    name = "min_static_normal_force_n"
    N0, slopes = _analytic_slopes(config)
    k = int(np.argmin(N0))
    assert N0[k] > 0
    # the same wheel is the minimum in every sample: the metric is exactly linear
    sampled = read_back(config.model, config.seed, n)
    # the run drew these variates and reports these values: the laws checked on the
    # rebuilt samples above are those of the run
    order = np.argsort(res.index)
    np.testing.assert_array_equal(res.index[order], np.arange(n))
    np.testing.assert_array_equal(res.variates[order], sampled["u"])
    np.testing.assert_allclose(res.values[order], sampled["values"], rtol=1e-15, atol=0)
    assert np.all(res.status == 0)
    Rh = np.asarray(config.model.nominal.layout.contact_dirs)
    F = sampled["preload_n"] + sampled["sphere_mass"] * np.array(GRAVITY)
    N_all = np.linalg.solve(Rh.T[None], F[..., None])[..., 0]
    assert np.all(np.argmin(N_all, axis=1) == k)
    np.testing.assert_allclose(res.metric(name), N_all[:, k], rtol=1e-12)

    # each draw's contribution: slope × scale × std of the law (scipy), computed here
    sd = float(law(distribution).std())
    # (reports use the canonical path names: "preload", not the alias "preload_n")
    scales = {"sphere_mass": 0.06 * SPHERE_MASS, "preload[0]": 0.5, "preload[1]": 1.0}
    scales["preload[2]"] = 1.5
    col = {"sphere_mass": 0, "preload[0]": 1, "preload[1]": 2, "preload[2]": 3}
    rows = {r["parameter"]: r["gradient_std"] for r in s["importance"][name]}
    assert set(rows) == set(col)
    for p, j in col.items():
        expected = slopes[k, j] * scales[p] * sd
        # 1e-10: forward-mode derivative of a linear solve vs NumPy's inverse
        assert rows[p] == pytest.approx(expected, rel=1e-10, abs=1e-12), (p, distribution)
    pred = s["gradient_predicted_std"][name]
    assert pred == pytest.approx(math.sqrt(sum(v * v for v in rows.values())), rel=1e-12)
    # the prediction is the sampled std, within 5 standard errors of a sample std; the
    # metric is a sum of independent draws of laws with kurtosis <= 3, so its sample std has
    # a relative standard error <= 1/√(2(n−1)) (the normal case)
    std = s["metrics"][name]["std"]
    assert abs(std / pred - 1.0) <= Z / math.sqrt(2 * (n - 1)), (std, pred, distribution)


@pytest.mark.parametrize("distribution", mc.DISTRIBUTIONS)
def test_variate_std_is_the_std_of_the_law(distribution):
    """The spread that scales the contributions, against scipy's std of each law."""
    lay = aj.presets.atlas(np.radians(40.0))
    p = aj.make_params(lay, aj.WheelShape.standard(14.0, 0.4, 0.0758, num_wheels=3))
    for c in (1.0, TRUNCATE, 3.0):
        s = mc.make_spread(p, "sphere_mass", distribution=distribution, absolute=0.1, truncate=c)
        expected = {
            "normal": 1.0,
            "uniform": 1.0 / math.sqrt(3.0),
            "truncated_normal": float(st.truncnorm(-c, c).std()),
            "lognormal": 1.0,  # u = (value − nominal)/tolerance has std 1 by construction
        }[distribution]
        assert float(s.variate_std()) == pytest.approx(expected, rel=1e-12)


def test_ranks_and_spearman_with_ties_against_scipy():
    """Average ranks of tied values (pairs and triples) and Spearman's ρ on tied data equal
    SciPy's (rankdata is 1-based)."""
    import scipy.stats

    from atlasjax._montecarlo.model import rank, spearman

    x = np.array([3.0, 1.0, 1.0, 2.0, 5.0, 5.0, 5.0, 0.5, 2.0, 7.0])
    np.testing.assert_allclose(rank(x), scipy.stats.rankdata(x) - 1.0, rtol=0, atol=1e-12)
    y = np.random.default_rng(4).normal(size=x.size)
    rho = spearman(x[:, None], y[:, None])[0, 0]
    assert rho == pytest.approx(scipy.stats.spearmanr(x, y).statistic, abs=1e-12)
