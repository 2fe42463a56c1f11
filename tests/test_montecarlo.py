"""Monte Carlo over tolerances: determinism, devices, resume, statistics, failures.

All simulation-backed tests share one short scenario (0.05 s simulated, chunk 8) so they
reuse one compilation in this process; the 4-device run happens in a subprocess (XLA_FLAGS
must be set before jax is imported) started first so that it compiles concurrently.
"""

from __future__ import annotations

import copy
import json
import math
import os
import subprocess
import sys
import tomllib
from pathlib import Path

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
from atlasjax.cli import main as cli_main

REPO = Path(__file__).resolve().parents[1]
SAMPLES = 22  # not a multiple of the chunk: the last chunk is padded
CHUNK = 8


def study_dict(**sections) -> dict:
    """The built-in default study, shortened: 0.05 s simulated, 22 samples, chunk 8."""
    d = copy.deepcopy(mcfg.default_config_dict())
    d["montecarlo"].update(samples=SAMPLES, chunk_size=CHUNK, sensitivities=False, seed=7)
    d["montecarlo"]["run"].update(t_end_s=0.05)
    for name, table in sections.items():
        d.setdefault(name, {}).update(table)
    return d


CHILD = r"""
import json, sys
import numpy as np
import jax
import atlasjax as aj
from atlasjax._montecarlo import run as mr
from atlasjax import montecarlo as mcfg
cfg = json.load(open(sys.argv[1]))
out = {"device_count": jax.device_count()}
for chunk in (6, 8):   # 6 is padded to 8 = 2 samples per device
    res = mr.run_montecarlo(mcfg.config_from_dict(cfg, chunk_size=chunk), None, progress=False)
    np.savez(sys.argv[2] + f"_{chunk}.npz", index=res.index, variates=res.variates,
             values=res.values, metrics=res.metrics, status=res.status)
    out[f"padded_{chunk}"] = res.summary["timing"]["padded_chunk"]
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def four_device_child(tmp_path_factory):
    """Start the 4-device run in a subprocess now; the test collects it."""
    d = tmp_path_factory.mktemp("mc4")
    cfg_path = d / "cfg.json"
    cfg_path.write_text(json.dumps(study_dict()))
    env = dict(os.environ)
    # multi_thread_eigen and 1 OpenBLAS thread: see the XLA:CPU note in docs/montecarlo.md
    env["XLA_FLAGS"] = (
        env.get("XLA_FLAGS", "")
        + " --xla_force_host_platform_device_count=4 --xla_cpu_multi_thread_eigen=false"
    ).strip()
    env["JAX_PLATFORMS"] = "cpu"
    env["OPENBLAS_NUM_THREADS"] = "1"
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(cfg_path), str(d / "res")],
        env=env,
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    return proc, d


@pytest.fixture(scope="module")
def reference_run():
    """The uninterrupted single-device run of the shortened default study."""
    return mr.run_montecarlo(mcfg.config_from_dict(study_dict()), None, progress=False)


def test_four_devices_equal_single_device(four_device_child, reference_run, same_bits):
    proc, d = four_device_child
    ref = reference_run
    out, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err[-3000:]
    info = json.loads(out.strip().splitlines()[-1])
    assert info["device_count"] == 4
    assert info["padded_6"] == 8 and info["padded_8"] == 8
    assert ref.complete and ref.summary["timing"]["devices"] == 1
    np.testing.assert_array_equal(ref.index, np.arange(SAMPLES))
    for chunk in (6, 8):
        with np.load(d / f"res_{chunk}.npz") as z:
            np.testing.assert_array_equal(z["index"], ref.index)
            # the draws are bitwise identical (fold_in(key, i) per sample) ...
            same_bits(z["variates"], ref.variates)
            same_bits(z["values"], ref.values)
            np.testing.assert_array_equal(z["status"], ref.status)
            # ... and the metrics equal to round-off (XLA may pick other kernels for another
            # batch shape; 1e-12 relative is ~4 ulp-level orders above float64 eps)
            np.testing.assert_allclose(z["metrics"], ref.metrics, rtol=1e-12, atol=1e-18)
    assert np.all(ref.status == 0)
    assert np.all(np.isfinite(ref.metrics))
    # the sample really is spread: placement errors move ξ, stiffness/η move the peak
    j = ref.metric_names.index("peak_displacement_m")
    assert np.std(ref.metrics[:, j]) > 0


def test_resume_after_interruption(tmp_path, reference_run):
    config = mcfg.config_from_dict(study_dict())
    out = tmp_path / "run"
    seen = []

    def kill_after_two(done, total):
        seen.append(done)
        if len(seen) == 2:
            raise mr.StopRun  # as if killed right after the second checkpoint

    part = mr.run_montecarlo(config, out, progress=False, on_chunk=kill_after_two)
    assert not part.complete and seen == [8, 16]
    assert not (out / "summary.json").exists()
    ck = mr.load_checkpoint(out, config)
    np.testing.assert_array_equal(ck["index"], np.arange(16))
    # a kill in the middle of writing the next part leaves only a temporary file
    (out / "checkpoint" / "part_000002.npz.tmp").write_bytes(b"\x00garbage")
    full = mr.run_montecarlo(config, out, resume=True, progress=False)
    assert full.complete
    np.testing.assert_array_equal(full.index, np.arange(SAMPLES))  # all, each exactly once
    parts = sorted((out / "checkpoint").glob("part_*.npz"))
    idx = np.concatenate([np.load(p)["index"] for p in parts])
    assert len(idx) == SAMPLES and len(np.unique(idx)) == SAMPLES
    assert full.summary["timing"]["evaluated"] == SAMPLES - 16
    np.testing.assert_array_equal(full.variates, reference_run.variates)
    np.testing.assert_array_equal(full.metrics, reference_run.metrics)
    with np.load(out / "samples.npz") as z:
        np.testing.assert_array_equal(z["index"], np.arange(SAMPLES))
    # resuming a finished run evaluates nothing; another study is refused
    again = mr.run_montecarlo(config, out, resume=True, progress=False, write_files=False)
    assert again.summary["timing"]["evaluated"] == 0
    np.testing.assert_array_equal(again.metrics, reference_run.metrics)
    other = mcfg.config_from_dict(study_dict(montecarlo={"seed": 8}))
    with pytest.raises(ConfigError, match="different study"):
        mr.run_montecarlo(other, out, resume=True, progress=False)


def _spreads(d):
    return d["montecarlo"]["parameters"]


def kinematic_study(**sections):
    d = study_dict(**sections)
    d["montecarlo"]["simulate"] = False
    return d


def test_deterministic_regardless_of_chunk_size(reference_run, same_bits):
    """The draws depend on (seed, sample index) only: a kinematics-only run with chunk 7
    draws exactly the samples of the simulation run with chunk 8 (another program, another
    batch shape) and gives the same kinematic metrics."""
    config = mcfg.config_from_dict(kinematic_study(), chunk_size=7)
    run = mr.run_montecarlo(config, None, progress=False)
    ref = reference_run
    # equal bits as users compile; under the suite's fast emitters (tests/conftest.py) the
    # two batch shapes round the draws' transform apart: 21 of 572 variates, by ≤ 4.4e-16
    same_bits(run.variates, ref.variates)
    same_bits(run.values, ref.values)
    k = len(mc.KINEMATIC_METRICS)
    assert run.metric_names == ref.metric_names[:k]
    np.testing.assert_allclose(run.metrics, ref.metrics[:, :k], rtol=1e-13, atol=1e-18)
    # the first samples of a longer run are the same samples
    longer = mr.run_montecarlo(
        mcfg.config_from_dict(kinematic_study(), chunk_size=7, samples=30), None, progress=False
    )
    same_bits(longer.variates[:SAMPLES], ref.variates)
    # another seed, other samples
    other = mr.run_montecarlo(
        mcfg.config_from_dict(kinematic_study(), chunk_size=7, seed=8), None, progress=False
    )
    assert not np.any(other.variates == ref.variates)


def test_zero_tolerance_gives_the_nominal(reference_run):
    d = study_dict()
    for spec in d["montecarlo"]["parameters"].values():
        for k in ("absolute", "relative_pct"):
            if k in spec:
                spec[k] = 0.0
    config = mcfg.config_from_dict(d)
    res = mr.run_montecarlo(config, None, progress=False)
    nominal = config.model.nominal
    np.testing.assert_array_equal(res.values, np.broadcast_to(res.values[0], res.values.shape))
    # atol: the nominal tilts are atan2 round-off (~1e-15 deg) around 0
    np.testing.assert_allclose(
        res.values[0], np.asarray(config.model.nominal_values()), rtol=1e-12, atol=1e-12
    )
    # the metrics through the public API, computed independently of the Monte Carlo code
    w = jnp.array([0.1, 1.2, 0.9])
    sim = jax.jit(
        lambda p: aj.simulate(
            p, aj.constant_speed_drive(w), 0.05, dt=1e-3, substeps=10, save_history=False
        )
    )(nominal)
    J = aj.jacobian(nominal.layout)
    expected = {
        "slip_indicator": 0.0,
        "transmission_effectiveness": aj.transmission_effectiveness(nominal.layout, w),
        "sigma_min": np.linalg.svd(np.asarray(J), compute_uv=False)[-1],
        "min_static_normal_force_n": np.min(np.asarray(aj.static_normal_forces(nominal))),
        "peak_displacement_m": sim.peak_displacement_m,
        "peak_elastic_displacement_m": sim.peak_elastic_displacement_m,
        "required_preload_n": sim.required_preload_n,
        "min_slip_margin_n": sim.min_slip_margin_n,
    }
    assert set(expected) == set(res.metric_names)
    for name, v in expected.items():
        # 1e-10: vmapped vs single evaluation and eigvalsh vs SVD for sigma_min
        np.testing.assert_allclose(res.metric(name), float(v), rtol=1e-10, atol=1e-15)
    assert np.all(res.status == 0)
    s = res.summary["metrics"]["peak_displacement_m"]
    assert s["quantiles"]["5%"] == s["quantiles"]["95%"]
    # every spread is zero: Spearman is undefined (null), never a fake number
    assert all(r["spearman"] is None for r in res.summary["importance"]["peak_displacement_m"])
    assert float(sim.peak_displacement_m) > 0  # a non-trivial nominal


def test_gradient_predicted_std_matches_sampled_std_for_a_linear_metric():
    """Static normal forces are linear in the sphere mass (Σ Nᵢ R̂ᵢ = M_s g, eq. 3.37): the
    sampled spread must match the first-order (gradient) prediction."""
    n = 400
    d = kinematic_study(
        montecarlo={"samples": n, "chunk_size": 200, "sensitivities": True},
        platform={"gravity_m_per_s2": [0.0, 0.0, -9.81]},
    )
    d["montecarlo"]["parameters"] = {
        "sphere_mass": {"distribution": "normal", "relative_pct": 5.0},
        "friction": {"distribution": "uniform", "relative_pct": 10.0},
        "roundness": {"distribution": "truncated_normal", "absolute": 0.02, "truncate": 1.5},
    }
    config = mcfg.config_from_dict(d)
    res = mr.run_montecarlo(config, None, progress=False)
    s = res.summary
    name = "min_static_normal_force_n"
    N0 = s["nominal"]["metrics"][name]
    assert N0 > 0
    # analytic: N_min = M_s · (N_min / M_s), so ∂N/∂u = N_min · 5 %
    pred = s["gradient_predicted_std"][name]
    assert pred == pytest.approx(N0 * 0.05, rel=1e-10)
    m = res.parameter("sphere_mass")
    y = res.metric(name)
    # exactly linear: sample std of the metric = |slope| × sample std of the parameter
    np.testing.assert_allclose(np.std(y), N0 / 5.0 * np.std(m), rtol=1e-10)
    # and the sampled std matches the predicted one within sampling error (std of the sample
    # std of a normal ≈ σ/√(2(n−1)); 4 of those)
    assert abs(np.std(y, ddof=1) / pred - 1) < 4 / math.sqrt(2 * (n - 1))
    # only the mass matters for it, by both importance measures
    top = s["importance"][name][0]
    assert top["parameter"] == "sphere_mass" and top["spearman"] == pytest.approx(1.0)
    # the other laws: uniform within ±10 %, std = half-width/√3; truncated within ±1.5 σ
    mu = res.values[:, [res.parameter_names.index(f"friction[{i}]") for i in range(3)]]
    assert np.all(np.abs(mu / 0.9 - 1) <= 0.1) and np.min(np.abs(mu / 0.9 - 1)) < 0.01
    assert np.std(mu) / 0.9 == pytest.approx(0.1 / math.sqrt(3), rel=0.1)
    eta = res.values[:, [res.parameter_names.index(f"roundness[{i}]") for i in range(3)]]
    assert np.all(np.abs(eta - 0.4485) <= 1.5 * 0.02 + 1e-15)
    std_tn = float(mc.truncated_normal_std(1.5))
    assert np.std(eta) == pytest.approx(0.02 * std_tn, rel=0.1)
    # μ, η move nothing kinematic or static: zero gradient contributions
    assert s["importance_by_parameter"][name]["friction"]["gradient_std"] == 0.0


def test_redundant_layout_slip_indicator():
    """Six-wheel orthogonal layout: the nominal slip indicator is the
    thesis' S = 0.52 for ω = (1, 1, 1, 1.5, 1.5, 1.5) (eqs. 2.35-2.36), and placement
    errors spread it."""
    d = {
        "montecarlo": {
            "samples": 12,
            "chunk_size": 12,
            "seed": 1,
            "sensitivities": True,
            "simulate": False,
            "parameters": {"placement_tilt_deg": {"distribution": "normal", "absolute": 1.0}},
        },
        "layout": {"preset": "orthogonal6"},
        "drive": {"constant": [1.0, 1.0, 1.0, 1.5, 1.5, 1.5]},
    }
    res = mr.run_montecarlo(mcfg.config_from_dict(d), None, progress=False)
    s = res.summary
    assert s["nominal"]["metrics"]["slip_indicator"] == pytest.approx(0.52, abs=0.005)
    S = res.metric("slip_indicator")
    assert np.all(res.status == 0) and np.std(S) > 0
    assert len(res.parameter_names) == 6
    assert s["gradient_predicted_std"]["slip_indicator"] > 0


def test_a_failing_part_names_the_parameter_and_its_value(tmp_path, capsys):
    """The printed closure sign (docs/model.md F5) with K' around 9·10⁴ N/m: the coupled
    Atlas model loses a mode near K' ≈ 9.7·10⁴ N/m, so a shared 10 % normal spread of K'
    (no part below 0: Φ(−10)) makes some parts unstable. Every failed part is unstable by
    an independent modal analysis, and the others are not; the failure names K' and its
    drawn value, in N/m, with its distance from the nominal in σ."""
    k0, rel = 9e4, 0.10
    d = study_dict(
        montecarlo={"samples": 16},
        platform={"closure_sign": "printed", "closure_stiffness_n_per_m": k0},
    )
    d["montecarlo"]["parameters"] = {
        "closure_stiffness": {"distribution": "normal", "relative_pct": 100 * rel, "shared": True}
    }
    config = mcfg.config_from_dict(d)
    res = mr.run_montecarlo(config, tmp_path, progress=False)
    bad = res.status != 0
    assert 0 < bad.sum() < len(bad)
    assert np.all(res.status[bad] == mc.STATUS_SIM_UNSTABLE)
    K = res.parameter("closure_stiffness[0]")
    # one shared draw: the failures are exactly the stiffest parts
    assert K[bad].min() > K[~bad].max()
    for i in range(len(K)):
        part = config.model.apply(jnp.asarray(res.variates[i]))
        assert bool(np.any(np.asarray(aj.modal_analysis(part).unstable))) == bool(bad[i])
    f = res.summary["failures"]
    assert f["by_status"]["2"]["furthest_parameters"] == {"closure_stiffness[0]": int(bad.sum())}
    assert "diverges" in f["by_status"]["2"]["message"]
    assert "closure" not in f["by_status"]["2"]["message"]  # the message claims no cause
    for m in f["members"]:
        i = m["index"]
        far = m["furthest"]
        assert far["parameter"] == "closure_stiffness[0]" and far["unit"] == "N/m"
        assert far["value"] == K[i] and not far["outside_domain"]
        assert far["z"] == pytest.approx((K[i] - k0) / (rel * k0), rel=1e-12)
        assert f"closure_stiffness[0] = {K[i]:.6g} N/m" in m["message"]
        assert m["message"].startswith("simulation: the linear vibration model is unstable")
    # K' alone at its nominal makes each of them stable: it is what made them fail
    assert f["by_status"]["2"]["stable_when_reset"] == {"closure_stiffness": int(bad.sum())}
    for m in f["members"]:
        assert m["stable_when_reset"] == ["closure_stiffness"]
        assert "; stable again with closure_stiffness alone at its nominal; " in m["message"]
    spread = res.summary["parameters"]["closure_stiffness"]
    assert spread["domain"] == "[0, ∞)"
    assert spread["impossible_share"] == pytest.approx(st.norm.cdf(-1 / rel), rel=1e-10)
    # the command's table names it
    from atlasjax.cli._cmd_montecarlo import _print_table

    _print_table(res.summary)
    text = capsys.readouterr().out
    assert f"status 2: {int(bad.sum())} (the linear vibration model is unstable" in text
    assert f"furthest out (parts): closure_stiffness[0] ({int(bad.sum())})" in text
    assert f"nominal (listed parts): closure_stiffness ({int(bad.sum())})" in text
    # the per-sample outputs name it too
    with np.load(tmp_path / "samples.npz") as z:
        assert np.all(z["furthest_parameter"] == res.parameter_names.index("closure_stiffness[0]"))
        np.testing.assert_allclose(z["furthest_z"], (K - k0) / (rel * k0), rtol=1e-12)
    rows = (tmp_path / "samples.csv").read_text().strip().splitlines()
    header = rows[0].split(",")
    assert header[-2:] == ["furthest_parameter", "furthest_z"]
    for r in rows[1:]:
        cells = r.split(",")
        i = int(cells[0])
        assert cells[-2] == "closure_stiffness[0]"
        assert float(cells[-1]) == pytest.approx((K[i] - k0) / (rel * k0), rel=1e-5)


def test_stable_when_reset_names_the_parameters_an_unstable_part_needs():
    """Printed closure sign, K' = 9·10⁴ N/m (shared draw) and K per wheel, 10 % each: which
    spread, set back alone to its nominal, makes the part stable, against an independent
    modal analysis of each reset part. A stiff K' (+2 σ) fails by itself; K' at +0.5 σ
    fails only with soft contacts (−3 σ), so resetting K (not K') saves it; at +1.5 σ with
    −2 σ contacts neither alone does."""
    p = aj.thesis_atlas_params(
        vibration_model="coupled",
        contact_damping=8500.0,
        gravity=(0.0, 0.0, -9.81),
        closure_stiffness=9e4,
        closure_sign="printed",
    )
    model = mc.UncertaintyModel(
        p,
        (
            mc.make_spread(p, "closure_stiffness", relative_pct=10.0, shared=True),
            mc.make_spread(p, "contact_stiffness", relative_pct=10.0),
        ),
    )
    U = jnp.array([[2.0, 0, 0, 0], [0.5, -3, -3, -3], [1.5, -2, -2, -2], [0.2, 0, 0, 0]])
    flags = np.asarray(jax.vmap(mc.stable_when_reset, in_axes=(None, 0))(model, U))

    def unstable(u):
        return bool(np.any(np.asarray(aj.modal_analysis(model.apply(u)).unstable)))

    assert [unstable(u) for u in U] == [True, True, True, False]
    for u, row in zip(U, flags):
        reset = [unstable(u.at[0].set(0.0)), unstable(u.at[1:].set(0.0))]
        assert row.tolist() == [not r for r in reset]
    assert flags[:3].tolist() == [[True, False], [False, True], [False, False]]


# a 16-part run (about 10 s on 2 cores): slow set; the law's moments, its domain and its
# gradient are checked in the default run (tests/test_montecarlo_domain.py)
@pytest.mark.slow
def test_lognormal_stiffness_of_80_pct_simulates_with_no_failure():
    """The spread that the normal law draws impossibly (K < 0 in Φ(−1.25) = 10.6 % of the
    draws, refused: test_montecarlo_domain.py) as a lognormal law: every part has K > 0 and
    runs; the softest parts are far below the nominal, so the spread is really wide."""
    d = study_dict(montecarlo={"samples": 16})
    d["montecarlo"]["parameters"]["contact_stiffness"] = {
        "distribution": "lognormal",
        "relative_pct": 80.0,
    }
    res = mr.run_montecarlo(mcfg.config_from_dict(d), None, progress=False)
    K = res.values[:, [res.parameter_names.index(f"contact_stiffness[{i}]") for i in range(3)]]
    assert np.all(K > 0)
    # P(K < K₀/2) = Φ((ln 0.5 + σ²/2)/σ) = 0.26 per draw, σ² = ln 1.64: 48 draws reach it
    assert K.min() < 0.5 * 188208.0
    assert res.summary["failures"]["count"] == 0 and np.all(res.status == 0)
    assert res.summary["metrics"]["peak_displacement_m"]["count"] == 16


def test_mecanum_wheels_have_no_roundness_tolerance():
    """Mecanum wheels have η = 1 by construction: the default set leaves η alone on them (a
    truncated normal of 0.02 around 1 put half the parts at η > 1), and a table on it is an
    error naming the key."""
    d = kinematic_study()
    d["preset"] = "atlas_mecanum"
    del d["montecarlo"]["parameters"]
    config = mcfg.config_from_dict(d)
    assert config.model.nominal.shape.kind == "mecanum"
    paths = {s.path for s in config.model.spreads}
    assert "roundness" not in paths and {"contact_stiffness", "friction"} <= paths
    d["montecarlo"]["parameters"] = {"eta": {"distribution": "normal", "absolute": 0.01}}
    with pytest.raises(ConfigError, match=r"^\[montecarlo.parameters.eta\] Mecanum wheels"):
        mcfg.config_from_dict(d)
    # `atlasjax config init --study montecarlo` writes the same set
    from atlasjax._config.starter import starter_file

    assert "[montecarlo.parameters.roundness]" in starter_file("atlas", "montecarlo")
    text = starter_file("atlas_mecanum", "montecarlo")
    assert "roundness" not in text.split("[montecarlo]")[1]
    assert "[montecarlo.parameters.friction]" in text


def test_cli_outputs(tmp_path, capsys):
    cfg = tmp_path / "study.toml"
    cfg.write_text(_to_toml(study_dict()))
    out = tmp_path / "out"
    rc = cli_main(
        ["montecarlo", "--config", str(cfg), "--out", str(out), "--json", "--no-progress"]
    )
    assert rc == 0
    s = json.loads(capsys.readouterr().out)
    for f in ("samples.npz", "samples.csv", "summary.json", "histograms.png", "scatter.png"):
        assert (out / f).is_file(), f
    assert s["samples_completed"] == SAMPLES and s["failures"]["count"] == 0
    rows = (out / "samples.csv").read_text().strip().splitlines()
    assert len(rows) == SAMPLES + 1
    header = rows[0].split(",")
    assert header[:2] == ["index", "status"] and "peak_displacement_m" in header
    assert "placement_latitude_deg[2]" in header
    q = s["metrics"]["peak_displacement_m"]["quantiles"]
    assert q["5%"] <= q["50%"] <= q["95%"]
    # the readable table
    rc = cli_main(
        ["montecarlo", "--config", str(cfg), "--out", str(out), "--resume", "--no-progress"]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "peak_displacement_m" in text and "failed members: 0" in text


@pytest.mark.slow
def test_simulation_sensitivities_match_finite_differences():
    """Gradient sensitivities through the simulator (forward mode) against central
    differences of the same metrics, for η of wheel 2 and the latitude of wheel 1."""
    config = mcfg.config_from_dict(study_dict(montecarlo={"sensitivities": True}))
    res = mr.run_montecarlo(config, None, progress=False)
    s = res.summary
    assert s["nominal"]["status"] == 0
    imp = {r["parameter"]: r for r in s["importance"]["peak_elastic_displacement_m"]}
    assert all(math.isfinite(r["gradient_std"]) for r in imp.values())
    model, sc = config.model, config.scenario
    f = jax.jit(lambda u: mc.evaluate(model.apply(u), sc)[0])
    names = model.draw_names()
    j = res.metric_names.index("peak_elastic_displacement_m")
    for p in ("roundness[1]", "placement_latitude_deg[0]"):
        d = names.index(p)
        h = 1e-3
        e = jnp.zeros(model.num_draws).at[d].set(h)
        fd = (f(e)[j] - f(-e)[j]) / (2 * h)
        std_u = float(model.variate_std()[d])
        assert imp[p]["gradient_std"] == pytest.approx(float(fd) * std_u, rel=1e-3)
    assert s["gradient_predicted_std"]["peak_displacement_m"] > 0


@pytest.mark.slow
def test_two_processes_equal_one_process(tmp_path):
    """Multi-host path: two processes on localhost (jax.distributed + gloo), one CPU device
    each, through the command line; process 0 writes the same samples as a single run."""
    import socket

    cfg = tmp_path / "study.toml"
    cfg.write_text(_to_toml(kinematic_study(montecarlo={"samples": 40})))
    with socket.socket() as sock:
        sock.bind(("localhost", 0))
        port = sock.getsockname()[1]
    env = dict(os.environ, JAX_PLATFORMS="cpu")
    base = [sys.executable, "-m", "atlasjax", "montecarlo", "--config", str(cfg)]
    base += ["--no-progress", "--json"]
    procs = [
        subprocess.Popen(
            base
            + ["--out", str(tmp_path / "mh"), "--coordinator", f"localhost:{port}"]
            + ["--num-processes", "2", "--process-id", str(i)],
            env=env,
            cwd=REPO,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in (1, 0)
    ]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err[-2000:]
    single = subprocess.run(
        base + ["--out", str(tmp_path / "one")], env=env, cwd=REPO, capture_output=True
    )
    assert single.returncode == 0
    s = json.loads((tmp_path / "mh" / "summary.json").read_text())
    assert s["timing"]["processes"] == 2 and s["timing"]["devices"] == 2
    with (
        np.load(tmp_path / "mh" / "samples.npz") as a,
        np.load(tmp_path / "one" / "samples.npz") as b,
    ):
        np.testing.assert_array_equal(a["index"], b["index"])
        np.testing.assert_array_equal(a["variates"], b["variates"])
        np.testing.assert_allclose(a["metrics"], b["metrics"], rtol=1e-12, atol=1e-18)


def test_example_file_is_the_builtin_default():
    ex = tomllib.loads((REPO / "examples" / "montecarlo_atlas.toml").read_text())
    assert mr.fingerprint(mcfg.config_from_dict(ex)) == mr.fingerprint(mcfg.default_config())
    c = mcfg.default_config()
    # the documented nominal: thesis_atlas_params(vibration_model="coupled", C = 8500)
    nominal = aj.thesis_atlas_params(
        vibration_model="coupled", contact_damping=8500.0, gravity=(0.0, 0.0, -9.81)
    )
    la, ta = jax.tree_util.tree_flatten(c.model.nominal)
    lb, tb = jax.tree_util.tree_flatten(nominal)
    assert ta == tb
    for x, y in zip(la, lb):
        np.testing.assert_allclose(np.asarray(x), np.asarray(y), rtol=1e-15, atol=1e-15)
    assert c.samples == mcfg.config_from_dict(ex).samples
    paths = {s.path for s in c.model.spreads}
    assert {"placement_latitude_deg", "contact_stiffness", "roundness", "com_offset"} <= paths


@pytest.mark.parametrize(
    "mutate, match",
    [
        (lambda d: _spreads(d).update(bogus={"absolute": 1.0}), "unknown parameter path"),
        (lambda d: _spreads(d)["friction"].update(colour=1), "unknown key"),
        (lambda d: _spreads(d)["friction"].update(absolute=0.1), "exactly one"),
        (lambda d: _spreads(d)["friction"].update(distribution="cauchy"), "distribution"),
        (
            lambda d: _spreads(d).update(com_offset={"relative_pct": 5.0}),
            "nominal value is 0",
        ),
        (lambda d: d["drive"].update(constant=[1.0, 2.0]), r"\[drive\] `constant`"),
        (lambda d: d.update(layout={"preset": "hexapod"}), r"\[layout\] `preset`"),
        (lambda d: d["platform"].update(contact_damping=1.0), r"unknown key.*\[platform\]"),
        (lambda d: d["montecarlo"]["run"].update(dt_s=-1.0), r"\[montecarlo.run\] `dt_s`"),
        (lambda d: d["drive"].update(mode="torque"), "constant wheel speeds"),
        (lambda d: d["montecarlo"].update(samples=0), r"\[montecarlo\] `samples`"),
    ],
)
def test_bad_config_names_the_field(mutate, match):
    d = study_dict()
    mutate(d)
    with pytest.raises(ConfigError, match=match):
        mcfg.config_from_dict(d)


def test_spearman_matches_definition():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(50, 2))
    y = np.stack([x[:, 0] ** 3, -np.exp(x[:, 1]), rng.normal(size=50)], 1)
    r = mc.spearman(x, y)
    assert r[0, 0] == pytest.approx(1.0) and r[1, 1] == pytest.approx(-1.0)
    # against Pearson of the ranks computed independently
    rx = np.argsort(np.argsort(x[:, 0]))
    ry = np.argsort(np.argsort(y[:, 2]))
    assert r[0, 2] == pytest.approx(np.corrcoef(rx, ry)[0, 1], rel=1e-12)
    assert np.isnan(mc.spearman(np.ones((10, 1)), y[:10])[0, 0])  # constant column: undefined


def _to_toml(d: dict) -> str:
    """The study as a TOML file (the library's writer, nested tables included)."""
    from atlasjax._config.platform import dumps_toml

    return dumps_toml(d)


def test_simulating_chunks_on_one_cpu_device_are_capped_where_jaxlib_deadlocks(monkeypatch):
    """On an affected jaxlib, one CPU device, a simulating chunk above `CPU_SIM_BATCH` is
    capped with a warning that says why (chunks of 1024 of the default study deadlocked in
    batched LAPACK calls); kinematics-only studies, small chunks and unaffected releases
    keep the chunk the user asked for."""
    mesh = mr._mesh(1)
    cap = mr.CPU_SIM_BATCH
    monkeypatch.setattr(mr, "affected", lambda v: True)
    with pytest.warns(RuntimeWarning, match=f"capped at {cap}: jaxlib .* deadlock"):
        assert mr._cpu_safe_chunk(4 * cap, 1, mesh, True) == cap
    assert mr._cpu_safe_chunk(cap, 1, mesh, True) == cap
    assert mr._cpu_safe_chunk(4 * cap, 1, mesh, False) == 4 * cap
    monkeypatch.setattr(mr, "affected", lambda v: False)
    assert mr._cpu_safe_chunk(4 * cap, 1, mesh, True) == 4 * cap


def test_the_worst_phase_metric_of_every_part_equals_its_direct_evaluation(
    reference_run, same_bits
):
    """`[montecarlo] worst_phase = true` (without the simulation): the same parts as the
    reference run (the draws depend on seed and index only), and each part's
    `worst_phase_peak_m` and elastic part are `worst_phase_vibration` of that part's
    parameters, evaluated one by one (no horizon or initial phase enters them)."""
    d = kinematic_study()
    d["montecarlo"]["worst_phase"] = True
    cfg = mcfg.config_from_dict(d, samples=6)
    res = mr.run_montecarlo(cfg, None, progress=False)
    k = len(mc.KINEMATIC_METRICS)
    assert res.metric_names == list(mc.KINEMATIC_METRICS) + list(mc.WORST_PHASE_METRICS)
    same_bits(res.variates, reference_run.variates[:6])
    np.testing.assert_allclose(res.metrics[:, :k], reference_run.metrics[:6, :k], rtol=1e-13)
    w = cfg.scenario.wheel_speeds
    one = jax.jit(lambda p: aj.worst_phase_vibration(p, w))
    for i in range(6):
        wp = one(cfg.model.apply(jnp.asarray(res.variates[i])))
        assert res.metric("worst_phase_peak_m")[i] == pytest.approx(float(wp.peak_m), rel=1e-10)
        assert res.metric("worst_phase_elastic_peak_m")[i] == pytest.approx(
            float(wp.peak_elastic_m), rel=1e-10
        )
    peaks = res.metric("worst_phase_peak_m")
    assert np.all(res.status == 0) and np.ptp(peaks) > 0.01 * peaks.mean()  # parts differ
    assert "worst_phase_peak_m" in res.summary["metrics"]
