"""For every target a run does not meet: what bounds it, from that run's own figures, and
what was tried against it.

`annotate(cases)` sets two fields of each case that has a target:

- `bound`: a sentence computed from the figures of the same run only (what the target
  would need, beside what this run measured, and the structure that stands in the way);
- `tried`: what was tried against it. The measurements behind these summaries, with their
  dates and machines, are in docs/performance.md under the heading each names; this text
  quotes no figure of another run.

The table prints both under every row that fails, and `python -m benchmarks.quote` renders
them as the "Unmet targets" table of the docs.
"""

from __future__ import annotations

from ._common import Case, fmt_s
from .targets import TARGETS, power_of_ten

PERF = "docs/performance.md"
#: the Monte Carlo target's workload: its row is named after it
STUDY = TARGETS["montecarlo_default_study"]


def _ns(t: float) -> str:
    return f"{t * 1e9:.0f} ns"


def _find(cases, prefix: str) -> Case | None:
    return next((c for c in cases if c.name.startswith(prefix)), None)


def _single(c: Case, cases) -> tuple[str, str]:
    first = _find(cases, "single sim vs fastest matched scipy/NumPy")
    x = first.extra if first else {}
    steps = x.get("num_steps")
    jax_s, base_s = c.extra.get("jax_s", x.get("jax_s")), c.extra["baseline_s"]
    need = base_s / c.target
    bound = f"{c.target:g}× the baseline's {fmt_s(base_s)} needs {fmt_s(need)}"
    if steps and jax_s:
        bound += (
            f" for the {steps} fine steps that matched accuracy needs here (dt = "
            f"{x['dt']:g} s): {_ns(need / steps)} a step, against {_ns(jax_s / steps)} a step "
            "in this run"
        )
        lim = _find(cases, "fast-path fine step")
        if lim is not None:
            m = lim.extra["one_process_member_step_s"]
            rel = "above" if m > need / steps else "below"
            bound += (
                f". A single run is one chain of 12-state steps, each waiting on the last; "
                f"with 1024 members side by side filling the vector lanes, a step cost "
                f"{_ns(m)} per member in one process in this run, {rel} the {_ns(need / steps)} "
                "needed"
            )
    tried = (
        "the blocked fine-step pass (block-Toeplitz products and recursive doubling: adopted "
        "for single runs), a two-level block form and a segment recurrence (faster alone, not "
        "inside the pass: removed); not tried: a modal form (ill-conditioned eigenvectors of "
        "the stiff contact mode), an FFT convolution (the impulse response does not decay "
        "without mount damping), exact integration of the profile's edges at a larger dt. "
        f"{PERF}, 'Recurrence forms tried'"
    )
    return bound + ".", tried


def _flops(c: Case, cases) -> tuple[str, str]:
    x = c.extra
    need = x["core_matmul_flops_per_s"] / c.target
    bound = (
        f"within {c.target:g}× of one core's {x['core_matmul_flops_per_s'] / 1e9:.1f} GFLOP/s "
        f"needs {need / 1e9:.1f} GFLOP/s, a {x['flops_per_step']}-flop step in "
        f"{_ns(x['flops_per_step'] / need)}; this run: {_ns(x['single_step_s'])} a step. The "
        "step is a 12 × 12 matrix-vector product and its outputs, each waiting on the last "
        "(latency, not arithmetic)"
    )
    lim = _find(cases, "fast-path fine step")
    if lim is not None:
        gf = x["flops_per_step"] / lim.extra["one_process_member_step_s"] / 1e9
        bound += f"; with members side by side the same step ran at {gf:.1f} GFLOP/s"
    tried = (
        "the blocked forms, which turn steps into products at 2-5× the arithmetic; "
        f"{PERF}, 'Recurrence forms tried'"
    )
    return bound + ".", tried


def _batch(c: Case, cases) -> tuple[str, str]:
    x = c.extra
    per_member = x["batch_s"] / 1024
    need = x["single_s"] / c.target
    bound = (
        f"{c.target:g}× needs {fmt_s(need)} per member; this run: {fmt_s(per_member)} per "
        f"member against a single run of {fmt_s(x['single_s'])}. The single run is the "
        "blocked pass; the batch runs the per-step scan with the members vectorised (the "
        "blocked pass is slower per member under vmap), so the ratio compares the best form "
        "of each"
    )
    tried = (
        "members-last batching rules (kept for the wheel profile; not faster for the LTI loop "
        "and the input product), an unrolled members-last macro step (slower), chunk sizes "
        "32-256 (128 kept), the blocked pass under vmap (slower per member). "
        f"{PERF}, 'Targets' and benchmarks/README.md, 'How the batching target is read'"
    )
    return bound + ".", tried


def _grad(c: Case, cases) -> tuple[str, str]:
    x = c.extra
    bound = (
        f"≤ {c.target:g}× needs the gradient in {fmt_s(c.target * x['forward_s'])}; this run: "
        f"{fmt_s(x['grad_s'])} against a forward pass of {fmt_s(x['forward_s'])}. The reverse "
        "pass runs the forward, rematerialises each chunk's forward (checkpoint='auto': the "
        "10-s run's residuals exceed the 32 MB budget) and the transposed block products and "
        "statistics"
    )
    if x.get("grad_no_remat_s") is not None:
        nr = x["grad_no_remat_s"]
        bound += (
            f"; without rematerialisation (checkpoint=False) it took {fmt_s(nr)} "
            f"({nr / x['forward_s']:.2f}×) in this run"
        )
    tried = (
        "checkpoint=False (timed in this run, above), a custom JVP of the fine-step "
        "recurrence (kept: it fixed grad of vmap), a segment recurrence (slower reverse "
        f"pass); not tried: a reverse recurrence cheaper than the forward. {PERF}, 'Targets'"
    )
    return bound + ".", tried


def _step(c: Case, cases) -> tuple[str, str]:
    x = c.extra
    bound = (
        f"the step is a gradient and an optax update: step / gradient = "
        f"{x['step_s'] / x['grad_s']:.2f} in this run, so it meets ≤ {c.target:g}× only with "
        "the gradient row"
        if "grad_s" in x
        else "the step is a gradient and an optax update: it follows the gradient row"
    )
    return bound + ".", "what the gradient row tried"


def _compile(c: Case, cases) -> tuple[str, str]:
    x = c.extra
    bound = f"≤ {c.target:g} s; this run: {x['compile_s']:.2f} s"
    if x.get("lower_s") is not None:
        bound += (
            f" = {x['lower_s']:.2f} s tracing and lowering + "
            f"{x['compile_s'] - x['lower_s']:.2f} s XLA compile"
        )
    bound += (
        ". The program holds the model set-up, the rigid path and the blocked pass, whose "
        "doubling levels and block matrices are unrolled at trace time (a gradient also holds "
        "the rematerialised forward and the transposed pass)"
    )
    tried = (
        "the φ-function step in N × N arithmetic instead of the 36 × 36 block exponential "
        "(adopted), a fixed-order Padé exponential (small gain, not adopted); the persistent "
        "compilation cache (the CLI's default) removes the compile from warm runs "
        f"(benchmarks/cold_warm.py). {PERF}, 'Targets'"
    )
    return bound + ".", tried


def _montecarlo(c: Case, cases) -> tuple[str, str]:
    x = c.extra
    need = STUDY.size / (c.target * 60.0)
    rate = x["samples_per_s"]
    bound = (
        f"{power_of_ten(STUDY.size)} samples in {c.target:g} min needs {need:.0f} samples/s, "
        f"{1e6 / need:.0f} µs a sample; this run: {rate:.0f} samples/s, {1e6 / rate:.0f} µs"
    )
    if x.get("fine_steps_per_sample"):
        n = x["fine_steps_per_sample"]
        bound += (
            f" a sample, {_ns(1 / rate / n)} per fine step of its {n}-step run (every member "
            "has its own model, wheel profile and placement)"
        )
    tried = (
        "the φ-function step (adopted: the per-member discretisation no longer computes "
        "five Padé orders and 16 squarings of a 36 × 36 matrix under vmap), two forms of the "
        "per-member excitation-by-map product (slower), 2 host devices (no gain on 2 cores: "
        "the scaling row), the worst-phase study instead of the simulation (`worst_phase = "
        "true, simulate = false`: slower on CPU, its information row); not tried: an "
        f"accelerator (none lent to this project's runs). {PERF}, 'Targets'"
    )
    return bound + ".", tried


def _robust(c: Case, cases) -> tuple[str, str]:
    x = c.extra
    S = x["samples"]
    bound = (
        f"≥ {c.target:g}× needs a robust step within {fmt_s(S * x['nominal_step_s'] / c.target)}; "
        f"this run: {fmt_s(x['robust_step_s'])}. Each part runs a forward pass (its terms) "
        "and a reverse pass (its gradient), a nominal step's work; vmapping the parts gains "
        "what the batch row gains"
    )
    batch = _find(cases, "batch of 1024 differing members, per core")
    if batch is not None and batch.ratio is not None:
        bound += f" ({batch.ratio:.2f}× per core in this run)"
    tried = (
        "per-part gradients in chunks (kept: memory per chunk); not tried: one reverse pass "
        "through a vmap over all parts (memory grows with S), reusing the forward pass's "
        f"residuals. {PERF}, 'Targets'"
    )
    return bound + ".", tried


def _superposition(c: Case, cases) -> tuple[str, str]:
    x = c.extra
    need = x["baseline_s"] / c.target
    pts = x["num_points"]
    per = max(x["single_s"] - x["table_s"], 0.0) / pts
    bound = (
        f"{c.target:g}× the baseline's {fmt_s(x['baseline_s'])} needs {fmt_s(need)}; this run "
        f"took {fmt_s(x['jax_s'])}: the {x['nodes']}-node pitch tables {fmt_s(x['table_s'])} "
        f"and {pts} output points at {_ns(per)} a point (one interpolation in each wheel's "
        "table, gather-bound on XLA:CPU). The output grid is set by the elastic peak's "
        f"sampling error (dt = {x['dt']:g} s), so the points cannot be fewer; the tables "
        f"alone take {x['table_s'] / need:.2g}× the time budget"
    )
    tried = (
        "block sizes of the output scan (500 kept), the pitch table in blocks of √M instead "
        "of a 2M-step chain, transient powers by doubling and skipped after decay, the "
        "tabulated direct terms (no profile per point), take modes of the gather; not tried: "
        "windows of contiguous table rows per block (a table spaced at the output step), a "
        f"continuous peak by local refinement of a coarser grid. {PERF}, 'Targets'"
    )
    return bound + ".", tried


def _loop(c: Case, cases) -> tuple[str, str]:
    x = c.extra
    sup = _find(cases, "10-s case by superposition vs fastest matched scipy")
    y = sup.extra if sup else {}
    bound = (
        f"faster than the loop's {fmt_s(x['baseline_s'])} ({x['loop_steps']} steps at "
        f"{_ns(x['loop_step_s'])} a step, its largest matched step h = {x['h']:g} s) needs "
        f"superposition under it; this run took {fmt_s(x['jax_s'])}"
    )
    if y:
        bound += (
            f", of which the {y['nodes']}-node pitch tables {fmt_s(y['table_s'])} and "
            f"{y['num_points']} output points the rest: the points are as many as the loop's "
            "steps (both sample the same peaks), and a point's table lookups cost about what "
            "a loop step costs"
        )
    tried = "as the scipy row above (the same superposition run). " + (
        _superposition(sup, cases)[1] if sup else PERF
    )
    return bound + ".", tried


def _flagship_step(c: Case, cases) -> tuple[str, str]:
    x = c.extra
    need = x["former_step_s"] / c.target
    bound = (
        f"{c.target:g}× the former step's {fmt_s(x['former_step_s'])} needs today's step within "
        f"{fmt_s(need)}; this run: {fmt_s(x['today_step_s'])}. Today's vibration term has a "
        "third motion (pitch, which the former duty left out and which its optimum made "
        "worse), and each motion's worst phase builds every wheel's periodic response over a "
        "pitch and searches the phase torus in 128 directions, forward and reverse; the rest "
        "of the loss (ξ over 26 directions, slip, preload, constraints) is the same on both "
        "sides"
    )
    worst = _find(cases, "worst-phase metric of a layout")
    if worst is not None:
        bound += (
            f" (the worst-phase metric of one motion alone: {fmt_s(worst.extra['run_s'])} "
            f"forward, its gradient {fmt_s(worst.extra['grad_s'])}, this run)"
        )
    tried = (
        "the worst-phase metric's defaults (128 nodes a pitch, refined 4×, 128 directions: "
        "the peaks' accuracy, docs/model.md F22); not tried: coarser tables or fewer "
        "directions inside the optimiser's loss with the reported peak at the defaults, "
        f"sharing work between the motions (their wheel speeds differ). {PERF}, 'Targets'"
    )
    return bound + ".", tried


RULES = (
    ("flagship optimiser step", _flagship_step),
    ("10-s case by superposition vs the compiled loop", _loop),
    ("10-s case by superposition vs fastest matched scipy", _superposition),
    ("single sim vs fastest matched", _single),
    ("fine-step cost, single simulation", _flops),
    ("batch of 1024 differing members, per core", _batch),
    ("reverse-mode grad vs forward", _grad),
    ("optimisation step vs forward", _step),
    ("cold compile", _compile),
    (f"default study, {STUDY.size:.0e} samples", _montecarlo),
    ("robust step", _robust),
)


def annotate(cases: list[Case]) -> list[Case]:
    """Fill `bound` and `tried` of every case with a target (see the module docstring).
    Also applied by `python -m benchmarks.quote` to a run's JSON: the bounds are a function
    of the run's figures, so quoting recomputes them from those figures."""
    for c in cases:
        if c.target is None or c.ratio is None:
            continue
        rule = next((f for prefix, f in RULES if c.name.startswith(prefix)), None)
        if rule is None:
            c.bound = "no analysis recorded: this row met its target in the runs recorded"
            c.tried = PERF
            continue
        try:
            c.bound, c.tried = rule(c, cases)
        except KeyError as e:  # a figure the rule reads is missing from this run
            c.bound, c.tried = f"not computed: this run has no {e} figure", PERF
    return cases
