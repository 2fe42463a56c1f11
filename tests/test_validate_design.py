"""`atlasjax validate --design`: a design and its start on the optimiser's duty motions, in
MuJoCo with the exported contact compliance and in atlasjax, like for like: the same preload
(sized so that every contact stays pressed), metrics over the same window after the start
transient, a verdict per motion (short horizons, reduced cases)."""

import copy
import dataclasses
import json
import math

import numpy as np
import pytest

import atlasjax as aj
from atlasjax._config.platform import load_config
from atlasjax._validate._design import (
    PRELOAD_SAFETY,
    PRELOAD_STEP,
    TOLERANCE,
    design_motions,
    motion_verdict,
    mujoco_options,
    mujoco_timestep,
    required_preload,
    validate_design,
    with_preload,
)
from atlasjax._vibration import settle_time, slowest_decay_rate

mujoco = pytest.importorskip("mujoco")

DESIGN = 'preset = "atlas"\n[layout]\nelevation_deg = 30.0\n[platform]\nrigid_mount = true\n'
START = 'preset = "atlas"\n[platform]\nrigid_mount = true\n'


def _params(tmp_path, text, name):
    path = tmp_path / name
    path.write_text(text)
    return load_config(path).params


def test_motions_are_the_flagship_duty_motions():
    from atlasjax._config.optimize import merge_study

    got = np.stack(list(design_motions().values()))
    want = merge_study(None)["duty_cycle"]["vibration_omegas_rad_s"]
    np.testing.assert_array_equal(got, np.asarray(want))


def test_mujoco_step_resolves_the_compliant_contacts():
    """The atlas preset mounts its wheels (0.25 kg) compliantly and damps its contacts with
    8500 N s/m: 0.2 ms is too long for them, the chosen round fraction of it is accepted, and
    both platforms of a check share the shorter of their steps."""
    p = load_config(None, preset="atlas").params
    opts = mujoco_options(p)
    k = 2.0e-4 / opts["timestep"]
    assert k > 1 and abs(k - round(k)) < 1e-9
    assert opts["compliant_mounts"] and opts["contact"] == "compliant" and opts["preload_margin"]
    aj.to_mjcf(p, **opts)
    with pytest.raises(ValueError, match="timestep"):
        aj.to_mjcf(p, **{**opts, "timestep": 2.0e-4})
    soft = dataclasses.replace(p, rigid_mount=True)
    assert mujoco_timestep(soft) == 2.0e-4  # the sphere (5 kg) takes 8500 N s/m at 0.2 ms
    assert mujoco_timestep(soft, p) == opts["timestep"]


def test_preload_margin_rests_the_loaded_sphere_on_the_touching_geometry():
    """With `preload_margin` the compliant springs carry the static normal forces N⁰ = K N⁰/K
    at zero overlap: at the reference state, every wheel touches on one roller (its middle),
    at distance 0, with force N⁰ (gravity and a 300 N preload)."""
    p = with_preload(load_config(None, preset="atlas").params, 300.0)
    opts = mujoco_options(p)
    from atlasjax._export.mjcf import to_mjcf_with_info

    xml, info = to_mjcf_with_info(p, **opts)
    N0 = np.asarray(aj.static_normal_forces(p))
    np.testing.assert_allclose(info.contact_margin, N0 / np.asarray(p.contact_stiffness))
    assert np.all(info.contact_margin > 2.0 * info.depth)  # deeper than the gaps
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    for i in range(p.num_wheels):
        d.qpos[m.jnt_qposadr[m.joint(f"wheel{i}_hinge").id]] = info.reference_angles[i]
    mujoco.mj_forward(m, d)
    f = np.zeros(6)
    got = {}
    for c in range(d.ncon):
        con = d.contact[c]
        mujoco.mj_contactForce(m, d, c, f)
        wheel = int(m.geom(con.geom2).name[len("wheel")])
        assert abs(con.dist) < 1e-8
        got.setdefault(wheel, []).append(f[0])
    assert sorted(got) == list(range(p.num_wheels))
    for i, forces in got.items():
        assert len(forces) == 1 and forces[0] == pytest.approx(N0[i], rel=1e-3)
    with pytest.raises(ValueError, match="preload_margin"):
        aj.to_mjcf(p, preload_margin=True)  # stiff contacts have no spring to preload


def test_required_preload_is_exact_for_the_linear_model():
    """The linear model's normal forces shift by P n_c with the preload (n_c the static
    normal forces per newton): the preload that `required_preload` sizes from a run on the
    platform's own load brings the smallest normal force exactly to 0, and the
    displacement does not change with the preload."""
    from atlasjax._validate._atlasjax import run_atlasjax

    p = load_config(None, preset="atlas").params
    w = np.asarray(aj.inverse_kinematics(p.layout, design_motions()["about_z"]))
    own = run_atlasjax(p, w, np.zeros(3), 0.06, 2.0e-4)
    assert np.min(own.normal_forces) < 0  # the cusps throw the sphere off under gravity alone
    P = required_preload(p, np.min(own.normal_forces, 0))
    loaded = run_atlasjax(with_preload(p, P), w, np.zeros(3), 0.06, 2.0e-4)
    assert np.min(loaded.normal_forces) == pytest.approx(0.0, abs=1e-6 * P)
    np.testing.assert_allclose(loaded.displacement, own.displacement, rtol=0, atol=1e-12)
    assert required_preload(p, np.full(3, 1.0)) == 0.0


def test_settle_window_leaves_the_transient_out():
    """Past the settle time (the slowest mode decayed to 1e-3) the window's peak no longer
    depends on where the window starts; from t = 0 the start transient raises it (atlas
    start, yaw, atlasjax with the rolling added mass, as the check runs it)."""
    from atlasjax._validate._atlasjax import run_atlasjax

    p = dataclasses.replace(load_config(None, preset="atlas").params, rolling_inertia=True)
    s = settle_time(p)
    assert s == pytest.approx(0.05 * math.ceil(math.log(1e3) / slowest_decay_rate(p) / 0.05))
    assert 0.3 < s < 1.0
    w = np.asarray(aj.inverse_kinematics(p.layout, design_motions()["about_z"]))
    run = run_atlasjax(p, w, np.zeros(3), s + 0.25, 2.0e-4)
    r = np.linalg.norm(run.displacement, axis=1)

    def peak(t0):
        return np.max(r[run.t >= t0 - 1e-9])

    assert peak(s + 0.1) == pytest.approx(peak(s), rel=1e-3)
    assert peak(0.0) > 1.1 * peak(s)


def _runs(r_mj, r_aj, pressed=(True, True)):
    runs = {k: {"contacts_pressed": v} for k, v in zip(("start", "design"), pressed)}
    runs["improvement"] = {"mujoco": {"peak": r_mj}, "atlasjax": {"peak": r_aj}}
    return runs


def test_verdict_follows_from_the_numbers():
    v = motion_verdict("about_x", _runs(2.4, 2.3))
    assert v["relative_difference"] == pytest.approx(2.4 / 2.3 - 1)
    assert v["confirmed"] and "confirmed within 10 %" in v["sentence"]
    assert "2.4x" in v["sentence"] and "2.3x" in v["sentence"] and "+4.35 %" in v["sentence"]
    assert not motion_verdict("about_x", _runs(2.4, 2.0))["confirmed"]  # +20 %
    assert motion_verdict("about_x", _runs(0.91, 1.0))["confirmed"]  # -9 %
    lost = motion_verdict("about_x", _runs(2.3, 2.3, pressed=(True, False)))
    assert not lost["confirmed"] and "lifted off" in lost["sentence"]
    assert TOLERANCE == 0.10


def test_reduced_check(tmp_path):
    """One motion, 0.12 s, rigid mounts: the auto preload keeps every contact pressed in both
    engines, atlasjax's displacement does not depend on it, the metrics come from the
    window after the settle time and the verdict from the ratios."""
    ri = "rolling_inertia = true\n"  # the prediction's model already: no run as given
    design = _params(tmp_path, DESIGN + ri, "design.toml")
    start = _params(tmp_path, START + ri, "start.toml")
    s = validate_design(design, start, t_end=0.12, settle=0.06, motions=("about_z",))
    assert list(s["motions"]) == ["about_z"] and s["settle_source"] == "set"
    need = s["preload_required_n"]["both"]
    assert need > 0 and s["preload_source"] == "auto"
    assert s["preload_n"] == PRELOAD_STEP * math.ceil(PRELOAD_SAFETY * need / PRELOAD_STEP)
    runs = s["motions"]["about_z"]
    for k in ("start", "design"):
        r = runs[k]
        assert np.all(np.asarray(r["mujoco"]["contact_fraction"]) == 1.0)
        assert np.min(r["atlasjax"]["min_normal_force_n"]) > 0
        assert np.min(r["mujoco"]["min_normal_force_n"]) > 0
        assert r["contacts_pressed"] and r["preload_effect_m"] < 1e-12
        assert "atlasjax_as_given" not in r
        assert r["mujoco"]["displacement"]["peak_m"] > 1e-4  # the gaps do excite the sphere
        assert r["mujoco_settle_speed_m_s"] < 1e-6
        # the engines agree on the platform itself, not only on the ratio
        a, b = (r[e]["displacement"]["peak_m"] for e in ("mujoco", "atlasjax"))
        assert a == pytest.approx(b, rel=0.05)
    imp = runs["improvement"]
    for eng in ("mujoco", "atlasjax"):
        a, b = (runs[k][eng]["displacement"]["peak_m"] for k in ("start", "design"))
        assert imp[eng]["peak"] == pytest.approx(a / b)
    v = runs["verdict"]
    assert v == motion_verdict("about_z", runs) and s["verdicts"] == [v]
    assert s["all_confirmed"] == v["confirmed"]
    assert abs(v["relative_difference"]) < 0.05, v["sentence"]
    # an explicit preload is applied as given
    with pytest.raises(ValueError, match="preload"):
        validate_design(design, start, preload=-1.0)
    with pytest.raises(ValueError, match="t_end"):
        validate_design(design, start, t_end=0.05, settle=0.06)
    with pytest.raises(ValueError, match="motions"):
        validate_design(design, start, motions=("about_w",))


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--preload", "-5"], "--preload"),
        (["--preload", "lots"], "--preload"),
        (["--settle", "soon"], "--settle"),
        (["--t-end", "0.1", "--settle", "0.2"], "longer than `--settle`"),
        (["--t-end", "-1"], "--t-end"),
        (["--start", "no_such_preset"], "--start"),
    ],
)
def test_cli_options_are_checked(tmp_path, capsys, extra, message):
    from atlasjax.cli import main

    design = tmp_path / "design.toml"
    design.write_text(DESIGN)
    args = ["validate", "--design", str(design), "--start", "atlas", "--out", str(tmp_path)]
    assert main([*args, *extra]) == 2
    assert message in capsys.readouterr().err


# slow: the whole CLI path on the three motions (about 15 s on two cores); the default
# `test_reduced_check` covers the check itself on one motion and
# `test_cli_options_are_checked` the command's options
@pytest.mark.slow
def test_cli_validate_design(tmp_path, capsys):
    from atlasjax.cli import main

    design, start = tmp_path / "design.toml", tmp_path / "start.toml"
    design.write_text(DESIGN)
    start.write_text(START)
    out = tmp_path / "v"
    args = ["validate", "--design", str(design), "--start", str(start), "--t-end", "0.15"]
    rc = main([*args, "--settle", "0.05", "--preload", "900", "--out", str(out)])
    s = json.loads((out / "summary.json").read_text())
    assert rc == (0 if s["all_confirmed"] else 1)
    assert s["preload_n"] == 900.0 and s["preload_source"] == "set"
    assert set(s["motions"]) == {"about_z", "about_x", "about_y"}
    printed = capsys.readouterr().out
    report = (out / "report.md").read_text()
    for name, runs in s["motions"].items():
        assert runs["verdict"]["sentence"] in printed and runs["verdict"]["sentence"] in report
        for k in ("start", "design"):
            assert runs[k]["contacts_pressed"]
            for eng in ("mujoco", "atlasjax"):
                # the sphere turns at J ω in both engines (MuJoCo: within its creep)
                tol = 0.6 if eng == "atlasjax" else 3.0
                assert runs[k][eng]["rate"]["mean_rate_error_pct"] < tol
    # about z every wheel turns at the same speed and phase: the sphere moves vertically only
    for k in ("start", "design"):
        for eng in ("mujoco", "atlasjax"):
            p2p = s["motions"]["about_z"][k][eng]["displacement"]["p2p_axis_m"]
            assert max(p2p[0], p2p[1]) < 1e-2 * p2p[2]
    other = copy.deepcopy(s["motions"]["about_x"])
    other["improvement"]["mujoco"]["peak"] *= 1.5
    assert not motion_verdict("about_x", other)["confirmed"]


def test_envelope_contacts_take_ideal_mecanum_rollers_and_refuse_cylinders():
    """The design check's one-roller-per-wheel contact (`envelope_contacts`) needs a support
    that changes hands midway between roller middles: barrels and the ideal Mecanum rollers
    of the geometric profile (F21) have it, eq. 4.6's cylinders do not. On ideal rollers a
    short compliant run keeps every wheel touching through one roller at a time."""
    from atlasjax._validate._mujoco import run_mujoco

    base = aj.thesis_atlas_params(wheel="mecanum", rigid_contact=False, rigid_mount=True)
    shape = aj.WheelShape.mecanum(16.0, 9e-3, 0.0758, profile="geometric", num_wheels=3)
    ideal = dataclasses.replace(base, shape=shape)
    w = np.asarray(aj.inverse_kinematics(ideal.layout, np.array([0.0, 0.0, 1.0])))
    opts = mujoco_options(ideal)
    run = run_mujoco(ideal, w, 0.05, settle_s=0.05, envelope_contacts=True, **opts)
    np.testing.assert_array_equal(run.contact_fraction, 1.0)
    assert np.all(run.normal_forces[1:] > 0.0)
    with pytest.raises(ValueError, match="envelope_contacts"):
        run_mujoco(base, w, 0.01, envelope_contacts=True, **mujoco_options(base))
