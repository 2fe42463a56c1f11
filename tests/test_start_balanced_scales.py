"""`balance = "start"`: the vibration motion scales are the start design's worst-phase peaks,
given to the compiled loss at run time and read from its first evaluation (no separate
program computes them); the same evaluations carry the per-motion worst phases that the
held-out check starts its runs from."""

from __future__ import annotations

import types

import jax.numpy as jnp
import numpy as np
import pytest

import atlasjax as aj
from atlasjax._optimize.constraints import Constraints
from atlasjax._optimize.design import DesignSpace
from atlasjax._optimize.objectives import (
    DutyCycle,
    Objective,
    start_motion_scales,
    worst_phase_table,
)
from atlasjax._optimize.report import held_out_check
from atlasjax._optimize.run import OptimizeConfig, Problem, optimize

OMEGAS = [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]


def _problem(scales="start"):
    params = aj.thesis_atlas_params(
        vibration_model="coupled", contact_damping=8500.0, gravity=(0.0, 0.0, -9.81)
    )
    duty = DutyCycle.default(3, directions=6, vibration_omegas=OMEGAS, t1=0.02)
    vib = {"metric": "worst_phase", "motion_scales_m": scales, "no_worse": True}
    return Problem(
        DesignSpace(params, free={"elevation": "tied"}),
        Objective({"isotropy": 1.0, "vibration": 1.0}, duty, {"vibration": vib}),
        Constraints(),
    )


@pytest.fixture(scope="module")
def deferred():
    return _problem()


def test_the_scales_are_the_start_designs_peaks_and_the_loss_equals_the_fixed_one(deferred):
    """Resolved from one evaluation of the compiled loss at the start design, the scales
    equal the stand-alone worst-phase program's (to rounding: two programs); the loss and
    its gradient equal those of the objective with the same scales typed in as numbers, and
    at the start the balanced term is the largest scale (every ratio is 1)."""
    p = deferred
    assert p.num_motion_scales == 2 and p.needs_motion_scales
    sc = p.motion_scales()
    assert not p.needs_motion_scales and sc.shape == (2,)
    p0 = p.space.to_params(p.space.initial_vector())
    np.testing.assert_allclose(sc, start_motion_scales(p.objective, p0), rtol=1e-12)
    fixed = _problem([float(v) for v in sc])
    assert fixed.num_motion_scales == 0
    x = jnp.asarray(p.space.initial_vector())[None] + jnp.array([[0.05]])
    (f, aux), g = p.value_and_grad(x, p.unit_coefficients())
    (f2, aux2), g2 = fixed.value_and_grad(x, fixed.unit_coefficients())
    np.testing.assert_allclose(f, f2, rtol=1e-13)
    np.testing.assert_allclose(g, g2, rtol=1e-10)
    assert p.unit_coefficients().shape == (len(p.term_names) + 1 + 2,)
    (_, a0), _ = p.value_and_grad(
        jnp.asarray(p.space.initial_vector())[None], p.unit_coefficients("vibration")
    )
    j = p.term_names.index("vibration")
    assert float(a0["terms"][0, j]) == pytest.approx(float(np.max(sc)), rel=1e-12)
    # the per-motion fields ride along: (motions,) peaks, (motions, wheels) phases
    d = a0["diagnostics"]
    assert d["worst_phase_peak_m"].shape == (1, 2) and d["worst_phase_phases"].shape == (1, 2, 3)
    np.testing.assert_allclose(d["worst_phase_smooth_peak_m"][0], sc, rtol=1e-12)


def test_bad_scales_and_missing_scales_are_refused(deferred):
    p = _problem()
    with pytest.raises(ValueError, match="motion_scales_m"):
        p.set_motion_scales([0.0, 1e-4])
    with pytest.raises(ValueError, match="motion_scales_m"):
        p.set_motion_scales([1e-4])
    assert p.needs_motion_scales  # a refused value is not kept
    p0 = p.space.to_params(p.space.initial_vector())
    with pytest.raises(ValueError, match="start design"):
        p.objective.evaluate(p0)
    with pytest.raises(ValueError, match="does not take them"):
        _problem([1e-4, 1e-4]).objective.evaluate(p0, jnp.ones(2))
    with pytest.raises(ValueError, match='numbers or "start"'):
        _problem("begin")


def test_the_run_reads_the_scales_and_worst_phases_from_its_own_evaluations(
    deferred, monkeypatch
):
    """`optimize` resolves the scales from its first evaluation of the starts and keeps the
    worst phases of the start design and of the optimum (`OptimizeResult.worst_phase`);
    they equal the stand-alone search's, and the held-out check gives the same numbers
    from them as from its own search."""
    p = _problem()
    res = optimize(p, OptimizeConfig(method="adam", steps=2, num_starts=2), progress=False)
    assert not p.needs_motion_scales
    np.testing.assert_allclose(p.motion_scales(), deferred.motion_scales(), rtol=1e-12)
    om = jnp.asarray(OMEGAS)
    p0 = p.space.to_params(p.space.initial_vector())
    for label, params in (("before", p0), ("after", res.params)):
        own, table = res.worst_phase[label], worst_phase_table(params, om)
        for k in ("peak_m", "phases", "speeds"):
            np.testing.assert_allclose(own[k], np.asarray(table[k]), rtol=1e-12, atol=1e-15)
    kw = dict(phases=1, t1=0.03, seed=3, settle=0.0)
    b = held_out_check(p, types.SimpleNamespace(params=res.params), **kw)
    import atlasjax._optimize.report as report

    def no_search(*a, **k):
        raise AssertionError("the held-out check searched phases the run had evaluated")

    monkeypatch.setattr(report.objectives, "worst_phase_table", no_search)
    a = held_out_check(p, res, **kw)
    for ma, mb in zip(a["motions"], b["motions"]):
        for k in ("before_m", "after_m", "worst_phase_before_m", "worst_phase_after_m"):
            assert ma[k] == pytest.approx(mb[k], rel=1e-10), k
    assert a["sentence"] == b["sentence"]
