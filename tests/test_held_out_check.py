"""The optimiser's held-out check: the optimum against the start on motions, phases and
horizons that the objective never saw, with a sentence computed from its numbers."""

from __future__ import annotations

import logging
import threading
import types

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import atlasjax as aj
import atlasjax._optimize.report as report
from atlasjax._optimize.constraints import Constraints
from atlasjax._optimize.design import DesignSpace
from atlasjax._optimize.objectives import DutyCycle, Objective
from atlasjax._optimize.report import held_out_check, held_out_segments, report_markdown
from atlasjax._optimize.run import Problem

T1, PHASES, SEED = 0.06, 2, 5


@pytest.fixture(scope="module")
def problem():
    params = aj.thesis_atlas_params(
        vibration_model="coupled", contact_damping=8500.0, gravity=(0.0, 0.0, -9.81)
    )
    duty = DutyCycle.default(
        3, directions=6, vibration_omegas=[[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]], t1=0.02
    )
    return Problem(
        DesignSpace(params, free={"elevation": "tied"}),
        Objective({"isotropy": 1.0, "vibration": 1.0}, duty),
        Constraints(),
    )


def _result(problem, elevation_shift):
    x = np.asarray(problem.space.initial_vector()) + elevation_shift
    return types.SimpleNamespace(params=problem.space.to_params(jnp.asarray(x)))


def _direct_peak(params, omega, phases, duty):
    """The largest peak over the phases, one `simulate` call per phase."""
    w = aj.inverse_kinematics(params.layout, jnp.asarray(omega))
    peaks = []
    for ph in phases:
        th0 = jnp.asarray(ph) * 2.0 * jnp.pi / params.shape.num_rollers
        r = aj.simulate(
            params,
            aj.constant_speed_drive(w, wheel_angles0=th0),
            T1,
            dt=duty.dt,
            substeps=duty.substeps,
            smooth_p=duty.smooth_p,
        )
        peaks.append(float(r.peak_displacement_m))
    return max(peaks)


def test_held_out_peaks_equal_direct_runs_and_the_sentence_follows(problem):
    res = _result(problem, 0.4)
    extra = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]  # roll is a duty motion: not repeated
    ho = held_out_check(
        problem,
        res,
        phases=PHASES,
        t1=T1,
        seed=SEED,
        extra_omegas=extra,
        settle=0.0,
        worst_phase_runs=False,
    )  # from rest, random phases only: one `simulate` call per run, as `_direct_peak`
    assert ho["settle_s"] == 0.0 and "runs from rest" in ho["sentence"]
    assert all(m["startup_before_m"] is None for m in ho["motions"])
    oms = [m["omega_rad_s"] for m in ho["motions"]]
    assert oms == [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    assert [m["duty"] for m in ho["motions"]] == [True, True, False]
    # the phases are fresh draws of the seed, not the objective's Halton samples
    phases = np.random.default_rng(SEED).random((PHASES, 3))
    duty_phases = np.asarray(problem.objective.duty.vibration_phases)
    assert np.min(np.abs(phases[:, None, :] - duty_phases[None]).sum(-1)) > 1e-3
    p0 = problem.space.to_params(problem.space.initial_vector())
    for m in ho["motions"]:
        b = _direct_peak(p0, m["omega_rad_s"], phases, problem.objective.duty)
        a = _direct_peak(res.params, m["omega_rad_s"], phases, problem.objective.duty)
        assert m["before_m"] == pytest.approx(b, rel=1e-9)
        assert m["after_m"] == pytest.approx(a, rel=1e-9)
        assert m["change_pct"] == pytest.approx(100 * (a / b - 1), rel=1e-9)
        assert b > 0 and a > 0 and abs(a - b) > 1e-3 * b  # the two designs differ
    duty_rows = [m for m in ho["motions"] if m["duty"]]
    assert ho["duty_no_worse"] == all(m["after_m"] <= m["before_m"] for m in duty_rows)
    s = ho["sentence"]
    if ho["duty_no_worse"]:
        assert "less than the start" in s
        for m in duty_rows:
            assert f"{-m['change_pct']:.1f} %" in s
    else:
        for m in duty_rows:
            if m["after_m"] > m["before_m"]:
                assert f"+{m['change_pct']:.1f} %" in s
        assert "does not hold" in s
    other = ho["motions"][2]
    assert f"{other['change_pct']:+.1f} %" in s
    assert ho["worst_after_m"] == pytest.approx(max(m["after_m"] for m in ho["motions"]))
    # the report carries the sentence and one table row per motion
    md = report_markdown(_minimal_result(ho), [])
    assert s in md and md.count("| (") == 3


def test_the_settled_check_continues_each_run_and_reports_the_start_up_apart(problem):
    """With a settle, each run turns `settle` seconds from rest, then `t1` seconds more from
    the settled state: the two stages end where one run of `settle + t1` ends (to 1e-12),
    the compared peak is that of the second stage, and the first stage's peak is reported
    as the start-up transient."""
    settle = 0.03
    res = _result(problem, 0.4)
    ho = held_out_check(
        problem, res, phases=1, t1=T1, seed=SEED, settle=settle, worst_phase_runs=False
    )
    assert ho["settle_s"] == pytest.approx(settle, abs=1e-15)
    duty = problem.objective.duty
    ph = np.random.default_rng(SEED).random((1, 3))[0]
    for m in ho["motions"][:1]:  # one motion: the check runs them all alike (vmapped)
        w = aj.inverse_kinematics(res.params.layout, jnp.asarray(m["omega_rad_s"]))
        th0 = jnp.asarray(ph) * 2.0 * jnp.pi / res.params.shape.num_rollers
        kw = dict(dt=duty.dt, substeps=duty.substeps, smooth_p=duty.smooth_p, save_history=False)
        r0 = aj.simulate(res.params, aj.constant_speed_drive(w, wheel_angles0=th0), settle, **kw)
        r1 = aj.simulate(
            res.params,
            aj.constant_speed_drive(w, wheel_angles0=r0.final_wheel_angles),
            T1,
            X0=r0.final_state,
            **kw,
        )
        whole = aj.simulate(
            res.params, aj.constant_speed_drive(w, wheel_angles0=th0), settle + T1, **kw
        )
        np.testing.assert_allclose(r1.final_state, whole.final_state, rtol=0, atol=1e-12)
        assert m["after_m"] == pytest.approx(float(r1.peak_displacement_m), rel=1e-9)
        assert m["startup_after_m"] == pytest.approx(float(r0.peak_displacement_m), rel=1e-9)
        assert float(whole.peak_displacement_m) == pytest.approx(
            max(float(r0.peak_displacement_m), float(r1.peak_displacement_m)), rel=1e-9
        )
    s = ho["sentence"]
    assert f"runs after a {settle:g}-s settle" in s
    sa = max(m["startup_after_m"] for m in ho["motions"] if m["duty"])
    assert f"{1e3 * sa:.4f} mm for the optimum" in s
    assert all(m["startup_after_m"] > 0 for m in ho["motions"])


def test_each_design_also_runs_from_its_own_worst_phases_and_reaches_that_peak(problem):
    """Settled, each design's held-out peak includes a run from its own worst phases of the
    steady state, so it reaches the worst-phase peak (to the time step's sampling) and
    never exceeds it (the settled transient is 1e-3 of the start's)."""
    res = _result(problem, 0.4)
    ho = held_out_check(problem, res, phases=1, t1=T1, seed=SEED)
    assert ho["settle_s"] > 0 and "own worst phases" in ho["sentence"]
    p0 = problem.space.to_params(problem.space.initial_vector())
    peak = jax.jit(  # one compile, not eager dispatch
        lambda p, om: aj.worst_phase_vibration(p, aj.inverse_kinematics(p.layout, om)).peak_m
    )
    for m in ho["motions"]:
        for side, params in (("before", p0), ("after", res.params)):
            wp = float(peak(params, jnp.asarray(m["omega_rad_s"])))
            assert m[f"worst_phase_{side}_m"] == pytest.approx(wp, rel=1e-12)
            assert 0.99 * wp <= m[f"{side}_m"] <= 1.001 * wp, (m, side, wp)


def test_an_unchanged_design_is_no_worse(problem):
    ho = held_out_check(problem, _result(problem, 0.0), phases=1, t1=T1, seed=SEED, settle=0.0)
    assert ho["duty_no_worse"]
    assert all(m["change_pct"] == pytest.approx(0.0, abs=1e-9) for m in ho["motions"])
    assert "equals the start's" in ho["sentence"]


def _minimal_result(ho):
    return {
        "study": "t",
        "timing_s": {"total": 1.0, "first_call": 1.0},
        "num_steps": 1,
        "reason": "max_steps",
        "best_start": 0,
        "objective": {"before": 1.0, "after": 0.5},
        "terms": {},
        "diagnostics": {},
        "held_out": ho,
        "variables": {},
        "violations": {},
        "penalty": {"before": 0.0, "after": 0.0},
    }


def test_the_segment_length_depends_on_the_window_only():
    """The segment is the longest dividing the window's macro steps and the automatic
    settle's 0.05-s grid (so an automatic settle runs as it is); where that makes more than
    64 segments, the window runs in the smallest count >= 10 (or >= its steps) of equal
    segments that divides it (else in one). A settle off the segments is rounded up: the
    segment length, hence the one compiled program, does not depend on the designs'
    settle time."""
    H = 0.01  # the macro step dt·substeps
    assert held_out_segments(H, 2.0, 0.6) == (5, 12, 40)  # the flagship's
    assert held_out_segments(H, 2.0, 0.45) == (5, 9, 40)  # on the grid: as it is
    assert held_out_segments(H, 2.0, 0.63) == (5, 13, 40)  # rounded up: 0.65 s
    assert held_out_segments(H, 2.0, 0.0) == (5, 0, 40)
    assert held_out_segments(H, T1, 0.03) == (1, 3, 6)  # 6 steps: 6 segments of 1
    assert held_out_segments(H, 1.21, 0.05) == (11, 1, 11)  # 121 steps: 11 of 11
    assert held_out_segments(H, 9.97, 0.1) == (997, 1, 1)  # a prime: one segment
    assert held_out_segments(0.03, 2.1, 0.1) == (7, 1, 10)  # 0.05 s: not whole steps
    with pytest.raises(ValueError, match="t1"):
        held_out_segments(H, 0.0, 0.0)


def test_a_settle_between_segments_is_rounded_up(problem):
    res = _result(problem, 0.4)
    kw = dict(phases=1, t1=T1, seed=SEED, worst_phase_runs=False)
    ho = held_out_check(problem, res, settle=0.031, **kw)  # 3.1 macro steps: 4 of 1
    assert ho["settle_s"] == pytest.approx(0.04, abs=1e-15)
    assert "after a 0.04-s settle" in ho["sentence"]
    exact = held_out_check(problem, res, settle=0.04, **kw)
    assert ho["motions"] == exact["motions"]


def test_a_prepared_check_compiles_nothing_and_gives_the_same_numbers(problem, caplog):
    """`prepare_held_out` traces the check's programs for the start design and its tasks
    compile them (on a thread, as `atlasjax optimize` runs them while its loss traces):
    the check that follows, with the optimum, compiles nothing and gives the numbers of a
    check without preparation."""
    res = _result(problem, 0.4)
    kw = dict(phases=1, t1=T1, seed=SEED, extra_omegas=[[0.0, 1.0, 0.0]])
    ref = held_out_check(problem, res, **kw)
    report._segment_program.cache_clear()  # new programs: nothing compiled for them yet
    report._rest_program.cache_clear()
    tasks = report.prepare_held_out(problem, **kw, worst_phases_from_run=False)
    assert len(tasks) == 4  # settle matrices, worst-phase table, rest state, segment
    th = threading.Thread(target=report.run_tasks, args=(tasks,))
    th.start()
    th.join()
    caplog.set_level(logging.WARNING)
    with jax.log_compiles(True):
        ho = held_out_check(problem, res, **kw)
    compiled = [r.getMessage() for r in caplog.records if "XLA compilation" in r.getMessage()]
    assert compiled == []
    assert ho == ref


def test_the_quickly_compiled_programs_give_the_numbers_of_fully_optimised_ones(
    problem, monkeypatch
):
    """The check's programs and a design's model matrices are compiled with XLA's
    optimisation passes and fusion emitters off (`QUICK_COMPILE`: they run a few dozen
    times, their compile is the cost). Compiled with XLA's defaults they give the same
    motions, peaks and matrices to rounding."""
    from atlasjax._vibration import _model_matrices

    res = _result(problem, 0.4)
    kw = dict(phases=1, t1=T1, seed=SEED, extra_omegas=[[0.0, 1.0, 0.0]])
    quick = held_out_check(problem, res, **kw)
    report._segment_program.cache_clear()
    report._rest_program.cache_clear()
    monkeypatch.setattr(report, "QUICK_COMPILE", None)  # XLA's default options
    try:
        full = held_out_check(problem, res, **kw)
    finally:  # the next test's programs are the product's again
        report._segment_program.cache_clear()
        report._rest_program.cache_clear()
    assert quick["sentence"] == full["sentence"]
    assert len(quick["motions"]) == len(full["motions"]) == 3  # 2 duty motions, 1 more
    for q, f in zip(quick["motions"], full["motions"]):
        assert q["omega_rad_s"] == f["omega_rad_s"]
        for k in ("before_m", "after_m", "startup_before_m", "worst_phase_after_m"):
            assert q[k] > 0 and q[k] == pytest.approx(f[k], rel=1e-12, abs=0.0)
    p0 = problem.space.to_params(problem.space.initial_vector())
    for a, b in zip(_model_matrices(p0), jax.jit(_model_matrices.__wrapped__)(p0)):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-13, atol=0.0)
