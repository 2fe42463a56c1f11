"""Simulation cases on the thesis' vibration case (Figs. 3.11-3.13), plus the FLOP limit.

Scenario ("10-s thesis case"): orthogonal layout, per-contact ("thesis") model, printed
eq. 3.11 wheel profile (pinned: `profile="thesis"`), ω = (0.1, 1.2, 0.3) rad/s,
K = 188 208 N/m, C = 8500 N s/m, k = 2·10⁵ N/m, c = 50 N s/m, M_s = 5 kg, m = 0.25 kg,
η = 0.4485, 14 rollers, 10 s simulated (1 s in quick mode, for both sides).

Single-simulation baseline: the fastest of scipy's stiff solvers (LSODA, BDF, Radau over
rtol 1e-3 ... 1e-8) and the NumPy exact discretisation whose total and elastic peaks are
within `MATCH` of a converged reference; atlasjax runs at the largest step whose peaks are
within `MATCH` too. RK45 at the old tolerances stays as an informative row.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

import atlasjax as aj

from ._common import Case, Prepared, Timing, compile_and_time, fmt_s, interleave
from .targets import TARGETS

W = (0.1, 1.2, 0.3)
PROTO = dict(M_s=5.0, m=0.25, K=188208.0, C=8500.0, k=2.0e5, c=50.0)
#: matched accuracy: total and elastic peak within this relative difference of the
#: converged reference (the exact solution sampled every `REF_DT`)
MATCH = 1e-4
#: sampling step of the converged reference: the elastic peak sampled every 1e-4 s differs
#: from the 2e-5 s one by 3.5e-5 and the 2e-5 s one from 1e-5 s by < 1e-6 (measured)
REF_DT = 2e-5
#: sampling step of the scipy solutions (t_eval) and of the NumPy exact discretisation
HOST_DT = 1e-4
#: scipy solvers and tolerances tried for the baseline (atol = rtol x 1e-6 m: the peaks
#: are ~1e-4 m (elastic) and ~1e-3 m (total))
SOLVERS = ("LSODA", "BDF", "Radau")
RTOLS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
#: atlasjax (dt, substeps) tried, coarsest fine step first; the largest that matches is used
STEPS = ((1e-3, 10), (5e-4, 10), (2.5e-4, 10), (1e-4, 10), (1e-4, 40), (5e-5, 50))
#: repetitions of each side of the single-simulation ratio (interleaved, minimum of N)
REPEATS = 5
BATCH = 1024
#: the batch is evaluated as a vmap over chunks of this many members (`jax.lax.map` with
#: `batch_size`): intermediates of 128 members stay in cache; one vmap over all 1024 is
#: reported beside it
BATCH_CHUNK = 128


def prototype_params(vibration_model="thesis"):
    """The 10-s thesis case, with the printed eq. 3.11 profile pinned."""
    return aj.thesis_orthogonal_params(
        contact_damping=PROTO["C"], vibration_model=vibration_model, profile="thesis"
    )


def _scipy_reference():
    from atlasjax._reproduce import _scipy_reference

    return _scipy_reference


def _rel(got, want):
    return abs(got / want - 1.0)


def host_baselines(rs, t1: float, ref_peaks) -> list[dict]:
    """One run of every scipy solver x rtol and of the NumPy exact discretisation: time,
    peaks, and whether both peaks match `ref_peaks` to `MATCH` (the selection sweep)."""
    N = rs.orthogonal_normals()
    rows = []

    def add(name, rtol, fn):
        t = time.perf_counter()
        out = fn()
        wall = time.perf_counter() - t
        ok = bool(out.get("success", True)) and np.isfinite(out["peak_abs_m"])
        d_t = _rel(out["peak_abs_m"], ref_peaks[0]) if ok else float("inf")
        d_e = _rel(out["peak_elastic_m"], ref_peaks[1]) if ok else float("inf")
        rows.append(
            dict(
                solver=name,
                rtol=rtol,
                wall_s=wall,
                peak_m=float(out["peak_abs_m"]),
                peak_elastic_m=float(out["peak_elastic_m"]),
                rel_total=d_t,
                rel_elastic=d_e,
                matched=bool(d_t <= MATCH and d_e <= MATCH),
                call=fn,
            )
        )

    for method in SOLVERS:
        for rtol in RTOLS:

            def f(method=method, rtol=rtol):
                return rs.simulate_reference(
                    N, np.asarray(W), t1, model="thesis", method=method, rtol=rtol,
                    atol=rtol * 1e-6, dt_eval=HOST_DT, **PROTO,
                )  # fmt: skip

            add(method, rtol, f)
            if rows[-1]["matched"]:
                break  # tighter tolerances of this solver only cost more

    def exact():
        return rs.simulate_exact(N, np.asarray(W), t1, model="thesis", dt_eval=HOST_DT, **PROTO)

    add("NumPy exact discretisation", None, exact)
    return rows


def member_params(p0):
    """θ = (log K/K₀, log C/C₀, η, log k/k₀) ↦ the prototype's parameters (the batch
    members' map; the steady group's batch uses it too)."""
    K0, C0, k0 = p0.contact_stiffness, p0.contact_damping, p0.mount_stiffness

    def params(theta):
        return eqx.tree_at(
            lambda p: (
                p.contact_stiffness,
                p.contact_damping,
                p.shape.roundness,
                p.mount_stiffness,
            ),
            p0,
            (
                K0 * jnp.exp(theta[0]),
                C0 * jnp.exp(theta[1]),
                jnp.full((3,), theta[2]),
                k0 * jnp.exp(theta[3]),
            ),
        )

    return params


def member_fn(p0, t1, dt, substeps, recurrence="sequential", checkpoint="auto"):
    """θ = (log K/K₀, log C/C₀, η, log k/k₀) ↦ simulation result of the prototype.
    `recurrence`: "blocked" is what a single run uses (the CLI's choice, 2-3× faster alone),
    "sequential" what a batch uses (the library default: faster per member under vmap)."""
    drive = aj.constant_speed_drive(jnp.asarray(W))
    params = member_params(p0)

    def member(theta):
        return aj.simulate(
            params(theta),
            drive,
            t1,
            dt=dt,
            substeps=substeps,
            save_history=False,
            recurrence=recurrence,
            checkpoint=checkpoint,
        )

    return member


def batch_thetas(size: int = BATCH) -> np.ndarray:
    """The batch's members: θ = (log K/K₀, log C/C₀, η, log k/k₀), K ±20 %, C ±30 %,
    η 0.35-0.55, k ±20 % (fixed seed: every process draws the same members)."""
    rng = np.random.default_rng(1)
    return np.stack(
        [
            rng.uniform(-0.2, 0.2, size),
            rng.uniform(-0.3, 0.3, size),
            rng.uniform(0.35, 0.55, size),
            rng.uniform(-0.2, 0.2, size),
        ],
        1,
    )


def whole_machine_batch(t1, dt, substeps, processes=None, timeout_s=600.0) -> dict:
    """Run the batch on all cores of this machine: `processes` (default: the CPU count)
    processes of `benchmarks._batch_worker`, one CPU device each, joined by
    `jax.distributed` (the Monte Carlo runner's multi-host path). Returns the worker's
    record (timings, gathered peaks), or {"error": ...} when it cannot run."""
    import json
    import os
    import socket
    import subprocess
    import tempfile

    processes = processes or os.cpu_count() or 1
    if processes < 2:
        return {"error": "one core: nothing to distribute"}
    with socket.socket() as sock:
        sock.bind(("localhost", 0))
        port = sock.getsockname()[1]
    env = dict(os.environ, JAX_PLATFORMS="cpu", OPENBLAS_NUM_THREADS="1")
    flags = env.get("XLA_FLAGS", "").split()
    env["XLA_FLAGS"] = " ".join(f for f in flags if "host_platform_device_count" not in f)
    root = Path(__file__).resolve().parents[1]
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "batch.json"
        cmd = [sys.executable, "-m", "benchmarks._batch_worker"]
        cmd += ["--coordinator", f"localhost:{port}", "--num-processes", str(processes)]
        cmd += ["--t1", repr(float(t1)), "--dt", repr(float(dt)), "--substeps", str(substeps)]
        cmd += ["--json", str(out)]
        procs = [
            subprocess.Popen(
                cmd + ["--process-id", str(i)],
                cwd=root,
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.PIPE,
                text=True,
            )
            for i in reversed(range(processes))
        ]
        errors = []
        for p in procs:
            try:
                _, err = p.communicate(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                p.kill()
                _, err = p.communicate()
                errors.append("timed out")
            if p.returncode != 0:
                errors.append((err or "")[-500:])
        if errors or not out.exists():
            return {"error": "; ".join(e for e in errors if e) or "no output"}
        return json.loads(out.read_text())


def _whole_machine_case(dist, outb, t_one, horizon) -> Case:
    name = f"batch of {BATCH} differing members, per member: whole machine (information)"
    if "error" in dist:
        return Case(
            "simulation",
            name,
            horizon,
            "not run",
            f"single {fmt_s(t_one)}",
            None,
            None,
            note=f"the multi-process batch did not run: {dist['error']}",
        )
    per = dist["run_s"] / dist["members"]
    same = bool(
        np.allclose(dist["peak_displacement_m"], np.asarray(outb[0]), rtol=1e-12, atol=0)
        and np.allclose(dist["peak_elastic_m"], np.asarray(outb[1]), rtol=1e-12, atol=0)
    )
    return Case(
        "simulation",
        name,
        horizon + f"; {dist['processes']} processes x 1 CPU device (jax.distributed), "
        f"shard_map over the members, vmap in chunks of {BATCH_CHUNK} on each",
        f"{fmt_s(per)}/member ({fmt_s(dist['run_s'])} total)",
        f"single {fmt_s(t_one)}",
        t_one / per,
        None,
        note=f"information (the target is read per core, next row): per core "
        f"{t_one / (per * dist['processes']):.2f}x; one process per core; "
        f"timed from a barrier of all processes to the last one's shard; same peaks as "
        f"the one-process batch: {same}; compile {dist['compile_s']:.1f} s per process",
        extra=dict(
            batch_s=dist["run_s"],
            runs_s=dist["runs_s"],
            processes=dist["processes"],
            devices=dist["devices"],
            compile_s=dist["compile_s"],
            same_peaks=same,
            single_s=t_one,
        ),
    )


def _peak(res):
    return res.peak_displacement_m, res.peak_elastic_displacement_m, res.status


def run(quick: bool, results: dict) -> list[Case]:
    t1 = 1.0 if quick else 10.0
    horizon = f"{t1:g} s simulated" + (" (quick: 1 s both sides)" if quick else "")
    cases = []
    rs = _scipy_reference()
    # ---------------------------------------------------------------- converged reference
    N_orth = rs.orthogonal_normals()
    conv = rs.simulate_exact(N_orth, np.asarray(W), t1, model="thesis", dt_eval=REF_DT, **PROTO)
    ref_peaks = (conv["peak_abs_m"], conv["peak_elastic_m"])
    # ---------------------------------------------------------------- atlasjax step: the
    # largest dt whose total and elastic peaks are within MATCH of the converged reference
    theta0 = jnp.array([0.0, 0.0, 0.4485, 0.0])
    p0 = prototype_params("thesis")
    tried = []
    for dt, sub in STEPS:
        # a single simulation as a user would run it: the blocked fine-step pass
        member = member_fn(p0, t1, dt, sub, recurrence="blocked")
        single = Prepared(lambda th: _peak(member(th)), theta0)
        single.run()
        out = single.out
        d_t, d_e = _rel(float(out[0]), ref_peaks[0]), _rel(float(out[1]), ref_peaks[1])
        tried.append(dict(dt=dt, substeps=sub, rel_total=d_t, rel_elastic=d_e))
        if d_t <= MATCH and d_e <= MATCH:
            break
    matched_jax = d_t <= MATCH and d_e <= MATCH
    results["steps"] = dict(dt=dt, substeps=sub, num_steps=int(round(t1 / dt)))
    # ---------------------------------------------------------------- host baselines
    sweep = host_baselines(rs, t1, ref_peaks)
    matched = [r for r in sweep if r["matched"]]
    best = min(matched or sweep, key=lambda r: r["wall_s"])
    exact = next(r for r in sweep if r["solver"].startswith("NumPy"))
    # the same repetitions and statistic on both sides: REPEATS calls each, interleaved
    # (jax, baseline, jax, baseline, ...), minimum of each
    t_j, t_b, t_x = [], [], []
    reps = REPEATS if not quick else 3
    for _ in range(reps):
        t_j.append(single.run())
        t0 = time.perf_counter()
        best["call"]()
        t_b.append(time.perf_counter() - t0)
        if exact is not best:
            t0 = time.perf_counter()
            exact["call"]()
            t_x.append(time.perf_counter() - t0)
    t_single = Timing(single.compile_s, min(t_j), t_j, single.lower_s)
    t_best = min(t_b)
    t_exact = min(t_x) if t_x else t_best

    def label(r):
        return r["solver"] + ("" if r["rtol"] is None else f" rtol {r['rtol']:g}")

    table = "; ".join(
        f"{label(r)}: {fmt_s(r['wall_s'])}, d {r['rel_total']:.1e}/{r['rel_elastic']:.1e}"
        + (" (matched)" if r["matched"] else "")
        for r in sweep
    )
    results["baseline_sweep"] = [{k: v for k, v in r.items() if k != "call"} for r in sweep]
    cases.append(
        Case(
            "simulation",
            "single sim vs fastest matched scipy/NumPy",
            horizon + f"; matched: total and elastic peak within {MATCH:g} of the converged "
            "reference (exact, sampled every 2e-5 s)",
            f"jax {fmt_s(t_single.run_s)} (dt={dt:g}, {sub} substeps; compile "
            f"{t_single.compile_s:.1f} s)",
            f"{label(best)} {fmt_s(t_best)}",
            t_best / t_single.run_s,
            **TARGETS["single_vs_scipy"].fields(),
            note=f"min of {reps} interleaved calls each side; jax peaks differ by "
            f"{d_t:.1e} (total) / {d_e:.1e} (elastic)"
            + ("" if matched_jax else " (NOT matched at the finest step tried)")
            + f"; NumPy exact discretisation {fmt_s(t_exact)} "
            f"({t_exact / t_single.run_s:.0f}x); sweep (one call each): {table}",
            extra=dict(
                jax_s=t_single.run_s,
                jax_runs_s=t_j,
                baseline_s=t_best,
                baseline_runs_s=t_b,
                baseline=best["solver"],
                baseline_rtol=best["rtol"],
                exact_numpy_s=t_exact,
                num_steps=results["steps"]["num_steps"],
                compile_s=t_single.compile_s,
                dt=dt,
                substeps=sub,
                steps_tried=tried,
                jax_rel_total=d_t,
                jax_rel_elastic=d_e,
                reference_peak_m=ref_peaks[0],
                reference_peak_elastic_m=ref_peaks[1],
                sweep=results["baseline_sweep"],
            ),
        )
    )
    # the wording of the target: the fastest scipy solver (the NumPy exact
    # discretisation above is not one; the row above keeps it as the stricter baseline)
    scipy_rows = [r for r in matched if r["solver"] in SOLVERS] or [
        r for r in sweep if r["solver"] in SOLVERS
    ]
    best_sp = min(scipy_rows, key=lambda r: r["wall_s"])
    t_sp = best_sp["wall_s"] if best_sp is not best else t_best
    # what the steady-state group compares against (benchmarks/steady_state.py)
    results["case"] = dict(
        t1=t1, horizon=horizon, ref_peaks=ref_peaks, scipy_call=best_sp["call"],
        scipy_label=label(best_sp), scipy_matched=bool(best_sp["matched"]),
    )  # fmt: skip
    cases.append(
        Case(
            "simulation",
            "single sim vs fastest matched scipy solver",
            horizon + f"; matched as above; scipy solve_ivp ({', '.join(SOLVERS)}) only",
            f"jax {fmt_s(t_single.run_s)} (dt={dt:g}, {sub} substeps)",
            f"{label(best_sp)} {fmt_s(t_sp)}",
            t_sp / t_single.run_s,
            **TARGETS["single_vs_scipy"].fields(),
            note="the baseline is the solver's one sweep call (scipy's stiff solvers take "
            "seconds: one call each) unless it is also the row above's timed baseline; "
            "jax side as in the row above",
            extra=dict(
                jax_s=t_single.run_s,
                baseline_s=t_sp,
                baseline=best_sp["solver"],
                baseline_rtol=best_sp["rtol"],
            ),  # fmt: skip
        )
    )
    # ---------------------------------------------------------------- RK45 (information)
    rk = rs.simulate_reference(
        N_orth, np.asarray(W), t1, model="thesis", method="RK45", rtol=1e-6, atol=1e-9, **PROTO
    )
    cases.append(
        Case(
            "simulation",
            "single sim vs scipy RK45 (information)",
            horizon + "; RK45 rtol 1e-6 / atol 1e-9, one call (explicit: limited by stiffness)",
            f"jax {fmt_s(t_single.run_s)}",
            f"RK45 {fmt_s(rk['wall_s'])} ({rk['nfev']} fev)",
            rk["wall_s"] / t_single.run_s,
            None,
            note=f"RK45 peaks differ by {_rel(rk['peak_abs_m'], ref_peaks[0]):.1e} / "
            f"{_rel(rk['peak_elastic_m'], ref_peaks[1]):.1e} from the converged reference; "
            f"RK45 / {best['solver']} = {rk['wall_s'] / t_best:.1f}",
            extra=dict(rk45_s=rk["wall_s"], jax_s=t_single.run_s, nfev=rk["nfev"]),
        )
    )

    # ---------------------------------------------------------------- batching
    thetas = jnp.asarray(batch_thetas())
    member_b = member_fn(p0, t1, dt, sub)  # batches: the per-step scan (library default)
    peak_fn = lambda th: _peak(member_b(th))  # noqa: E731
    batch = Prepared(lambda ths: jax.lax.map(peak_fn, ths, batch_size=BATCH_CHUNK), thetas)
    flat = Prepared(jax.vmap(peak_fn), thetas)
    t_single_b, t_batch, t_flat = interleave(
        [single, batch, flat], rounds=2 if quick else 1, min_total_s=0
    )
    outb = batch.out
    same = bool(np.allclose(np.asarray(outb[0]), np.asarray(flat.out[0]), rtol=1e-12, atol=0))
    per_member = t_batch.run_s / BATCH
    # the single side is the fastest of all its timed calls in this run (5 alone, 1-2 beside
    # the batch): a load spike during the few alternated calls must not flatter the ratio
    t_one = min(t_single.run_s, t_single_b.run_s)
    results["single"] = t_single
    results["batch_per_member_s"] = per_member
    results["single_s"] = t_one
    spread = float(np.ptp(np.asarray(outb[0])) / np.mean(np.asarray(outb[0])))
    # the same batch on every core: one process per core (jax.distributed), in this run
    dist = whole_machine_batch(t1, dt, sub, timeout_s=180.0 if quick else 600.0)
    if "error" not in dist:
        results["batch_machine_per_member_s"] = dist["run_s"] / dist["members"]
    cases.append(_whole_machine_case(dist, outb, t_one, horizon))
    cases.append(
        Case(
            "simulation",
            f"batch of {BATCH} differing members, per core: members per core-second / single "
            "simulations per core-second",
            horizon + f"; one process, one core: vmap in chunks of {BATCH_CHUNK} "
            "(lax.map batch_size)",
            f"{1 / per_member:.0f} members/core-s ({fmt_s(t_batch.run_s)} total)",
            f"{1 / t_one:.0f} sims/core-s (single {fmt_s(t_one)})",
            t_one / per_member,
            **TARGETS["batch_per_core"].fields(),
            note="the batching target, read per core (a single simulation is sequential in "
            "time and runs on one core); "
            f"K, C, k, eta differ per member (peak spread {spread:.0%}); "
            f"{int(np.sum(np.asarray(outb[2]) != 0))} failed; single timed in alternation; "
            f"one vmap over all {BATCH}: {fmt_s(t_flat.run_s / BATCH)}/member "
            f"({t_one / (t_flat.run_s / BATCH):.2f}x), same peaks: {same}",
            extra=dict(
                batch_s=t_batch.run_s,
                single_s=t_one,
                single_alternated_s=t_single_b.run_s,
                compile_s=batch.compile_s,
                chunk=BATCH_CHUNK,
                flat_vmap_s=t_flat.run_s,
                flat_vmap_ratio=t_one / (t_flat.run_s / BATCH),
                flat_same_peaks=same,
            ),
        )
    )

    # ---------------------------------------------------------------- gradient, opt. step
    def objective(th):
        res = member(th)
        # elastic vibration (smooth surrogate) in units of 10 µm, plus a preload penalty
        return res.smooth_peak_elastic_m / 1e-5 + 1e-3 * res.required_preload_n

    opt = optax.adam(1e-2)
    state0 = opt.init(theta0)

    def opt_step(th, state):
        val, grad = jax.value_and_grad(objective)(th)
        upd, state = opt.update(grad, state, th)
        return optax.apply_updates(th, upd), state, val

    # what was tried against the gradient's cost, timed beside it: no rematerialisation
    member_nr = member_fn(p0, t1, dt, sub, recurrence="blocked", checkpoint=False)

    def objective_nr(th):
        res = member_nr(th)
        return res.smooth_peak_elastic_m / 1e-5 + 1e-3 * res.required_preload_n

    fwd = Prepared(objective, theta0)
    grad = Prepared(jax.grad(objective), theta0)
    step = Prepared(opt_step, theta0, state0)
    preps = [fwd, grad, step]
    if not quick:  # the 1-s quick run stays within the memory budget: nothing to compare
        preps.append(Prepared(jax.grad(objective_nr), theta0))
    t_fwd, t_grad, t_step, *t_nr = interleave(preps, rounds=5)
    g = grad.out
    th1, _, val = step.out
    results["grad"] = t_grad
    results["opt_step"] = t_step
    what = "objective = smooth elastic peak + preload penalty, d/d(K, C, eta, k)"
    cases.append(
        Case(
            "gradient",
            "reverse-mode grad vs forward (simulator)",
            f"{horizon}; {what}",
            f"grad {fmt_s(t_grad.run_s)}",
            f"forward {fmt_s(t_fwd.run_s)}",
            t_grad.run_s / t_fwd.run_s,
            **TARGETS["grad_vs_forward"].fields(),
            note=f"gradient finite: {bool(np.all(np.isfinite(np.asarray(g))))}",
            extra=dict(
                grad_s=t_grad.run_s,
                forward_s=t_fwd.run_s,
                grad_no_remat_s=t_nr[0].run_s if t_nr else None,
                num_steps=results["steps"]["num_steps"],
            ),
        )
    )
    cases.append(
        Case(
            "gradient",
            "optimisation step vs forward objective",
            f"{horizon}; jit(value_and_grad) + optax.adam update",
            f"step {fmt_s(t_step.run_s)}",
            f"objective {fmt_s(t_fwd.run_s)}",
            t_step.run_s / t_fwd.run_s,
            **TARGETS["opt_step_vs_forward"].fields(),
            note=f"objective {float(val):.4g}, step finite: "
            f"{bool(np.all(np.isfinite(np.asarray(th1))))}",
            extra=dict(step_s=t_step.run_s, objective_s=t_fwd.run_s, grad_s=t_grad.run_s),
        )
    )

    # ---------------------------------------------------------------- coupled vs per-contact
    member_c = member_fn(prototype_params("coupled"), t1, dt, sub, recurrence="blocked")
    coupled = Prepared(lambda th: _peak(member_c(th)), theta0)
    t_thesis, t_coupled = interleave([single, coupled], rounds=5)
    outc = coupled.out
    cases.append(
        Case(
            "simulation",
            "coupled 3-D model vs per-contact fast path",
            horizon + " (orthogonal: same physics)",
            f"coupled {fmt_s(t_coupled.run_s)}",
            f"per-contact {fmt_s(t_thesis.run_s)}",
            t_coupled.run_s / t_thesis.run_s,
            **TARGETS["coupled_vs_fast_path"].fields(),
            note=f"peaks agree to {abs(float(outc[0]) / float(out[0]) - 1):.1e}",
            extra=dict(coupled_s=t_coupled.run_s, thesis_s=t_thesis.run_s),
        )
    )

    # ---------------------------------------------------------------- coupled: placement grad
    def placement_result(x):
        """Coupled model on a 3-wheel Atlas-type layout; x = (azimuth offset, elevation, log K)."""
        az = x[0] + jnp.array([0.0, 2.0, 4.0]) * (jnp.pi / 3.0)
        lay = aj.Layout.from_angles(
            az, -x[1] * jnp.ones(3), jnp.zeros(3), sphere_radius=1.22, wheel_radii=0.0758
        )
        p = aj.make_params(
            lay,
            vibration_model="coupled",
            contact_stiffness=188208.0 * jnp.exp(x[2]) * jnp.ones(3),
            contact_damping=8500.0,
            gravity=(0.0, 0.0, -9.81),
        )
        drive = aj.constant_speed_drive(jnp.asarray(W))
        return aj.simulate(p, drive, t1, dt=dt, substeps=sub, save_history=False)

    def vibration_terms(res):
        return res.smooth_peak_displacement_m / 1e-3 + res.smooth_peak_elastic_m / 1e-5

    def vibration_objective(x):  # the vibration the placement optimiser minimises
        return vibration_terms(placement_result(x))

    def preload_objective(x):  # the same plus the required preload (one simulation)
        res = placement_result(x)
        return vibration_terms(res) + 1e-3 * res.required_preload_n

    x0 = jnp.array([0.1, math.radians(40.0), 0.0])
    for label, fn in (
        ("vibration", vibration_objective),
        ("vibration + preload", preload_objective),
    ):
        fwd_c = Prepared(fn, x0)
        grad_c = Prepared(jax.grad(fn), x0)
        t_fc, t_gc = interleave([fwd_c, grad_c], rounds=5)
        cases.append(
            Case(
                "gradient",
                f"grad vs forward (coupled, placement): {label}",
                f"{horizon}; Atlas-type layout, d/d(azimuth, elevation, log K)",
                f"grad {fmt_s(t_gc.run_s)}",
                f"forward {fmt_s(t_fc.run_s)}",
                t_gc.run_s / t_fc.run_s,
                **TARGETS["placement_grad_vs_forward"].fields(),
                note=f"gradient finite: {bool(np.all(np.isfinite(np.asarray(grad_c.out))))}",
                extra=dict(grad_s=t_gc.run_s, forward_s=t_fc.run_s),
            )
        )
    return cases


def flop_cases(quick: bool, results: dict) -> list[Case]:
    """Near the limit: FLOPs per fine step of the fast path against the measured matmul rate."""
    p = prototype_params("thesis")
    model = aj.build_linear_model(p)
    n = p.num_wheels
    nz = model.num_dof
    N = 2 * nz  # state [w, ẇ]
    ny = 3 + 3 + n  # outputs ΔR, ΔR elastic, ΔN
    sub = results["steps"]["substeps"]
    # per fine step of the Z form (atlasjax/_simulate.py): Φ Z + g, C Z, the product of
    # [e, ė] with the stacked output/input maps ((K+1)/K evaluations per step), the affine
    # platform-acceleration terms, and the statistics (norms, p-power, margins)
    lti = 2 * N * N + N + 2 * ny * N
    inputs = (2 * (2 * n) * (ny + N) + 4 * (ny + N)) * (sub + 1) // sub + ny
    stats = 2 * 6 + 2 * 4 + 8 * n
    outputs = inputs + stats
    per_step = lti + outputs
    steps = results["steps"]["num_steps"]
    # like with like: the matmul uses every core (XLA:CPU's threaded dot), so the batch is the
    # whole-machine one when it ran (one process per core), else the one-process batch
    machine = "batch_machine_per_member_s" in results
    t_member_step = results["batch_machine_per_member_s" if machine else "batch_per_member_s"]
    t_member_step = t_member_step / steps
    t_core_step = results["batch_per_member_s"] / steps
    t_single_step = results["single_s"] / steps
    # float64 matmul rate on this machine, same run
    size = 1024
    a = jnp.asarray(np.random.default_rng(0).normal(size=(size, size)))
    t_mm, _ = compile_and_time(jnp.dot, a, a, repeat=5)
    peak = 2 * size**3 / t_mm.run_s
    achieved = per_step / t_member_step
    achieved_single = per_step / t_single_step
    # one core's float64 matmul rate: NumPy's OpenBLAS on one thread (the suite sets
    # OPENBLAS_NUM_THREADS=1), min of 5
    an = np.asarray(a)
    np.dot(an, an)
    t_core = min(_timed(lambda: np.dot(an, an)) for _ in range(5))
    core_peak = 2 * size**3 / t_core
    from atlasjax._recurrence import chunk_plan, flops_per_step

    plan = chunk_plan(steps // sub, sub, N, ny)
    blocked = flops_per_step(plan, N, ny)
    single_case = Case(
        "limit",
        "fine-step cost, single simulation, vs one core's float64 matmul rate",
        f"{per_step} flop/step of the problem (as below), N={N}; single simulation",
        f"{achieved_single / 1e9:.3f} GFLOP/s ({fmt_s(t_single_step)}/step)",
        f"one core {core_peak / 1e9:.2f} GFLOP/s (NumPy/OpenBLAS 1 thread, {size}^2 f64)",
        core_peak / achieved_single,
        **TARGETS["single_step_vs_core_matmul"].fields(),
        note=f"the problem's flops per fine step; the blocked pass does {blocked:.0f} "
        f"flop/step of recurrence arithmetic (block {plan.block}, {plan.blocks} blocks per "
        f"chunk), i.e. it runs at {(blocked + outputs) / t_single_step / 1e9:.2f} GFLOP/s",
        extra=dict(
            flops_per_step=per_step,
            blocked_flops_per_step=blocked,
            single_step_s=t_single_step,
            core_matmul_flops_per_s=core_peak,
            achieved_single_flops_per_s=achieved_single,
        ),
    )
    return [
        single_case,
        Case(
            "limit",
            "fast-path fine step vs float64 matmul rate",
            f"{per_step} flop/step (LTI {lti} + inputs/outputs/stats {outputs}), N={N}",
            f"{achieved / 1e9:.3f} GFLOP/s batched ({achieved_single / 1e9:.4f} single)",
            f"matmul {peak / 1e9:.2f} GFLOP/s ({size}^2 f64)",
            peak / achieved,
            **TARGETS["batch_step_vs_matmul"].fields(),
            note=f"{fmt_s(t_member_step)} per member-step in the {BATCH} batch "
            + ("on the whole machine" if machine else "in one process")
            + f" ({fmt_s(t_core_step)} in one process, {per_step / t_core_step / 1e9:.3f} "
            f"GFLOP/s); fraction of peak {achieved / peak:.1e}",
            extra=dict(
                flops_per_step=per_step,
                lti_flops=lti,
                output_flops=outputs,
                member_step_s=t_member_step,
                whole_machine=machine,
                one_process_member_step_s=t_core_step,
                single_step_s=t_single_step,
                matmul_flops_per_s=peak,
                achieved_flops_per_s=achieved,
            ),
        ),
    ]


def _timed(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


#: the target of each cold compile (benchmarks/targets.py; None: reported only)
COMPILE_TARGET_KEYS = {"single": "compile_simulate", "grad": "compile_grad", "opt_step": None}


def compile_cases(results: dict) -> list[Case]:
    rows = []
    for key, label in (
        ("single", "simulate"),
        ("grad", "grad of simulate"),
        ("opt_step", "optimisation step"),
    ):
        t = results[key]
        bar = COMPILE_TARGET_KEYS[key]
        rows.append(
            Case(
                "compile",
                f"cold compile: {label}",
                "jit(...).lower().compile()",
                f"{t.compile_s:.2f} s",
                "",
                t.compile_s,
                **(TARGETS[bar].fields() if bar else dict(sense="<=", unit="s")),
                extra=dict(compile_s=t.compile_s, lower_s=t.lower_s),
            )
        )
    return rows
