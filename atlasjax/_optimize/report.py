"""The report of an optimisation run: `result_dict` (result.json), the before/after
vibration traces, the PNG plots and report.md."""

from __future__ import annotations

import functools
import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from .._compile_options import QUICK_COMPILE
from .._kinematics import inverse_kinematics
from .._simulate import constant_speed_drive, rest_state, simulate
from .._status import Status
from .._trace_cache import cached_jit
from .._trace_cache import run_quietly as run_tasks  # noqa: F401 (runs prepare_held_out's tasks)
from .._vibration import SETTLE_GRID, _model_matrices, settle_time
from . import design, objectives
from .design import ANGLE_KINDS
from .objectives import SENSE


def _per_wheel(space, x):
    vals = space.values(x)
    out = {}
    for kind, v in vals.items():
        v = np.asarray(v)
        if kind in ANGLE_KINDS:
            out[f"{kind}_deg"] = np.degrees(v)
        else:
            unit = {"m": "m", "N/m": "n_per_m", "N s/m": "n_s_per_m", "-": ""}[design.UNITS[kind]]
            out[f"{kind}_{unit}" if unit else kind] = v
    return out


def result_dict(problem, res, cfg, timing) -> dict:
    space = problem.space
    x0 = np.asarray(space.initial_vector())
    d0, d1 = space.describe(x0), space.describe(res.x)
    variables = {}
    for (name, v0), (kind, _) in zip(d0.items(), space.owners):
        v1 = d1[name]
        if kind in ANGLE_KINDS:
            variables[name] = {"unit": "deg", "before": math.degrees(v0), "after": math.degrees(v1)}
        else:
            variables[name] = {"unit": space_unit(kind), "before": v0, "after": v1}
    terms = {}
    for i, k in enumerate(res.term_names):
        b, a = res.terms_before[k], res.terms_after[k]
        better = (a - b) * SENSE.get(k, 1.0) < 0
        terms[k] = {
            "before": b,
            "after": a,
            "unit": objectives.UNITS.get(k, "-"),
            "sense": "maximise" if SENSE.get(k, 1.0) < 0 else "minimise",
            "weight": problem.objective.weights[k],
            "scale": float(res.scales[i]),
            "change_pct": 100.0 * (a - b) / abs(b) if b != 0 else None,
            "improved": bool(better),
        }
    f0 = float(np.asarray(res.history["value"])[0, 0]) if len(res.history["value"]) else None
    return {
        "study": cfg.get("optimize", {}).get("study", "custom"),
        "objective": {"before": f0, "after": res.value},
        "terms": terms,
        "diagnostics": {
            k: {"before": res.diagnostics_before[k], "after": res.diagnostics_after.get(k)}
            for k in res.diagnostics_before
        },
        "true_peak_trace_m": timing.get("trace_peaks"),
        "penalty": {"before": res.penalty_before, "after": res.penalty_after},
        "violations": {
            k: {"before": res.violations_before[k], "after": res.violations_after[k]}
            for k in res.violations_before
        },
        "variables": variables,
        "parameters": {"before": _per_wheel(space, x0), "after": _per_wheel(space, res.x)},
        "design_vector": {"names": list(space.names), "before": x0, "after": res.x},
        "num_steps": res.num_steps,
        "reason": res.reason,
        "best_start": res.best_start,
        "converged": res.converged,
        "stopping": stopping_dict(res, cfg),
        "starts": {
            "num_starts": int(len(res.values_starts)),
            "values": res.values_starts,
            "reasons": list(res.reasons),
            "stop_steps": res.stop_steps,
            "pg_norm": res.pg_norm,
        },
        "optima": [
            {
                "value": o["value"],
                "starts": o["starts"],
                "count": o["count"],
                "design_vector": o["x"],
                "variables": _physical(space, o["x"]),
            }
            for o in res.optima
        ],
        "multistart": multistart_sentence(res.optima, len(res.values_starts)),
        "active_bounds": list(res.active_bounds or []),
        "active_bounds_sentence": active_bounds_sentence(res.active_bounds or []),
        # the shared status codes (`aj.Status`): a non-finite objective stops the run before
        # a result is written (`NonFiniteObjectiveError`, exit code 3), so a result is ok
        "status": int(Status.OK),
        "status_message": Status.OK.message,
        "timing_s": {k: v for k, v in timing.items() if k != "trace_peaks"},
        "config": cfg,
    }


def _physical(space, x) -> dict:
    """Free design variables by name, in the report's units (degrees for angles)."""
    return {
        name: math.degrees(v) if kind in ANGLE_KINDS else v
        for (name, v), (kind, _) in zip(space.describe(x).items(), space.owners)
    }


def stopping_dict(res, cfg) -> dict:
    """Why and where the run stopped, with the final measures of the best start."""
    ib = res.best_start
    rel = float(res.rel_change[ib])
    h = res.history
    stop = int(res.stop_steps[ib])
    pg_hist = np.asarray(h.get("pg_norm", np.zeros((0, 1))))
    values = np.asarray(h.get("value", np.zeros((0, 1))))
    at_stop = float(pg_hist[min(stop, len(pg_hist) - 1), ib]) if len(pg_hist) else float("nan")
    best_step = int(np.argmin(values[:, ib])) if len(values) else stop
    if len(values) and not values[best_step, ib] <= res.value:  # the final evaluation
        best_step = len(values)
    return {
        "reason": res.reason,
        "step": stop,
        "max_steps": cfg.get("optimize", {}).get("optimizer", {}).get("steps"),
        "method": cfg.get("optimize", {}).get("optimizer", {}).get("method"),
        # at the design returned (the lowest loss evaluated), and where the rule stopped
        "pg_norm": float(res.pg_norm[ib]),
        "pg_at_stop": at_stop,
        "best_step": best_step,
        "rel_change": rel if math.isfinite(rel) else None,
        **res.tolerances,
    }


def multistart_sentence(optima: list, num_starts: int) -> str:
    """One computed sentence: how many starts reached the best optimum."""
    if num_starts == 1:
        return "One start (`num_starts` = 1): no multi-start."
    if not optima:
        return f"None of the {num_starts} starts reached a finite loss."
    best = optima[0]
    found = (
        f"from {best['count']} of the {num_starts} starts "
        f"(starts {', '.join(str(i) for i in best['starts'])})"
        if best["count"] > 1
        else f"from one start only (start {best['starts'][0]}) of the {num_starts}"
    )
    others = len(optima) - 1
    return f"The best optimum (loss {best['value']:.6g}) was found {found}; " + (
        f"the starts reached {others} other optimum(s)." if others else "no other optimum."
    )


def _bound_text(b) -> str:
    v = b["bound"]
    return f"{math.degrees(v):.4g} deg" if b["kind"] in ANGLE_KINDS else f"{v:.4g} {b['unit']}"


def active_bounds_sentence(bounds: list) -> str:
    """Computed sentences: which bounds the optimum sits on and what relaxing each buys."""
    binding = [b for b in bounds if b["binding"]]
    near = [b for b in bounds if b["binding"] is False]
    saturated = [b for b in bounds if b["binding"] is None]
    if not bounds:
        return "No design variable ends on a bound: the optimum is inside the box."
    parts = []
    if binding:
        best = max(binding, key=lambda b: b["relax_gain"])
        parts.append(
            f"{len(binding)} design variable(s) end on a binding bound "
            f"({', '.join(b['name'] + ' at its ' + b['side'] for b in binding)}). "
            f"Relaxing {best['name']}'s {best['side']} bound ({_bound_text(best)}) by "
            f"{best['relax_step']} would lower the loss most, by about "
            f"{best['relax_gain']:.3g} to first order."
        )
    if near:
        parts.append(
            f"{len(near)} sit(s) at a bound that does not bind (the gradient points inwards): "
            f"{', '.join(b['name'] for b in near)}."
        )
    if saturated:
        parts.append(
            f"{len(saturated)} sit(s) so far onto a bound that the parameterisation has "
            "saturated (the gradient underflows to 0 in float64, so the multiplier is not "
            f"resolved): {', '.join(b['name'] + ' at its ' + b['side'] for b in saturated)}."
        )
    return " ".join(parts)


def space_unit(kind):
    return design.UNITS[kind]


def _phase_run(params, Om, phase, t1, duty, *, substeps, save_history=False):
    """`simulate` at the constant wheel speeds of motion Ω from initial roller phases
    `phase` (fractions of a roller pitch), at the duty cycle's step and smoothing."""
    w = inverse_kinematics(params.layout, Om)
    th0 = phase * 2.0 * jnp.pi / params.shape.num_rollers
    return simulate(
        params,
        constant_speed_drive(w, wheel_angles0=th0),
        t1,
        dt=duty.dt,
        substeps=substeps,
        save_history=save_history,
        smooth_p=duty.smooth_p,
    )


def vibration_traces(problem, res, cfg):
    """|ΔR|(t) of every vibration motion of the duty cycle, from the duty cycle's second
    initial phase sample (a generic roller phase; sample 0 has all rollers aligned), for
    `trace_t_end_s`, before and after. One compile (the motions are vmapped)."""
    duty = problem.objective.duty
    t1 = float(cfg["optimize"]["duty_cycle"].get("trace_t_end_s", 1.0))
    k = min(1, duty.vibration_phases.shape[0] - 1)
    phase = duty.vibration_phases[k]

    def one(params, Om):
        r = _phase_run(params, Om, phase, t1, duty, substeps=1, save_history=True)
        d = r.trajectory.displacement
        return r.trajectory.ts, jnp.sqrt(jnp.sum(d * d, -1)), r.peak_displacement_m

    # `one` reads exactly `phase`, `t1` and the duty cycle's step and smoothing
    closure = (phase, t1, duty.dt, duty.smooth_p)
    trace = cached_jit(jax.vmap(one, in_axes=(None, 0)), name="vibration-traces", closure=closure)
    space = problem.space
    p0 = space.to_params(space.initial_vector())
    out = {}
    for label, p in (("before", p0), ("after", res.params)):
        ts, mag, pk = trace(p, duty.vibration_omegas)
        out[label] = (np.asarray(ts), np.asarray(mag), np.asarray(pk))
    return out, np.asarray(duty.vibration_omegas), np.asarray(phase)


def _fmt_omega(om) -> str:
    return "(" + ", ".join(f"{v:g}" for v in np.round(np.asarray(om, float), 4)) + ")"


def held_out_motions(duty_omegas, extra_omegas=()) -> np.ndarray:
    """The motions of the held-out check (motions, 3): the duty's vibration motions, then
    the `extra_omegas` that are not among them."""
    om_duty = np.asarray(duty_omegas, float).reshape(-1, 3)
    extra = [
        np.asarray(o, float)
        for o in np.asarray(extra_omegas, float).reshape(-1, 3)
        if not any(np.allclose(o, d) for d in om_duty)
    ]
    return np.concatenate([om_duty, np.asarray(extra).reshape(-1, 3)])


#: where the automatic settle's grid gives no segment length (below), the held-out window
#: runs in this many segments of equal length, or in the fewest above it that divide its
#: steps (at most `MAX_SEGMENTS`, else in one segment)
WINDOW_SEGMENTS = 10
#: most segments of the window
MAX_SEGMENTS = 64


def held_out_segments(step: float, t1: float, settle: float) -> tuple[int, int, int]:
    """The held-out check's plan: `(segment steps, settle segments, window segments)`, in
    macro steps `step` = dt·substeps (what `simulate` steps its runs by).

    The segment is the longest that divides both the window of `t1` seconds (`simulate`'s
    count of macro steps, t1 rounded up) and the grid of the automatic settle time
    (`settle_time`, whole `SETTLE_GRID`s), so that an automatic settle runs as it is; where
    that cuts the window into more than `MAX_SEGMENTS`, or the grid is no whole number of
    steps, the window is cut into the smallest number d >= min(`WINDOW_SEGMENTS`, its steps)
    of equal segments that divides its steps (d <= `MAX_SEGMENTS`; otherwise one segment).
    The settle is rounded up to whole segments. The segment length thus depends on the
    window only, not on the designs' settle time: the one simulation program can be
    compiled before the optimum is known (`prepare_held_out`)."""
    if not t1 > 0:
        raise ValueError(f"the held-out window `t1` must be > 0 s, got {t1!r}.")
    n_m = max(1, math.ceil(t1 / step - 1e-9))
    grid = SETTLE_GRID / step
    seg = math.gcd(n_m, round(grid)) if abs(grid - round(grid)) < 1e-9 and grid >= 1 else 0
    if not seg or n_m // seg > MAX_SEGMENTS:
        lo = min(WINDOW_SEGMENTS, n_m)
        seg = n_m // next((k for k in range(lo, MAX_SEGMENTS + 1) if n_m % k == 0), 1)
    n_s = math.ceil(settle / step - 1e-9) if settle > 0 else 0
    return seg, -(-n_s // seg), n_m // seg


@functools.cache
def _segment_program(steps: int, dt: float, substeps: int, smooth_p: float) -> cached_jit:
    """The held-out runs of one segment of `steps` macro steps (dt·substeps), vmapped over
    motions and phases: `(params, Om (k, 3), theta0 (k, r, n), X0 (k, r, N)) → (peak, final
    state, final wheel angles, status)`, each run continuing from `X0` at the angles
    `theta0`. One program per segment length and duty step, kept for the process (the
    check and its preparation share it)."""
    kw = dict(dt=dt, substeps=substeps, save_history=False, smooth_p=smooth_p)

    def run(params, Om, theta0, X0):
        w = inverse_kinematics(params.layout, Om)
        drive = constant_speed_drive(w, wheel_angles0=theta0)
        r = simulate(params, drive, steps * dt * substeps, X0=X0, **kw)
        return r.peak_displacement_m, r.final_state, r.final_wheel_angles, r.status

    runs = jax.vmap(jax.vmap(run, in_axes=(None, None, 0, 0)), in_axes=(None, 0, 0, 0))
    return cached_jit(
        runs,
        name="held-out-check",
        closure=(steps, dt, substeps, smooth_p),
        compiler_options=QUICK_COMPILE,  # a few dozen calls: its compile is the cost
    )


@functools.cache
def _rest_program() -> cached_jit:
    """`rest_state` vmapped over motions and phases: each run's start (static equilibrium)."""
    return cached_jit(
        jax.vmap(jax.vmap(rest_state, in_axes=(None, 0)), in_axes=(None, 0)),
        name="held-out-rest",
        closure=(),
        compiler_options=QUICK_COMPILE,  # one call per design
    )


def _held_out_inputs(problem, phases: int, seed: int, extra_omegas):
    """The check's motions (k, 3), the duty's (m, 3), its random phases (phases, wheels)
    (fractions of a roller pitch, `seed`) and the start design."""
    duty = problem.objective.duty
    om_duty = np.asarray(duty.vibration_omegas, float).reshape(-1, 3)
    oms = held_out_motions(om_duty, extra_omegas)
    ph = np.random.default_rng(seed).random((phases, duty.num_wheels))
    space = problem.space
    return oms, om_duty, ph, space.to_params(space.initial_vector())


def _random_angles(params, ph, k: int) -> np.ndarray:
    pitch = 2.0 * np.pi / np.asarray(params.shape.num_rollers, dtype=float)
    return np.broadcast_to(ph * pitch, (k,) + ph.shape)


def prepare_held_out(
    problem,
    *,
    phases: int,
    t1: float,
    seed: int,
    extra_omegas=(),
    settle="auto",
    worst_phase_runs: bool = True,
    temperature=None,
    worst_phases_from_run: bool = True,
) -> list:
    """What `held_out_check` (same arguments) will compile, made ready before the optimum is
    known: its segment program, its rest state, the settle time's model matrices and, where
    the run's own evaluations will not give the worst phases (`worst_phases_from_run` False,
    or held-out motions beyond the duty's), the worst-phase table, all for the start design
    (the optimum has its shapes, so the check then compiles nothing).

    The tracing and lowering happen here, on the caller's thread; the returned tasks (no
    arguments) do XLA's compile, which runs outside the GIL, so a second thread can do it
    while the caller's thread traces the optimiser's loss (JAX's tracing is Python, one
    core). With the persistent cache on, the kept programs are loaded (or traced and
    exported) here, and the tasks compile them (`cached_jit.lower`). A failure here returns
    what was made ready so far: the check raises it where it belongs."""
    tasks = []
    try:
        duty = problem.objective.duty
        oms, om_duty, ph, p0 = _held_out_inputs(problem, phases, seed, extra_omegas)
        om = jnp.asarray(oms)
        if isinstance(settle, str):
            tasks.append(_model_matrices.lower(p0).compile)
        theta = _random_angles(p0, ph, len(oms))
        if worst_phase_runs:
            theta = np.concatenate([theta, theta[:, :1]], 1)
            if not worst_phases_from_run or len(oms) != len(om_duty):
                tasks.append(objectives.worst_phase_table.lower(p0, om, temperature).compile)
        seg, _, _ = held_out_segments(duty.dt * duty.substeps, t1, 0.0)
        theta = jnp.asarray(theta)
        rest = _rest_program()
        segment = _segment_program(seg, duty.dt, duty.substeps, duty.smooth_p)
        Xs = jax.eval_shape(rest._fn, p0, theta)
        X = jnp.zeros(Xs.shape, Xs.dtype)
        for prog, args in ((rest, (p0, theta)), (segment, (p0, om, theta, X))):
            lowered = prog.lower(*args)
            if lowered is not None:
                tasks.append(lowered.compile)
    except Exception:  # the check raises it where it belongs, on the main thread
        pass
    return tasks


def held_out_check(
    problem,
    res,
    *,
    phases: int,
    t1: float,
    seed: int,
    extra_omegas=(),
    settle="auto",
    worst_phase_runs: bool = True,
    temperature=None,
):
    """The optimum against the start on runs the optimiser did not see: the duty's vibration
    motions and `extra_omegas` (other motions, e.g. the three axes), each from `phases`
    random initial roller phases (uniform over a roller pitch per wheel, `seed`), for `t1`
    seconds, at the duty's step; simulated by `simulate` (the time-stepped recurrence,
    whatever the objective's vibration metric). A motion's peak is the largest true
    |ΔR| over its phases.

    `settle` [s] (`"auto"`: `settle_time` of both designs, the slowest mode decayed to
    10⁻³, as `atlasjax validate --design`): each run first turns its wheels for `settle`
    seconds from rest in static equilibrium, and the compared peak is that of the next `t1`
    seconds, continued from the settled state. The settle's own peak, the start-up
    transient of a sudden speed step from rest, is reported beside (`startup_*`) but not
    compared: the objective measures the steady vibration, and a motor does not step its
    speed in zero time. `settle = 0` compares the runs from rest. The runs go in segments of
    one length (`held_out_segments`: the longest dividing the window and the automatic
    settle's grid), each continuing the last one's state and angles, and a settle off that
    grid is rounded up to whole segments (a longer settle, never a shorter one): one
    compiled simulation program, which `prepare_held_out` can compile before the optimum
    exists.

    With `worst_phase_runs`, each design also runs once per motion from its own worst
    phases: the initial angles θ* − ω (settle + lead) reach, `lead` = 0.05 s into the
    compared window, the angles θ* where `worst_phase_vibration` finds the steady state's
    peak. Random phases alone favour a design whose wheels turn at commensurate speeds (the
    symmetric start): its relative roller phases never drift, so a few random draws may all
    miss its worst case, while an irregular design sweeps its phase torus within one run.
    The worst phases are those of the optimiser's own evaluations (`OptimizeResult.
    worst_phase`) where they cover the check's motions and designs; otherwise one program
    (`objectives.worst_phase_table`) searches them. `temperature` (the objective's
    vibration option) changes nothing of the check (it moves the smooth peak only).

    **Returns:** a dict (result.json `held_out`): per motion the peaks before and after and
    the change, whether the optimum is no worse than the start on every duty motion
    (`duty_no_worse`), and `sentence`, computed from those numbers."""
    duty = problem.objective.duty
    oms, om_duty, ph, p0 = _held_out_inputs(problem, phases, seed, extra_omegas)
    if isinstance(settle, str):
        if settle != "auto":
            raise ValueError(f"`settle` must be 'auto' or a time in seconds, got {settle!r}.")
        settle = settle_time(p0, res.params)
    settle = float(settle)
    if not (math.isfinite(settle) and settle >= 0):
        raise ValueError(f"`settle` must be >= 0 s, got {settle!r}.")
    step = duty.dt * duty.substeps
    seg, n_settle, n_window = held_out_segments(step, t1, settle)
    settle = step * (seg * n_settle)
    segment = _segment_program(seg, duty.dt, duty.substeps, duty.smooth_p)
    rest = _rest_program()

    def fn(params, om, theta):
        """Peak of the compared window, of the settle, and the worst status of each run."""
        X, ang = rest(params, theta), theta
        peaks = []
        st = np.zeros(theta.shape[:2], np.int64)
        for count in (n_settle, n_window):
            pk = np.zeros(theta.shape[:2])
            for _ in range(count):
                p_k, X, ang, s_k = segment(params, om, ang, X)
                pk, st = np.maximum(pk, np.asarray(p_k)), np.maximum(st, np.asarray(s_k))
            peaks.append(pk)
        return peaks[1], peaks[0], st

    # the worst run starts so that, `lead` seconds into the compared window, its wheels stand
    # at the angles where the steady state peaks (`worst_phase_vibration`)
    lead = min(0.05, 0.5 * t1)
    peaks, startup, worst_peak, status = {}, {}, {}, 0
    for label, p in (("before", p0), ("after", res.params)):
        theta = _random_angles(p, ph, len(oms))
        if worst_phase_runs:
            # initial angles that reach the steady state's worst angles settle + lead later
            kept = getattr(res, "worst_phase", None) or {}
            wp = kept.get(label) if len(oms) == len(om_duty) else None
            if wp is None:
                wp = objectives.worst_phase_table(p, jnp.asarray(oms), temperature)
            th_w = np.asarray(wp["phases"]) - np.asarray(wp["speeds"]) * (settle + lead)
            theta = np.concatenate([theta, th_w[:, None, :]], 1)
            worst_peak[label] = np.asarray(wp["peak_m"])
        pk, pk0, st = fn(p, jnp.asarray(oms), jnp.asarray(theta))
        peaks[label] = np.max(np.asarray(pk), 1)
        startup[label] = np.max(np.asarray(pk0), 1)
        status = max(status, int(np.max(np.asarray(st))))
    motions = []
    for i, om in enumerate(oms):
        b, a = float(peaks["before"][i]), float(peaks["after"][i])
        motions.append(
            {
                "omega_rad_s": om.tolist(),
                "duty": i < len(om_duty),
                "before_m": b,
                "after_m": a,
                "change_pct": 100.0 * (a / b - 1.0) if b > 0 else None,
                "startup_before_m": float(startup["before"][i]) if settle else None,
                "startup_after_m": float(startup["after"][i]) if settle else None,
                "worst_phase_before_m": (
                    float(worst_peak["before"][i]) if worst_phase_runs else None
                ),
                "worst_phase_after_m": float(worst_peak["after"][i]) if worst_phase_runs else None,
            }
        )
    duty_rows = [m for m in motions if m["duty"]]
    other = [m for m in motions if not m["duty"]]
    no_worse = all(m["after_m"] <= m["before_m"] for m in duty_rows)
    after = f" after a {settle:g}-s settle" if settle else " from rest"
    own = (
        " and one from each design's own worst phases of the steady state, so that a design "
        "cannot look better only because the random phases miss its worst case"
        if worst_phase_runs
        else ""
    )
    head = (
        f"Held-out check ({phases} random roller phases per motion, seed {seed}{own}; {t1:g} s "
        f"runs{after}, simulated by `simulate`, not by the objective's steady-state metric; "
        f"peak |ΔR|): "
    )
    ch = [m["change_pct"] for m in duty_rows if m["change_pct"] is not None]
    if no_worse and ch and max(abs(c) for c in ch) < 1e-9:
        text = "on every duty motion the optimum's peak equals the start's."
    elif no_worse and ch:
        lo, hi = -max(ch), -min(ch)
        text = (
            f"on every duty motion the optimum vibrates less than the start, by "
            f"{lo:.1f} % to {hi:.1f} %."
            if len(ch) > 1
            else f"on the duty motion the optimum vibrates {-ch[0]:.1f} % less than the start."
        )
    else:
        worse = [m for m in duty_rows if m["after_m"] > m["before_m"]]
        text = (
            "the optimum vibrates more than the start on "
            + "; ".join(
                f"Ω = {_fmt_omega(m['omega_rad_s'])} rad/s (+{m['change_pct']:.1f} %)"
                for m in worse
            )
            + ": the improvement does not hold there."
        )
    if other:
        better = sum(m["after_m"] <= m["before_m"] for m in other)
        w = max(other, key=lambda m: m["after_m"] / m["before_m"] if m["before_m"] > 0 else 0)
        text += (
            f" On the {len(other)} other motion{'s' if len(other) > 1 else ''} it is no worse "
            f"on {better}; the largest "
            f"change there is {w['change_pct']:+.1f} % at Ω = {_fmt_omega(w['omega_rad_s'])} "
            f"rad/s."
        )
    if settle and duty_rows:
        sb = max(m["startup_before_m"] for m in duty_rows)
        sa = max(m["startup_after_m"] for m in duty_rows)
        text += (
            f" The start-up transient of a sudden speed step from rest (the settle, not "
            f"compared) peaks at {1e3 * sb:.4f} mm for the start and {1e3 * sa:.4f} mm for the "
            f"optimum over the duty motions."
        )
    if status:
        text += f" Some runs ended with status {status} ({Status(status).name})."
    return {
        "phases": phases,
        "t_end_s": t1,
        "settle_s": settle,
        "seed": seed,
        "motions": motions,
        "duty_no_worse": bool(no_worse),
        "worst_before_m": float(np.max(peaks["before"])),
        "worst_after_m": float(np.max(peaks["after"])),
        "status": status,
        "sentence": head + text,
    }


def import_plotting():
    """matplotlib's pyplot (Agg backend) and 3-D axes, what `write_plots` draws with: about
    1 s to import, which `run_study` does on a thread while the optimiser runs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d import Axes3D  # noqa: F401 (registers the 3-D projection)

    return plt


def write_plots(out: Path, problem, res, traces, Om) -> list[str]:
    plt = import_plotting()

    files = []
    h = res.history
    steps = np.asarray(h["step"])
    # -- convergence
    names = res.term_names
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    axes[0].plot(steps, np.asarray(h["value"])[:, res.best_start], color="k")
    axes[0].set_xlabel("step")
    axes[0].set_ylabel("objective (weighted, normalised)")
    axes[0].set_title("objective")
    axes[0].grid(alpha=0.3)
    terms = np.asarray(h["terms"])[:, res.best_start, :]
    for j, k in enumerate(names):
        t0 = terms[0, j]
        axes[1].plot(steps, terms[:, j] / (abs(t0) if t0 != 0 else 1.0), label=k)
    axes[1].set_xlabel("step")
    axes[1].set_ylabel("term / |term at start|")
    axes[1].set_title("objective terms (raw, relative to the start)")
    axes[1].legend(fontsize=8)
    axes[1].grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / "convergence.png", dpi=110)
    plt.close(fig)
    files.append("convergence.png")
    # -- 3-D layout
    fig = plt.figure(figsize=(11, 5))
    space = problem.space
    for k, (label, p) in enumerate(
        (("before (demonstrator)", space.to_params(space.initial_vector())), ("after", res.params))
    ):
        ax = fig.add_subplot(1, 2, k + 1, projection="3d")
        lay = p.layout
        R = float(lay.sphere_radius)
        u, v = np.mgrid[0 : 2 * np.pi : 25j, 0 : np.pi : 13j]
        ax.plot_wireframe(
            R * np.cos(u) * np.sin(v),
            R * np.sin(u) * np.sin(v),
            R * np.cos(v),
            color="0.75",
            linewidth=0.5,
        )
        C = R * np.asarray(lay.contact_dirs)
        V = np.asarray(lay.actuation_dirs)
        ax.scatter(C[:, 0], C[:, 1], C[:, 2], color="C3", s=40, depthshade=False)
        ax.quiver(C[:, 0], C[:, 1], C[:, 2], V[:, 0], V[:, 1], V[:, 2], length=0.45 * R, color="C0")
        for i, c in enumerate(C):
            ax.text(*(1.12 * c), f"{i + 1}", color="C3")
        ax.set_title(label)
        ax.set_box_aspect((1, 1, 1))
        lim = 1.15 * R
        ax.set_xlim(-lim, lim)
        ax.set_ylim(-lim, lim)
        ax.set_zlim(-lim, lim)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
    fig.suptitle("contact points (red) and actuation directions v̂ (blue)")
    fig.tight_layout()
    fig.savefig(out / "layout.png", dpi=110)
    plt.close(fig)
    files.append("layout.png")
    # -- vibration traces
    Oms, phase = Om
    fig, axes = plt.subplots(len(Oms), 1, figsize=(9, 2.8 * len(Oms)), squeeze=False)
    for j, ax in enumerate(axes[:, 0]):
        for label, (ts, mag, pk) in traces.items():
            ax.plot(ts[j], 1e3 * mag[j], label=f"{label}: true peak {1e3 * pk[j]:.4f} mm", lw=0.8)
        ax.set_ylabel("|ΔR| [mm]")
        ax.set_title(
            f"Ω = ({', '.join(f'{v:g}' for v in Oms[j])}) rad/s, initial phases "
            f"({', '.join(f'{v:.2f}' for v in phase)}) roller pitch",
            fontsize=10,
        )
        ax.legend(fontsize=8, loc="upper right")
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    fig.suptitle("sphere-centre displacement |ΔR|(t), coupled model")
    fig.tight_layout()
    fig.savefig(out / "vibration.png", dpi=110)
    plt.close(fig)
    files.append("vibration.png")
    return files


def report_markdown(result: dict, files: list[str]) -> str:
    lines = [f"# atlasjax optimize: {result['study']}", ""]
    t = result["timing_s"]
    st = result.get("stopping")
    if st:
        cap = f" of at most {st['max_steps']}" if st.get("max_steps") else ""
        how = f" ({st['method']})" if st.get("method") else ""
        rel = (
            "n/a (fewer steps than the window)"
            if st["rel_change"] is None
            else (f"{st['rel_change']:.3g}")
        )
        lines += [
            f"- stopped: {st['reason']} after {st['step']} steps{cap}{how}",
            f"- projected-gradient norm at the design returned (scaled variables): "
            f"{st['pg_norm']:.3g} (gtol "
            f"{st['gtol']:g}); relative loss change over the last {st['window']} steps: "
            f"{rel} (ftol {st['ftol']:g})",
        ]
        if st.get("best_step") is not None and st["best_step"] < st["step"]:
            lines.append(
                f"- the design returned is the lowest loss evaluated, at step {st['best_step']}; "
                f"the rule stopped at step {st['step']} (projected gradient there "
                f"{st['pg_at_stop']:.3g}) after the line search had accepted steps uphill, so "
                "the returned design is not the stationary point the rule found"
            )
        lines += [
            "- the stopping rule measures the smooth loss the optimiser minimises (soft-min, "
            "soft-max and p-norm surrogates); the true extremes (Diagnostics) are reported, "
            "not optimised",
        ]
    lines += [
        f"- steps run: {result['num_steps']} ({result['reason']}); best start "
        f"{result['best_start']}",
        f"- wall time: {t.get('total', float('nan')):.1f} s (first call, i.e. compile + first "
        f"evaluation: {t.get('first_call', float('nan')):.1f} s)",
        f"- objective (weighted, normalised): {result['objective']['before']:.6g} → "
        f"{result['objective']['after']:.6g}",
        "",
        "## Objective terms",
        "",
        "| term | sense | weight | before | after | change |",
        "|---|---|---|---|---|---|",
    ]
    for k, v in result["terms"].items():
        ch = "n/a" if v["change_pct"] is None else f"{v['change_pct']:+.2f} %"
        lines.append(
            f"| {k} [{v['unit']}] | {v['sense']} | {v['weight']:g} | {v['before']:.6g} | "
            f"{v['after']:.6g} | {ch} |"
        )
    lines += ["", "## Diagnostics (true extremes)", "", "| quantity | before | after |"]
    lines.append("|---|---|---|")
    for k, v in result["diagnostics"].items():
        lines.append(f"| {k} | {v['before']:.6g} | {v['after']:.6g} |")
    tp = result.get("true_peak_trace_m")
    if tp:
        lines += [
            "",
            f"True peak |ΔR| of the vibration traces (vibration.png, longer runs than the "
            f"objective's): {1e3 * tp['before']:.4f} mm → {1e3 * tp['after']:.4f} mm.",
        ]
    ho = result.get("held_out")
    if ho:
        lines += [
            "",
            "## Held-out check",
            "",
            ho["sentence"],
            "",
            "| Ω [rad/s] | duty motion | start [mm] | optimum [mm] | change |",
            "|---|---|---|---|---|",
        ]
        for m in ho["motions"]:
            c = "n/a" if m["change_pct"] is None else f"{m['change_pct']:+.1f} %"
            lines.append(
                f"| {_fmt_omega(m['omega_rad_s'])} | {'yes' if m['duty'] else 'no'} | "
                f"{1e3 * m['before_m']:.4f} | {1e3 * m['after_m']:.4f} | {c} |"
            )
    if result.get("optima") is not None and result.get("multistart"):
        lines += ["", "## Starts", "", result["multistart"]]
        if result["starts"]["num_starts"] > 1:
            lines += ["", "| optimum | loss | starts | design |", "|---|---|---|---|"]
            for i, o in enumerate(result["optima"]):
                design_text = ", ".join(f"{k} = {v:.5g}" for k, v in o["variables"].items())
                starts = ", ".join(str(j) for j in o["starts"])
                lines.append(f"| {i + 1} | {o['value']:.6g} | {starts} | {design_text} |")
    if result.get("active_bounds_sentence"):
        lines += ["", "## Bounds", "", result["active_bounds_sentence"]]
        if result.get("active_bounds"):
            lines += [
                "",
                "| variable | bound | value | binding | multiplier | relaxation "
                "| first-order gain |",
                "|---|---|---|---|---|---|---|",
            ]
            for b in result["active_bounds"]:
                per = "per ln" if b["multiplier_per"] == "ln" else f"per {b['multiplier_per']}"
                if b["binding"] is None:
                    lines.append(
                        f"| {b['name']} | {b['side']} | {_bound_text(b)} | saturated | "
                        "not resolved | | |"
                    )
                    continue
                lines.append(
                    f"| {b['name']} | {b['side']} | {_bound_text(b)} | "
                    f"{'yes' if b['binding'] else 'no'} | {b['multiplier']:.3g} {per} | "
                    f"{b['relax_step']} | {b['relax_gain']:.3g} |"
                )
    lines += ["", "## Design variables", "", "| variable | before | after |", "|---|---|---|"]
    for k, v in result["variables"].items():
        lines.append(f"| {k} [{v['unit']}] | {v['before']:.6g} | {v['after']:.6g} |")
    relaxed = [k for k in result["variables"] if k.startswith("num_rollers")]
    if relaxed:
        lines += [
            "",
            "The roller count is a continuous relaxation: a wheel to build rounds "
            + ", ".join(f"{k} = {result['variables'][k]['after']:.3f}" for k in relaxed)
            + " to a whole number of rollers, and its figures are those of the rounded count "
            "only when rerun with it (design.toml keeps the relaxed value).",
        ]
    lines += ["", "## Constraints (worst violation, ≤ 0 feasible)", ""]
    for k, v in result["violations"].items():
        lines.append(f"- {k}: {v['before']:.4g} → {v['after']:.4g}")
    lines += [
        f"- penalty: {result['penalty']['before']:.4g} → {result['penalty']['after']:.4g}",
        "",
        "Files: result.json, history.csv, config_used.toml, design.toml (the optimised "
        "platform, for `atlasjax simulate --config`)" + "".join(f", {f}" for f in files) + ".",
        "",
    ]
    return "\n".join(lines)
