"""Convergence of `optimize`: the stopping rule (projected gradient over the box bounds in
the scaled variables, loss range over a window, the cap), L-BFGS against Adam, multi-start
from a scrambled Halton sequence with clustered optima, and the design.toml of the optimum.

The problems have known optima: the isotropic Atlas elevation tan θ = √2 (closed form,
optimize/README.md), the same with the box's upper bound below it (the optimum is the
bound), and a double well in the elevation with its minima at 30° and 60° exactly.
"""

import functools
import json
import logging
import math
import threading

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import atlasjax as aj
from atlasjax._optimize.constraints import Constraints
from atlasjax._optimize.design import DesignSpace
from atlasjax._optimize.objectives import DutyCycle, Objective
from atlasjax._optimize.report import (
    active_bounds_sentence,
    multistart_sentence,
    report_markdown,
    result_dict,
)
from atlasjax._optimize.run import (
    STOP_GRADIENT,
    STOP_LOSS,
    STOP_NO_DESCENT,
    OptimizeConfig,
    Problem,
    optimize,
)

THETA_ISO = math.atan(math.sqrt(2.0))
NO_CONSTRAINTS = Constraints(separation=False, min_normal_fraction=None, sigma_min=None)


def atlas(**kw):
    kw.setdefault("vibration_model", "coupled")
    kw.setdefault("gravity", (0.0, 0.0, -9.81))
    return aj.thesis_atlas_params(**kw)


@functools.cache
def iso_problem(upper_deg=85.0):
    """Isotropy of the Atlas ring over its tied elevation (optimum tan θ = √2 inside
    [5°, 85°]; with `upper_deg` < 54.7° the optimum is the upper bound)."""
    space = DesignSpace(
        atlas(),
        free={"elevation": "tied"},
        bounds={"elevation": (math.radians(5.0), math.radians(upper_deg))},
    )
    return Problem(space, Objective({"isotropy": 1.0}, DutyCycle.default(3, directions=6)), None)


def elevation(problem, x):
    return problem.space.describe(x)["elevation[0,1,2]"]


def custom_elevation_problem(name, fn):
    """The tied Atlas elevation in [10°, 80°] with one custom, unnormalised term."""
    space = DesignSpace(
        atlas(),
        free={"elevation": "tied"},
        bounds={"elevation": (math.radians(10.0), math.radians(80.0))},
    )
    obj = Objective(
        {name: 1.0}, DutyCycle.default(3, directions=6), custom_terms={name: fn}, normalise=False
    )
    return Problem(space, obj, NO_CONSTRAINTS)


# ---------------------------------------------------------------------------- stopping rule
def test_projected_gradient_vanishes_only_against_an_active_bound():
    sp = DesignSpace(atlas(), free={"elevation": "tied", "tilt": "tied"})
    x_in = np.array([0.3, 0.2])  # inside the box
    g = np.array([0.04, -0.7])
    s = sp.scaled(x_in)
    ds = 1 / (np.exp(-0.3) / (1 + np.exp(-0.3)) ** 2)  # ∂u/∂s of the sigmoid at u = 0.3
    pg = sp.projected_gradient(x_in, g)
    # inside the box (a small step stays inside): the gradient in the scaled variables
    assert pg[0] == pytest.approx(0.04 * ds, rel=1e-12)
    # a step that would leave the box is cut at the bound: pg is the distance to it
    assert sp.projected_gradient(x_in, np.array([0.4, 0.0]))[0] == pytest.approx(s[0], rel=1e-12)
    assert pg[1] == pytest.approx(-0.7 * 2 * math.pi, rel=1e-12)  # tilt: turns
    assert 0 < s[0] < 1 and s[1] == pytest.approx(0.2 / (2 * math.pi), rel=1e-12)
    # at the upper bound (u = 40: s = 1 − 4e-18): pushing outwards counts the distance
    # left (~0), pushing inwards the full scaled gradient, capped by the box
    up = np.array([40.0, 0.0])
    assert abs(sp.projected_gradient(up, np.array([-1e-3, 0.0]))[0]) < 1e-15
    assert sp.projected_gradient(up, np.array([1e-3, 0.0]))[0] == pytest.approx(1.0, rel=1e-12)
    # `from_scaled` inverts `scaled`
    np.testing.assert_allclose(sp.from_scaled(sp.scaled(x_in)), x_in, rtol=1e-12)


def test_stops_on_the_projected_gradient_at_the_known_optimum():
    prob = iso_problem()
    res = optimize(prob, OptimizeConfig(steps=400, learning_rate=0.1, gtol=1e-5, ftol=0.0))
    assert res.reason == STOP_GRADIENT and res.reasons == (STOP_GRADIENT,)
    k = int(res.stop_steps[0])
    assert 0 < k < 400 and res.num_steps == k + 1 and res.converged.all()
    pg = res.history["pg_norm"][:, 0]
    # it stopped at the first step where the criterion held, with that step's measure
    assert pg[k] < 1e-5 and np.all(pg[:k] >= 1e-5)
    assert res.pg_norm[0] < 1e-5
    assert abs(elevation(prob, res.x) - THETA_ISO) < 1e-5
    # the cap: the same run cut at 20 steps reports max_steps and a large gradient
    cut = optimize(prob, OptimizeConfig(steps=20, learning_rate=0.1, gtol=1e-5, ftol=0.0))
    assert cut.reason == "max_steps" and cut.stop_steps[0] == 20 and cut.pg_norm[0] > 1e-3


def test_stops_on_the_loss_change_and_reports_it():
    prob = iso_problem()
    cfg = OptimizeConfig(steps=1000, learning_rate=0.1, gtol=0.0, ftol=1e-10, window=5)
    res = optimize(prob, cfg)
    assert res.reason == STOP_LOSS
    k = int(res.stop_steps[0])
    f = res.history["value"][:, 0]
    # the measure, recomputed from the history: the loss range over steps k−5 … k
    w = f[k - 5 : k + 1]
    rel = (w.max() - w.min()) / max(np.abs(w).max(), 1.0)
    assert res.rel_change[0] == pytest.approx(rel, rel=1e-12) and rel < 1e-10
    w = f[k - 6 : k]
    assert (w.max() - w.min()) / max(np.abs(w).max(), 1.0) >= 1e-10  # not one step earlier
    assert abs(elevation(prob, res.x) - THETA_ISO) < 1e-4
    r = result_dict(prob, res, {"optimize": {"optimizer": {"steps": 1000}}}, {"total": 1.0})
    assert r["stopping"]["reason"] == STOP_LOSS and r["stopping"]["step"] == k
    text = report_markdown(r, [])
    assert f"- stopped: {STOP_LOSS} after {k} steps of at most 1000" in text
    assert f"{rel:.3g} (ftol 1e-10)" in text


@pytest.mark.slow  # a second problem, so a second L-BFGS compile (~20 s on 2 loaded cores)
def test_optimum_on_a_bound_converges_on_the_projected_gradient():
    """Upper bound 45° below the isotropic 54.7°: the gradient never vanishes, the projected
    gradient does (L-BFGS runs the sigmoid towards the bound; Adam, whose steps are scaled
    by its memory of the large early gradients, crawls there)."""
    prob = iso_problem(upper_deg=45.0)
    res = optimize(prob, OptimizeConfig(method="lbfgs", steps=200, gtol=1e-6, ftol=0.0))
    assert res.reason == STOP_GRADIENT
    el = elevation(prob, res.x)
    assert math.radians(45.0) - 1e-5 < el < math.radians(45.0)
    assert res.history["grad_norm"][-1, 0] > 0


# ---------------------------------------------------------------------------- L-BFGS
def test_lbfgs_reaches_the_known_optimum_in_fewer_steps_than_adam():
    prob = iso_problem()
    tol = dict(gtol=1e-6, ftol=0.0)
    adam = optimize(prob, OptimizeConfig(method="adam", steps=600, learning_rate=0.1, **tol))
    lbfgs = optimize(prob, OptimizeConfig(method="lbfgs", steps=600, **tol))
    both = optimize(prob, OptimizeConfig(method="adam+lbfgs", adam_steps=5, steps=600, **tol))
    for r in (adam, lbfgs, both):
        assert r.reason == STOP_GRADIENT
        assert abs(elevation(prob, r.x) - THETA_ISO) < 1e-6
    assert lbfgs.num_steps < adam.num_steps / 5
    assert abs(elevation(prob, lbfgs.x) - THETA_ISO) < 1e-8
    # adam+lbfgs: Adam's learning rate for the first 5 steps, the line search after
    lr = both.history["lr"]
    assert np.all(np.isfinite(lr[:5])) and np.all(np.isnan(lr[5:]))
    assert both.num_steps < adam.num_steps


def test_lbfgs_line_search_reuses_its_evaluation_and_meets_strong_wolfe(monkeypatch):
    """The line search calls the loop's compiled value-and-gradient, and its evaluation at
    the accepted point is the next step's: on this smooth problem L-BFGS takes one or two
    trials a step, so the run evaluates at most about twice per step (the zoom line search
    it replaced compiled the loss a second time and re-evaluated the accepted point). Each
    accepted step meets both strong Wolfe conditions."""
    import atlasjax._optimize.run as run_mod

    prob = iso_problem()
    calls = []
    real = run_mod._call

    def counting(problem, X, coeffs):
        out = real(problem, X, coeffs)
        calls.append((np.asarray(X).copy(), np.asarray(out[0][0]), np.asarray(out[1])))
        return out

    monkeypatch.setattr(run_mod, "_call", counting)
    res = optimize(prob, OptimizeConfig(method="lbfgs", steps=100, gtol=1e-8, ftol=0.0))
    assert res.reason == STOP_GRADIENT and res.num_steps >= 3
    # the calibration and the final evaluation at the best point (the last iterate's is
    # the last line search's, reused)
    loop_calls = len(calls) - 2
    assert res.num_steps <= loop_calls <= 2 * res.num_steps
    # the recorded losses are evaluations the line search made and accepted, in order
    f = res.history["value"][:, 0]
    assert np.all(np.diff(f) < 0.0)
    at = {float(fv[0]): (X[0], g[0]) for X, fv, g in calls}
    pts = [at[float(v)] for v in f]
    for (x0, g0), (x1, g1), f0, f1 in zip(pts, pts[1:], f, f[1:]):
        s_k = x1 - x0
        assert f1 <= f0 + run_mod.WOLFE_C1 * g0 @ s_k  # sufficient decrease
        assert abs(g1 @ s_k) <= run_mod.WOLFE_C2 * abs(g0 @ s_k)  # strong curvature


def test_lbfgs_stops_with_no_descent_on_a_jump_instead_of_spinning():
    """A loss with an upward jump right where its gradient points downhill (a kink the
    gradient cannot see): no step length decreases it, nor does −g after the memory is
    reset, so the start stops as "stopped: no descent" after two such steps, not at the
    cap, and is not reported as converged."""
    jump = math.radians(50.0)

    def ramp(params):  # falls towards higher θ, but jumps up by 1 at 50°: minimum at 50⁻
        th = -jnp.arcsin(params.layout.contact_dirs[0, 2])
        return -th + jnp.where(th > jump, 1.0, 0.0)

    prob = custom_elevation_problem("ramp", ramp)
    res = optimize(prob, OptimizeConfig(method="lbfgs", steps=200, gtol=1e-10, ftol=0.0))
    assert res.reason == STOP_NO_DESCENT and res.reasons == (STOP_NO_DESCENT,)
    assert not res.converged.any() and res.num_steps < 60
    el = math.degrees(elevation(prob, res.x))
    assert 49.0 < el < 50.0  # it got as close to the jump as the line search resolves


def _line(fn, monkeypatch):
    """`_wolfe_search` on the 1-D function `fn(x) -> (f, g)` (numpy), its trial steps
    recorded: the search's evaluations go to `fn` instead of a compiled loss."""
    from atlasjax._optimize import run

    trials = []

    def evaluate(problem, X, coeffs, per_start, rows=None, fill=None):
        X = np.asarray(X, dtype=float)
        rows = np.ones(len(X), bool) if rows is None else np.asarray(rows, bool)
        trials.append(float(X[0, 0]))
        f, g = (np.array(v, dtype=float) for v in zip(*(fn(x[0]) for x in X)))
        return f, {"terms": np.zeros((len(X), 1))}, g.reshape(-1, 1)

    monkeypatch.setattr(run, "_evaluate", evaluate)

    def search(x0, min_step=run.WOLFE_MIN_STEP):
        f0, g0 = fn(x0)
        X, g = np.array([[x0]]), np.array([[g0]])
        out = run._wolfe_search(
            None, X, -g, np.array([f0]), {"terms": np.zeros((1, 1))}, g, None,
            np.array([True]), np.array([True]), min_step=min_step,
        )
        return out, trials

    return search


def test_a_line_search_ends_at_the_shortest_step_instead_of_bisecting_on(monkeypatch):
    """Along a direction where the loss jumps up at once (a kink the gradient cannot see),
    no step decreases it: a search along a direction from L-BFGS's memory halves its step
    from t = 1 down to `WOLFE_MIN_STEP` (2⁻⁵, six trials) and ends there, not at
    `WOLFE_TRIES` (12), and the start stays put."""
    from atlasjax._optimize.run import WOLFE_MIN_STEP, WOLFE_TRIES

    jump = lambda x: (-x + (1.0 if x > 1e-12 else 0.0), -1.0)  # noqa: E731
    (X, f, _, _, curved, moved), trials = _line(jump, monkeypatch)(0.0)
    assert trials == [2.0**-k for k in range(6)] and trials[-1] == WOLFE_MIN_STEP
    assert len(trials) < WOLFE_TRIES
    assert not moved[0] and X[0, 0] == 0.0 and f[0] == 0.0


def test_along_minus_g_the_search_bisects_below_the_shortest_step(monkeypatch):
    """Along −g (no L-BFGS memory: the first step, or after a reset) t = 1 is no natural
    step, so no shortest step applies: where the loss decreases only for t ≤ 10⁻³ the
    search keeps bisecting and finds it, within `WOLFE_TRIES`."""
    from atlasjax._optimize.run import WOLFE_MIN_STEP, WOLFE_TRIES

    bump = lambda x: (-x + (1.0 if x > 1e-3 else 0.0), -1.0)  # noqa: E731
    (X, f, _, _, _, moved), trials = _line(bump, monkeypatch)(0.0, min_step=0.0)
    assert len(trials) <= WOLFE_TRIES and min(trials) < WOLFE_MIN_STEP
    assert moved[0] and 0.0 < X[0, 0] <= 1e-3 and f[0] == -X[0, 0]


def test_a_decrease_first_found_at_the_shortest_step_is_still_taken(monkeypatch):
    """The shortest step is itself tried: where the loss decreases only for t ≤ 0.04, the
    search finds sufficient decrease at t = 2⁻⁵ and moves (to the best such point it finds
    before it ends)."""
    jump = lambda x: (-x + (1.0 if x > 0.04 else 0.0), -1.0)  # noqa: E731
    (X, f, _, _, curved, moved), trials = _line(jump, monkeypatch)(0.0)
    assert trials[:6] == [2.0**-k for k in range(6)]
    assert moved[0] and 2.0**-5 <= X[0, 0] <= 0.04 and f[0] == -X[0, 0]


def test_the_loss_compiles_beside_the_callers_preparation_and_only_once(caplog):
    """`optimize` traces its loss, compiles it on a second thread and meanwhile runs
    `while_compiling` on the calling thread; the first evaluation then compiles no loss of
    its own, and the run equals one without the hook."""
    prob = custom_elevation_problem("well_once", well)
    cfg = OptimizeConfig(method="lbfgs", steps=30, num_starts=2, gtol=1e-8, ftol=0.0)
    seen = []

    def hook():
        seen.append(threading.current_thread() is threading.main_thread())

    caplog.set_level(logging.WARNING)
    with jax.log_compiles(True):  # this thread's setting: the background compile is silent
        res = optimize(prob, cfg, while_compiling=hook)
    msgs = [r.getMessage() for r in caplog.records if "jit(loss)" in r.getMessage()]
    assert seen == [True]
    assert sum(m.startswith("Compiling jit(loss)") for m in msgs) == 1  # lowered once
    # no compile of the loss on this thread: the first call found the program ready
    assert not any("XLA compilation" in m for m in msgs), msgs
    ref = optimize(custom_elevation_problem("well_again", well), cfg)
    np.testing.assert_array_equal(res.x_starts, ref.x_starts)
    assert res.value == ref.value and res.num_steps == ref.num_steps


# ---------------------------------------------------------------------------- multi-start
A, B = math.radians(30.0), math.radians(60.0)


def well(params):
    """A double well in the elevation θ: (θ − 30°)²(θ − 60°)² / (15°)⁴, minima 0 at 30°
    and 60° exactly, a maximum of 1 at 45°."""
    th = -jnp.arcsin(params.layout.contact_dirs[0, 2])
    return ((th - A) * (th - B)) ** 2 / math.radians(15.0) ** 4


def test_multistart_finds_both_minima_of_a_double_well():
    prob = custom_elevation_problem("well", well)
    space = prob.space
    cfg = OptimizeConfig(method="lbfgs", steps=100, num_starts=6, seed=1, gtol=1e-8, ftol=0.0)
    res = optimize(prob, cfg)
    # the starts: the configured design first (40°), then Halton points inside the box
    start_el = np.degrees([elevation(prob, x) for x in space.halton_starts(6, seed=1)])
    assert start_el[0] == pytest.approx(40.0, abs=1e-9)
    assert np.all((start_el > 10.0) & (start_el < 80.0)) and len(set(start_el.round(6))) == 6
    assert (start_el < 45).any() and (start_el > 45).any()
    assert res.converged.all()
    found = sorted(math.degrees(elevation(prob, o["x"])) for o in res.optima)
    assert len(res.optima) == 2
    np.testing.assert_allclose(found, [30.0, 60.0], atol=1e-5)
    assert all(o["value"] < 1e-12 for o in res.optima)
    assert sum(o["count"] for o in res.optima) == 6
    assert sorted(i for o in res.optima for i in o["starts"]) == list(range(6))
    # the computed sentence
    best = res.optima[0]
    r = result_dict(prob, res, {"optimize": {}}, {"total": 1.0})
    n = best["count"]
    assert r["multistart"] == multistart_sentence(res.optima, 6)
    expect = f"from {n} of the 6 starts" if n > 1 else "from one start only"
    assert expect in r["multistart"] and "1 other optimum" in r["multistart"]
    assert len(r["optima"]) == 2 and "## Starts" in report_markdown(r, [])
    # one start: said so
    assert multistart_sentence(res.optima[:1], 1).startswith("One start")


def test_per_start_evaluation_matches_the_batch_and_evaluates_only_running_starts(monkeypatch):
    """`evaluate = "per_start"` (the CPU default with several starts) runs the same
    optimisation as the vmapped batch: the same optima, stop reasons and steps, to
    rounding; but it evaluates only the starts still running, and in a line search only
    those whose search is open, so it makes fewer start-evaluations than the batch, which
    evaluates every start at every trial."""
    import atlasjax._optimize.run as run_mod

    prob = custom_elevation_problem("well", well)
    rows = []
    real = run_mod._call

    def counting(problem, X, coeffs):
        rows.append(np.shape(X)[0])
        return real(problem, X, coeffs)

    monkeypatch.setattr(run_mod, "_call", counting)
    out = {}
    for mode in ("batched", "per_start"):
        rows.clear()
        cfg = OptimizeConfig(
            method="lbfgs", steps=100, num_starts=6, seed=1, gtol=1e-8, ftol=0.0, evaluate=mode
        )
        assert cfg.per_start() == (mode == "per_start")
        out[mode] = (optimize(prob, cfg), list(rows))
    (rb, nb), (rp, npr) = out["batched"], out["per_start"]
    assert set(nb) == {6} and set(npr) == {1}  # one batch of all, or one start a call
    assert rp.reasons == rb.reasons and rp.num_steps == rb.num_steps
    np.testing.assert_array_equal(rp.stop_steps, rb.stop_steps)
    np.testing.assert_allclose(rp.values_starts, rb.values_starts, atol=1e-12)
    np.testing.assert_allclose(rp.x_starts, rb.x_starts, atol=1e-7)
    # the starts stop at different steps, so the batch pays for the stopped ones
    assert len(set(rb.stop_steps.tolist())) > 1
    assert sum(npr) < 0.8 * sum(nb)
    # "auto" picks per start on this CPU backend with several starts, the batch for one
    assert OptimizeConfig(num_starts=2).per_start() == (jax.default_backend() == "cpu")
    assert not OptimizeConfig(num_starts=1).per_start()
    with pytest.raises(ValueError, match="evaluate"):
        OptimizeConfig(evaluate="threads")


# ---------------------------------------------------------------------------- design.toml
STUDY = """
preset = "atlas"
[platform]
gravity_m_per_s2 = [0.0, 0.0, -9.81]
[optimize]
study = "design.toml test"
[optimize.objective]
isotropy = 1.0
xi = 1.0
[optimize.duty_cycle]
directions = 6
[optimize.optimizer]
method = "adam"  # the round trip, not the method (the flagship's 4-start L-BFGS costs more)
num_starts = 1
steps = 15
"""


def test_design_toml_round_trips_through_simulate(tmp_path, capsys):
    from atlasjax.cli import main

    cfg = tmp_path / "study.toml"
    cfg.write_text(STUDY)
    out = tmp_path / "opt"
    assert main(["optimize", "--config", str(cfg), "--out", str(out), "--json", "--no-plots"]) == 0
    r = json.loads((out / "result.json").read_text())
    capsys.readouterr()
    el = r["variables"]["elevation[0,1,2]"]["after"]
    assert abs(el - 40.0) > 1.0  # the design moved
    design = aj.config.load_config(out / "design.toml")
    lay = design.params.layout
    np.testing.assert_allclose(
        np.degrees(-np.arcsin(np.asarray(lay.contact_dirs)[:, 2])), el, rtol=1e-12
    )
    after = r["parameters"]["after"]
    np.testing.assert_allclose(design.params.contact_stiffness, after["contact_stiffness_n_per_m"])
    # `config check` accepts it and `simulate` runs the optimised geometry
    assert main(["config", "check", str(out / "design.toml")]) == 0
    capsys.readouterr()
    sim = tmp_path / "sim"
    argv = ["simulate", "--config", str(out / "design.toml"), "--out", str(sim)]
    assert main(argv + ["--t-end", "0.05", "--no-plots", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["status"] == 0
    used = aj.config.load_config(sim / "config_used.toml")
    np.testing.assert_allclose(used.params.layout.contact_dirs, lay.contact_dirs, rtol=1e-12)


def test_stopping_dict_says_when_the_returned_design_is_not_where_the_rule_stopped():
    """The returned design is the lowest loss evaluated; when the line search went uphill
    after it, the report names both points and the projected gradient at each."""
    import types

    from atlasjax._optimize.report import report_markdown, stopping_dict

    values = np.array([[1.0], [0.5], [0.4], [0.45], [0.46]])
    pg = np.array([[1.0], [0.5], [0.3], [1e-3], [1e-8]])
    res = types.SimpleNamespace(
        best_start=0,
        rel_change=np.array([1e-3]),
        reason="converged: projected gradient",
        stop_steps=np.array([4]),
        pg_norm=np.array([0.3]),
        value=0.4,
        history={"value": values, "pg_norm": pg},
        tolerances={"gtol": 1e-6, "ftol": 0.0, "window": 2},
    )
    st = stopping_dict(res, {"optimize": {"optimizer": {"steps": 10, "method": "lbfgs"}}})
    assert (st["step"], st["best_step"]) == (4, 2)
    assert st["pg_at_stop"] == pytest.approx(1e-8) and st["pg_norm"] == pytest.approx(0.3)
    result = {
        "study": "t",
        "timing_s": {"total": 1.0, "first_call": 1.0},
        "num_steps": 5,
        "reason": st["reason"],
        "best_start": 0,
        "objective": {"before": 1.0, "after": 0.4},
        "terms": {},
        "diagnostics": {},
        "variables": {},
        "violations": {},
        "stopping": st,
        "penalty": {"before": 0.0, "after": 0.0},
    }
    md = report_markdown(result, [])
    assert "lowest loss evaluated, at step 2" in md and "projected gradient there 1e-08" in md
    # the usual case: the rule stopped where the loss is lowest, and nothing more is said
    res.history = {"value": np.array([[1.0], [0.8], [0.6], [0.5], [0.4]]), "pg_norm": pg}
    res.value = 0.4
    st = stopping_dict(res, {"optimize": {"optimizer": {}}})
    assert st["best_step"] >= st["step"]
    assert "lowest loss evaluated" not in report_markdown({**result, "stopping": st}, [])


# ---------------------------------------------------------------------------- active bounds
def test_active_bounds_report_the_multiplier_of_a_binding_bound():
    """Upper bound 45° below the isotropic 54.7°: the isotropy falls towards 54.7°, so the
    upper bound binds and its multiplier is −∂f/∂θ there (central finite difference in θ);
    the lower bound 5° of the same box does not bind (the gradient points inwards)."""
    prob = iso_problem(upper_deg=45.0)
    sp = prob.space
    c = prob.unit_coefficients()
    spec = sp.kinds["elevation"]
    loss = jax.jit(lambda y: prob.loss(y, c)[0])  # one compile, not eager dispatch
    dloss = jax.jit(jax.grad(lambda y: prob.loss(y, c)[0]))

    def f(theta):
        return float(loss(jnp.asarray(spec.inverse(np.array([theta]), np.array([0])))))

    def grad_at(theta):
        x = jnp.asarray(spec.inverse(np.array([theta]), np.array([0])))
        return np.asarray(x), np.asarray(dloss(x))

    top = math.radians(45.0)
    theta = top - 1e-6
    x, g = grad_at(theta)
    (b,) = sp.active_bounds(x, g)
    h = 1e-7
    dfdtheta = (f(theta + h) - f(theta - h)) / (2 * h)
    assert dfdtheta < 0  # the loss still falls towards the isotropic elevation
    assert b["name"] == "elevation[0,1,2]" and b["side"] == "upper" and b["binding"]
    assert b["bound"] == pytest.approx(top, rel=1e-15)
    assert b["multiplier"] == pytest.approx(-dfdtheta, rel=1e-5)
    assert b["relax_gain"] == pytest.approx(-dfdtheta * math.radians(1.0), rel=1e-5)
    # far from both bounds: nothing reported
    x_mid, g_mid = grad_at(math.radians(30.0))
    assert sp.active_bounds(x_mid, g_mid) == []
    # at the lower bound the gradient points inwards: reported, not binding
    x_lo, g_lo = grad_at(math.radians(5.0) + 1e-6)
    (lo,) = sp.active_bounds(x_lo, g_lo)
    assert lo["side"] == "lower" and not lo["binding"] and lo["multiplier"] < 0
    assert lo["relax_gain"] == 0.0
    sentence = active_bounds_sentence([b, lo])
    assert "1 design variable(s) end on a binding bound (elevation[0,1,2] at its upper)" in sentence
    assert f"by about {-dfdtheta * math.radians(1.0):.3g} to first order" in sentence
    assert "1 sit(s) at a bound that does not bind" in sentence
    assert active_bounds_sentence([]).startswith("No design variable ends on a bound")


def test_a_log_space_bound_has_its_multiplier_per_unit_of_ln():
    """∂f/∂ln K at a binding lower stiffness bound: the multiplier is ∂f/∂s / ln(hi/lo)."""
    sp = DesignSpace(
        atlas(), free={"contact_stiffness": "tied"}, bounds={"contact_stiffness": (1e5, 1e6)}
    )
    x = sp.kinds["contact_stiffness"].inverse(np.array([1e5 * (1 + 1e-6)]), np.array([0]))
    g = np.array([2.5e-7])  # ∂f/∂u > 0: the loss rises with K, the lower bound binds
    (b,) = sp.active_bounds(x, g)
    s = float(sp.scaled(x)[0])
    expected = 2.5e-7 / (s * (1 - s)) / math.log(10.0)
    assert b["binding"] and b["side"] == "lower" and b["multiplier_per"] == "ln"
    assert b["multiplier"] == pytest.approx(expected, rel=1e-9)
    assert b["relax_gain"] == pytest.approx(expected * math.log(1.1), rel=1e-9)
    assert b["relax_step"] == "÷1.1"


# ---------------------------------------------------------------------------- per-wheel design
def test_the_per_wheel_design_reaches_the_closed_form_isotropic_layout_from_an_irregular_start():
    """Every wheel's elevation free and untied, from an irregular start (28°, 47°, 66°) at the
    ring's azimuths 0°, 120°, 240°: the isotropy AᵀA = c𝟙 needs Σ sin²θᵢ cos 2λᵢ =
    Σ sin²θᵢ sin 2λᵢ = 0, so sin²θᵢ all equal, and then tan θ = √2 (optimize/README.md):
    the unique isotropic layout. L-BFGS reaches it on every wheel."""
    el0 = np.radians([28.0, 47.0, 66.0])
    lay = aj.Layout.from_angles(
        np.radians([0.0, 120.0, 240.0]),
        -el0,
        np.zeros(3),
        sphere_radius=1.22,
        wheel_radii=0.0758,
    )
    p = aj.make_params(lay, gravity=(0.0, 0.0, -9.81))
    space = DesignSpace(p, free={"elevation": "all"})
    assert space.names == ("elevation[0]", "elevation[1]", "elevation[2]")  # untied
    prob = Problem(space, Objective({"isotropy": 1.0}, DutyCycle.default(3, directions=6)), None)
    res = optimize(prob, OptimizeConfig(method="lbfgs", steps=300, gtol=1e-9, ftol=0.0))
    assert res.reason == STOP_GRADIENT
    assert res.terms_before["isotropy"] > 1.05
    el = np.array(list(space.describe(res.x).values()))
    np.testing.assert_allclose(el, THETA_ISO, atol=1e-6)
    assert res.terms_after["isotropy"] == pytest.approx(1.0, abs=1e-10)
    A = np.asarray(aj.constraint_rows(res.params.layout))
    G = A.T @ A
    np.testing.assert_allclose(G, G[0, 0] * np.eye(3), atol=1e-8)
    assert res.active_bounds == []  # an interior optimum


def test_the_roller_count_is_a_continuous_design_variable_with_exact_gradients(tmp_path):
    """`num_rollers` relaxed to a real number: `to_params` sets the wheels' roller counts, and
    the gradient of the worst-phase vibration term through the design vector equals a
    central finite difference; its default bounds are [n₀/2, 2n₀]; the config names it."""
    p = atlas(contact_damping=8500.0)
    space = DesignSpace(p, free={"num_rollers": "tied"})
    spec = space.kinds["num_rollers"]
    np.testing.assert_allclose([spec.lo[0], spec.hi[0]], [7.0, 28.0])
    x = spec.inverse(np.array([15.3]), np.array([0]))
    np.testing.assert_allclose(np.asarray(space.to_params(jnp.asarray(x)).shape.num_rollers), 15.3)
    duty = DutyCycle.default(3, directions=6, vibration_omegas=[[0.0, 0.0, 1.0]])
    obj = Objective({"vibration": 1.0}, duty, options={"vibration": {"metric": "worst_phase"}})
    f = jax.jit(lambda y: obj.evaluate(space.to_params(y))[0]["vibration"])
    g = float(jax.jit(jax.grad(f))(jnp.asarray(x))[0])
    h = 1e-5
    fd = (float(f(jnp.asarray(x + h))) - float(f(jnp.asarray(x - h)))) / (2 * h)
    assert abs(g) > 0 and g == pytest.approx(fd, rel=1e-5)
    races = aj.config.resolve(
        {"layout": {"preset": "atlas_demonstrator"}, "wheel_shape": {"profile": "races"}}
    ).params
    assert int(races.shape.races) == 2
    with pytest.raises(ValueError, match="multi-race"):
        DesignSpace(races, free={"num_rollers": "all"})
    cfg = tmp_path / "n.toml"
    cfg.write_text(
        'preset = "atlas"\n[optimize.variables]\nnum_rollers = "tied"\n'
        "[optimize.bounds]\nnum_rollers = [10.0, 20.0]\n"
    )
    problem, *_ = aj.optimize.build_study(aj.config.load_config(cfg))
    assert problem.space.names == ("num_rollers[0,1,2]",)
    np.testing.assert_allclose(problem.space.kinds["num_rollers"].lo, 10.0)


def test_a_saturated_bound_is_reported_as_unresolved_not_as_slack():
    """Driven far onto its bound (u = −60: σ(u)σ(−u) ≈ 1e-26), the gradient underflows to
    exactly 0; that is not a slack bound, and the report says its multiplier is unresolved."""
    sp = DesignSpace(atlas(), free={"roundness": "tied"})
    (b,) = sp.active_bounds(np.array([-60.0]), np.array([0.0]))
    assert b["side"] == "lower" and b["binding"] is None and b["multiplier"] is None
    text = active_bounds_sentence([b])
    assert "1 sit(s) so far onto a bound that the parameterisation has saturated" in text
    assert "roundness[0,1,2] at its lower" in text
    # a finite gradient at the same point still gives a resolved, binding multiplier
    (c,) = sp.active_bounds(np.array([-20.0]), np.array([1e-9]))
    assert c["binding"] is True and c["multiplier"] > 0
