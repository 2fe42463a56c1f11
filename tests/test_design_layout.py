"""`atlasjax design` with `[spec.choices] layout = "optimized"`: each candidate's layout
also from the converged optimiser (the parts' motor-torque tail over every wheel's azimuth,
latitude and tilt), both layouts sized, the better by `rank_by` kept (docs/design.md).

The smoothed critical preload against the exact one; on a small specification the
optimiser lowers the loss from the ring, keeps its constraints, and the sheet reports the
comparison from its numbers; its design.toml builds the optimised layout."""

from __future__ import annotations

import math
import tomllib

import jax.numpy as jnp
import numpy as np
import pytest
from test_design_spec import SMALL_SPEC

import atlasjax as aj
from atlasjax._design import layout as L
from atlasjax._design import sizing
from atlasjax._layout import contact_frame

D = aj.design

# the small specification of the design tests, three Mecanum wheels, ranked by torque,
# with the optimiser's layouts
SPEC = (
    SMALL_SPEC.replace('wheel_types = ["standard"]', 'wheel_types = ["mecanum"]')
    .replace(
        "wheel_counts = [3, 4]", 'wheel_counts = [3]\nrank_by = "torque"\nlayout = "optimized"'
    )
    .replace(
        "samples = 4000\nverify_samples = 4000\nchunk_size = 2000",
        "samples = 2000\nverify_samples = 2000\nchunk_size = 1000",
    )
)


def test_smoothed_critical_preload_bounds_the_exact_one_from_above():
    """max(0, max lower end) ≤ the log-sum-exp ≤ it + τ log(count + 1), per part, and the
    torque surrogate approaches T* as its temperature falls."""
    cfg = aj.config.resolve(tomllib.loads(SPEC))
    spec = D.spec_from_config(cfg)
    p = D.candidate_params(cfg.params, "mecanum", 3, spec)
    u = D.preload_direction(p.layout)
    for mu in (0.6, 0.15):  # no preload needed at 0.6 with gravity; some at 0.15
        q = aj.make_params(
            p.layout,
            sphere_mass=float(p.sphere_mass),
            gravity=(0.0, 0.0, -9.81),
            friction=mu,
            rolling_arm=5e-4,
        )
        loads = sizing.part_loads(q, spec.envelope, u)
        exact = float(sizing.critical_preload(q, loads))
        count = 2 * loads.c.size + 1
        for tau in (1.0, 0.1):
            s = float(L.smooth_critical_preload(q, loads, tau))
            assert exact <= s <= exact + tau * math.log(count) + 1e-9
        # the torque surrogate: log-sum-exp at 1e-4 N m over the cases and wheels (at most
        # 1e-4 log(count) above), plus its smoothed |T| (1e-6 N m) and softplus normal force
        # (1e-3 N scale, times the rolling arm): the 1e-3 relative slack covers those and
        # the rounding of a 7 N m torque, far below the 10 % the layout test asks for
        T_exact, _ = sizing.torque_and_speed(q, loads, exact)
        T_s = float(L.smooth_torque(q, loads, exact, 1e-4))
        assert float(T_exact) <= T_s + 1e-6 and T_s - float(T_exact) < 1e-4 * math.log(
            2 * loads.c.size
        ) + 1e-3 * float(T_exact)
    assert exact > 0.0


@pytest.fixture(scope="module")
def optimised(tmp_path_factory):
    out = tmp_path_factory.mktemp("design_layout")
    cfg = aj.config.resolve(tomllib.loads(SPEC))
    return out, D.run_design_case(cfg, out)


def test_optimised_layout_lowers_the_torque_tail_and_keeps_its_constraints(optimised):
    _, s = optimised
    (c,) = s["candidates"]
    opt = c["optimizer"]
    assert opt["reason"].startswith("converged") and opt["steps"] >= 2
    assert opt["loss_optimum_n_m"] < 0.9 * opt["loss_ring_n_m"]  # at least 10 % lower
    assert opt["penalty"] < 1e-9  # separation, weight share and σ_min hold
    # both layouts were sized on the 2000 parts; ranked by torque, the optimiser's is kept
    # because its sized torque is lower too (the loss is over 128 other parts)
    assert c["layout"] == "optimized" and opt["kept"]
    ring = c["ring"]["motor_torque_n_m"]
    assert math.isfinite(ring) and c["motor_torque_n_m"] < 0.95 * ring
    # the independent check meets P(slip) <= 1 % within its interval (as the sheet
    # states it); on 2000 parts the interval's upper end stays within 3 %
    v = c["verification"]["slip"]
    assert c["feasible"] and v["low"] <= 0.01 and v["high"] < 0.03
    # the sheet's layout is a per-wheel one, not the ring's template
    lat = [w["latitude_deg"] for w in c["wheels"]]
    assert np.ptp(lat) > 0.1 or np.ptp([w["tilt_deg"] for w in c["wheels"]]) > 0.1


def test_sheet_reports_the_layout_comparison_and_builds_it(optimised):
    out, s = optimised
    (c,) = s["candidates"]
    text = (out / "report.md").read_text()
    opt = c["optimizer"]
    assert f"after {opt['steps']} steps" in text
    assert ("so it was kept" in text) == (c["layout"] == "optimized")
    cfg = aj.config.load_config(out / "design.toml")
    got = np.asarray(cfg.params.layout.contact_dirs)
    az, lat, tilt = (
        np.radians([w[k] for w in c["wheels"]]) for k in ("azimuth_deg", "latitude_deg", "tilt_deg")
    )
    R, _ = contact_frame(jnp.asarray(az), jnp.asarray(lat), jnp.asarray(tilt))
    np.testing.assert_allclose(got, np.asarray(R), atol=1e-9)


def test_docs_quote_the_kept_design_layouts_study(load_script):
    """docs/design.md's block is the rendering of the kept optimize/design_layouts.json,
    and the kept study is what the docs say it is: the built-in specification with the
    optimiser's layouts, ranked by torque, every candidate sized both ways, the kept
    layout the better by torque."""
    import json
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    m = load_script("optimize/design_layouts.py")
    kept = json.loads((root / "optimize" / "design_layouts.json").read_text())
    text = (root / "docs" / "design.md").read_text()
    assert m.quoted(text, kept) == text, "run python optimize/design_layouts.py --keep"
    assert kept["rank_by"] == "torque" and len(kept["rows"]) == 4
    for r in kept["rows"]:
        better = r["optimized_torque_n_m"] < r["ring_torque_n_m"]
        assert r["kept"] == ("optimized" if better else "isotropic ring"), r["candidate"]
