"""The optimiser loop: optax Adam (with a schedule), L-BFGS or Adam then L-BFGS, multi-start
under `vmap`, a stopping rule, a progress bar, checkpoints and exact resume.

Stopping rule (per start; a stopped start stops moving, the run ends when every start has
stopped or after `steps`): the norm of the projected gradient over the box bounds, in the
design's scaled variables (`DesignSpace.projected_gradient`), below `gtol`
("converged: projected gradient"), or the relative change of the loss over the last
`window` steps, (max − min of fⱼ, j = k − window … k) / max(maxⱼ |fⱼ|, 1), below `ftol`
("converged: loss change"): the range, so that an Adam run oscillating about or
overshooting its optimum is not taken as converged, scaled as SciPy's L-BFGS-B `ftol`;
otherwise "max_steps". 0 switches either test off.

Determinism: the loop is a pure function of the step index. Step k evaluates the loss and
its gradient at xₖ for every start (one jitted, vmapped `value_and_grad`), records them,
checks convergence on the host, and applies one optax update (a second jitted function).
L-BFGS's step length comes from a weak Wolfe line search on the host (`_wolfe_search`)
that calls the same compiled value-and-gradient; its evaluation at the accepted point is
the next step's (re-evaluated after a resume, the same function on the same inputs).
The learning-rate schedule reads the step count inside the optax state, and nothing else
carries hidden state, so a run stopped after k steps (`max_steps`, an interrupt) and resumed
from its checkpoint replays the remaining steps with the same compiled functions on the same
inputs: it ends bit-for-bit where the uninterrupted run ends (on the same machine and
XLA build; to float tolerance across builds).

A checkpoint (`checkpoint.npz` + `checkpoint.json` in the output folder, each written
atomically) holds the design vectors, the optimizer state flattened with
`jax.tree_util`, the step index, the history, the convergence bookkeeping, the term scales,
the PRNG key data and a fingerprint of the problem and configuration; a resume with a
different problem or configuration is refused. A non-finite objective or gradient stops the
run with `NonFiniteObjectiveError`, naming the offending terms and the design variables,
and leaves the last good checkpoint untouched.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import math
import os
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import optax

from .._trace_cache import cached_jit, check_once, start_quietly
from .constraints import Constraints, check_feasible, penalty
from .design import DesignSpace
from .objectives import Objective

METHODS = ("adam", "lbfgs", "adam+lbfgs")
STOP_GRADIENT = "converged: projected gradient"
STOP_LOSS = "converged: loss change"
#: The stop reasons of a start by code (0: still running when the loop ended).
STOP_NO_DESCENT = "stopped: no descent"
#: (3: L-BFGS found no decrease along its direction nor, after a memory reset, along −g:
#: a kink or the loss's rounding floor; not converged by the rule)
STOP_REASONS = {1: STOP_GRADIENT, 2: STOP_LOSS, 3: STOP_NO_DESCENT}
SCHEDULES = ("cosine", "exponential", "constant")
EVALUATE_MODES = ("auto", "batched", "per_start")
CHECKPOINT_NPZ = "checkpoint.npz"
CHECKPOINT_JSON = "checkpoint.json"
HISTORY_KEYS = ("step", "value", "grad_norm", "pg_norm", "terms", "penalty", "lr")


class NonFiniteObjectiveError(FloatingPointError):
    """The objective or its gradient became NaN/inf; the message names terms and variables."""


@dataclasses.dataclass(frozen=True)
class OptimizeConfig:
    """Settings of the optimiser loop.

    - `method`: "adam", "lbfgs" (`optax.lbfgs` with a weak Wolfe line search, on the
      smooth loss) or "adam+lbfgs" (`adam_steps` Adam steps from a start far from the optimum,
      then L-BFGS's fast local convergence from where Adam ended).
    - `steps`: maximum number of steps (the cap; 200 here, the config's default is the
      flagship's, `[optimize.optimizer]`); `learning_rate` (Adam peak rate, in
      unconstrained units); `schedule`: "cosine" (decay to `final_lr_fraction` of the peak
      over the Adam steps, default), "exponential" or "constant"; `warmup_steps` linear
      warm-up.
    - `num_starts`: starts optimised together under `vmap`; start 0 is the given design,
      the others a scrambled Halton sequence in the box (`DesignSpace.halton_starts`,
      seeded by `seed`).
    - Stopping rule (module docstring): `gtol` (projected-gradient norm, scaled
      variables, of the normalised loss), `ftol` (relative range of the loss over the last
      `window` steps); 0 turns a test off.
    - `cluster_distance` (scaled variables) and `cluster_loss` (relative): two starts'
      results are one optimum when both are within these (`cluster_optima`).
    - `checkpoint_every`: steps between checkpoints (0 = only at the end).
    - `evaluate`: how the starts' losses are evaluated. "batched": every evaluation runs
      all starts in one vmapped call. "per_start": one compiled call per start, and only
      the starts that need it (the running ones; in a line search, those whose search is
      still open). "auto" (default): "per_start" on a CPU backend with more than one
      start, else "batched". On CPU a vmapped batch costs about the sum of its members
      (4 flagship starts: 0.080 s against 4 × 0.025 s, 2 cores), so a line search that
      needs more trials for one start than for the others, and the starts that have
      already stopped, should not cost a whole batch each; on an accelerator the batch is
      nearly free. The results agree to rounding (the two compile differently).
    """

    method: str = "adam"
    steps: int = 200
    adam_steps: int = 50
    learning_rate: float = 0.05
    schedule: str = "cosine"
    final_lr_fraction: float = 0.01
    warmup_steps: int = 0
    num_starts: int = 1
    seed: int = 0
    gtol: float = 1e-6
    ftol: float = 1e-7
    window: int = 10
    cluster_distance: float = 0.02
    cluster_loss: float = 1e-4
    checkpoint_every: int = 25
    evaluate: str = "auto"

    def __post_init__(self):
        if self.method not in METHODS:
            raise ValueError(f"`method` must be one of {METHODS}, got {self.method!r}.")
        if self.evaluate not in EVALUATE_MODES:
            raise ValueError(f"`evaluate` must be one of {EVALUATE_MODES}, got {self.evaluate!r}.")
        if self.schedule not in SCHEDULES:
            raise ValueError(f"`schedule` must be one of {SCHEDULES}, got {self.schedule!r}.")
        for name in ("steps", "num_starts", "window"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"`{name}` must be >= 1, got {getattr(self, name)}.")
        if not (self.learning_rate > 0 and math.isfinite(self.learning_rate)):
            raise ValueError(f"`learning_rate` must be > 0, got {self.learning_rate}.")
        for name in ("gtol", "ftol", "final_lr_fraction", "cluster_distance", "cluster_loss"):
            v = getattr(self, name)
            if not (v >= 0 and math.isfinite(v)):
                raise ValueError(f"`{name}` must be a finite number >= 0, got {v}.")
        for name in ("checkpoint_every", "warmup_steps", "adam_steps"):
            if int(getattr(self, name)) < 0:
                raise ValueError(f"`{name}` must be >= 0, got {getattr(self, name)}.")

    @property
    def phases(self) -> tuple[str, ...]:
        """The optimisers of the run, in order ("adam", "lbfgs" or both)."""
        return ("adam", "lbfgs") if self.method == "adam+lbfgs" else (self.method,)

    def per_start(self) -> bool:
        """Whether evaluations run start by start (`evaluate`; "auto" reads the backend)."""
        if self.evaluate == "auto":
            return int(self.num_starts) > 1 and jax.default_backend() == "cpu"
        return self.evaluate == "per_start"

    def phase_at(self, step: int) -> int:
        """Index into `phases` of the optimiser that makes step `step`."""
        return int(self.method == "adam+lbfgs" and step >= self.adam_steps)

    def schedule_fn(self):
        """The Adam learning-rate schedule (an optax schedule of the step count)."""
        lr = self.learning_rate
        adam = self.adam_steps if self.method == "adam+lbfgs" else self.steps
        decay_steps = max(1, adam - self.warmup_steps)
        if self.schedule == "cosine":
            sched = optax.cosine_decay_schedule(lr, decay_steps, alpha=self.final_lr_fraction)
        elif self.schedule == "exponential":
            sched = optax.exponential_decay(lr, decay_steps, max(self.final_lr_fraction, 1e-12))
        else:
            sched = optax.constant_schedule(lr)
        if self.warmup_steps:
            sched = optax.join_schedules(
                [optax.linear_schedule(0.0, lr, self.warmup_steps), sched], [self.warmup_steps]
            )
        return sched

    def optimizer(self, phase: str | None = None) -> optax.GradientTransformation:
        """The optax optimiser of `phase` (default: the first of `phases`)."""
        if (phase or self.phases[0]) == "lbfgs":  # its step: `_wolfe_search`
            return optax.lbfgs(linesearch=None)
        return optax.adam(self.schedule_fn())


class Problem:
    """A design space, an objective and constraints: the loss the optimiser minimises.

    `loss(x, coeffs)` = Σₖ coeffsₖ valueₖ + coeffs[K] · penalty (K terms), with the term
    coefficients wₖ senseₖ / scaleₖ passed as an *array argument*, so one compiled function
    serves calibration, per-term gradients, finite differences and the optimisation.
    When the objective takes its vibration motion scales at run time (`balance = "start"`,
    `Objective.num_motion_scales`), they follow: coeffs[K+1:], resolved from the first
    evaluation of the start design (`motion_scales`), so that no separate program computes
    them. Feasibility is checked up front (`check_feasible`).
    """

    def __init__(self, space: DesignSpace, objective: Objective, constraints: Constraints | None):
        self.space = space
        self.objective = objective
        self.constraints = constraints if constraints is not None else Constraints()
        check_feasible(space, self.constraints)
        # structural errors of the terms (wrong wheel count, n = 3 slip, ...) at trace time
        # (a pass is remembered with the persistent cache on: `check_once`)
        self.num_motion_scales = objective.num_motion_scales
        ones = jnp.ones(self.num_motion_scales) if self.num_motion_scales else None
        check_once(
            lambda x: objective.evaluate(space.to_params(x), ones),
            space.initial_vector(),
            name="objective-structure",
            closure=(space, objective),
        )
        self.term_names = objective.names
        vg = jax.vmap(jax.value_and_grad(self.loss, has_aux=True), in_axes=(0, None))
        if type(self) is Problem:  # `loss` reads exactly these (a subclass may read more)
            closure = (self.space, self.objective, self.constraints, self.term_names)
            self._vg = cached_jit(vg, name="optimize-value-and-grad", closure=closure)
        else:
            self._vg = jax.jit(vg)
        self._scales = None
        self._motion_scales = None

    def _runtime_scales(self, coeffs):
        """The motion scales in `coeffs` (after the terms' and the penalty's), or None."""
        k = len(self.term_names) + 1
        return coeffs[k : k + self.num_motion_scales] if self.num_motion_scales else None

    def loss(self, x, coeffs):
        params = self.space.to_params(x)
        vals, diag = self.objective.evaluate(params, self._runtime_scales(coeffs))
        pen, worst = penalty(params, self.constraints)
        terms = jnp.stack([vals[k] for k in self.term_names])
        K = len(self.term_names)
        total = jnp.sum(coeffs[:K] * terms) + coeffs[K] * pen
        return total, {"terms": terms, "penalty": pen, "diagnostics": diag, "violations": worst}

    # ---- the motion scales of `balance = "start"`
    @property
    def needs_motion_scales(self) -> bool:
        """True while the objective's run-time motion scales are not yet resolved."""
        return bool(self.num_motion_scales) and self._motion_scales is None

    def provisional_coefficients(self):
        """Unit coefficients with unit motion scales: an evaluation with them gives the
        start design's per-motion peaks (what `set_motion_scales` takes) before the scales
        are known."""
        return jnp.concatenate(
            [self._base_unit(None, True), jnp.ones(self.num_motion_scales)]
        )

    def motion_scales_in(self, aux, row: int) -> np.ndarray:
        """The smooth worst-phase peak of each vibration motion at row `row` of a batched
        evaluation's aux: the motion scales when that row is the start design."""
        return np.asarray(aux["diagnostics"]["worst_phase_smooth_peak_m"])[row]

    def set_motion_scales(self, scales) -> None:
        """Fix the run-time motion scales (motions,) [m].

        **Raises:** `ValueError` unless they are one positive, finite scale per motion (a
        start design that does not vibrate on a motion cannot balance it)."""
        sc = np.asarray(scales, dtype=float).reshape(-1)
        if sc.shape != (self.num_motion_scales,) or not np.all(np.isfinite(sc) & (sc > 0)):
            raise ValueError(
                f"vibration option `motion_scales_m` must hold one positive scale per "
                f"vibration motion ({self.num_motion_scales}), got {sc.tolist()!r}: with "
                '`balance = "start"`, the start design must vibrate on every motion.'
            )
        self._motion_scales = sc

    def motion_scales(self) -> np.ndarray | None:
        """The run-time motion scales: the start design's smooth worst-phase peak of each
        vibration motion, from one evaluation of the compiled loss at the start design the
        first time they are needed (`optimize` reads them from its calibration call
        instead); None when the objective takes none."""
        if not self.num_motion_scales:
            return None
        if self._motion_scales is None:
            x0 = jnp.asarray(self.space.initial_vector())[None]
            (_, aux), _ = self.value_and_grad(x0, self.provisional_coefficients())
            self.set_motion_scales(self.motion_scales_in(_np_tree(aux), 0))
        return self._motion_scales

    def _with_motion_scales(self, c):
        if not self.num_motion_scales:
            return jnp.asarray(c)
        return jnp.concatenate([jnp.asarray(c, dtype=float), jnp.asarray(self.motion_scales())])

    def value_and_grad(self, X, coeffs):
        """Batched (starts, size) loss, aux and gradient (jitted, compiled once per batch)."""
        return self._vg(jnp.atleast_2d(X), jnp.asarray(coeffs))

    def prepare_value_and_grad(self, rows: int, coeffs):
        """What the first `value_and_grad` of `rows` design vectors with coefficients shaped
        as `coeffs` would compile, traced and lowered now, on the caller's thread: a task
        (no arguments) that compiles it, XLA's work outside the GIL which another thread can
        do, after which that call runs without compiling; None when it is ready already."""
        X = jnp.zeros((int(rows), self.space.size))
        low = self._vg.lower(X, jnp.zeros(jnp.shape(coeffs)))
        return None if low is None else low.compile

    def step_coefficients(self, coeffs, step: int):
        """The coefficients used at optimiser step `step` (the same at every step here; a
        robust problem carries its sample epoch in them)."""
        return coeffs

    def _base_unit(self, term, penalty_on):
        c = np.zeros(len(self.term_names) + 1)
        if term is None:
            c[:-1] = 1.0
        else:
            c[self.term_names.index(term)] = 1.0
        c[-1] = 1.0 if (penalty_on and term is None) else 0.0
        return jnp.asarray(c)

    def unit_coefficients(self, term=None, penalty_on=True):
        """Coefficients selecting one raw term (value, not sense-signed), or all with 1
        (then the motion scales, `motion_scales`)."""
        return self._with_motion_scales(self._base_unit(term, penalty_on))

    def coefficients(self, scales, weights=None):
        """wₖ senseₖ / scaleₖ per term, then 1 for the penalty; `weights` overrides the
        objective's weights (a sweep over weights reuses the compiled loss)."""
        w = self.weights(weights)
        c = [w[k] * self.objective.sense(k) / scales[i] for i, k in enumerate(self.term_names)]
        return self._with_motion_scales(jnp.asarray(c + [1.0]))

    def weights(self, override=None) -> dict:
        w = dict(self.objective.weights)
        if override:
            for k, v in override.items():
                if k not in w:
                    raise ValueError(
                        f"weight given for {k!r}, which is not a term of this objective "
                        f"({', '.join(self.term_names)})."
                    )
                if not (math.isfinite(float(v)) and float(v) >= 0):
                    raise ValueError(f"weight of objective term {k!r} must be >= 0, got {v!r}.")
                w[k] = float(v)
            if not any(v > 0 for v in w.values()):
                raise ValueError("the objective has no term with a positive weight.")
        return w

    def calibration_terms(self, aux0):
        """The raw terms (terms,) that normalise the objective: those of the start design
        (the first start) in the calibration call's aux."""
        return aux0["terms"][0]

    def scales_from(self, terms0):
        t = np.abs(np.asarray(terms0, dtype=float))
        if not self.objective.normalise:
            return np.ones_like(t)
        return np.where(t > 1e-12, t, 1.0)

    def fingerprint(self, config: OptimizeConfig, weights=None) -> str:
        """Hash of everything that determines the run: design space (base parameters,
        free variables, bounds), objective (weights, options, duty cycle, custom term
        names), constraints and optimiser configuration."""
        cfg = dataclasses.asdict(config)
        kinds = self.space.kinds
        bounds = {
            k: None if not kinds[k].bounded else [kinds[k].lo.tolist(), kinds[k].hi.tolist()]
            for k in kinds
        }
        blob = json.dumps(
            {
                "base": _hash_tree(self.space.base),
                "duty": _hash_tree(self.objective.duty),
                "bounds": bounds,
                "custom": sorted(self.objective.custom),
                "normalise": self.objective.normalise,
                "names": self.space.names,
                "x0": np.asarray(self.space.initial_vector()).round(15).tolist(),
                "weights": self.weights(weights),
                "options": {k: dict(v) for k, v in self.objective.options.items()},
                "constraints": dataclasses.asdict(self.constraints),
                "config": cfg,
            },
            sort_keys=True,
            default=str,
        )
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


@dataclasses.dataclass
class OptimizeResult:
    """What `optimize` returns.

    `x` (best design vector over all starts and steps), `params`, `value` (its loss),
    `best_start`; `x_starts`/`values_starts` (the best per start); `terms_before` and
    `terms_after` ({term: raw value} at the start design and at `x`), `diagnostics_before`/
    `_after` (true peak, ...), `penalty_before`/`_after`, `violations_before`/`_after`;
    `history` (arrays: `step`, `value` (steps, starts), `grad_norm`, `pg_norm` (projected
    gradient, scaled variables), `terms` (steps, starts, terms),
    `penalty`, `lr`); `num_steps`, `converged` (per start), `reason` (the best start's:
    "converged: projected gradient", "converged: loss change", "max_steps" or
    "interrupted"), `reasons` and `stop_steps` (per start: why and after how many updates it
    stopped), `pg_norm` (per start: projected-gradient norm at `x_starts`), `rel_change`
    (per start: the last relative loss change over the window, NaN before `window`
    steps), `tolerances` ({gtol, ftol, window}), `optima` (the distinct optima of the
    starts, best first: {value, x, starts, count}; `cluster_optima`), `scales`,
    `term_names`, `variable_names`, `wall_time_s`, `first_call_s` (compile + first eval);
    `grad` (∂f/∂u at `x`, the frozen variables zeroed) and `active_bounds` (the bounds `x`
    sits on with their multipliers, `DesignSpace.active_bounds`); `worst_phase` (with the
    worst-phase vibration metric: its per-motion peaks, phases and wheel speeds at the start
    design, "before", and at `x`, "after"; else None).
    """

    x: np.ndarray
    params: object
    value: float
    best_start: int
    x_starts: np.ndarray
    values_starts: np.ndarray
    terms_before: dict
    terms_after: dict
    diagnostics_before: dict
    diagnostics_after: dict
    penalty_before: float
    penalty_after: float
    violations_before: dict
    violations_after: dict
    history: dict
    num_steps: int
    converged: np.ndarray
    reason: str
    reasons: tuple
    stop_steps: np.ndarray
    pg_norm: np.ndarray
    rel_change: np.ndarray
    tolerances: dict
    optima: list
    scales: np.ndarray
    term_names: tuple
    variable_names: tuple
    wall_time_s: float
    first_call_s: float
    grad: np.ndarray | None = None
    active_bounds: list | None = None
    worst_phase: dict | None = None


def _hash_tree(tree) -> str:
    """Content hash of a pytree: its structure (static fields included) and leaf bytes."""
    leaves, treedef = jax.tree_util.tree_flatten(tree)
    h = hashlib.sha256(str(treedef).encode())
    for leaf in leaves:
        a = np.asarray(leaf)
        h.update(str((a.dtype, a.shape)).encode())
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()[:16]


def _np_tree(tree):
    return jax.tree_util.tree_map(np.asarray, tree)


def _aux_at(aux, i, names):
    terms = {k: float(aux["terms"][i, j]) for j, k in enumerate(names)}
    # the scalar diagnostics (per-motion arrays: `_worst_phase_at`)
    diag = {k: float(v[i]) for k, v in aux["diagnostics"].items() if np.ndim(v) == 1}
    viol = {k: float(v[i]) for k, v in aux["violations"].items()}
    return terms, diag, float(aux["penalty"][i]), viol


def _worst_phase_at(aux, i):
    """The worst-phase metric's per-motion fields at row i of a batched aux ({name: array}
    without the `worst_phase_` prefix), or None without that metric."""
    d = aux["diagnostics"]
    pre = "worst_phase_"
    wp = {k[len(pre) :]: np.asarray(v[i]) for k, v in d.items() if k.startswith(pre)}
    return wp or None


def _atomic_write(path: Path, write):
    tmp = path.with_name(path.name + ".tmp")
    write(tmp)
    os.replace(tmp, path)


def optimize(
    problem: Problem,
    config: OptimizeConfig | None = None,
    *,
    out_dir=None,
    resume: bool = False,
    max_steps: int | None = None,
    progress: bool = False,
    x0=None,
    weights=None,
    mask=None,
    scales=None,
    while_compiling=None,
) -> OptimizeResult:
    """Minimise `problem`'s loss from its start design (plus random starts).

    **Arguments:**

    - `problem`: a `Problem`; `config`: an `OptimizeConfig` (default settings if `None`).
    - `out_dir`: folder for checkpoints (none written when `None`).
    - `resume`: continue from `out_dir`'s checkpoint (same problem and configuration).
    - `max_steps`: stop after this global step index even if `config.steps` is larger
      (a programmatic interruption; a checkpoint is written so `resume` continues).
    - `progress`: show a tqdm progress bar with the objective terms of the best start.
    - `x0`: optional (starts, size) start vectors replacing the built-in multi-start.
    - `weights`: optional {term: weight} overriding the objective's weights for this run
      (same compiled loss: a weight sweep compiles once).
    - `mask`: optional boolean (size,) or list of variable names: the design-vector entries
      the optimiser may move; the others keep their start values (staged optimisation on
      one compiled loss).
    - `scales`: optional (terms,) term scales replacing the calibration at the first start
      (a run continued from another run's result, `x0`, keeps that run's weighting by
      passing its `OptimizeResult.scales`).
    - `while_compiling`: optional callable (no arguments) run on the calling thread while
      the loss's first compile runs on a second one (XLA's work, outside the GIL; the
      loss is traced first): the caller's own preparation, e.g. the tracing of programs
      it will need after the run (`run_study`'s held-out check).

    **Returns:** `OptimizeResult`.

    **Raises:** `NonFiniteObjectiveError` on a NaN/inf objective or gradient; `ValueError`
    for a missing or mismatched checkpoint.
    """
    config = config or OptimizeConfig()
    t_start = time.perf_counter()
    space = problem.space
    names = problem.term_names
    S = int(config.num_starts)
    key = jax.random.key(config.seed)
    out = Path(out_dir) if out_dir is not None else None
    if mask is None:
        mask_np = np.ones(space.size, bool)
    elif len(mask) and isinstance(next(iter(mask)), str):
        unknown = sorted(set(mask) - set(space.names))
        if unknown:
            raise ValueError(
                f"`mask` names unknown design variables {unknown}; known: {', '.join(space.names)}."
            )
        mask_np = np.array([n in set(mask) for n in space.names])
    else:
        mask_np = np.asarray(mask, dtype=bool).reshape(space.size)
    if not mask_np.any():
        raise ValueError("nothing to optimise: `mask` freezes every design variable.")
    if x0 is not None:
        X0 = jnp.asarray(x0, dtype=float).reshape(S, space.size)
    phases = config.phases
    sched = config.schedule_fn() if "adam" in phases else None
    fp = problem.fingerprint(config, weights) + ("" if mask is None else _hash_tree(mask_np))
    total_steps = int(config.steps)
    stop_at = total_steps if max_steps is None else min(total_steps, int(max_steps))
    window = int(config.window)

    ck = None
    if resume:  # before any compilation: a missing or foreign checkpoint fails fast
        if out is None:
            raise ValueError("`resume` needs `out_dir` (where the checkpoint is).")
        ck = load_checkpoint(out)
        if ck["meta"]["fingerprint"] != fp:
            raise ValueError(
                f"checkpoint in {out} was written for a different problem or configuration "
                f"(fingerprint {ck['meta']['fingerprint']} != {fp}); start a fresh run."
            )

    # ---- the loss's compile on a second thread while this one makes the rest ready: the
    # caller's `while_compiling` and the starts (the scrambled Halton points import scipy)
    t0 = time.perf_counter()
    per_start = config.per_start()
    first = (
        problem.provisional_coefficients()
        if problem.needs_motion_scales
        else problem.unit_coefficients()
    )
    compiling = _compile_in_background(problem, 1 if per_start else S, first)
    try:
        if while_compiling is not None:
            while_compiling()
        if x0 is None:  # frozen (masked) entries keep their start values in every start
            starts = space.halton_starts(S, config.seed)
            X0 = jnp.asarray(np.where(mask_np, starts, np.asarray(space.initial_vector())))
    finally:  # a failed compile is the first call's to raise, where it belongs
        compiling.join()

    # ---- calibration: raw terms at every start (one call of the compiled function)
    # the first start is the start design (unless `x0` says otherwise): its evaluations
    # give the motion scales and the worst phases "before"
    first_is_start = np.array_equal(np.asarray(X0[0]), np.asarray(space.initial_vector()))
    if problem.needs_motion_scales:
        # the start design's per-motion peaks from the starts' first evaluation (the call
        # that compiles), the scales' own evaluation only when no start is the start design
        _, aux_p, _ = _evaluate(problem, X0, problem.provisional_coefficients(), per_start)
        if first_is_start:
            problem.set_motion_scales(problem.motion_scales_in(aux_p, 0))
        else:
            problem.motion_scales()
    _, aux0, _ = _evaluate(problem, X0, problem.unit_coefficients(), per_start)
    first_call = time.perf_counter() - t0
    before = _aux_at(aux0, 0, names)
    _check_finite_start(problem, X0, aux0)
    if scales is None:
        scales = problem.scales_from(problem.calibration_terms(aux0))
    else:
        scales = np.asarray(scales, dtype=float).reshape(len(names))
        if not (np.all(np.isfinite(scales)) and np.all(scales > 0)):
            raise ValueError(f"`scales` must be positive and finite, got {scales.tolist()}.")
    coeffs = problem.coefficients(scales, weights)

    with _optax_promotion():  # one state per optimiser of the run (Adam, L-BFGS or both)
        state = tuple(config.optimizer(ph).init(X0[0]) for ph in phases)
    # strong types: the line search's info scalars start weak-typed, and an update that
    # returns them strong would otherwise compile the L-BFGS step a second time
    state = jax.tree_util.tree_map(
        lambda a: jnp.broadcast_to(jnp.asarray(a, dtype=jnp.asarray(a).dtype), (S,) + jnp.shape(a)),
        state,
    )
    fresh = state  # the initial states: a start's L-BFGS memory is reset to its own
    X = X0
    step = 0
    hist = {k: [] for k in HISTORY_KEYS}
    active = np.ones(S, bool)
    stop_code = np.zeros(S, np.int64)  # STOP_REASONS
    stop_step = np.full(S, -1, np.int64)
    last_rel = np.full(S, np.nan)
    best_x = np.asarray(X0).copy()
    best_f = np.full(S, np.inf)
    reason = "max_steps"
    ckpt_step = None

    if ck is not None:
        leaves, treedef = jax.tree_util.tree_flatten(state)
        saved = ck["opt_leaves"]
        if len(saved) != len(leaves):
            raise ValueError(f"checkpoint in {out}: optimizer state does not match.")
        state = jax.tree_util.tree_unflatten(
            treedef, [jnp.asarray(s, dtype=jnp.asarray(l).dtype) for s, l in zip(saved, leaves)]
        )
        X = jnp.asarray(ck["x"])
        step = int(ck["meta"]["step"])
        active = ck["active"].astype(bool)
        stop_code = ck["stop_code"].astype(np.int64)
        stop_step = ck["stop_step"].astype(np.int64)
        last_rel = ck["last_rel"]
        best_x, best_f = ck["best_x"], ck["best_f"]
        scales = ck["scales"]
        coeffs = problem.coefficients(scales, weights)
        hist = {k: list(ck["history"][k]) for k in hist}
        ckpt_step = step
        reason = ck["meta"].get("reason", "max_steps")

    updates = [_update_fn(problem, config, ph) for ph in phases]

    def save(step_now, reason_now):
        if out is None:
            return
        out.mkdir(parents=True, exist_ok=True)
        leaves = [np.asarray(v) for v in jax.tree_util.tree_leaves(state)]
        arrays = {
            "x": np.asarray(X),
            "active": active,
            "stop_code": stop_code,
            "stop_step": stop_step,
            "last_rel": last_rel,
            "best_x": best_x,
            "best_f": best_f,
            "scales": np.asarray(scales),
            "rng": np.asarray(jax.random.key_data(key)),
        }
        arrays.update({f"opt_{i}": a for i, a in enumerate(leaves)})
        arrays.update({f"hist_{k}": np.asarray(v[:step_now]) for k, v in hist.items()})
        meta = {
            "step": int(step_now),
            "fingerprint": fp,
            "num_opt_leaves": len(leaves),
            "reason": reason_now,
            "variable_names": list(space.names),
            "term_names": list(names),
            "config": dataclasses.asdict(config),
        }
        _atomic_write(out / CHECKPOINT_NPZ, lambda p: _savez(p, arrays))
        _atomic_write(out / CHECKPOINT_JSON, lambda p: p.write_text(json.dumps(meta, indent=1)))

    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=total_steps, initial=step, desc="optimize", leave=True, dynamic_ncols=True)
    ahead = None  # the line search's evaluation at X: (coeffs, f, aux, g)
    last = None  # the latest evaluation at X (per start, stopped starts are not re-evaluated)
    stuck = np.zeros(S, np.int64)  # consecutive L-BFGS steps without decrease, per start
    try:
        while step < stop_at and active.any():
            coeffs_k = problem.step_coefficients(coeffs, step)
            if ahead is not None and np.array_equal(np.asarray(ahead[0]), np.asarray(coeffs_k)):
                f_np, aux, g_np = ahead[1:]
            elif last is not None and np.array_equal(np.asarray(last[0]), np.asarray(coeffs_k)):
                # a stopped start has not moved: its last evaluation stands (per start)
                f_np, aux, g_np = _evaluate(problem, X, coeffs_k, per_start, active, last[1:])
            else:
                f_np, aux, g_np = _evaluate(problem, X, coeffs_k, per_start)
            ahead = None
            g_np = g_np * mask_np
            last = (coeffs_k, f_np, aux, g_np)
            g = jnp.asarray(g_np)
            if not (np.all(np.isfinite(f_np[active])) and np.all(np.isfinite(g_np[active]))):
                raise NonFiniteObjectiveError(
                    _nonfinite_message(
                        problem, X, f_np, g_np, _np_tree(aux), active, step, out, ckpt_step
                    )
                )
            gn = np.linalg.norm(g_np, axis=1)
            pgn = np.linalg.norm(space.projected_gradient(np.asarray(X), g_np), axis=1)
            ph = config.phase_at(step)
            no_descent = np.zeros(S, bool)
            with _optax_promotion():
                lr = float(sched(step)) if phases[ph] == "adam" else float("nan")
            better = active & (f_np < best_f)
            best_f_new = np.where(better, f_np, best_f)
            best_x_new = np.where(better[:, None], np.asarray(X), best_x)
            # the stopping rule (host side, per start; module docstring)
            rel = np.full(S, np.nan)
            if step >= window:
                w = np.stack(hist["value"][step - window :] + [f_np])  # (window + 1, S)
                den = np.maximum(np.max(np.abs(w), axis=0), 1.0)
                rel = (np.max(w, axis=0) - np.min(w, axis=0)) / den
            conv_pg = active & (pgn < config.gtol)
            conv_f = active & ~conv_pg & (rel < config.ftol)
            now_active = active & ~(conv_pg | conv_f)
            if phases[ph] == "lbfgs":
                # a direction from memory (L-BFGS has stored a pair since its last reset)
                # has t = 1 as its natural step: its search has a shortest step; −g has not
                from_memory = np.asarray(state[ph][0].count) > 0
                D, sub = updates[ph](X, state[ph], g, jnp.asarray(now_active))
                X_new, f_a, aux_a, g_a, curved, moved = _wolfe_search(
                    problem, X, D, f_np, aux, g_np, coeffs_k, now_active, mask_np, per_start,
                    min_step=np.where(from_memory, WOLFE_MIN_STEP, 0.0),
                )
                stuck = np.where(now_active & ~moved, stuck + 1, 0)
                no_descent = stuck >= 2  # also along −g after the reset below
                now_active = now_active & ~no_descent
                reset = now_active & ~curved  # no curvature to store: fresh memory (−g next)
                if reset.any():
                    sub = jax.tree_util.tree_map(
                        lambda a, b: jnp.where(
                            jnp.asarray(reset).reshape((-1,) + (1,) * (a.ndim - 1)), b, a
                        ),
                        sub,
                        fresh[ph],
                    )
                X_new = jnp.asarray(X_new)
                ahead = (coeffs_k, f_a, aux_a, g_a)
            else:
                X_new, sub = updates[ph](X, state[ph], g, jnp.asarray(now_active))
            jax.block_until_ready(X_new)
            # commit the step as a whole (an interrupt leaves a consistent state to save)
            for k, v in zip(
                HISTORY_KEYS,
                (step, f_np, gn, pgn, aux["terms"], aux["penalty"], lr),
            ):
                hist[k].append(v)
            stop_code = np.where(conv_pg, 1, np.where(conv_f, 2, stop_code))
            stop_code = np.where(no_descent, 3, stop_code)
            stop_step = np.where(conv_pg | conv_f | no_descent, step, stop_step)
            last_rel = np.where(active, rel, last_rel)
            X, active = X_new, now_active
            state = state[:ph] + (sub,) + state[ph + 1 :]
            best_f, best_x = best_f_new, best_x_new
            step += 1
            if bar is not None:
                i = int(np.argmin(best_f))
                post = {"f": f"{f_np[i]:.5g}", "pg": f"{pgn[i]:.2g}"}
                post.update({k: f"{aux['terms'][i, j]:.4g}" for j, k in enumerate(names)})
                post["pen"] = f"{aux['penalty'][i]:.2g}"
                bar.set_postfix(post, refresh=False)
                bar.update(1)
            if config.checkpoint_every and step % config.checkpoint_every == 0:
                save(step, "checkpoint")
                ckpt_step = step
        if not active.any():
            reason = "converged"
        elif step >= total_steps:
            reason = "max_steps"
        else:
            reason = "interrupted"
    except KeyboardInterrupt:
        save(step, "interrupted")
        raise
    finally:
        if bar is not None:
            bar.close()

    # ---- final evaluation at the last iterates: the best over all evaluated points
    coeffs = problem.step_coefficients(coeffs, max(step - 1, 0))
    if ahead is not None and np.array_equal(np.asarray(ahead[0]), np.asarray(coeffs)):
        f_np = ahead[1]  # the last line search's evaluation at X
    else:
        f_np = _evaluate(problem, X, coeffs, per_start)[0]
    if np.all(np.isfinite(f_np)):
        better = f_np < best_f
        best_f = np.where(better, f_np, best_f)
        best_x = np.where(better[:, None], np.asarray(X), best_x)
    save(step, reason)
    ib = int(np.argmin(best_f))
    _, aux_b, g_b = _evaluate(problem, best_x, coeffs, per_start)
    g_best = g_b * mask_np
    pg_final = np.linalg.norm(space.projected_gradient(best_x, g_best), axis=1)
    after = _aux_at(aux_b, ib, names)
    history = {k: np.asarray(v) for k, v in hist.items()}
    tail = "interrupted" if reason == "interrupted" else "max_steps"
    reasons = tuple(STOP_REASONS.get(int(c), tail) for c in stop_code)
    if reason == "converged" or stop_code[ib] != 0:  # why the best start stopped
        reason = reasons[ib]
    return OptimizeResult(
        x=np.asarray(best_x[ib]),
        params=space.to_params(jnp.asarray(best_x[ib])),
        value=float(best_f[ib]),
        best_start=ib,
        x_starts=np.asarray(best_x),
        values_starts=np.asarray(best_f),
        terms_before=before[0],
        terms_after=after[0],
        diagnostics_before=before[1],
        diagnostics_after=after[1],
        penalty_before=before[2],
        penalty_after=after[2],
        violations_before=before[3],
        violations_after=after[3],
        history=history,
        num_steps=step,
        converged=np.isin(stop_code, (1, 2)),
        reason=reason,
        reasons=reasons,
        stop_steps=np.where(stop_step >= 0, stop_step, step),
        pg_norm=pg_final,
        rel_change=np.asarray(last_rel),
        tolerances={"gtol": config.gtol, "ftol": config.ftol, "window": window},
        optima=cluster_optima(space, best_x, best_f, config.cluster_distance, config.cluster_loss),
        scales=np.asarray(scales),
        term_names=tuple(names),
        variable_names=tuple(space.names),
        wall_time_s=time.perf_counter() - t_start,
        first_call_s=first_call,
        grad=g_best[ib],
        active_bounds=space.active_bounds(best_x[ib], g_best[ib]),
        worst_phase=_worst_phases(aux0, aux_b, ib, first_is_start),
    )


def _worst_phases(aux0, aux_b, ib, first_is_start: bool):
    """{"before": at the start design, "after": at the optimum} of the worst-phase metric's
    per-motion fields (`_worst_phase_at`), where the run evaluated them: "before" only when
    the first start is the start design; None without that metric."""
    after = _worst_phase_at(aux_b, ib)
    if after is None:
        return None
    return {"before": _worst_phase_at(aux0, 0) if first_is_start else None, "after": after}


def cluster_optima(space: DesignSpace, X, F, distance: float, loss_tol: float) -> list[dict]:
    """The distinct optima among the starts' results `X` (starts, size) with losses `F`:
    greedily from the best, a result joins the first optimum whose best point is within
    `distance` in the scaled variables (`DesignSpace.scaled_distance`) and within
    `loss_tol`·max(1, |f|) in loss, else it founds a new one. Returns
    [{value, x, starts, count}], best first (non-finite results are left out)."""
    X, F = np.asarray(X), np.asarray(F)
    optima: list[dict] = []
    for i in np.argsort(F, kind="stable"):
        if not np.isfinite(F[i]):
            continue
        for o in optima:
            same_x = space.scaled_distance(X[i], o["x"]) <= distance
            if same_x and abs(F[i] - o["value"]) <= loss_tol * max(1.0, abs(o["value"])):
                o["starts"].append(int(i))
                o["count"] += 1
                break
        else:
            optima.append({"value": float(F[i]), "x": X[i].copy(), "starts": [int(i)], "count": 1})
    return optima


def _compile_in_background(problem, rows: int, coeffs) -> threading.Thread:
    """The loss's first compile (`Problem.prepare_value_and_grad`: traced and lowered here)
    started on a second thread; a failure is left to the first call, which compiles again
    and raises it."""
    try:
        task = problem.prepare_value_and_grad(rows, coeffs)
    except Exception:  # a tracing error: the first call raises it
        task = None
    return start_quietly([task] if task is not None else [], name="atlasjax-loss-compile")


def _optax_promotion():
    """optax mixes int32 step counts with floats (bias correction, schedules), which the
    strict dtype-promotion mode (our tests) rejects; trace optax under standard promotion."""
    return jax.numpy_dtype_promotion("standard")


def _call(problem, X, coeffs):
    return problem.value_and_grad(X, coeffs)


#: Threads of the per-start evaluations: a batch-of-one program runs mostly on one core, and
#: two calls in flight at once on 2 cores take 0.043 s for the 4 flagship starts, against
#: 0.061 s one after the other (and 0.080 s for the vmapped batch).
_POOL_WORKERS = max(1, min(4, os.cpu_count() or 1))


@functools.cache
def _pool() -> ThreadPoolExecutor:
    """The process's evaluation pool, made on first use."""
    return ThreadPoolExecutor(_POOL_WORKERS, thread_name_prefix="atlasjax-eval")


def _evaluate(problem, X, coeffs, per_start: bool, rows=None, fill=None):
    """The loss, aux and gradient at the starts `X` (starts, size), as NumPy.

    Batched (`per_start` False): one vmapped call over all starts. Per start: one call of
    the batch-of-one program per start in `rows` (all by default; the calls are
    run on a small thread pool, two or more in flight), and the other starts'
    entries copied from `fill` = `(f, aux, g)`, their evaluation at the same point
    (`OptimizeConfig.evaluate`)."""
    if not per_start:
        (f, aux), g = _call(problem, jnp.asarray(X), coeffs)
        return np.asarray(f), _np_tree(aux), np.asarray(g)
    X = np.asarray(X)
    S = X.shape[0]
    idx = np.flatnonzero(np.ones(S, bool) if rows is None else np.asarray(rows, bool))
    if fill is None and len(idx) < S:
        raise ValueError("internal: a partial evaluation needs the other starts' values.")

    def one(i):
        (f, a), g = _call(problem, jnp.asarray(X[i : i + 1]), coeffs)
        return np.asarray(f), _np_tree(a), np.asarray(g)

    if len(idx) > 1 and _POOL_WORKERS > 1:
        outs = [one(idx[0])] + list(_pool().map(one, idx[1:]))  # the first call compiles
    else:
        outs = [one(i) for i in idx]
    if fill is None:
        f = np.concatenate([o[0] for o in outs])
        aux = jax.tree_util.tree_map(lambda *a: np.concatenate(a), *[o[1] for o in outs])
        return f, aux, np.concatenate([o[2] for o in outs])
    f, g = np.array(fill[0], dtype=float), np.array(fill[2], dtype=float)
    aux = jax.tree_util.tree_map(np.array, fill[1])
    leaves = jax.tree_util.tree_leaves(aux)
    for i, (fi, ai, gi) in zip(idx, outs):
        f[i], g[i] = fi[0], gi[0]
        for A, a in zip(leaves, jax.tree_util.tree_leaves(ai)):
            A[i] = a[0]
    return f, aux, g


def _update_fn(problem, config: OptimizeConfig, phase: str):
    """Jitted, vmapped optax update of one optimiser of the run (`phase`: "adam" or
    "lbfgs"); stopped starts (`active` False) stay put. The box bounds need nothing here:
    they are the parameterisation's (design.py), so both optimisers work on unconstrained
    variables.

    - Adam: `(X, state, G, active) -> (X_new, state)`.
    - L-BFGS: `(X, state, G, active) -> (D, state)`, the quasi-Newton direction
      D = −H G (`optax.lbfgs` without a line search, which updates its memory from the
      params and gradients it is given). The step along D is `_wolfe_search`'s, on the
      host, with the loop's own compiled value-and-gradient: no second compiled copy of
      the loss (optax's zoom line search inside the update compiled one, about 36 s cold
      for the flagship, and re-evaluated the accepted point).

    Cached on the problem per optimiser settings, so repeated and resumed runs reuse the
    compiled update."""
    key = (  # L-BFGS has no settings here; Adam's schedule reads these
        ("lbfgs",)
        if phase == "lbfgs"
        else (
            phase,
            config.method,
            config.steps,
            config.adam_steps,
            config.learning_rate,
            config.schedule,
            config.final_lr_fraction,
            config.warmup_steps,
        )
    )
    cache = problem.__dict__.setdefault("_update_cache", {})
    if key in cache:
        return cache[key]
    opt = config.optimizer(phase)

    def one(x, st, g, act):
        with _optax_promotion():
            upd, new = opt.update(g, st, x)
        new = jax.tree_util.tree_map(lambda a, b: jnp.where(act, a, b), new, st)
        if phase == "lbfgs":
            return jnp.where(act, upd, 0.0), new
        return jnp.where(act, optax.apply_updates(x, upd), x), new

    fn = jax.jit(jax.vmap(one))
    cache[key] = fn
    return fn


#: Strong Wolfe constants of the L-BFGS line search (sufficient decrease, curvature; the
#: usual quasi-Newton values, Nocedal & Wright §3.1) and its most trial steps per step.
WOLFE_C1, WOLFE_C2, WOLFE_TRIES = 1e-4, 0.9, 12
#: The shortest trial step along a quasi-Newton direction from L-BFGS's memory, as a
#: fraction of that direction (t = 1, its natural step): a search whose next trial would be
#: shorter ends there. In the flagship run every accepted step was at least 2⁻⁵; the
#: searches that bisected below it (one start, at a jump of the worst-phase peak in the
#: design) spent up to 12 evaluations each for at most 3·10⁻⁸ of decrease. Along −g (the
#: first step, after a reset, or where the direction is not one of descent) the step has no
#: natural length and the search bisects as far as `WOLFE_TRIES` allows: the per-wheel
#: flagship's first steps need t below 2⁻⁵.
WOLFE_MIN_STEP = 2.0**-5


def _wolfe_search(
    problem, X, D, f, aux, g, coeffs, active, gmask, per_start=False, min_step=0.0
):
    """A strong Wolfe line search along D for every active start, on the loop's compiled
    value-and-gradient: each trial evaluates the starts whose search is still open (per
    start), or all starts in one batch, the accepted and stopped ones where they stand
    (batched; `_evaluate`). From t = 1 the step doubles while the loss
    still descends steeply along D, and bisects its bracket once a step is too long or
    passes the line's minimum, until sufficient decrease f(x + tD) ≤ f + c₁ t gᵀD and
    |∇f(x + tD)ᵀD| ≤ c₂ |gᵀD| both hold (Nocedal & Wright §3.1). A direction that is not one
    of descent falls back to −g. A search ends without a Wolfe point after `WOLFE_TRIES`
    trials, or where its next trial would be shorter than `min_step` (per start; none along
    the −g fallback); the start then keeps the best sufficient-decrease point found, or
    stays where it is.

    **Returns:** `(X_new, f_new, aux_new, g_new, curved, moved)`, with the loss, aux and
    gradient at X_new (the next step's evaluation), `curved` (starts): the accepted step
    has positive curvature sᵀy > 0, so L-BFGS may store it, and `moved` (starts): the loss
    decreased sufficiently (False for a start that found no such step)."""
    X, D, f, g = (np.asarray(a, dtype=float) for a in (X, D, f, g))
    slope = np.sum(g * D, axis=1)
    steep = active & ~(slope < 0.0)
    D = np.where(steep[:, None], -g, D)
    min_step = np.where(steep, 0.0, np.broadcast_to(np.asarray(min_step, float), steep.shape))
    slope = np.where(steep, -np.sum(g * g, axis=1), slope)
    moving = active & (slope < 0.0)
    acc_X, acc_f, acc_g = X.copy(), f.copy(), g.copy()
    acc_aux = jax.tree_util.tree_map(np.array, aux)
    fb = np.zeros(len(X), bool)  # a sufficient-decrease point is held as fallback
    fb_X, fb_f, fb_g, fb_aux = acc_X.copy(), acc_f.copy(), acc_g.copy(), acc_aux
    t = np.where(moving, 1.0, 0.0)
    lo, hi = np.zeros(len(X)), np.full(len(X), np.inf)
    done = ~moving

    def take(mask, Xt, ft, gt, auxt, into):
        Xa, fa, ga, auxa = into
        Xa = np.where(mask[:, None], Xt, Xa)
        fa = np.where(mask, ft, fa)
        ga = np.where(mask[:, None], gt, ga)
        auxa = jax.tree_util.tree_map(
            lambda a, b: np.where(mask.reshape((-1,) + (1,) * (a.ndim - 1)), b, a), auxa, auxt
        )
        return Xa, fa, ga, auxa

    ended = np.zeros(len(X), bool)  # a search ended without a Wolfe point (too short a step)
    for _ in range(WOLFE_TRIES):
        closed = done | ended
        if closed.all():
            break
        Xt = X + t[:, None] * D
        ft, auxt, gt = _evaluate(problem, Xt, coeffs, per_start, ~closed, (f, aux, g))
        gt = gt * np.asarray(gmask)
        ft = np.where(closed, np.nan, ft)  # a closed search ignores its row
        finite = np.isfinite(ft) & np.all(np.isfinite(gt), axis=1)
        armijo = finite & (ft <= f + WOLFE_C1 * t * slope)
        dslope = np.sum(gt * D, axis=1)
        short = dslope < WOLFE_C2 * slope  # still descending steeply: step longer
        ok = ~closed & armijo & ~short & (dslope <= -WOLFE_C2 * slope)
        acc_X, acc_f, acc_g, acc_aux = take(ok, Xt, ft, gt, auxt, (acc_X, acc_f, acc_g, acc_aux))
        better = ~closed & armijo & (~fb | (ft < fb_f))
        fb_X, fb_f, fb_g, fb_aux = take(better, Xt, ft, gt, auxt, (fb_X, fb_f, fb_g, fb_aux))
        fb |= better
        done |= ok
        closed = done | ended
        hi = np.where(~closed & ~(armijo & short), t, hi)  # too far, or past the line's minimum
        lo = np.where(~closed & armijo & short, t, lo)
        t = np.where(closed, t, np.where(np.isfinite(hi), 0.5 * (lo + hi), 2.0 * t))
        ended |= ~closed & (t < min_step)
    failed = ~done & fb
    acc_X, acc_f, acc_g, acc_aux = take(
        failed, fb_X, fb_f, fb_g, fb_aux, (acc_X, acc_f, acc_g, acc_aux)
    )
    s, y = acc_X - X, acc_g - g
    sy = np.sum(s * y, axis=1)
    curved = sy > 1e-12 * np.linalg.norm(s, axis=1) * np.linalg.norm(y, axis=1)
    return acc_X, acc_f, acc_aux, acc_g, curved, done | fb


def _savez(path: Path, arrays):
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


def load_checkpoint(out_dir) -> dict:
    """Read `checkpoint.npz`/`checkpoint.json` from `out_dir` (see module docstring)."""
    out = Path(out_dir)
    pj, pn = out / CHECKPOINT_JSON, out / CHECKPOINT_NPZ
    if not (pj.is_file() and pn.is_file()):
        raise ValueError(f"no checkpoint to resume from in {out} (expected {pn.name}, {pj.name}).")
    meta = json.loads(pj.read_text())
    with np.load(pn) as z:
        arrays = {k: z[k] for k in z.files}
    k = int(meta["num_opt_leaves"])
    return {
        "meta": meta,
        "x": arrays["x"],
        "active": arrays["active"],
        "stop_code": arrays["stop_code"],
        "stop_step": arrays["stop_step"],
        "last_rel": arrays["last_rel"],
        "best_x": arrays["best_x"],
        "best_f": arrays["best_f"],
        "scales": arrays["scales"],
        "rng": arrays["rng"],
        "opt_leaves": [arrays[f"opt_{i}"] for i in range(k)],
        "history": {h: list(arrays[f"hist_{h}"]) for h in HISTORY_KEYS},
    }


def _check_finite_start(problem, X0, aux0):
    t = aux0["terms"]
    if np.all(np.isfinite(t)) and np.all(np.isfinite(aux0["penalty"])):
        return
    bad = [k for j, k in enumerate(problem.term_names) if not np.all(np.isfinite(t[:, j]))]
    raise NonFiniteObjectiveError(
        f"objective not finite at the start design: term(s) {', '.join(bad) or 'penalty'} "
        f"non-finite; design variables: {problem.space.format(X0[0])}."
    )


def _nonfinite_message(problem, X, f, g, aux, active, step, out, ckpt_step) -> str:
    names = problem.term_names
    idx = [
        i
        for i in range(f.shape[0])
        if active[i] and not (np.isfinite(f[i]) and np.all(np.isfinite(g[i])))
    ]
    i = idx[0]
    t = aux["terms"][i]
    bad_terms = [k for j, k in enumerate(names) if not np.isfinite(t[j])]
    if not np.isfinite(aux["penalty"][i]):
        bad_terms.append("penalty (constraints)")
    bad_grad = [problem.space.names[j] for j in range(g.shape[1]) if not np.isfinite(g[i, j])]
    if not bad_terms and bad_grad:
        # value finite, gradient not: find the term(s) whose gradient is non-finite
        for k in names:
            (_, _), gk = problem.value_and_grad(X[i : i + 1], problem.unit_coefficients(k))
            if not np.all(np.isfinite(np.asarray(gk))):
                bad_terms.append(f"{k} (gradient)")
    values = ", ".join(f"{k} = {t[j]:.6g}" for j, k in enumerate(names))
    where = (
        f"last good checkpoint kept: {out / CHECKPOINT_NPZ} (step {ckpt_step})"
        if (out is not None and ckpt_step is not None)
        else "no checkpoint had been written"
    )
    return (
        f"non-finite objective at step {step} (start {i}): term(s) "
        f"{', '.join(bad_terms) or 'unknown'}; term values: {values}; design variables: "
        f"{problem.space.format(np.asarray(X[i]))}"
        + (f"; non-finite gradient w.r.t. {', '.join(bad_grad)}" if bad_grad else "")
        + f". Stopped; {where}."
    )


def write_history_csv(result: OptimizeResult, path) -> None:
    """One row per (step, start): step, start, objective, grad_norm, pg_norm (projected
    gradient, scaled variables), lr, penalty, terms."""
    h = result.history
    cols = ["step", "start", "objective", "grad_norm", "pg_norm", "lr", "penalty"]
    cols += list(result.term_names)
    lines = [",".join(cols)]
    for k in range(len(h["step"])):
        for s in range(h["value"].shape[1]):
            row = [
                str(int(h["step"][k])),
                str(s),
                repr(float(h["value"][k, s])),
                repr(float(h["grad_norm"][k, s])),
                repr(float(h["pg_norm"][k, s])),
                repr(float(h["lr"][k])),
                repr(float(h["penalty"][k, s])),
            ] + [repr(float(v)) for v in h["terms"][k, s]]
            lines.append(",".join(row))
    Path(path).write_text("\n".join(lines) + "\n")


def make_problem(
    base,
    *,
    free,
    objective: Objective,
    ties=None,
    bounds=None,
    constraints: Constraints | None = None,
) -> Problem:
    """Convenience: `Problem(DesignSpace(base, free, ties, bounds), objective, constraints)`."""
    return Problem(DesignSpace(base, free, ties, bounds), objective, constraints)


__all__ = [
    "NonFiniteObjectiveError",
    "cluster_optima",
    "OptimizeConfig",
    "OptimizeResult",
    "Problem",
    "load_checkpoint",
    "make_problem",
    "optimize",
    "write_history_csv",
]
