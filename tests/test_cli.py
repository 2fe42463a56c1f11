"""Command-line tests: `atlasjax kinematics` and `atlasjax simulate`, run in-process through
`atlasjax.cli.main`, plus the TOML config schema (atlasjax/_config/, docs/config.md).

Simulations are short (0.5 s, a few compiles in all); everything else avoids compiling.
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import inspect
import io
import json
import math
import tomllib
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

import atlasjax as aj
from atlasjax._config import schema
from atlasjax._config.platform import dumps_toml, load_config, platform_field, resolve
from atlasjax._io.thesis_figures import thesis_figures
from atlasjax.cli import main


def _built(cfg, **kw):
    """A resolved config with every simulation object built (errors surface here)."""
    return resolve(cfg, **kw).build()


ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: What presses the presets' contacts (atlasjax/_config/presets/*.toml).
PRELOAD = (20.0, 20.0, 20.0)
GRAVITY = (0.0, 0.0, -9.81)


def run_cli(*argv):
    """Run `atlasjax ARGV` in-process; return (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main([str(a) for a in argv])
    return rc, out.getvalue(), err.getvalue()


def run_json(*argv):
    rc, out, err = run_cli(*argv, "--json")
    assert rc == 0, err
    return json.loads(out)


# --------------------------------------------------------------------------------------
# kinematics
# --------------------------------------------------------------------------------------


def test_kinematics_json_default_keys_and_inverse():
    rep = run_json("kinematics")
    for key in (
        "jacobian",
        "inverse_jacobian",
        "singular_values",
        "condition_number",
        "no_slip_condition",
        "status",
        "status_message",
    ):
        assert key in rep, key
    J = np.array(rep["jacobian"])
    Ji = np.array(rep["inverse_jacobian"])
    assert J.shape == (3, 3) and Ji.shape == (3, 3)
    np.testing.assert_allclose(J @ Ji, np.eye(3), atol=1e-12)
    sv = np.array(rep["singular_values"])
    assert sv.shape == (3,) and np.all(sv > 0)
    np.testing.assert_allclose(sv, np.linalg.svd(J, compute_uv=False), rtol=1e-10)
    assert math.isclose(rep["condition_number"], sv.max() / sv.min(), rel_tol=1e-10)
    assert rep["no_slip_condition"] is True and rep["status"] == 0
    assert "sphere_angular_velocity" not in rep  # only with --wheel-speeds


def test_kinematics_orthogonal6_slip_indicator():
    w = [1, 1, 1, 1.5, 1.5, 1.5]
    rep = run_json("kinematics", "--preset", "orthogonal6", "--wheel-speeds", ",".join(map(str, w)))
    for key in (
        "sphere_angular_velocity",
        "slip_ratios",
        "slip_indicator",
        "transmission_ratio",
        "transmission_effectiveness",
    ):
        assert key in rep, key
    # thesis §2.3 (eqs. 2.101-2.110): S = 0.52 for these speeds
    assert round(rep["slip_indicator"], 2) == 0.52
    lay = aj.presets.orthogonal6()
    assert math.isclose(
        rep["slip_indicator"],
        float(aj.slip_indicator(lay, jnp.array(w, dtype=float))),
        rel_tol=1e-12,
    )
    assert len(rep["slip_ratios"]) == 6
    np.testing.assert_allclose(
        rep["sphere_angular_velocity"], aj.forward_kinematics(lay, jnp.array(w)), rtol=1e-12
    )


def test_kinematics_mecanum_orthogonal_is_singular_without_nan():
    rep = run_json("kinematics", "--preset", "orthogonal", "--roller-angle", "45")
    assert rep["no_slip_condition"] is False
    assert rep["status"] == aj.Status.SINGULAR == 3  # the shared code of a singular layout
    assert rep["status_message"]
    for key in ("jacobian", "inverse_jacobian", "singular_values"):
        a = np.array(rep[key], dtype=float)  # JSON null (NaN/inf) would become nan here
        assert np.all(np.isfinite(a)), key


def test_kinematics_layout_file_equals_atlas_preset():
    a = run_json("kinematics", "--layout", EXAMPLES / "layout_atlas.toml")
    b = run_json("kinematics", "--preset", "atlas", "--elevation", "40")
    np.testing.assert_allclose(a["jacobian"], b["jacobian"], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(a["inverse_jacobian"], b["inverse_jacobian"], rtol=1e-12)


def test_kinematics_reads_the_layout_of_a_simulation_config():
    a = run_json("kinematics", "--layout", EXAMPLES / "simulate_atlas_coupled.toml")
    b = run_json("kinematics", "--preset", "atlas")
    np.testing.assert_allclose(a["jacobian"], b["jacobian"], rtol=1e-12, atol=1e-14)


def test_kinematics_table_output():
    rc, out, _ = run_cli("kinematics", "--wheel-speeds", "0.1,1.2,0.9")
    assert rc == 0
    assert "Jacobian" in out and "slip indicator" in out and "satisfied" in out


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["kinematics", "--preset", "tetrahedron"], "tetrahedron"),
        (["kinematics", "--wheel-speeds", "1,2"], "--wheel-speeds"),
        (["kinematics", "--preset", "orthogonal6", "--wheel-speeds", "1,2,3"], "6 values"),
        (["kinematics", "--wheel-speeds", "1,x,3"], "--wheel-speeds"),
    ],
)
def test_kinematics_bad_arguments_exit_2(argv, needle):
    rc, out, err = run_cli(*argv)
    assert rc == 2
    assert needle in err and "error" in err
    assert out == ""


def test_kinematics_unknown_layout_key_exit_2(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text((EXAMPLES / "layout_atlas.toml").read_text() + "azimuth_degs = 3.0\n")
    rc, _, err = run_cli("kinematics", "--layout", f)
    assert rc == 2 and "azimuth_degs" in err and "wheel 3" in err
    g = tmp_path / "bad2.toml"
    g.write_text('[layout]\npreset = "atlas"\nradius = 2.0\n')
    rc, _, err = run_cli("kinematics", "--layout", g)
    assert rc == 2 and "'radius'" in err and "[layout]" in err


# --------------------------------------------------------------------------------------
# simulate: the default case
# --------------------------------------------------------------------------------------

SUMMARY_KEYS = (
    "peak_displacement_m",
    "peak_elastic_displacement_m",
    "natural_frequencies_hz",
    "num_steps",
    "status",
    "status_message",
    "smooth_peak_displacement_m",
    "min_slip_margin_n",
    "required_preload_n",
    "static_normal_forces_n",
    "wall_time_s",
    "config",
)


def expected_columns(n=3):
    cols = ["t_s"]
    cols += [f"Omega_{c}_rad_s" for c in "xyz"] + [f"Omega_rolling_{c}_rad_s" for c in "xyz"]
    cols += ["rate_ripple_percent"] + [f"q_{c}" for c in "wxyz"]
    cols += [f"R_l_{c}_m" for c in "xyz"] + [f"V_l_{c}_m_s" for c in "xyz"]
    cols += [f"dR_{c}_m" for c in "xyz"] + ["dR_norm_m"]
    cols += [f"dR_elastic_{c}_m" for c in "xyz"] + ["dR_elastic_norm_m"]
    for prefix, unit in (
        ("theta", "_rad"),
        ("omega", "_rad_s"),
        ("N", "_n"),
        ("traction", "_n"),
        ("slip_margin", "_n"),
    ):
        cols += [f"{prefix}_{i + 1}{unit}" for i in range(n)]
    return cols


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("simulate_default")
    rc, stdout, stderr = run_cli("simulate", "--t-end", "0.5", "--json", "--out", out)
    assert rc == 0, stderr
    return out, json.loads(stdout)


def test_simulate_json_summary(default_run):
    out, s = default_run
    for key in SUMMARY_KEYS:
        assert key in s, key
    assert s["status"] == 0 and s["status_message"] == "ok"
    assert s["num_steps"] == round(0.5 / 2.5e-4)
    assert s["preset"] == "orthogonal"
    # the same object goes to summary.json
    assert json.loads((out / "summary.json").read_text()) == s
    params = aj.thesis_orthogonal_params(contact_damping=8500.0)
    np.testing.assert_allclose(
        s["natural_frequencies_hz"], aj.modal_analysis(params).frequencies_hz, rtol=1e-12
    )
    assert len(s["natural_frequencies_hz"]) == 6 and min(s["natural_frequencies_hz"]) > 0
    assert 0 < s["peak_elastic_displacement_m"] < s["peak_displacement_m"]
    assert s["smooth_peak_displacement_m"] <= s["peak_displacement_m"]
    # the default profile is the roller-level envelope, not the printed one of Fig. 3.12
    assert s["thesis_figures"] == {}
    assert s["config"]["wheel_shape"]["profile"] == "geometric"
    assert s["config"]["platform"]["contact_damping_n_s_per_m"] == [8500.0] * 3
    assert s["config"]["drive"]["constant"] == [0.1, 1.2, 0.3]  # a one-sample schedule


def test_simulate_timeseries_files(default_run):
    out, s = default_run
    with open(out / "timeseries.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    header, body = rows[0], np.array(rows[1:], dtype=float)
    assert header == expected_columns(3)
    assert body.shape == (s["num_macro_steps"] + 1, len(header)) == (51, len(header))
    np.testing.assert_allclose(body[:, 0], 0.01 * np.arange(51), rtol=1e-12, atol=1e-15)
    npz = np.load(out / "timeseries.npz")
    assert sorted(npz.files) == sorted(header)
    for j, name in enumerate(header):
        np.testing.assert_array_equal(npz[name], body[:, j], err_msg=name)
    # the sampled |dR| never exceeds the true (every fine step) peak
    assert np.max(npz["dR_norm_m"]) <= s["peak_displacement_m"] * (1 + 1e-12)
    np.testing.assert_allclose(
        npz["dR_norm_m"], np.linalg.norm(body[:, header.index("dR_x_m") :][:, :3], axis=1)
    )
    # speed drive: constant wheel speeds, wheel angles ω t
    np.testing.assert_allclose(npz["omega_2_rad_s"], 1.2, rtol=1e-14)
    np.testing.assert_allclose(npz["theta_3_rad"], 0.3 * npz["t_s"], rtol=1e-12, atol=1e-15)
    q = np.stack([npz[f"q_{c}"] for c in "wxyz"], 1)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)


def test_simulate_png_files(default_run):
    out, s = default_run
    for name in ("omega.png", "quaternion.png", "platform.png", "displacement.png"):
        data = (out / name).read_bytes()
        assert len(data) > 1000, name
        assert data[:8] == PNG_SIGNATURE, name
        assert name in s["figures"] and s["figures"][name]
    assert "Fig." not in s["figures"]["displacement.png"]


def test_simulate_config_echo_reloads_to_the_same_case(default_run, allclose):
    out, _ = default_run
    cfg = load_config(out / "config_used.toml").build()
    assert allclose(
        cfg.params, aj.thesis_orthogonal_params(contact_damping=8500.0, preload=PRELOAD)
    )
    assert allclose(cfg.drive, aj.constant_speed_drive([0.1, 1.2, 0.3]))
    assert cfg.run.t_end_s == 0.5 and cfg.run.dt_s == 2.5e-4 and cfg.run.substeps == 40


def test_simulate_progress_reaches_the_caller(tmp_path):
    """In-scan progress of a case (`report_steps`) arrives at the caller's sink: macro
    steps out of the run's total, up to the last one; without a sink the hook is a no-op."""
    from atlasjax._simulation_case import _progress_hook, run_simulation_case

    cfg = load_config(t_end=0.5).build()
    calls = []
    case = run_simulation_case(
        cfg, tmp_path, plots=False, progress=lambda d, t: calls.append((d, t)), report_steps=True
    )
    n = case.result.num_macro_steps
    assert n == 50 and calls
    assert {t for _, t in calls} == {n} and max(d for d, _ in calls) == n
    assert all(1 <= d <= n for d, _ in calls)
    _progress_hook(9, 10)  # no sink: ignored


def test_simulate_readable_output(tmp_path):
    # same structure as the default run: compiled once per process, so this is cheap
    rc, out, err = run_cli("simulate", "--t-end", "0.5", "--no-plots", "--out", tmp_path)
    assert rc == 0, err
    assert "peak displacement" in out and "sphere rate vs J omega" in out
    assert not list(tmp_path.glob("*.png"))
    assert (tmp_path / "summary.json").is_file()


# --------------------------------------------------------------------------------------
# simulate: physics through the command line
# --------------------------------------------------------------------------------------


def test_perfect_world_preset(tmp_path):
    """§3.2.1 perfect world: Ω linear in t with the slope of the torques, R_l parabolic with
    P/M_T, zero displacement (thesis Figs. 3.3-3.5)."""
    s = run_json(
        "simulate", "--preset", "perfect_world", "--t-end", "0.5", "--no-plots", "--out", tmp_path
    )
    assert s["status"] == 0
    assert s["thesis_figures"] == {
        "omega": "Fig. 3.3",
        "quaternion": "Fig. 3.4",
        "platform": "Fig. 3.5",
    }
    ts = np.load(tmp_path / "timeseries.npz")
    t = ts["t_s"]
    params = load_config(preset="perfect_world").build().params
    P = jnp.array([0.1, 0.2, 0.3])
    T = jnp.array([0.1, 0.2, 0.3])
    a_l = P / params.total_mass
    slope = np.asarray(aj.torque_drive_acceleration(params, jnp.array([1.0, 0, 0, 0]),
                                                    jnp.zeros(3), T, a_l))  # fmt: skip
    assert np.all(np.abs(slope) > 0.1)
    Om = np.stack([ts[f"Omega_{c}_rad_s"] for c in "xyz"], 1)
    np.testing.assert_allclose(Om, slope[None, :] * t[:, None], rtol=1e-9, atol=1e-15)
    Rl = np.stack([ts[f"R_l_{c}_m"] for c in "xyz"], 1)
    np.testing.assert_allclose(Rl, 0.5 * np.asarray(a_l)[None] * t[:, None] ** 2, rtol=1e-9)
    for c in ("x", "y", "z", "norm"):
        assert np.all(ts[f"dR_{c}_m"] == 0.0)
        assert np.all(ts[f"dR_elastic_{c}_m"] == 0.0)
    assert s["peak_displacement_m"] == 0.0 and s["natural_frequencies_hz"] == []
    q = np.stack([ts[f"q_{c}"] for c in "wxyz"], 1)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0, atol=1e-12)


@pytest.mark.parametrize("example", sorted(EXAMPLES.glob("simulate_*.toml")), ids=lambda p: p.name)
def test_examples_run(example, tmp_path):
    # 0.5 s, like the default run: simulate_orthogonal.toml reuses its compiled simulation
    s = run_json("simulate", "--config", example, "--t-end", "0.5", "--no-plots", "--out", tmp_path)
    assert s["status"] == 0, s["status_message"]
    assert s["config_file"] == str(example)
    assert s["num_samples"] == 51 and s["t_simulated_s"] == pytest.approx(0.5, rel=1e-12)
    assert math.isfinite(s["peak_displacement_m"]) and s["peak_displacement_m"] > 0


def test_examples_all_load():
    """Every simulation config and layout example loads (other commands' examples, e.g.
    montecarlo_*.toml, are tested with those commands)."""
    sims = sorted(EXAMPLES.glob("simulate_*.toml"))
    layouts = sorted(EXAMPLES.glob("layout_*.toml"))
    assert {f.name for f in sims + layouts} >= {
        "simulate_orthogonal.toml",
        "simulate_atlas_coupled.toml",
        "layout_atlas.toml",
    }
    for f in sims:
        assert load_config(f).build().params.num_wheels == 3
    for f in layouts:
        assert run_json("kinematics", "--layout", f)["no_slip_condition"] is True


def test_example_orthogonal_is_the_thesis_case(allclose):
    cfg = load_config(EXAMPLES / "simulate_orthogonal.toml").build()
    # the example reproduces Fig. 3.12, so it pins the printed profile
    assert allclose(
        cfg.params,
        aj.thesis_orthogonal_params(
            contact_damping=8500.0, profile="thesis", preload=PRELOAD, vibration_model="thesis"
        ),
    )
    assert allclose(cfg.drive, aj.constant_speed_drive([0.1, 1.2, 0.3]))
    assert cfg.run.t_end_s == 10.0


def test_example_atlas_coupled_schedule():
    cfg = load_config(EXAMPLES / "simulate_atlas_coupled.toml").build()
    p, d = cfg.params, cfg.drive
    assert p.vibration_model == "coupled" and d.wheel.interpolation == "linear"
    np.testing.assert_allclose(d.wheel(1.0), [0.05, 0.6, 0.45], rtol=1e-12)
    np.testing.assert_allclose(d.wheel(7.0), [0.1, 1.2, 0.9], rtol=1e-12)
    assert np.all(np.asarray(aj.static_normal_forces(p)) > 0)  # gravity + preload


def test_non_finite_simulation_exit_3(tmp_path):
    """A contact stiffness of 1e300 N/m overflows the discretisation: status 1 (non-finite),
    exit code 3, the message on stderr, summary.json and the time series still written,
    no plots, no numbers for the peaks. Same structure as the default run: no compile."""
    cfg = tmp_path / "huge.toml"
    cfg.write_text("[platform]\ncontact_stiffness_n_per_m = 1e300\n")
    out = tmp_path / "out"
    rc, stdout, err = run_cli("simulate", "--config", cfg, "--t-end", "0.5", "--json", "--out", out)
    assert rc == 3
    s = json.loads(stdout)
    assert s["status"] == 1
    assert s["status_message"] in err and "status 1" in err
    assert json.loads((out / "summary.json").read_text()) == s
    assert s["peak_displacement_m"] is None and s["min_slip_margin_n"] is None
    assert (out / "timeseries.csv").is_file() and not list(out.glob("*.png"))
    assert s["plots"].startswith("skipped")


@pytest.mark.slow
def test_unstable_simulation_exit_3(tmp_path):
    """The printed closure sign with a large K' makes the vibration model unstable
    (docs/model.md F5): status 2, exit code 3, summary still written. Slow: one more compile."""
    cfg = tmp_path / "unstable.toml"
    cfg.write_text('[platform]\nclosure_sign = "printed"\nclosure_stiffness_n_per_m = 1e7\n')
    out = tmp_path / "out"
    rc, stdout, err = run_cli(
        "simulate", "--config", cfg, "--t-end", "0.2", "--no-plots", "--json", "--out", out
    )
    assert rc == 3
    s = json.loads(stdout)
    assert s["status"] == 2
    assert s["status_message"] in err
    assert json.loads((out / "summary.json").read_text())["status"] == 2
    assert s["unstable_modes"] > 0
    assert s["thesis_figures"] == {}  # K' ≠ 0: not a thesis case


# --------------------------------------------------------------------------------------
# simulate: bad input
# --------------------------------------------------------------------------------------

BAD_CONFIGS = [
    ("[platform]\nsphere_mass_kg = -1.0\n", ["sphere_mass_kg", "[platform]", "positive"]),
    ("[platform]\nsphere_mass_kg = nan\n", ["sphere_mass_kg", "finite"]),
    ("[platform]\nwheel_mass_kg = [0.25, -0.1, 0.25]\n", ["wheel_mass_kg", "positive"]),
    ("[platform]\nplatform_mass_kg = -5.0\n", ["platform_mass_kg", "non-negative"]),
    ("[platform]\ncontact_stiffness_n_per_m = -1.0\n", ["contact_stiffness_n_per_m"]),
    ("[platform]\nmount_stiffness_n_per_m = [1e5, nan, 1e5]\n", ["mount_stiffness_n_per_m"]),
    ("[platform]\nclosure_stiffness_n_per_m = -3.0\n", ["closure_stiffness_n_per_m"]),
    (
        "[platform]\ncontact_damping_n_s_per_m = [1.0, 2.0]\n",
        ["contact_damping_n_s_per_m", "3 wheels"],
    ),
    ("[platform]\nfriction = 0.0\n", ["friction", "positive"]),
    (
        "[platform]\nsphere_inertia_kg_m2 = [1.0, -1.0, 1.0]\n",
        ["sphere_inertia_kg_m2", "positive definite"],
    ),
    ('[platform]\nrigid_contact = "yes"\n', ["rigid_contact", "true or false"]),
    ('[platform]\nvibration_model = "fem"\n', ["vibration_model", "'coupled'"]),
    ("[platform]\nsphere_mas_kg = 5.0\n", ["sphere_mas_kg", "[platform]"]),
    ("[wheel_shape]\nroundness = 1.5\n", ["roundness", "[0, 1]", "[wheel_shape]"]),
    ("[wheel_shape]\nroundness = -0.1\n", ["roundness", "[0, 1]"]),
    ("[wheel_shape]\nroundness = nan\n", ["roundness", "finite"]),
    ("[wheel_shape]\nnum_rollers = 0\n", ["num_rollers", "at least 1"]),
    ('[wheel_shape]\nkind = "mecanum"\nroundness = 0.5\n', ["roundness", "standard"]),
    ("[wheel_shape]\nbase_radius_m = -0.07\n", ["base_radius_m", "positive"]),
    ("[run]\nt_end_s = 0.0\n", ["t_end_s", "positive", "[run]"]),
    ("[run]\nt_end_s = -2.0\n", ["t_end_s", "positive"]),
    ("[run]\nsubsteps = 0\n", ["substeps"]),
    ("[run]\nsubsteps = 2.5\n", ["substeps", "integer"]),
    ("[run]\ndt_s = 20.0\n", ["dt_s", "t_end_s"]),
    ("[run]\nsteps = 3\n", ["steps", "[run]"]),
    (
        "[drive]\ntimes_s = [0.0, 2.0, 1.0]\n"
        "values = [[0.1, 0.2, 0.3], [0.1, 0.2, 0.3], [0, 0, 0]]\n",
        ["times_s", "strictly increasing", "[drive]"],
    ),
    (
        "[drive]\ntimes_s = [0.0, 1.0]\nvalues = [[0.1, 0.2, 0.3], [0.1, 0.2, 0.3], [0, 0, 0]]\n",
        ["values", "3 rows", "2 entries"],
    ),
    (
        "[drive]\ntimes_s = [0.0, 1.0]\nvalues = [[0.1, 0.2, 0.3], [0.1, 0.2]]\n",
        ["values", "row 2", "expected 3"],
    ),
    ("[drive]\ntimes_s = [1.0, 2.0]\nvalues = [[1, 2, 3], [1, 2, 3]]\n", ["times_s", "start at 0"]),
    ("[drive]\ntimes_s = [0.0, 1.0]\n", ["values", "required"]),
    ("[drive]\nconstant = [0.1, 1.2]\n", ["constant", "3 wheels"]),
    ('[drive]\nmode = "speed"\n', ["constant", "times_s"]),
    ('[drive]\nmode = "velocity"\nconstant = [1, 2, 3]\n', ["mode", "'torque'"]),
    ("[drive]\nconstant = [1, 2, 3]\nplatform_force_n = [1, 2]\n", ["platform_force_n"]),
    ("[drive]\nconstant = [1, 2, 3]\nomega0_rad_s = [1, 2, 3]\n", ["omega0_rad_s", "torque"]),
    ("[drive]\nconstant = [1, 2, 3]\nspeed = 2\n", ["'speed'", "[drive]"]),
    ("[output]\nplots = false\n", ["'output'", "top level"]),
    ('preset = "hexapod"\n', ["hexapod", "orthogonal_rigid"]),
    ("[layout]\nsphere_radius_m = -1.0\n", ["sphere_radius", "positive", "[layout]"]),
    ("[layout]\nelevation_deg = 30.0\n", ["elevation_deg", "orthogonal"]),
    # was a TypeError traceback from the orthogonal layout's builder
    ('[layout]\nconvention = "2.94"\n', ["[layout] `convention`", "atlas", "orthogonal"]),
    ('[layout]\npreset = "collinear"\nroller_angle_deg = 45\n', ["roller_angle_deg", "collinear"]),
    ('[layout]\npreset = "orthogonal"\nradius_m = 1.0\n', ["radius_m", "[layout]"]),
]


@pytest.mark.parametrize("text, needles", BAD_CONFIGS, ids=[b[1][0] for b in BAD_CONFIGS])
def test_bad_config_exit_2(text, needles, tmp_path, capsys):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    rc = main(["simulate", "--config", str(f), "--out", str(tmp_path / "out"), "--json"])
    captured = capsys.readouterr()
    assert rc == 2
    assert captured.out == ""
    assert captured.err.startswith("atlasjax simulate: error:")
    for needle in needles:
        assert needle in captured.err, (needle, captured.err)
    assert not (tmp_path / "out").exists()  # nothing is written for bad input


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["--preset", "hexapod"], "hexapod"),
        (["--t-end=-1"], "--t-end"),
        (["--t-end", "0"], "--t-end"),
        (["--t-end", "nan"], "--t-end"),
        (["--config", "does/not/exist.toml"], "not found"),
    ],
)
def test_bad_simulate_arguments_exit_2(argv, needle, tmp_path, capsys):
    rc = main(["simulate", *argv, "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert rc == 2 and needle in err


def test_invalid_toml_exit_2(tmp_path, capsys):
    f = tmp_path / "broken.toml"
    f.write_text("[platform\nsphere_mass_kg = 5\n")
    assert main(["simulate", "--config", str(f)]) == 2
    assert "invalid TOML" in capsys.readouterr().err


# --------------------------------------------------------------------------------------
# Config schema
# --------------------------------------------------------------------------------------


def test_schema_covers_every_platform_parameter():
    keys = schema.PlatformTable.keys()
    fields = {f.name for f in dataclasses.fields(aj.PlatformParams)} - {"layout", "shape"}
    covered = {platform_field(k) for k in keys}
    assert fields == covered, fields ^ covered
    kwargs = set(inspect.signature(aj.make_params).parameters) - {"layout", "shape"}
    assert kwargs == {schema.strip_unit(k) for k in keys}
    # the wheel-shape table covers every WheelShape field
    shape_fields = {f.name for f in dataclasses.fields(aj.WheelShape)}
    # a multi-race wheel's race count and offset are the layout's (`profile = "races"`
    # reads them from `race_types` and `race_offsets`): no key of their own
    shape_fields -= {"races", "race_offset"}
    assert shape_fields == {schema.strip_unit(k) for k in schema.WheelShapeTable.keys()}


def test_every_key_carries_its_unit():
    """A key's unit is its suffix: every dimensional key of every table has one."""
    unitless = {"friction", "closure_axis", "num_rollers", "roundness", "q0", "substeps"}
    for name, table in schema.TABLES.items():
        for key, f in table.model_fields.items():
            extra = f.json_schema_extra or {}
            assert f.description and "x-default" in extra, (name, key)
    assert schema.unit_of("contact_damping_n_s_per_m") == "N s/m"
    assert schema.unit_of("gravity_m_per_s2") == "m/s²"
    assert schema.unit_of("t_end_s") == "s" and schema.unit_of("sphere_mass_kg") == "kg"
    for key in schema.PlatformTable.keys() | schema.RunTable.keys():
        if key not in unitless and not key.startswith(("rigid", "closure_sign", "vibration")):
            # switches and choices are dimensionless (rolling_inertia: a boolean)
            if key not in ("excitation_form", "smooth_p", "rolling_inertia"):
                assert schema.unit_of(key) != "-", key


@pytest.mark.parametrize(
    "name, expected",
    [
        (
            "orthogonal",
            lambda: aj.thesis_orthogonal_params(contact_damping=8500.0, preload=PRELOAD),
        ),
        (
            "orthogonal_rigid",
            lambda: aj.thesis_orthogonal_params(
                rigid_contact=True, rigid_mount=True, preload=PRELOAD
            ),
        ),
        (
            "perfect_world",
            lambda: aj.thesis_orthogonal_params(
                eta=0.0, rigid_contact=True, rigid_mount=True, preload=PRELOAD
            ),
        ),
        (
            "atlas",
            lambda: aj.thesis_atlas_params(
                vibration_model="coupled", contact_damping=8500.0, gravity=GRAVITY
            ),
        ),
        (
            "atlas_mecanum",
            lambda: aj.thesis_atlas_params(
                wheel="mecanum", vibration_model="coupled", contact_damping=8500.0, gravity=GRAVITY
            ),
        ),
    ],
)
def test_presets_equal_the_core_constructors(name, expected, allclose):
    cfg = load_config(preset=name).build()
    assert allclose(cfg.params, expected())
    # the echo reloads to the same objects (TOML round trip)
    echo = tomllib.loads(dumps_toml(cfg.echo()))
    again = _built(echo)
    assert allclose(again.params, cfg.params)
    assert allclose(again.drive, cfg.drive)
    assert again.run == cfg.run


def test_preset_drives():
    d = load_config(preset="perfect_world").build().drive
    assert d.mode == "torque"
    np.testing.assert_array_equal(d.wheel(3.0), [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(d.platform_force(3.0), [0.1, 0.2, 0.3])
    d = load_config(preset="atlas").build().drive
    np.testing.assert_array_equal(d.wheel(1.0), [0.1, 1.2, 0.9])


def test_merge_rules(allclose):
    # [platform] merges key by key onto the base preset
    cfg = _built({"platform": {"contact_damping_n_s_per_m": 20000}})
    assert allclose(
        cfg.params, aj.thesis_orthogonal_params(contact_damping=20000.0, preload=PRELOAD)
    )
    assert thesis_figures(cfg.params, cfg.drive) == {}  # geometric profile: not Fig. 3.13
    cfg = _built(
        {"platform": {"contact_damping_n_s_per_m": 20000}, "wheel_shape": {"profile": "thesis"}}
    )
    assert thesis_figures(cfg.params, cfg.drive) == {"displacement": "Fig. 3.13"}
    # a different wheel kind replaces the base's [wheel_shape]
    cfg = _built({"preset": "atlas", "wheel_shape": {"kind": "mecanum", "num_rollers": 16}})
    assert cfg.params.shape.kind == "mecanum"
    np.testing.assert_array_equal(cfg.params.shape.roller_radius, 9e-3)
    # [layout] without [[wheel]] merges onto the base's layout ...
    cfg = _built({"preset": "atlas", "layout": {"elevation_deg": 30.0}})
    ref = aj.presets.atlas(math.radians(30.0))
    np.testing.assert_allclose(cfg.params.layout.contact_dirs, ref.contact_dirs, atol=1e-15)
    assert float(cfg.params.layout.sphere_radius) == 1.22
    # ... unless it names another preset
    cfg = _built({"preset": "atlas", "layout": {"preset": "orthogonal"}})
    np.testing.assert_array_equal(cfg.params.layout.contact_dirs, np.eye(3))
    # [[wheel]] tables replace the preset's layout; per-wheel lists follow the wheel count
    wheels = [
        {"azimuth_deg": a, "latitude_deg": -30.0, "radius_m": 0.05} for a in (0, 90, 180, 270)
    ]
    cfg = _built(
        {
            "layout": {"sphere_radius_m": 0.5},
            "wheel": wheels,
            "platform": {"contact_stiffness_n_per_m": [1e5, 2e5, 3e5, 4e5]},
            "drive": {"constant": [1.0, 1.0, 1.0, 1.0]},
        }
    )
    assert cfg.params.num_wheels == 4
    np.testing.assert_array_equal(cfg.params.contact_stiffness, [1e5, 2e5, 3e5, 4e5])
    np.testing.assert_array_equal(cfg.params.shape.base_radius, 0.05)
    # --preset overrides the file's preset; --t-end overrides [run]
    cfg = _built({"preset": "atlas", "run": {"dt_s": 1e-3}}, preset="orthogonal_rigid", t_end=2.0)
    assert cfg.preset == "orthogonal_rigid" and cfg.params.rigid_contact
    assert cfg.run.t_end_s == 2.0 and cfg.run.dt_s == 1e-3


def test_sphere_inertia_forms():
    for value, diag in ((2.0, [2.0, 2.0, 2.0]), ([1.0, 2.0, 3.0], [1.0, 2.0, 3.0])):
        cfg = _built({"platform": {"sphere_inertia_kg_m2": value}})
        np.testing.assert_array_equal(cfg.params.sphere_inertia, np.diag(diag))
    m = [[2.0, 0.1, 0.0], [0.1, 2.0, 0.0], [0.0, 0.0, 1.0]]
    cfg = _built({"platform": {"sphere_inertia_kg_m2": m}})
    np.testing.assert_array_equal(cfg.params.sphere_inertia, m)


def test_thesis_figure_references():
    def refs(preset, profile="thesis", **platform):
        cfg = _built(
            {
                "preset": preset,
                "wheel_shape": {"profile": profile},
                **({"platform": platform} if platform else {}),
            }
        )
        return thesis_figures(cfg.params, cfg.drive)

    assert refs("orthogonal") == {"displacement": "Fig. 3.12"}
    assert refs("orthogonal", profile="geometric") == {}
    assert refs("orthogonal_rigid", profile="half_sine") == {}

    assert refs("orthogonal_rigid") == {"displacement": "Fig. 3.8"}
    assert refs("orthogonal", contact_damping_n_s_per_m=0.0) == {"displacement": "Fig. 3.11"}
    assert refs("orthogonal", contact_damping_n_s_per_m=1234.0) == {}
    assert refs("atlas") == {}
    cfg = _built(
        {"preset": "orthogonal_rigid", "wheel_shape": {"roundness": 0.3, "profile": "thesis"}}
    )
    assert thesis_figures(cfg.params, cfg.drive) == {"displacement": "Fig. 3.6"}


def test_a_closed_pipe_ends_the_command_quietly(tmp_path):
    """`atlasjax config init | head -1`: when the reader of stdout goes away the command
    stops with 141 (128 + SIGPIPE) and no traceback, like other command-line tools."""
    import subprocess
    import sys

    proc = subprocess.Popen(
        [sys.executable, "-c", "from atlasjax.cli import main; raise SystemExit(main())",
         "config", "init"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    proc.stdout.close()  # before the command writes anything
    with proc.stderr:
        err = proc.stderr.read().decode()
    assert proc.wait(timeout=120) == 141, err
    assert "Traceback" not in err and "Exception ignored" not in err, err
