"""`atlasjax validate --design`: a design and its start on the optimiser's duty motions, in
MuJoCo with the exported contact compliance and in atlasjax (short horizons)."""

import json

import numpy as np
import pytest

import atlasjax as aj
from atlasjax._config.platform import load_config
from atlasjax._validate._design import design_motions, mujoco_options

pytest.importorskip("mujoco")

DESIGN = 'preset = "atlas"\n[layout]\nelevation_deg = 30.0\n[platform]\nrigid_mount = true\n'
START = 'preset = "atlas"\n[platform]\nrigid_mount = true\n'


def test_motions_are_the_flagship_duty_motions():
    from atlasjax._config.optimize import merge_study

    got = np.stack(list(design_motions().values()))
    want = merge_study(None)["duty_cycle"]["vibration_omegas_rad_s"]
    np.testing.assert_array_equal(got, np.asarray(want))


def test_mujoco_step_resolves_the_compliant_contacts():
    """The atlas preset mounts its wheels (0.25 kg) compliantly and damps its contacts with
    8500 N s/m: 0.2 ms is too long for them, the chosen round fraction of it is accepted."""
    p = load_config(None, preset="atlas").params
    opts = mujoco_options(p)
    k = 2.0e-4 / opts["timestep"]
    assert k > 1 and abs(k - round(k)) < 1e-9
    assert opts["compliant_mounts"] and opts["contact"] == "compliant"
    aj.to_mjcf(p, **opts)
    with pytest.raises(ValueError, match="timestep"):
        aj.to_mjcf(p, **{**opts, "timestep": 2.0e-4})


def test_cli_validate_design(tmp_path):
    from atlasjax.cli import main

    design, start = tmp_path / "design.toml", tmp_path / "start.toml"
    design.write_text(DESIGN)
    start.write_text(START)
    out = tmp_path / "v"
    args = ["validate", "--design", str(design), "--start", str(start), "--t-end", "0.1"]
    assert main([*args, "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert set(s["motions"]) == {"about_z", "about_x", "about_y"}
    for name, runs in s["motions"].items():
        for eng in ("mujoco", "atlasjax"):
            a, b = (runs[k][eng]["displacement"] for k in ("start", "design"))
            assert runs["improvement"][eng]["peak"] == pytest.approx(a["peak_m"] / b["peak_m"])
            assert a["peak_m"] > 1e-5 and b["peak_m"] > 1e-5  # the gaps do excite the sphere
            # the sphere turns at J ω in both engines (MuJoCo: within its creep and the
            # per-step spikes at the cusps, which a 0.1 s mean does not average away)
            # (atlasjax about y: 0.6 %. The 0.1 s window holds a non-integer number of each
            # wheel's roller passes, so the mean keeps part of the rate ripple; measured
            # 0.42 % about y against < 0.2 % about z and x. The limit is the window's.)
            tol = (0.6 if name == "about_y" else 0.2) if eng == "atlasjax" else 3.0
            for k in ("start", "design"):
                assert runs[k][eng]["rate"]["mean_rate_error_pct"] < tol
    # about z every wheel turns at the same speed and phase: the sphere moves vertically only
    for k in ("start", "design"):
        for eng in ("mujoco", "atlasjax"):
            p2p = s["motions"]["about_z"][k][eng]["displacement"]["p2p_axis_m"]
            assert max(p2p[0], p2p[1]) < 1e-3 * p2p[2]
    # ... and at 12 rad/s per wheel under gravity alone the cusps throw it off its wheels: both
    # engines say so (MuJoCo's unilateral contacts open, atlasjax's springs would pull)
    r = s["motions"]["about_z"]["start"]
    assert r["contact_lost"]
    assert max(r["mujoco"]["contact_fraction"]) < 1.0
    assert max(r["atlasjax"]["min_normal_force_n"]) < 0.0
    assert main([*args[:-4], "--start", "no_such_preset", "--out", str(out)]) == 2
