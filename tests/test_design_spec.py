"""`atlasjax design`: from a specification to a sized platform (docs/design.md).

The statistics (order-statistic quantile bounds, Clopper–Pearson), the exact per-part
critical preload against plain evaluation of the kinetic-slip margin, a specification
whose design preload has a closed form, the design sheet's config run by `simulate` and
`montecarlo` with an independent Monte Carlo of its P(slip), and bad specifications."""

from __future__ import annotations

import math
import tomllib

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy import stats

import atlasjax as aj
from atlasjax.config import ConfigError

D = aj.design


# ---------------------------------------------------------------------------- statistics
@pytest.mark.parametrize("n,q", [(299, 0.99), (1000, 0.99), (20000, 0.99), (500, 0.9)])
def test_order_statistic_ranks_are_the_binomial_bounds(n, q):
    """X₍ₖ₎ is an upper 95 % bound on the q-quantile for the smallest k with
    P(Bin(n, q) ≤ k − 1) ≥ 0.95, and the lower rank mirrors it; too few draws give None."""
    k = D.upper_rank(n, q, 0.95)
    assert stats.binom.cdf(k - 1, n, q) >= 0.95 > stats.binom.cdf(k - 2, n, q)
    j = D.lower_rank(n, q, 0.95)
    assert stats.binom.sf(j - 1, n, q) >= 0.95 > stats.binom.sf(j, n, q)
    assert D.upper_rank(D.minimum_samples(0.99, 0.95) - 1, 0.99, 0.95) is None
    assert D.minimum_samples(0.99, 0.95) == 299


def test_order_statistic_bound_covers_the_quantile_at_its_confidence():
    """Over 2000 repeated samples of a known law the upper bound lies above the true
    quantile as often as P(Bin(n, q) ≤ k − 1) ≥ 95 % says (the bound is distribution-free;
    the discreteness of k makes it a little more than 95 %)."""
    rng = np.random.default_rng(0)
    q, n = 0.99, 600
    true = stats.norm.ppf(q)
    x = np.sort(rng.standard_normal((2000, n)), axis=1)
    k = D.upper_rank(n, q, 0.95)
    cover = np.mean(x[:, k - 1] >= true)
    exact = stats.binom.cdf(k - 1, n, q)
    assert exact >= 0.95
    assert abs(cover - exact) < 3 * math.sqrt(exact * (1 - exact) / 2000)


def test_clopper_pearson_interval():
    lo, hi = D.clopper_pearson(0, 10000)
    assert lo == 0.0 and hi == pytest.approx(1 - 0.025 ** (1 / 10000), rel=1e-9)
    lo, hi = D.clopper_pearson(84, 10000)
    assert lo < 0.0084 < hi and stats.binom.sf(83, 10000, lo) == pytest.approx(0.025, rel=1e-6)
    s = D.share(np.arange(100) < 3)
    assert (s["count"], s["samples"], s["share"]) == (3, 100, 0.03)


# ---------------------------------------------------------------------------- layouts
@pytest.mark.parametrize("wheel", ["standard", "mecanum"])
@pytest.mark.parametrize("n", [3, 4, 5])
def test_closed_form_layouts_are_isotropic(wheel, n):
    """Equally spaced wheels at the isotropic latitude: condition number of J is 1, the
    optimum of the optimiser's isotropy term; contacts below the equator."""
    lay = D.isotropic_layout(n, wheel, sphere_radius=1.22, wheel_radius=0.0758)
    s = np.linalg.svd(np.asarray(aj.jacobian(lay)), compute_uv=False)
    assert s.max() / s.min() == pytest.approx(1.0, abs=1e-12)
    assert np.all(np.asarray(lay.contact_dirs)[:, 2] < 0)
    expected = {"standard": 54.7356, "mecanum": 35.2644}[wheel]
    assert -math.degrees(D.isotropic_latitude(D.WHEEL_TYPES[wheel])) == pytest.approx(
        expected, abs=1e-4
    )


@pytest.mark.parametrize("wheel", ["standard", "mecanum"])
def test_closed_form_latitude_is_the_optimum_of_the_isotropy_term(wheel):
    """The optimiser's `isotropy` term (the Frobenius condition number of J⁻¹ against its
    isotropic value) is stationary at the closed-form latitude and larger on either side:
    the optimiser run per candidate would end where the closed form starts."""
    alpha = math.radians(D.WHEEL_TYPES[wheel])

    def kappa(lat):
        az = jnp.arange(4, dtype=float) * (jnp.pi / 2)
        lay = aj.Layout.from_angles(az, jnp.full(4, lat), jnp.zeros(4), roller_angles=alpha)
        m = aj.inverse_jacobian(lay)
        return jnp.linalg.norm(m) * jnp.linalg.norm(jnp.linalg.pinv(m)) / 3.0

    lat0 = D.isotropic_latitude(D.WHEEL_TYPES[wheel])
    assert float(kappa(lat0)) == pytest.approx(1.0, abs=1e-12)
    assert abs(float(jax.grad(kappa)(lat0))) < 1e-7
    assert kappa(lat0 - 0.05) > 1.0 + 1e-4 and kappa(lat0 + 0.05) > 1.0 + 1e-4


# ---------------------------------------------------------------------------- sizing
def _platform(wheel="standard", n=3, **kw):
    lay = D.isotropic_layout(n, wheel, sphere_radius=1.22, wheel_radius=0.0758)
    base = dict(sphere_mass=25.0, gravity=(0.0, 0.0, -9.81), friction=0.6)
    base.update(rolling_arm=5e-4, spin_lever=2e-3)
    base.update(kw)
    return aj.make_params(lay, **base)


def _model(p, friction_pct=10.0, shared=False):
    spreads = (
        aj.montecarlo.make_spread(
            p,
            "friction",
            distribution="truncated_normal",
            relative_pct=friction_pct,
            shared=shared,
        ),
        aj.montecarlo.make_spread(p, "placement_latitude_deg", absolute=0.5),
        aj.montecarlo.make_spread(p, "placement_tilt_deg", absolute=0.5),
        aj.montecarlo.make_spread(p, "sphere_mass", relative_pct=5.0),
    )
    return aj.montecarlo.UncertaintyModel(p, spreads)


@pytest.mark.parametrize(
    "wheel,n",
    # Mecanum × 4 repeats the check on another wheel type (about 12 s on 2 cores): slow set
    [("standard", 3), pytest.param("mecanum", 4, marks=pytest.mark.slow)],
)
def test_critical_preload_is_where_plain_evaluation_starts_to_hold(wheel, n):
    """A part holds at P ≥ P* and slips below it, by plain evaluation (static normal
    forces at F_ext = P û, `traction_forces`, `kinetic_slip_margin` over every case), with
    resistances that grow with the preload."""
    p = _platform(wheel, n)
    env = D.motion_envelope(2.0, 8.0, D.cube_directions(6))  # the cube faces: 42 cases
    model = _model(p)
    u = D.preload_direction(p.layout)
    key = jax.random.PRNGKey(3)
    idx = jnp.arange(64)
    P = np.asarray(D.sample_critical_preloads(model, env, u, key, idx))
    assert np.all(np.isfinite(P)) and np.all(P > 0)
    for f, slips in ((1.0 + 1e-6, False), (1.0 - 1e-6, True)):
        got = [
            bool(D.direct_slip(model.apply(model.draw(key, i)), env, u, P[i] * f)) for i in range(8)
        ]
        assert got == [slips] * 8


def test_worst_centre_of_mass_bounds_every_sampled_offset():
    """The analytic worst case over the centre-of-mass ball is reached: P* with an offset
    range r is at least P* of every offset of length r tried, and within 1 % of the best."""
    p = _platform(com_offset=(0.0, 0.0, 0.0))
    r = 0.03
    env0 = D.motion_envelope(2.0, 8.0, D.cube_directions(6))
    env = D.motion_envelope(2.0, 8.0, D.cube_directions(6), r)
    u = D.preload_direction(p.layout)
    worst = float(D.critical_preload(p, D.part_loads(p, env, u)))
    rng = np.random.default_rng(1)
    c = rng.standard_normal((400, 3))
    c = r * c / np.linalg.norm(c, axis=1, keepdims=True)

    def one(ci):
        q = aj.make_params(
            p.layout,
            sphere_mass=25.0,
            gravity=(0.0, 0.0, -9.81),
            friction=0.6,
            rolling_arm=5e-4,
            spin_lever=2e-3,
            com_offset=ci,
        )
        # the part's own offset enters the traction directly in the plain evaluation
        Pq = jnp.asarray(worst)
        return D.direct_slip(q, env0, u, Pq), D.direct_slip(q, env0, u, 0.99 * Pq)

    holds = [one(ci) for ci in c[:40]]
    assert not any(h[0] for h in holds)  # the worst-case preload holds every offset
    assert any(h[1] for h in holds)  # and 1 % less lets some offset slip


def test_design_preload_is_the_closed_form_quantile():
    """No gravity, no resistance, no centre-of-mass offset, one friction μ shared by the
    wheels, truncated-normal: P* = C/μ with C = max over cases and contacts of
    |λᵢ| / (sin αᵢ n_c,ᵢ), so the (1 − t)-quantile of P* is C / μ_t with μ_t the
    t-quantile of the law of μ. The design preload (an upper 95 % order-statistic bound)
    lies above it, a lower 95 % bound below it, and both within 3 %."""
    mu0, pct, c, t = 0.6, 10.0, 3.0, 0.01
    base = aj.make_params(aj.presets.atlas(), friction=mu0, sphere_mass=5.0)
    spec = D.DesignSpec(
        envelope=D.motion_envelope(1.0, 4.0, D.cube_directions(6)),
        slip_probability_max=t,
        wheel_types=("standard",),
        wheel_counts=(3,),
        samples=6000,
        verify_samples=2000,
        chunk_size=2000,
    )
    spread = {
        "friction": dict(distribution="truncated_normal", relative_pct=pct, truncate=c, shared=True)
    }

    def spreads_for(p):
        return [aj.montecarlo.make_spread(p, k, **v) for k, v in spread.items()]

    res = D.run_design(base, spreads_for, spec)
    chosen = res["chosen"]
    p = res["params"][chosen["label"]]
    # C from the physics functions alone
    u = D.preload_direction(p.layout)
    # eq. 3.37 for three wheels: Σ Nᵢ R̂ᵢ = P û
    nc = np.linalg.solve(np.asarray(p.layout.contact_dirs).T, np.asarray(u))
    env = spec.envelope
    q0 = jnp.array([1.0, 0.0, 0.0, 0.0])
    lam = jax.vmap(lambda om, omd: aj.traction_forces(p, q0, om, omd, jnp.zeros(3)))(
        env.omega, env.omega_dot
    )
    C = float(jnp.max(jnp.abs(lam) / (jnp.sin(p.layout.roller_angles) * nc)))
    Phi = stats.norm.cdf
    z_t = stats.norm.ppf(Phi(-c) + t * (Phi(c) - Phi(-c)))
    closed = C / (mu0 * (1.0 + pct / 100.0 * z_t))
    assert chosen["critical_preload_n"]["nominal_part"] == pytest.approx(C / mu0, rel=1e-9)
    P = np.sort(
        np.asarray(
            D.sample_critical_preloads(
                D_model(p, spreads_for(p)), env, u, jax.random.PRNGKey(0), jnp.arange(6000)
            )
        )
    )
    lo = P[D.lower_rank(6000, 1 - t, 0.95) - 1]
    assert lo <= closed <= chosen["preload_n"]
    assert chosen["preload_n"] == pytest.approx(closed, rel=0.03)
    # the independent check of the sheet agrees with the requirement
    v = chosen["verification"]["slip"]
    assert v["low"] <= t


def D_model(p, spreads):  # noqa: N802
    return aj.montecarlo.UncertaintyModel(p, tuple(spreads))


# ---------------------------------------------------------------------------- the command
SMALL_SPEC = """
preset = "atlas"
[platform]
gravity_m_per_s2 = [0.0, 0.0, -9.81]
friction = 0.6
rolling_arm_m = 5.0e-4
[spec.payload]
mass_kg = 20.0
com_offset_max_m = 0.0
[spec.motion]
speed_rad_s = 2.0
acceleration_rad_s2 = 8.0
directions = 6
[spec.choices]
wheel_types = ["standard"]
wheel_counts = [3, 4]
[spec.sizing]
samples = 4000
verify_samples = 4000
chunk_size = 2000
[montecarlo.parameters.friction]
distribution = "truncated_normal"
relative_pct = 10.0
[montecarlo.parameters.placement_tilt_deg]
absolute = 0.5
"""


@pytest.fixture(scope="module")
def sheet(tmp_path_factory):
    out = tmp_path_factory.mktemp("design")
    cfg = aj.config.resolve(tomllib.loads(SMALL_SPEC))
    summary = D.run_design_case(cfg, out)
    return out, summary


def test_design_sheet_is_written_from_the_numbers(sheet):
    out, s = sheet
    assert {"summary.json", "report.md", "design.toml"} <= {f.name for f in out.iterdir()}
    chosen = next(c for c in s["candidates"] if c["label"] == s["chosen"])
    text = (out / "report.md").read_text()
    assert f"{chosen['preload_n']:.6g} N" in text
    assert f"{chosen['motor_torque_n_m']:.6g} N m" in text
    v = chosen["verification"]["slip"]
    assert f"{v['count']} of {v['samples']}" in text
    assert [c["label"] for c in s["candidates"]] == sorted(
        [c["label"] for c in s["candidates"]],
        key=lambda lab: next(c["preload_n"] for c in s["candidates"] if c["label"] == lab),
    )
    assert s["price"]["preload_n"] == pytest.approx(
        chosen["preload_n"] - chosen["nominal"]["preload_n"]
    )


def test_design_toml_is_a_config_every_command_builds(sheet):
    """The sheet's config resolves for simulate and montecarlo, carries the design preload,
    and an independent Monte Carlo of it (its own tolerance model, another seed, plain
    evaluation of the slip margin) reproduces the sheet's P(slip) within the interval."""
    out, s = sheet
    chosen = next(c for c in s["candidates"] if c["label"] == s["chosen"])
    cfg = aj.config.load_config(out / "design.toml").build()
    assert cfg.params.num_wheels == chosen["num_wheels"]
    P = float(jnp.linalg.norm(cfg.params.preload))
    assert P == pytest.approx(chosen["preload_n"], rel=1e-12)
    mcc = aj.montecarlo.config_from_dict(cfg)
    # the sheet's own envelope (SMALL_SPEC: 2 rad/s, 8 rad/s², the 6 cube directions, no
    # centre-of-mass range, which `direct_slip` needs)
    env = D.motion_envelope(2.0, 8.0, D.cube_directions(6))
    u = cfg.params.preload / P
    n = 4000
    slips = np.asarray(
        D.sample_direct_slip(mcc.model, env, u, P, jax.random.PRNGKey(11), jnp.arange(n))
    )
    v = chosen["verification"]["slip"]
    lo, hi = D.clopper_pearson(int(slips.sum()), n)
    assert v["low"] <= slips.mean() <= v["high"]  # reproduces the sheet's P(slip)
    assert lo <= 0.01 and v["low"] <= 0.01  # and meets the requirement within its interval
    assert hi > 0


@pytest.mark.slow
def test_design_toml_runs_simulate_and_montecarlo(sheet, tmp_path):
    out, _ = sheet
    cfg = aj.config.load_config(out / "design.toml")
    run = aj.run_simulation_case(cfg, tmp_path / "sim")
    assert run is not None
    mcc = aj.montecarlo.config_from_dict(cfg, samples=8, chunk_size=8)
    res = aj.montecarlo.run_montecarlo(mcc, tmp_path / "mc", progress=False)
    assert res.summary["failures"]["count"] == 0


@pytest.mark.slow
def test_chance_constraint_against_plain_sampling_of_1e5_parts():
    """The design preload sized on 2·10⁴ parts, judged by plain evaluation of 10⁵ other
    parts: the share that slips is at most the target within its interval, and it is
    exactly the share whose critical preload exceeds the design preload."""
    p = _platform("standard", 3)
    spec = D.DesignSpec(
        envelope=D.motion_envelope(2.0, 8.0, D.cube_directions(14)),
        wheel_types=("standard",),
        wheel_counts=(3,),
        samples=20000,
        verify_samples=2000,
        chunk_size=2000,
    )
    spreads = list(_model(p).spreads)
    res = D.run_design(p, lambda q: spreads, spec)
    c = res["chosen"]
    model = aj.montecarlo.UncertaintyModel(res["params"][c["label"]], tuple(spreads))
    u = D.preload_direction(model.nominal.layout)
    n, key = 100_000, jax.random.PRNGKey(99)
    (S,) = D.chunked(D.sample_direct_slip, n, 5000, model, spec.envelope, u, c["preload_n"], key)
    (Pv,) = D.chunked(D.sample_critical_preloads, n, 5000, model, spec.envelope, u, key)
    assert np.array_equal(S, Pv > c["preload_n"])
    lo, hi = D.clopper_pearson(int(S.sum()), n)
    assert lo <= 0.01


# ---------------------------------------------------------------------------- bad specs
def _spec_error(extra: dict, match: str):
    cfg = tomllib.loads(SMALL_SPEC)
    for table, vals in extra.items():
        d = cfg
        for part in table.split("."):
            d = d.setdefault(part, {})
        d.update(vals)
    with pytest.raises(ConfigError, match=match):
        D.run_design_case(aj.config.resolve(cfg), "/nonexistent/never-written")


@pytest.mark.parametrize(
    "extra,match",
    [
        (
            {"spec.requirements": {"slip_probability_max": 0.0}},
            r"\[spec.requirements\] `slip_probability_max` must lie strictly between 0 and 1",
        ),
        (
            {"spec.requirements": {"slip_probability_max": 1.0}},
            r"\[spec.requirements\] `slip_probability_max` must lie strictly between 0 and 1",
        ),
        (
            {"spec.choices": {"wheel_types": ["omni"]}},
            r"\[spec.choices\] `wheel_types 1` must be one of 'standard', 'mecanum', got 'omni'",
        ),
        ({"spec.choices": {"wheel_counts": [2]}}, r"`wheel_counts.*at least 3"),
        ({"spec.sizing": {"samples": 200}}, r"\[spec.sizing\] `samples` = 200.*at least 299"),
        ({"spec.sizing": {"verify_seed": 0}}, r"\[spec.sizing\] `verify_seed` must differ"),
        ({"spec.motion": {"directions": 7}}, r"\[spec.motion\] `directions`"),
        ({"spec.payload": {"mass_kg": -1.0}}, r"\[spec.payload\] `mass_kg` must be non-neg"),
        ({"spec": {"speed": 1.0}}, r"unknown key\(s\) 'speed' in \[spec\]"),
        (
            {"spec.requirements": {"vibration_probability_max": 0.01}},
            r"`vibration_probability_max` needs `vibration_peak_max_m`",
        ),
        (
            {
                "spec.requirements": {
                    "vibration_probability_max": 0.01,
                    "vibration_peak_max_m": 1e-3,
                },
                "spec.sizing": {"vibration_samples": 100},
            },
            r"\[spec.sizing\] `vibration_samples` = 100.*at least 299",
        ),
        ({"platform": {"friction": [0.6, 0.6, 0.6]}}, r"\[platform\] `friction`.*one number"),
    ],
)
def test_bad_specifications_name_the_key(extra, match):
    _spec_error(extra, match)


# runs a whole design before it refuses (about 35 s on 2 cores): slow set; the schema's
# refusals of bad specifications stay in the default run (test_bad_specifications_name_the_key)
@pytest.mark.slow
def test_unreachable_acceleration_names_the_motor_limit_and_the_envelope():
    """A motor too weak for the envelope's acceleration: no candidate meets the spec, the
    error names both keys (after sizing, in seconds)."""
    _spec_error(
        {
            "spec.requirements": {"motor_torque_max_n_m": 0.5},
            "spec.sizing": {"samples": 400, "verify_samples": 400, "chunk_size": 400},
        },
        r"motor_torque_max_n_m` = 0.5.*acceleration_rad_s2",
    )


# ---------------------------------------------------------------------------- the study
def test_docs_quote_the_kept_robust_preload_study(load_script):
    """docs/design.md's block is the rendering of the kept docs/robust_preload.json, and the
    kept study says what the docs claim: every robust preload within 1 % on its interval."""
    import json
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    m = load_script("optimize/robust_preload.py")
    kept = json.loads((root / "docs" / "robust_preload.json").read_text())
    text = (root / "docs" / "design.md").read_text()
    assert m.quoted(text, kept) == text, "run python optimize/robust_preload.py --keep"
    assert kept["check_samples"] >= 10_000 and kept["check_seed"] != kept["sizing_seed"]
    assert all(r["robust_slip"]["low"] <= 0.01 for r in kept["rows"])
    assert D.upper_rank(20000, 0.99, 0.95) == 19824  # the docs' rank of the default


@pytest.mark.slow
def test_vibration_requirement_refuses_and_names_the_key():
    """A vibration limit below what the design reaches is refused, naming the key."""
    small = {
        "spec.sizing": {"samples": 400, "verify_samples": 400, "chunk_size": 400},
        "spec.choices": {"wheel_counts": [3]},
    }
    _spec_error(
        {**small, "spec.requirements": {"vibration_peak_max_m": 1e-9}},
        r"vibration_peak_max_m` = 1e-09",
    )


def test_cli_design_writes_the_sheet_and_refuses_bad_specs(tmp_path):
    """`atlasjax design --config F --json` prints the summary and writes the sheet; a bad
    specification exits 2 with the key in the message."""
    import contextlib
    import io
    import json

    from atlasjax.cli import main

    f = tmp_path / "spec.toml"
    text = SMALL_SPEC.replace("samples = 4000", "samples = 400").replace(
        "wheel_counts = [3, 4]", "wheel_counts = [3]"
    )
    f.write_text(text)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["design", "--config", str(f), "--out", str(tmp_path / "o"), "--json"])
    assert rc == 0, err.getvalue()
    s = json.loads(out.getvalue())
    assert s["chosen"] == "3 standard wheels" and (tmp_path / "o" / "design.toml").exists()
    f.write_text(text.replace("[spec.sizing]", "[spec.sizing]\nseed = 1"))
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(["design", "--config", str(f), "--out", str(tmp_path / "o2")])
    assert rc == 2 and "`verify_seed` must differ" in err.getvalue()


@pytest.mark.parametrize(
    "table", ["spec.payload", "spec.motion", "spec.requirements", "spec.choices", "spec.sizing"]
)
def test_every_spec_key_with_a_wrong_value_is_a_config_error_or_valid(table):
    """Each `[spec.*]` key set to each wrong value (and the wrong values of
    tests/test_config.py): building the study's `DesignSpec` succeeds or raises
    `ConfigError`, never another exception."""
    import contextlib

    from atlasjax._config import schema

    failures = []
    wrong = [-1.0, "x", [1.0, 2.0], 1e300, 0, True, [[1.0]], 0.5, [], ["standard", 3]]
    for key in schema.TABLES[table].model_fields:
        for value in wrong:
            cfg = tomllib.loads(SMALL_SPEC)
            cfg.setdefault("spec", {}).setdefault(table.split(".")[1], {})[key] = value
            try:
                with contextlib.suppress(ConfigError):
                    D.spec_from_config(aj.config.resolve(cfg))
            except Exception as e:  # noqa: BLE001 (the point of the test)
                failures.append(f"[{table}] {key} = {value!r}: {type(e).__name__}: {e}")
    assert not failures, "\n".join(failures)


def test_a_normal_force_drop_proportional_to_the_preload_response_shifts_p_star_exactly():
    """With the drop r = δ n_c (per wheel) the friction capacity is that of a preload δ
    lower, so the nominal part's P* grows by exactly δ, and every part's by about δ
    (resistances keep the static N)."""
    p = _platform("standard", 3, rolling_arm=0.0, spin_lever=0.0)
    env = D.motion_envelope(2.0, 8.0, D.cube_directions(6))  # the cube faces: 42 cases
    u = D.preload_direction(p.layout)
    model = _model(p)
    key, idx = jax.random.PRNGKey(5), jnp.arange(32)
    P0 = np.asarray(D.sample_critical_preloads(model, env, u, key, idx))
    nc = D.part_loads(p, env, u).nc
    delta = 12.5
    P1 = np.asarray(D.sample_critical_preloads(model, env, u, key, idx, ripple=delta * nc))
    # the parts' own n_c differ from the nominal's (placement errors): δ to first order
    assert np.all(P0 > 0)
    np.testing.assert_allclose(P1 - P0, delta, rtol=5e-2)
    loads = D.part_loads(p, env, u, delta * nc)
    P_nom1 = float(D.critical_preload(p, loads))
    P_nom0 = float(D.critical_preload(p, D.part_loads(p, env, u)))
    assert P_nom1 - P_nom0 == pytest.approx(delta, rel=1e-10)


@pytest.mark.slow
def test_vibration_ripple_raises_the_preload_and_is_reported(tmp_path):
    """`[spec.sizing] vibration_ripple = true`: each wheel's worst-phase normal-force drop
    (F22) enters the slip test; the design preload grows and the sheet says so."""
    text = SMALL_SPEC.replace("wheel_counts = [3, 4]", "wheel_counts = [3]")
    off = D.run_design_case(aj.config.resolve(tomllib.loads(text)), tmp_path / "off")
    on_text = text.replace("[spec.sizing]", "[spec.sizing]\nvibration_ripple = true")
    on = D.run_design_case(aj.config.resolve(tomllib.loads(on_text)), tmp_path / "on")
    c0, c1 = off["candidates"][0], on["candidates"][0]
    assert c1["preload_n"] > c0["preload_n"]
    assert all(r >= 0 for r in c1["normal_force_ripple_n"]) and max(c1["normal_force_ripple_n"]) > 0
    assert "Roller-gap ripple" in (tmp_path / "on" / "report.md").read_text()


# ---------------------------------------------------------------------------- vibration
def test_the_vibration_requirement_over_the_parts_is_their_order_statistic():
    """`vibration_probability_max`: every part's worst-phase peak over the envelope's
    speeds, driven at the nominal layout's commanded speeds, equals `worst_phase_vibration`
    of that part evaluated alone; the requirement is met exactly when the distribution-free
    bound on the (1 − t_v)-quantile of the sizing parts is at most the limit; the
    independent parts give the share above it with its interval."""
    from atlasjax._montecarlo.model import UncertaintyModel, make_spread

    cfg = aj.config.resolve(tomllib.loads(SMALL_SPEC))
    # two speeds (x, y) only: each speed is a worst-phase table per part, and the
    # identities checked here hold speed by speed
    env = D.motion_envelope(2.0, 8.0, np.eye(3)[:2])
    nominal = D.candidate_params(cfg.params, "standard", 3, D.DesignSpec(envelope=env))
    spreads = (make_spread(nominal, "roundness", relative_pct=10.0),)
    kw = dict(envelope=env, vibration_samples=80, chunk_size=40, vibration_probability_max=0.05)
    probe = D.vibration_over_parts(nominal, spreads, D.DesignSpec(vibration_peak_max=1.0, **kw))
    bound = probe["sizing"]["peak_m"]
    assert probe["meets"] and bound["samples"] == 80
    assert bound["rank"] == D.upper_rank(80, 0.95, 0.95)
    # each part's peak, evaluated alone
    model = UncertaintyModel(nominal, spreads)
    om = np.unique(np.round(np.asarray(env.omega), 12), axis=0)
    om = om[np.linalg.norm(om, axis=1) > 0]
    w = np.stack([np.asarray(aj.inverse_kinematics(nominal.layout, jnp.asarray(o))) for o in om])
    key = jax.random.PRNGKey(0)
    peaks = np.asarray(D.sample_vibration_peaks(model, jnp.asarray(w), key, jnp.arange(80)))
    one = jax.jit(lambda p, wi: aj.worst_phase_vibration(p, wi).peak_m)
    for i in (0, 41):
        part = model.apply(model.draw(key, i))
        direct = max(float(one(part, jnp.asarray(wi))) for wi in w)
        assert peaks[i] == pytest.approx(direct, rel=1e-12)
    assert bound["upper"] == pytest.approx(np.sort(peaks)[bound["rank"] - 1], rel=1e-12)
    assert np.ptp(peaks) > 0.05 * np.median(peaks)  # the roundness spread matters
    # a limit at the median is not met (the bound lies above it); the share above it on the
    # independent parts comes with its interval
    med = float(np.median(peaks))
    assert bound["upper"] > med
    tight = D.vibration_over_parts(nominal, spreads, D.DesignSpec(vibration_peak_max=med, **kw))
    assert not tight["meets"] and tight["sizing"]["peak_m"] == bound
    check = tight["verification"]["above_max"]
    assert tight["verification"]["seed"] == 1 and check["samples"] == 80
    assert 0 < check["count"] < 80 and check["low"] <= check["share"] <= check["high"]
    with pytest.raises(ValueError, match="needs `vibration_peak_max`"):
        D.DesignSpec(envelope=env, vibration_probability_max=0.05)
    with pytest.raises(ValueError, match="at least 59 are needed"):
        D.DesignSpec(vibration_peak_max=1.0, **{**kw, "vibration_samples": 50})


# a whole design with the parts' vibration (about a minute on 2 cores): slow set; the
# default run checks the requirement's statistics (the test above) and its config errors
@pytest.mark.slow
def test_a_design_with_a_probabilistic_vibration_requirement_writes_it_on_the_sheet(tmp_path):
    text = SMALL_SPEC.replace("wheel_counts = [3, 4]", "wheel_counts = [3]")
    text = text.replace(
        "[spec.sizing]",
        "[spec.requirements]\nvibration_peak_max_m = 0.05\nvibration_probability_max = 0.05\n"
        "[spec.sizing]\nvibration_samples = 100",
    )
    s = D.run_design_case(aj.config.resolve(tomllib.loads(text)), tmp_path)
    chosen = next(c for c in s["candidates"] if c["label"] == s["chosen"])
    vp = chosen["vibration_parts"]
    assert vp["meets"] and vp["sizing"]["peak_m"]["upper"] <= 0.05
    report = (tmp_path / "report.md").read_text()
    assert "Vibration of the built parts" in report
    assert f"{vp['verification']['above_max']['count']} of 100" in report
    assert s["spec"]["vibration_probability_max"] == 0.05
