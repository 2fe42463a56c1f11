"""The one configuration of every command (atlasjax/_config/, docs/config.md): generated
docs, one file for all commands, errors that name the key in every command, refused and
flagged runs, `atlasjax config init|check`, the shared status codes, presets that hold
their contacts, and the persistent compilation cache.

Everything here runs before any compile except the tests marked slow and the one
roller-pass simulation (0.02 s simulated).
"""

from __future__ import annotations

import contextlib
import io
import itertools
import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

import atlasjax as aj
from atlasjax import _kinematics, _simulate
from atlasjax._check_case import check_file
from atlasjax._config import docs, schema
from atlasjax._config.optimize import FLAGSHIP
from atlasjax._config.platform import SIM_PRESETS, load_config, resolve
from atlasjax._config.starter import starter_file
from atlasjax._dynamics import static_normal_forces
from atlasjax._limits import MIN_STEPS_PER_PASS, estimate, roller_pass
from atlasjax._montecarlo import model as mc
from atlasjax._montecarlo_case import default_config
from atlasjax.cli import enable_compile_cache, main

ROOT = Path(__file__).resolve().parents[1]
ATLAS = ROOT / "examples" / "atlas.toml"


def run_cli(*argv):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main([str(a) for a in argv])
    return rc, out.getvalue(), err.getvalue()


# ---------------------------------------------------------------------------- generated docs
def test_generated_docs_are_up_to_date():
    """docs/config.md's key tables and docs/atlasjax.schema.json are what
    `python docs/scripts/config_docs.py` writes from the declaration."""
    md = (ROOT / "docs" / "config.md").read_text()
    assert docs.update_markdown(md) == md, "run python docs/scripts/config_docs.py"
    committed = (ROOT / "docs" / "atlasjax.schema.json").read_text()
    assert committed == docs.json_schema_text(), "run python docs/scripts/config_docs.py"
    for name in SIM_PRESETS:
        assert f"`{name}`" in md, name


def test_json_schema_describes_every_key_with_its_unit():
    s = json.loads(docs.json_schema_text())
    assert set(s["properties"]) == schema.ConfigFile.keys()
    plat = s["$defs"]["PlatformTable"]["properties"]
    assert plat["contact_damping_n_s_per_m"]["x-unit"] == "N s/m"
    assert plat["sphere_mass_kg"]["x-unit"] == "kg" and "description" in plat["friction"]
    assert s["$defs"]["PlatformTable"]["additionalProperties"] is False  # unknown keys flagged


# ---------------------------------------------------------------------------- one file
def test_atlas_example_is_valid_for_every_command():
    rep = check_file(ATLAS)
    assert rep["commands"] == ["kinematics", "export-mjcf", "simulate", "optimize", "montecarlo"]
    cfg = rep["config"]
    assert cfg["optimize"]["study"].startswith("Atlas layout")
    assert cfg["optimize"]["duty_cycle"]["num_phases"] == 8  # the flagship default, merged
    assert cfg["montecarlo"]["samples"] == 200
    run = {"t_end_s": 1.0, "dt_s": 1e-3, "substeps": 10, "smooth_p": 16.0}  # over [run]
    assert cfg["montecarlo"]["run"] == run
    assert cfg["run"]["t_end_s"] == 5.0 and cfg["platform"]["gravity_m_per_s2"][2] == -9.81
    # every study reads the same platform
    c = resolve(tomllib.loads(ATLAS.read_text()))
    problem, _, _ = aj.optimize.build_study(c)
    start = problem.space.to_params(problem.space.initial_vector())
    np.testing.assert_allclose(start.layout.contact_dirs, c.params.layout.contact_dirs, atol=1e-12)
    m = aj.montecarlo.config_from_dict(c)
    np.testing.assert_array_equal(m.model.nominal.contact_damping, c.params.contact_damping)
    np.testing.assert_array_equal(m.scenario.wheel_speeds, [0.1, 1.2, 0.9])


def test_atlas_example_runs_kinematics_and_export(tmp_path):
    rc, out, err = run_cli("kinematics", "--config", ATLAS, "--json")
    assert rc == 0, err
    rep = json.loads(out)
    # the file's [drive] speeds: Ω = J ω
    np.testing.assert_allclose(
        rep["sphere_angular_velocity"], np.array(rep["jacobian"]) @ [0.1, 1.2, 0.9], rtol=1e-12
    )
    rc, out, err = run_cli("export-mjcf", "--config", ATLAS, "--out", tmp_path / "a.xml", "--json")
    assert rc == 0, err
    assert json.loads(out)["num_wheels"] == 3 and (tmp_path / "a.xml").stat().st_size > 10_000


@pytest.mark.slow
def test_atlas_example_drives_simulate_optimize_and_montecarlo(tmp_path):
    rc, out, err = run_cli(
        "simulate", "--config", ATLAS, "--t-end", "0.2", "--no-plots", "--json", "--out",
        tmp_path / "s",
    )  # fmt: skip
    assert rc == 0, err
    s = json.loads(out)
    assert s["status"] == 0 and s["contacts"].startswith("hold")
    rc, out, err = run_cli(
        "montecarlo", "--config", ATLAS, "--samples", "4", "--chunk-size", "4", "--json",
        "--no-progress", "--out", tmp_path / "m",
    )  # fmt: skip
    assert rc == 0, err
    m = json.loads(out)
    assert m["samples_completed"] == 4 and m["contacts"]["slipping"] == 0
    rc, out, err = run_cli(
        "optimize", "--config", ATLAS, "--steps", "2", "--no-plots", "--json", "--out",
        tmp_path / "o",
    )  # fmt: skip
    assert rc == 0, err
    r = json.loads(out)
    assert r["num_steps"] == 2 and r["study"].startswith("Atlas layout")
    again = tomllib.loads((tmp_path / "o" / "config_used.toml").read_text())
    assert again["optimize"]["optimizer"]["steps"] == 2  # the --steps flag won over the file


# ---------------------------------------------------------------------------- errors
BAD = "[platform]\nsphere_mass_kg = -1.0\n"


@pytest.mark.parametrize(
    "argv",
    [
        ["kinematics", "--config"],
        ["simulate", "--config"],
        ["optimize", "--config"],
        ["montecarlo", "--config"],
        ["export-mjcf", "--config"],
        ["config", "check"],
    ],
    ids=lambda a: a[0],
)
def test_every_command_names_the_bad_key(argv, tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text(BAD)
    rc, out, err = run_cli(*argv, f)
    command = argv[0]
    assert rc == 2 and out == ""
    assert err.startswith(f"atlasjax {command}: error: [platform] `sphere_mass_kg` must be")
    assert "positive kg, got -1.0." in err


@pytest.mark.parametrize(
    "text, needle",
    [
        ("[montecarlo]\nsampels = 3\n", "unknown key(s) 'sampels' in [montecarlo]"),
        ("[montecarlo.run]\ndt_s = -1.0\n", "[montecarlo.run] `dt_s` must be positive s"),
        (
            '[montecarlo.parameters.friction]\ndistribution = "cauchy"\nabsolute = 0.1\n',
            "[montecarlo.parameters.friction] `distribution` must be one of",
        ),
        ("[optimize.duty_cycle]\nt1_s = 0.2\n", "'t1_s' in [optimize.duty_cycle]"),
        # was an OverflowError from the simulator's Hermite basis at dt = 1e300
        ("[optimize.duty_cycle]\ndt_s = 1e300\n", "[optimize.duty_cycle] `dt_s` = 1e+300 must"),
        ("[optimize.duty_cycle]\ntrace_t_end_s = 1e-4\n", "must not exceed `trace_t_end_s`"),
        ("[optimize.optimizer]\nsteps = 0\n", "[optimize.optimizer] `steps` must be at least 1"),
        ("[optimize.bounds]\nelevation_deg = [10.0]\n", "`elevation_deg` must be a list of 2"),
        ("[optimize.objective]\nisotropie = 1.0\n", "'isotropie' in [optimize.objective]"),
        ("[wheel_shape]\nroundness = 2\n", "[wheel_shape] `roundness` must lie in [0, 1]"),
        ("[[wheel]]\nradius_m = 0.1\n[[wheel]]\nradius_m = 'x'\n", "[wheel 2] `radius_m`"),
        ("[run]\nsubsteps = 2.5\n", "[run] `substeps` must be an integer"),
        ("title = 3\n", "[top level] `title` must be a string"),
        ("platform = 3\n", "[platform] must be a table"),
        # a key of the former per-command dialects says where it lives now
        ("[platform]\neta = 0.3\n", "`eta` is now [wheel_shape] `roundness`"),
        ("[drive]\nwheel_speeds = [1, 2, 3]\n", "`wheel_speeds` is now [drive] `constant`"),
    ],
)
def test_study_and_platform_errors_name_the_table_and_key(text, needle, tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('preset = "atlas"\n' + text)
    rc, _, err = run_cli("config", "check", f)
    assert rc == 2 and needle in err, err


#: Wrong values of every kind: sign, type, shape, overflow (the default run); zero, bool and a
#: list of lists as well with -m slow (each value costs ~7 s here: most reach the optimiser's
#: trace).
WRONG = [-1.0, "x", [1.0, 2.0], 1e300]
WRONG_MORE = [0, True, [[1.0]]]
FUZZED = [
    *("layout", "wheel_shape", "platform", "drive", "run", "montecarlo"),
    *("optimize.duty_cycle", "optimize.constraints", "optimize.optimizer", "optimize.bounds"),
]


@pytest.mark.parametrize(
    "values", [WRONG, pytest.param(WRONG_MORE, marks=pytest.mark.slow)], ids=["quick", "more"]
)
@pytest.mark.parametrize("table", FUZZED)
def test_every_key_with_a_wrong_value_is_a_config_error_or_valid(table, values):
    """Each key of the table set to each wrong value (on the atlas preset, speed-driven; for
    `[layout]` also on the orthogonal one): building the platform, the Monte Carlo study and
    the optimisation study either succeeds or raises `ConfigError`, never another exception
    (a traceback for the user). When first run it found an OverflowError (duty-cycle
    `dt_s` = 1e300, a step longer than the run). It does not cover valid values in the
    wrong place (`convention` on a non-Atlas layout, a TypeError before; the CLI's
    bad-input table has that case)."""
    from atlasjax._montecarlo_case import config_from_dict
    from atlasjax._optimize_case import build_study

    failures = []
    presets = ("atlas", "orthogonal") if table == "layout" else ("atlas",)
    *outer, name = table.split(".")
    keys = schema.TABLES[table].model_fields
    for key, value, preset in itertools.product(keys, values, presets):
        cfg = d = {"preset": preset}
        for part in outer:
            d = d.setdefault(part, {})
        d[name] = {key: value}
        if table == "drive" and key != "constant":
            d[name]["constant"] = [0.1, 1.2, 0.9]
        try:
            c = resolve(cfg).build()
            for build in (config_from_dict, build_study):
                with contextlib.suppress(aj.config.ConfigError):
                    build(c)
        except aj.config.ConfigError:
            pass
        except Exception as e:  # noqa: BLE001 (the point of the test)
            failures.append(f"{preset}: [{table}] {key} = {value!r}: {type(e).__name__}: {e}")
    assert not failures, "\n".join(failures)


# ---------------------------------------------------------------------------- refused runs
@pytest.mark.parametrize(
    "argv, text, needle",
    [
        (["simulate"], "[run]\nt_end_s = 1e9\n", "[run] `t_end_s` asks for 4e+12 steps"),
        (["simulate", "--t-end", "1e9"], "", "[run] `t_end_s` asks for 4e+12 steps"),
        (["montecarlo"], "[montecarlo.run]\nt_end_s = 1e6\n", "[montecarlo.run] `t_end_s`"),
        (
            ["optimize"],
            "[optimize.duty_cycle]\nt_end_s = 1e7\n",
            "[optimize.duty_cycle] `t_end_s` asks for",
        ),
    ],
)
def test_runs_out_of_reach_are_refused_before_compiling(argv, text, needle, tmp_path):
    f = tmp_path / "huge.toml"
    f.write_text('preset = "atlas"\n' + text)
    rc, out, err = run_cli(*argv, "--config", f, "--out", tmp_path / "o")
    assert rc == 2 and needle in err, err
    assert "steps" in err and ("B " in err or "B:" in err or "TB" in err or "GB" in err)
    assert not (tmp_path / "o").exists()


def test_memory_estimate_is_calibrated_and_scales():
    """The estimate covers XLA's own figure for the default orthogonal run (4 s at 0.25 ms:
    temporaries 514688 B + outputs 122532 B, measured with `memory_analysis()`), and scales
    linearly with time, wheels and batch."""
    e = estimate(4.0, 2.5e-4, 40, 3)
    assert e["num_steps"] == 16000 and e["num_macro_steps"] == 400
    assert 514688 + 122532 < e["memory_bytes"] < 3 * (514688 + 122532)
    assert estimate(8.0, 2.5e-4, 40, 3)["memory_bytes"] == pytest.approx(2 * e["memory_bytes"])
    assert estimate(4.0, 2.5e-4, 40, 6, batch=2)["memory_bytes"] == pytest.approx(
        4 * e["memory_bytes"]
    )


def test_roller_pass_resolution():
    # 14 rollers at 1.2 rad/s: 2.67 Hz, 1496 steps of 0.25 ms per pass
    ok = roller_pass([0.1, 1.2, 0.3], 14.0, 2.5e-4)
    assert ok["status"] == 0
    assert ok["roller_pass_hz"] == pytest.approx(14 * 1.2 / (2 * np.pi), rel=1e-12)
    assert ok["steps_per_roller_pass"] == pytest.approx(1 / (ok["roller_pass_hz"] * 2.5e-4))
    bad = roller_pass([1e6, 1e6, 1e6], 14.0, 2.5e-4)
    assert bad["status"] == aj.Status.UNRESOLVED and "not resolved" in bad["message"]
    # the threshold: just below and just above MIN_STEPS_PER_PASS steps per pass
    w = 2 * np.pi / (14.0 * 2.5e-4 * MIN_STEPS_PER_PASS)
    assert roller_pass([0.999 * w], 14.0, 2.5e-4)["status"] == 0
    assert roller_pass([1.001 * w], 14.0, 2.5e-4)["status"] == aj.Status.UNRESOLVED


def test_unresolved_roller_pass_is_flagged_in_the_status(tmp_path):
    """Wheel speeds of 1e6 rad/s: the run happens, but its status says the time step does
    not resolve the roller passes (exit code 3, message on stderr)."""
    f = tmp_path / "fast.toml"
    f.write_text("[drive]\nconstant = [1e6, 1e6, 1e6]\n[run]\nt_end_s = 0.02\ndt_s = 2.5e-4\n")
    rc, out, err = run_cli("simulate", "--config", f, "--no-plots", "--json", "--out", tmp_path)
    s = json.loads(out)
    assert rc == 3 and s["status"] == aj.Status.UNRESOLVED == 5
    assert "roller-pass frequency is not resolved" in s["status_message"]
    # 14 rollers at 1e6 rad/s: 2.2 MHz, 0.0018 steps of 0.25 ms per roller pass
    assert s["steps_per_roller_pass"] == pytest.approx(2 * np.pi / (14e6 * 2.5e-4), rel=1e-9)
    assert "status 5" in err


# ---------------------------------------------------------------------------- config init/check
@pytest.mark.parametrize("preset", list(SIM_PRESETS))
@pytest.mark.parametrize("study", [None, "optimize", "montecarlo"])
def test_init_writes_a_file_that_checks(preset, study, tmp_path):
    if study and SIM_PRESETS[preset]["drive"]["mode"] == "torque":
        with pytest.raises(aj.config.ConfigError, match="speed-driven preset"):
            starter_file(preset, study)
        return
    text = starter_file(preset, study)
    f = tmp_path / "start.toml"
    f.write_text(text)
    rep = check_file(f)
    assert "simulate" in rep["commands"]
    if study:
        assert study in rep["commands"] and study in rep["config"]
    # the preset's own values are set, the other keys are commented out with their default
    assert f'preset = "{preset}"' in text
    assert "# sphere_mass_kg = 5.0  # [kg] sphere mass M_s" in text
    # and the file describes the preset exactly
    c = resolve(tomllib.loads(text))
    base = load_config(preset=preset).build()
    np.testing.assert_allclose(c.params.contact_damping, base.params.contact_damping)
    np.testing.assert_allclose(c.params.layout.contact_dirs, base.params.layout.contact_dirs)


def test_init_and_check_through_the_cli(tmp_path):
    out = tmp_path / "s.toml"
    assert run_cli("config", "init", "--study", "montecarlo", "--out", out)[0] == 0
    rc, _, err = run_cli("config", "init", "--out", out)
    assert rc == 2 and "--force" in err  # an existing file is not overwritten
    rc, text, err = run_cli("config", "check", out)
    assert rc == 0, err
    # no [optimize]: `atlasjax optimize` runs the flagship study, which this platform takes
    assert "valid for kinematics, export-mjcf, simulate, optimize, montecarlo" in text
    printed = tomllib.loads(text)  # the merged config is valid TOML with every default
    assert printed["platform"]["sphere_mass_kg"] == 5.0 and printed["run"]["substeps"] == 40
    assert printed["montecarlo"]["parameters"]["friction"]["distribution"] == "truncated_normal"
    rc, js, _ = run_cli("config", "check", out, "--json")
    assert rc == 0 and json.loads(js)["estimates"]["simulate"]["num_steps"] == 40000


def test_check_builds_the_studies_optimize_would_run(tmp_path):
    """`config check` refuses what `atlasjax optimize` refuses: a bad `[robust]` (built only
    by the optimiser) fails the check with its key; a platform the flagship study cannot
    run on is valid for the other commands, with the reason noted."""
    f = tmp_path / "r.toml"
    f.write_text('preset = "atlas"\n[optimize]\n[robust]\nsamples = 1\n')
    with pytest.raises(aj.config.ConfigError, match=r"\[robust\] `samples` must be >= 2"):
        check_file(f)
    rc, _, err = run_cli("optimize", "--config", f, "--steps", "1")
    assert rc == 2 and "[robust] `samples`" in err
    f.write_text('preset = "orthogonal"\n')
    rep = check_file(f)
    assert rep["commands"] == ["kinematics", "export-mjcf", "simulate", "montecarlo"]
    assert any("cannot run the flagship study" in n and "elevation" in n for n in rep["notes"])


@pytest.mark.parametrize("source", ["montecarlo", "optimize", "example"])
def test_checked_config_reloads_to_itself(source, tmp_path):
    """What `config check` prints is a config file: checked again, it prints itself (every
    study section in schema keys, e.g. the Monte Carlo tolerances as the file gave them)."""
    first = tmp_path / "first.toml"
    first.write_text(ATLAS.read_text() if source == "example" else starter_file("atlas", source))
    rc, text, err = run_cli("config", "check", first)
    assert rc == 0, err
    again = tmp_path / "again.toml"
    again.write_text(text)
    rc, text2, err = run_cli("config", "check", again)
    assert rc == 0, err
    assert tomllib.loads(text2) == tomllib.loads(text)
    if source == "montecarlo":
        spread = tomllib.loads(text)["montecarlo"]["parameters"]["contact_stiffness"]
        assert spread == {"distribution": "normal", "relative_pct": 10.0}
        assert tomllib.loads(text)["drive"]["constant"] == [0.1, 1.2, 0.9]


def test_flags_override_the_file(tmp_path):
    f = tmp_path / "f.toml"
    f.write_text('preset = "atlas"\n[run]\nt_end_s = 3.0\n[montecarlo]\nsamples = 7\nseed = 3\n')
    c = aj.montecarlo.config_from_dict(tomllib.loads(f.read_text()), samples=5)
    assert c.samples == 5 and c.seed == 3  # the flag wins, the file's other keys stay
    s = load_config(f, t_end=2.0).build()
    assert s.run.t_end_s == 2.0 and s.run.dt_s == 2.5e-4  # flag > file > preset > default
    _, opt, _ = aj.optimize.build_study(dict(FLAGSHIP), steps=4)
    assert opt.steps == 4


# ---------------------------------------------------------------------------- status
def test_one_status_enum_for_every_layer():
    S = aj.Status
    assert (_simulate.STATUS_OK, _simulate.STATUS_NONFINITE, _simulate.STATUS_UNSTABLE) == (
        S.OK,
        S.NONFINITE,
        S.UNSTABLE,
    )
    assert _kinematics.STATUS_SINGULAR == S.SINGULAR and _kinematics.STATUS_NONFINITE == 1
    assert _kinematics.STATUS_ILL_CONDITIONED == S.ILL_CONDITIONED
    assert mc.STATUS_SIM_NONFINITE == mc.STATUS_NONFINITE == S.NONFINITE
    assert mc.STATUS_SIM_UNSTABLE == S.UNSTABLE and mc.STATUS_SINGULAR == S.SINGULAR
    assert len({int(s) for s in S}) == len(S)
    for s in S:
        assert aj.status_message(int(s)) == s.message and s.message
    assert "simulation" in mc.status_message(S.UNSTABLE, sim_status=2)
    # a singular layout reports the shared code through the kinematics
    cond = aj.no_slip_condition(aj.presets.orthogonal(roller_angle=np.pi / 4))
    assert int(cond.status) == S.SINGULAR


# ---------------------------------------------------------------------------- contacts
@pytest.mark.parametrize("preset", list(SIM_PRESETS))
def test_every_preset_presses_every_contact(preset):
    """Gravity carried by the wheels or a preload: every static normal force is positive
    (the margin each preset holds its contacts with is checked by the slow test below)."""
    p = load_config(preset=preset).build().params
    N0 = np.asarray(static_normal_forces(p))
    assert np.all(N0 > 10.0), N0


def test_default_studies_press_every_contact():
    for p in (default_config(samples=1).model.nominal, resolve(FLAGSHIP).params):
        N0 = np.asarray(static_normal_forces(p))
        np.testing.assert_allclose(N0, 25.436, rtol=1e-3)  # 5 kg on three wheels at 40°


@pytest.mark.slow
@pytest.mark.parametrize("preset", list(SIM_PRESETS))
def test_every_preset_holds_its_contacts_over_its_run(preset, tmp_path):
    argv = ("simulate", "--preset", preset, "--no-plots", "--json", "--out", tmp_path)
    rc, out, err = run_cli(*argv)
    s = json.loads(out)
    assert rc == 0, err
    assert s["min_slip_margin_n"] > 0 and s["contacts"].startswith("hold")
    assert s["required_preload_n"] < 0.7 * 34.64 + 1e-9  # the stated 1.5x margin (or gravity)


# ---------------------------------------------------------------------------- compile cache
def test_compile_cache_switches(monkeypatch, tmp_path):
    import jax

    before = jax.config.jax_compilation_cache_dir
    try:
        monkeypatch.setenv("ATLASJAX_CACHE_DIR", str(tmp_path / "c"))
        monkeypatch.setenv("ATLASJAX_NO_COMPILE_CACHE", "1")
        assert enable_compile_cache() is None  # the environment variable turns it off
        monkeypatch.setenv("ATLASJAX_NO_COMPILE_CACHE", "0")
        assert enable_compile_cache(off=True) is None  # so does --no-compile-cache
        assert enable_compile_cache() == tmp_path / "c"
        assert jax.config.jax_compilation_cache_dir == str(tmp_path / "c")
    finally:
        jax.config.update("jax_compilation_cache_dir", before)


@pytest.mark.slow
def test_second_run_loads_compiled_programs(tmp_path):
    env = {**os.environ, "ATLASJAX_CACHE_DIR": str(tmp_path / "cache"), "PYTHONPATH": str(ROOT)}
    env.pop("ATLASJAX_NO_COMPILE_CACHE", None)
    cmd = [sys.executable, "-m", "atlasjax", "simulate", "--t-end", "0.1", "--no-plots", "--json"]
    runs = [
        json.loads(subprocess.run(
            cmd + ["--out", str(tmp_path / f"o{i}")], env=env, capture_output=True, text=True,
            check=True,
        ).stdout)
        for i in range(2)
    ]  # fmt: skip
    assert any((tmp_path / "cache").iterdir())
    assert runs[1]["compile_time_s"] < 0.5 * runs[0]["compile_time_s"]
    assert runs[1]["peak_displacement_m"] == runs[0]["peak_displacement_m"]
