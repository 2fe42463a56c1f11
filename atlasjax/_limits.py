"""What a run can reach: refused and flagged runs (core: `aj.simulate` applies it at trace
time, the config layer before anything is built or compiled).

- **Out of reach**: a run whose step count or memory cannot be met is refused with an
  error that names the argument or config key and the estimate (`t1 = 1e9` would otherwise
  end in an out-of-memory traceback inside XLA). `aj.simulate` raises `ValueError` naming
  `t1`; the config layer raises `ConfigError` naming the table and key (`check_reachable`).
- **Not resolved**: a run whose roller-pass frequency n ω / 2π is not resolved by the
  vibration step (fewer than `MIN_STEPS_PER_PASS` steps per roller pass) gives numbers
  that describe the time step, not the platform: it is flagged with `Status.UNRESOLVED`
  and a message (the run still happens). `aj.simulate` sets that status itself from the
  fastest roller pass of its own trajectory (`SimulationResult.steps_per_roller_pass`);
  `roller_pass` is the same test on the host, before a run.

The memory model is calibrated on `jax.jit(aj.simulate).lower(...).compile()
.memory_analysis()` for the orthogonal and Atlas presets (3 wheels, 4 s at dt = 0.25 ms):
≈ 25 B of temporaries per fine step and ≈ 590 B per macro step with the history saved
(285 B without); the estimate doubles them as a margin and scales them with the number of
wheels and the batch.
"""

from __future__ import annotations

import math
import os

import numpy as np

from ._errors import ConfigError
from ._status import Status

#: Bytes per fine (vibration) step and wheel, with a 2x margin.
BYTES_PER_FINE_STEP_PER_WHEEL = 2 * 25 / 3
#: Bytes per macro step and wheel, with and without the saved history, with a 2x margin.
BYTES_PER_MACRO_STEP_PER_WHEEL = 2 * 285 / 3
BYTES_PER_SAMPLE_PER_WHEEL = 2 * (590 - 285) / 3
#: Fine steps per simulation beyond which a run is refused (about 10 h of CPU at the
#: measured ~0.1 µs per fine step and wheel; override with ATLASJAX_MAX_STEPS).
MAX_STEPS = float(os.environ.get("ATLASJAX_MAX_STEPS", 1e11))
#: Fewest vibration steps per roller pass for a meaningful vibration result.
MIN_STEPS_PER_PASS = 8


def memory_limit_bytes() -> float:
    """Half the physical memory (override with ATLASJAX_MEMORY_LIMIT_BYTES)."""
    env = os.environ.get("ATLASJAX_MEMORY_LIMIT_BYTES")
    if env:
        return float(env)
    try:
        return 0.5 * os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover (non-POSIX)
        return 8e9


def _bytes(x: float) -> str:
    for unit, f in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if x >= f:
            return f"{x / f:.3g} {unit}"
    return f"{x:.0f} B"


def estimate(
    t_end_s: float,
    dt_s: float,
    substeps: int,
    num_wheels: int,
    *,
    save_history: bool = True,
    batch: int = 1,
) -> dict:
    """Steps and memory of `batch` simulations of `t_end_s` (see the module docstring)."""
    macro = math.ceil(t_end_s / (substeps * dt_s))
    steps = macro * substeps
    mem = (
        batch
        * num_wheels
        * (
            BYTES_PER_FINE_STEP_PER_WHEEL * steps
            + (BYTES_PER_SAMPLE_PER_WHEEL * macro if save_history else 0.0)
        )
    )
    return {
        "num_steps": steps,
        "num_macro_steps": macro,
        "memory_bytes": mem,
        "message": f"{steps:.4g} steps ({macro:.4g} macro steps), about {_bytes(mem)}"
        + (f" for {batch} runs" if batch > 1 else ""),
    }


def out_of_reach(est: dict, name: str, dt: str = "`dt_s`", more: str = "") -> str | None:
    """Why a run with estimate `est` is out of reach ("`name` asks for ..."), or None."""
    limit = memory_limit_bytes()
    if est["num_steps"] > MAX_STEPS:
        return (
            f"{name} asks for {est['message']}: more than the {MAX_STEPS:.3g} steps "
            f"a run may take; shorten it or raise {dt}."
        )
    if est["memory_bytes"] > limit:
        return (
            f"{name} asks for {est['message']}: more than the {_bytes(limit)} "
            "available (half the memory; ATLASJAX_MEMORY_LIMIT_BYTES overrides); shorten "
            f"it, raise {dt}{more}."
        )
    return None


def check_reachable(est: dict, where: str, key: str = "t_end_s") -> None:
    """Refuse a configured run whose step count or memory estimate is out of reach
    (`ConfigError` naming `[where] key`)."""
    more = (" or `substeps`" if key == "t_end_s" else "") + (
        " or the chunk size" if "montecarlo" in where else ""
    )
    why = out_of_reach(est, f"[{where}] `{key}`", more=more)
    if why:
        raise ConfigError(why)


def roller_pass(wheel_speeds, num_rollers, dt_s: float) -> dict:
    """The fastest roller-pass frequency f = nᵢ |ωᵢ| / 2π [Hz] and the vibration steps
    per pass, 1 / (f dt); `status` is `Status.UNRESOLVED` below `MIN_STEPS_PER_PASS`."""
    w = np.abs(np.asarray(wheel_speeds, dtype=float))
    f = float(np.max(w * np.broadcast_to(np.asarray(num_rollers, float), w.shape[-1:]))) / (
        2 * math.pi
    )
    per_pass = math.inf if f == 0 else 1.0 / (f * dt_s)
    ok = per_pass >= MIN_STEPS_PER_PASS
    return {
        "roller_pass_hz": f,
        "steps_per_roller_pass": per_pass,
        "status": int(Status.OK if ok else Status.UNRESOLVED),
        "message": "ok" if ok else unresolved_message(f, per_pass, dt_s),
    }


def unresolved_message(roller_pass_hz: float, steps_per_pass: float, dt_s: float) -> str:
    """The message of `Status.UNRESOLVED`, with the numbers (before a run or after it)."""
    return (
        f"{Status.UNRESOLVED.message}: the fastest roller pass is {roller_pass_hz:.4g} Hz, "
        f"{steps_per_pass:.3g} steps of dt = {dt_s:g} s per pass (at least "
        f"{MIN_STEPS_PER_PASS} needed); the vibration numbers describe the time step, "
        "not the platform"
    )


def contacts_verdict(min_slip_margin_n, required_preload_n=None) -> str:
    """In words: do the contacts hold (kinetic-slip margin μN − |f| ≥ 0 at every instant)?"""
    m = float(np.asarray(min_slip_margin_n)) if min_slip_margin_n is not None else math.nan
    if not math.isfinite(m):
        return "unknown (no finite slip margin)"
    if m >= 0:
        return f"hold: every contact stays inside its friction cone (margin {m:.4g} N)"
    need = "" if required_preload_n is None else float(np.asarray(required_preload_n))
    tail = f"; a preload of {need:.4g} N would hold them" if need != "" else ""
    return (
        f"SLIP: the friction force exceeds μN by up to {-m:.4g} N (the sphere slips on its "
        f"wheels; add gravity that the wheels carry, or a preload{tail})"
    )
