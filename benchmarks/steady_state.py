"""The constant-speed cases by the periodic steady state (`atlasjax.superposition_run`,
`atlasjax.worst_phase_vibration`), against the fastest scipy solver and the compiled loop a
performance-minded user would write (`benchmarks/_numba_loop.py`).

The 10-s thesis case is the simulation group's (same layout, speeds, initial state and
converged reference, read from its results). Each side runs at the coarsest setting whose
total and elastic peaks are within `MATCH` of the converged reference:

- atlasjax: (output step, nodes per pitch) from `SUPERPOSITION`, the tabulated form;
- the compiled loop: the first-order-hold step from `LOOP_STEPS`, the largest that matches.

Timing: the same repetitions and statistic on both sides (interleaved calls, minimum).
"""

from __future__ import annotations

import copy
import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import atlasjax as aj

from . import _numba_loop
from ._common import Case, Prepared, Timing, fmt_s
from .optimize_methods import FORMER_DEFAULT
from .simulation import MATCH, W, _rel, batch_thetas, member_params, prototype_params
from .targets import TARGETS

#: atlasjax's settings tried, cheapest first: (output step dt [s], nodes per roller pitch)
SUPERPOSITION = ((2e-4, 4096), (2e-4, 8192), (1e-4, 4096), (1e-4, 8192), (1e-4, 16384),
                 (5e-5, 16384))  # fmt: skip
#: the compiled loop's first-order-hold steps tried, largest first [s]
LOOP_STEPS = (4e-4, 2e-4, 1e-4, 5e-5, 2.5e-5)
#: members of the batched comparison (the loop runs them one after the other)
BATCH = 64
#: the worst-phase case: the Atlas preset (coupled model) yawing and rolling at once
WORST_OMEGA = (0.6, 0.0, 0.8)


def _superposition(p, t1, dt, M):
    w = jnp.asarray(W)

    def peaks(p):
        r = aj.superposition_run(
            p, w, t1, dt=dt, samples_per_pitch=M, refine=1, direct="tabulated",
            wheel_angles0=jnp.zeros(3),
        )  # fmt: skip
        return r.peak_displacement_m, r.peak_elastic_displacement_m

    return peaks


def _interleave_host(preps, host_fns, rounds):
    """Alternate compiled atlasjax calls and host calls; minimum of each."""
    for p in preps:
        p.run()
    for f in host_fns:
        f()
    tj = [[] for _ in preps]
    th = [[] for _ in host_fns]
    for _ in range(rounds):
        for p, r in zip(preps, tj):
            r.append(p.run())
        for f, r in zip(host_fns, th):
            t = time.perf_counter()
            f()
            r.append(time.perf_counter() - t)
    return [Timing(p.compile_s, min(r), r, p.lower_s) for p, r in zip(preps, tj)], [
        min(r) for r in th
    ]


def run(quick: bool, results: dict) -> list[Case]:
    if "case" not in results:
        raise ValueError("the steady group compares with the simulation group's run: run both")
    case = results["case"]
    t1, horizon, ref = case["t1"], case["horizon"], case["ref_peaks"]
    p0 = prototype_params("thesis")
    w = np.asarray(W)
    cases = []

    def matched(out):
        d = (_rel(float(out[0]), ref[0]), _rel(float(out[1]), ref[1]))
        return d, d[0] <= MATCH and d[1] <= MATCH

    # ------------------------------------------------------------ atlasjax: coarsest match
    tried_j = []
    for dt, M in SUPERPOSITION:
        sup = Prepared(_superposition(p0, t1, dt, M), p0)
        sup.run()
        d, ok = matched(sup.out)
        tried_j.append(dict(dt=dt, nodes=M, rel_total=d[0], rel_elastic=d[1]))
        if ok:
            break
    d_j = d
    # ------------------------------------------------------------ compiled loop: largest h
    arrays = _numba_loop.model_arrays(p0)
    tried_l = []
    t0 = time.perf_counter()
    _numba_loop.run_member(arrays, w, LOOP_STEPS[0], 0.01)  # numba compiles on first call
    loop_compile = time.perf_counter() - t0
    for h in LOOP_STEPS:
        out = _numba_loop.run_member(arrays, w, h, t1)
        d, ok = matched(out)
        tried_l.append(dict(h=h, rel_total=d[0], rel_elastic=d[1]))
        if ok:
            break
    d_l, h_l = d, h

    def loop():
        return _numba_loop.run_member(arrays, w, h_l, t1)

    steps = results["steps"]
    sim = Prepared(
        lambda p: aj.simulate(
            p, aj.constant_speed_drive(jnp.asarray(W)), t1, dt=steps["dt"],
            substeps=steps["substeps"], save_history=False, recurrence="blocked",
        ).peak_displacement_m,
        p0,
    )  # fmt: skip
    table = Prepared(
        lambda p: aj.periodic_response(p, jnp.asarray(W), samples_per_pitch=M).node_outputs, p0
    )
    reps = 3 if quick else 5
    (t_sup, t_sim, t_tab), (t_loop,) = _interleave_host([sup, sim, table], [loop], reps)
    # the scipy solver takes seconds a call: fewer rounds, the same statistic on both sides
    sp_rounds = 2 if quick else 3
    (t_sup_sp,), (t_sp,) = _interleave_host([sup], [case["scipy_call"]], sp_rounds)
    setting = f"dt = {dt:g} s, {M} nodes a pitch"
    results["steady"] = dict(run_s=t_sup.run_s, dt=dt, nodes=M)
    note_j = (
        f"superposition_run(direct='tabulated'), {setting}: peaks differ by "
        f"{d_j[0]:.1e} / {d_j[1]:.1e} (total / elastic) from the converged reference"
    )
    cases.append(
        Case(
            "steady",
            "10-s case by superposition vs fastest matched scipy solver",
            horizon + f"; matched: both peaks within {MATCH:g} of the converged reference",
            f"jax {fmt_s(t_sup_sp.run_s)} (compile {t_sup.compile_s:.1f} s)",
            f"{case['scipy_label']} {fmt_s(t_sp)}",
            t_sp / t_sup_sp.run_s,
            **TARGETS["steady_vs_scipy"].fields(),
            note=f"{note_j}; min of {sp_rounds} interleaved calls each side"
            + ("" if case["scipy_matched"] else "; the scipy solver did NOT match"),
            extra=dict(
                jax_s=t_sup_sp.run_s,
                baseline_s=t_sp,
                compile_s=t_sup.compile_s,
                dt=dt,
                nodes=M,
                tried=tried_j,
                jax_rel_total=d_j[0],
                jax_rel_elastic=d_j[1],
                num_points=int(round(t1 / dt)),
                table_s=t_tab.run_s,
                single_s=t_sup.run_s,
            ),
        )
    )
    n_loop = int(round(t1 / h_l))
    cases.append(
        Case(
            "steady",
            "10-s case by superposition vs the compiled loop (numba)",
            horizon + f"; the first-order-hold recurrence as a numba loop, one core, "
            f"float64, h = {h_l:g} s (the largest matched), scipy step maps included",
            f"jax {fmt_s(t_sup.run_s)}",
            f"numba {fmt_s(t_loop)} ({n_loop} steps)",
            t_loop / t_sup.run_s,
            **TARGETS["steady_vs_loop"].fields(),
            note=f"{note_j}; loop peaks differ by {d_l[0]:.1e} / {d_l[1]:.1e}; "
            f"min of {reps} interleaved calls each side; loop steps tried: "
            + ", ".join(
                f"{r['h']:g} s ({r['rel_total']:.1e}/{r['rel_elastic']:.1e})" for r in tried_l
            ),  # fmt: skip
            extra=dict(
                jax_s=t_sup.run_s,
                baseline_s=t_loop,
                h=h_l,
                jax_compile_s=t_sup.compile_s,
                loop_steps=n_loop,
                loop_step_s=t_loop / n_loop,
                tried=tried_l,
                loop_compile_s=loop_compile,
            ),  # fmt: skip
        )
    )
    cases.append(
        Case(
            "steady",
            "simulator recurrence vs the compiled loop (information)",
            horizon + f"; aj.simulate at dt = {steps['dt']:g} s, {steps['substeps']} substeps "
            "(the simulation group's matched step) against the loop above",
            f"jax {fmt_s(t_sim.run_s)}",
            f"numba {fmt_s(t_loop)}",
            t_loop / t_sim.run_s,
            None,
            note="the recurrence stays for schedules and torque drives; its fine steps are "
            f"{steps['num_steps']} against the loop's {n_loop}",
            extra=dict(jax_s=t_sim.run_s, baseline_s=t_loop),
        )
    )
    # ------------------------------------------------------------ batched
    nb = 16 if quick else BATCH
    thetas = jnp.asarray(batch_thetas(nb))
    mk = member_params(p0)
    sup_fn = _superposition(p0, t1, dt, M)
    # members in turn (lax.map): under vmap the table lookups become batched gathers, slower
    # per member than one member alone
    batch = Prepared(lambda ths: jax.lax.map(lambda th: sup_fn(mk(th)), ths), thetas)
    member_arrays = [_numba_loop.model_arrays(mk(th)) for th in thetas]

    def loop_batch():
        return _numba_loop.run_batch(member_arrays, w, h_l, t1)

    (t_b,), (t_lb,) = _interleave_host([batch], [loop_batch], 2 if quick else 3)
    lb = loop_batch()
    agree = float(np.max(np.abs(np.asarray(batch.out[0]) / lb[:, 0] - 1)))
    per_j, per_l = t_b.run_s / nb, t_lb / nb
    batch_pm = results.get("batch_per_member_s")
    cases.append(
        Case(
            "steady",
            f"batch of {nb} differing members by superposition, per member, vs the compiled loop's",
            horizon + "; K, C, eta, k differ per member; members in turn on one core on both sides "
            "(lax.map, numba's loop)",
            f"jax {fmt_s(per_j)}/member",
            f"numba {fmt_s(per_l)}/member",
            per_l / per_j,
            None,
            note=f"total peaks of the two agree to {agree:.1e} (their steps differ); the "
            "simulator's batched recurrence (simulation group): "
            + (
                f"{fmt_s(batch_pm)}/member, {per_l / batch_pm:.2f}x the loop's"
                if batch_pm
                else "not run"
            )  # fmt: skip
            + f"; per step: the loop {fmt_s(per_l / n_loop)}",
            extra=dict(
                jax_member_s=per_j,
                loop_member_s=per_l,
                members=nb,
                recurrence_member_s=batch_pm,
                agree=agree,
            ),  # fmt: skip
        )
    )
    # ------------------------------------------------------------ worst phase
    pa = aj.thesis_atlas_params(vibration_model="coupled")
    ws = aj.wheel_speeds_from_angular_velocity(pa.layout, jnp.asarray(WORST_OMEGA))
    worst = Prepared(
        lambda p: (lambda r: (r.peak_m, r.smooth_peak_m))(aj.worst_phase_vibration(p, ws)), pa
    )
    smooth_grad = Prepared(
        jax.grad(lambda k: aj.worst_phase_vibration(
            eqx.tree_at(lambda p: p.contact_stiffness, pa, k), ws).smooth_peak_m),
        pa.contact_stiffness,
    )  # fmt: skip
    worst.run()  # warm-up
    runs = [worst.run() for _ in range(reps)]
    t_w = Timing(worst.compile_s, min(runs), runs, worst.lower_s)
    smooth_grad.run()
    t_g = min(smooth_grad.run() for _ in range(reps))
    cases.append(
        Case(
            "steady",
            "worst-phase metric of a layout, warm",
            f"Atlas preset (coupled), Omega = {WORST_OMEGA} rad/s; the default settings "
            "(128 nodes a pitch refined 4x, 128 directions)",
            f"{t_w.run_s * 1e3:.2f} ms (compile {t_w.compile_s:.1f} s)",
            "",
            t_w.run_s * 1e3,
            **TARGETS["worst_phase_warm"].fields(),
            note=f"peak {float(worst.out[0]) * 1e3:.4f} mm, smooth form "
            f"{float(worst.out[1]) * 1e3:.4f} mm; gradient of the smooth form w.r.t. the "
            f"contact stiffnesses {fmt_s(t_g)} (compile {smooth_grad.compile_s:.1f} s)",
            extra=dict(
                run_s=t_w.run_s,
                compile_s=t_w.compile_s,
                grad_s=t_g,
                peak_m=float(worst.out[0]),
                smooth_peak_m=float(worst.out[1]),
            ),
        )
    )
    # ------------------------------------------------------------ the flagship's step
    cases.append(_flagship_step(reps))
    return cases


def _flagship_config(former: bool) -> dict:
    """The flagship study (`atlasjax optimize` without a file); `former`: its objective and
    duty cycle as the former default set them (`optimize_methods.FORMER_DEFAULT`: the
    short-run vibration metric on yaw and roll, 8 phases of 0.25 s)."""
    cfg = copy.deepcopy(dict(aj.optimize.FLAGSHIP))
    if former:
        opt = cfg["optimize"]
        opt["objective"] = copy.deepcopy(FORMER_DEFAULT["objective"])
        opt["duty_cycle"].update(FORMER_DEFAULT["duty_cycle"])
    return cfg


def _flagship_step(reps: int) -> Case:
    """Warm value-and-gradient of the flagship loss at its start (one start), the former
    vibration term against today's, interleaved, minimum of `reps` each."""
    preps, sizes = [], []
    for former in (True, False):
        problem, _, _ = aj.optimize.build_study(_flagship_config(former))
        x = problem.space.initial_vector()[None]
        c = problem.unit_coefficients()
        preps.append(Prepared(lambda X, c=c, pr=problem: pr.value_and_grad(X, c), x))
        sizes.append(problem.space.size)
    for p in preps:
        p.run()
    times = [[], []]
    for _ in range(reps):
        for k, p in enumerate(preps):
            times[k].append(p.run())
    t_old, t_new = (min(t) for t in times)
    return Case(
        "steady",
        "flagship optimiser step: former short-run vibration term vs worst phase",
        f"the flagship study's loss and gradient at its start, one start ({sizes[1]} "
        "variables); former: the short runs of 2 motions (8 phases x 0.25 s, dt 1 ms, 10 "
        "substeps) and a rewarded slip margin; today: the worst phase of 3 motions",
        f"today {fmt_s(t_new)}",
        f"former {fmt_s(t_old)}",
        t_old / t_new,
        **TARGETS["flagship_step_speedup"].fields(),
        note=f"compile: former {preps[0].compile_s:.1f} s, today {preps[1].compile_s:.1f} s; "
        "the answers: the held-out check of the kept flagship (optimize/README.md) compares "
        "today's optimum with its start on runs neither objective saw",
        extra=dict(former_step_s=t_old, today_step_s=t_new, variables=sizes[1]),
    )
