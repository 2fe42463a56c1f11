"""The speed targets of the benchmarks: one table, `TARGETS`, that every benchmark reads.

Each entry names a bar a benchmark row is measured against: its stable key, its value, the
sense of the comparison (the row's figure must be `>=` or `<=` the value) and the unit of
that figure, and one line on what it asks and why. The suite (`python -m benchmarks`), the
cold/warm runs (`benchmarks/cold_warm.py`) and the optimiser comparison
(`benchmarks/optimize_methods.py`) take their targets from here, each case records the key
it was measured against (`target_key` in the JSON), and `python -m benchmarks.quote --write`
renders the table into README.md and benchmarks/README.md (`render`). No target is typed
anywhere else: tests/test_benchmark_targets.py checks the benchmark modules for literals and
the kept runs for targets that are no longer this table's.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

#: the command that measures each target (`Target.bench`)
COMMANDS = {
    "benchmarks": "python -m benchmarks",
    "cold_warm": "python -m benchmarks.cold_warm",
    "optimize_methods": "python -m benchmarks.optimize_methods",
}
SENSES = {">=": "≥", "<=": "≤"}
_SUPERSCRIPT = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")


def power_of_ten(n: int) -> str:
    """10**k written as "10ᵏ" (e.g. "10⁶"); other numbers as they are."""
    k = len(str(n)) - 1
    return "10" + str(k).translate(_SUPERSCRIPT) if n == 10**k else str(n)


@dataclass(frozen=True)
class Target:
    """One speed target: the row's figure (in `unit`) compared with `value` by `sense`."""

    key: str
    value: float
    sense: str  # ">=" (the figure must be at least `value`) or "<=" (at most)
    unit: str  # of the figure: "x" (a ratio), "s", "ms", "min", "%"
    what: str  # what it asks and why, one line; "{size}" stands for `size`
    bench: str = "benchmarks"  # the module that measures it (`COMMANDS`)
    size: int | None = None  # the workload the target is stated for, where it names one

    def __post_init__(self):
        if self.sense not in SENSES:
            raise ValueError(f"{self.key}: sense {self.sense!r} is not one of {list(SENSES)}")
        if self.bench not in COMMANDS:
            raise ValueError(f"{self.key}: no benchmark {self.bench!r}")

    def met(self, figure: float) -> bool:
        return figure >= self.value if self.sense == ">=" else figure <= self.value

    def text(self) -> str:
        """The bar as the docs write it, e.g. "≥ 1000×", "≤ 5 min"."""
        unit = "×" if self.unit == "x" else f" {self.unit}"
        return f"{SENSES[self.sense]} {self.value:.4g}{unit}"

    @property
    def description(self) -> str:
        return self.what.format(size=power_of_ten(self.size) if self.size else "")

    def fields(self) -> dict:
        """The keyword arguments of a benchmark `Case` measured against this target."""
        return dict(target=self.value, sense=self.sense, unit=self.unit, target_key=self.key)


_ENTRIES = (
    Target(
        "kinematics_vs_loop", 100.0, ">=", "x",
        "Jacobian, slip indicator and ξ of many random 4-wheel layouts under `jit(vmap)` "
        "against the same maths as a per-layout NumPy loop: what batching the kinematics "
        "gains over the loop a user would write",
    ),
    Target(
        "kinematics_vs_numpy", 1.0, ">=", "x",
        "the same against vectorised NumPy (batched `np.linalg.solve`): atlasjax is never "
        "the slower way to batch the kinematics",
    ),
    Target(
        "single_vs_scipy", 1000.0, ">=", "x",
        "one 10-s simulation of the thesis case at matched accuracy (total and elastic peak "
        "within 1e-4 of a converged reference) against the fastest matched scipy stiff solver "
        "(LSODA, BDF, Radau), and the same against the NumPy exact discretisation: the "
        "simulator pays for a single run",
    ),
    Target(
        "batch_per_core", 5.0, ">=", "x",
        "members per core-second of a batch of differing members against single simulations "
        "per core-second: batching a design study pays even on one core",
    ),
    Target(
        "grad_vs_forward", 3.0, "<=", "x",
        "reverse-mode gradient of a simulation objective against the forward simulation: a "
        "gradient costs a small multiple of a run",
    ),
    Target(
        "opt_step_vs_forward", 3.0, "<=", "x",
        "one `jit` optimisation step (`value_and_grad` and an optax update) against the "
        "forward objective: an optimiser step costs little more than its gradient",
    ),
    Target(
        "coupled_vs_fast_path", 1.5, "<=", "x",
        "the coupled 3-D contact model against the per-contact fast path on the orthogonal "
        "layout (the same physics): the general model costs little more",
    ),
    Target(
        "placement_grad_vs_forward", 4.0, "<=", "x",
        "gradient of the coupled model's vibration (alone, and with the required preload) "
        "with respect to the wheel placement against its forward pass: placement "
        "optimisation through the coupled model stays affordable",
    ),
    Target(
        "single_step_vs_core_matmul", 5.0, "<=", "x",
        "one core's float64 matmul rate against a single simulation's rate on the problem's "
        "flops per fine step: how near the sequential recurrence runs to the arithmetic",
    ),
    Target(
        "batch_step_vs_matmul", 20.0, "<=", "x",
        "the machine's float64 matmul rate against the FLOP rate of the batched fast path on "
        "the whole machine: how near a batch runs to the machine's arithmetic",
    ),
    Target(
        "compile_simulate", 1.0, "<=", "s",
        "cold compile of a single `simulate` (`jit(...).lower().compile()`): first calls in "
        "scripts and in the test suite are quick",
    ),
    Target(
        "compile_grad", 2.0, "<=", "s",
        "cold compile of the gradient of `simulate`: the first optimiser step is quick",
    ),
    Target(
        "steady_vs_scipy", 1000.0, ">=", "x",
        "the 10-s case by the periodic steady state (`superposition_run`) at matched accuracy "
        "against the fastest matched scipy solver",
    ),
    Target(
        "steady_vs_loop", 1.0, ">=", "x",
        "the same against its first-order-hold discretisation written as a numba loop (one "
        "core, float64, the loop's largest matched step): faster than what a "
        "performance-minded user would write",
    ),
    Target(
        "worst_phase_warm", 5.0, "<=", "ms",
        "the worst-phase vibration metric of a layout (`worst_phase_vibration`, default "
        "settings), warm: cheap enough to sit inside an optimiser's loss",
    ),
    Target(
        "flagship_step_speedup", 5.0, ">=", "x",
        "one warm step (value and gradient, one start) of the flagship objective as the former "
        "default set it (16 short runs: yaw and roll, 8 roller phases, 0.25 s) against the "
        "same step with today's worst-phase vibration term (yaw, roll and pitch): the "
        "structure of the problem pays inside the optimiser",
    ),
    Target(
        "montecarlo_default_study", 1.0, "<=", "min",
        "{size} samples of the default Monte Carlo study (`atlasjax montecarlo`), "
        "extrapolated from the measured rate, compile excluded: a full tolerance study runs "
        "in a minute",
        size=10**6,
    ),
    Target(
        "robust_step", 5.0, ">=", "x",
        "S nominal optimiser steps against one robust step over S perturbed parts (S·t_nominal "
        "/ t_robust): a robust design costs a fraction of stepping each part in turn",
    ),
    Target(
        "optimize_warm_over_cold", 1 / 3, "<=", "x",
        "wall time of a warm `atlasjax optimize` (the persistent compilation cache filled) "
        "over a cold one: the cache removes most of the compile from repeated runs",
        bench="cold_warm",
    ),
    Target(
        "optimizer_time_ratio", 1.5, "<=", "x",
        "cold wall time of the flagship study with the default optimiser over the former "
        "default's: the better optimum does not cost much more time",
        bench="optimize_methods",
    ),
    Target(
        "optimizer_loss_gap", 0.5, "<=", "%",
        "the default optimiser's loss above the lowest of the comparable methods, relative to "
        "max(|f|, 1): the default reaches the best optimum the methods find",
        bench="optimize_methods",
    ),
)  # fmt: skip

#: every speed target, by key (read-only)
TARGETS = MappingProxyType({t.key: t for t in _ENTRIES})
assert len(TARGETS) == len(_ENTRIES), "two targets share a key"

BEGIN, END = "<!-- targets:begin -->", "<!-- targets:end -->"


def render() -> str:
    """The Markdown table of `TARGETS` that README.md and benchmarks/README.md quote."""
    lines = [
        "Speed targets (`benchmarks/targets.py`, the one table the benchmarks read); "
        "generated by `python -m benchmarks.quote`:",
        "",
        "| target | bar | measured by | what it asks |",
        "|---|---|---|---|",
    ]
    for t in TARGETS.values():
        cells = (f"`{t.key}`", t.text(), f"`{COMMANDS[t.bench]}`", t.description)
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return "\n".join(lines)
