"""A guard against a deadlock of batched LAPACK calls in jaxlib 0.10.x on CPU.

**The fault.** jaxlib 0.10.0 – 0.10.2 (and 0.11.0) split a batched LAPACK call (LU, Cholesky,
triangular solve, …: every `jnp.linalg.solve`, `inv` or `expm` under `vmap`) across XLA's
intra-op thread pool once the batch holds more than about 2·10⁵ flop, then block the calling
thread until the pieces finish. When XLA runs two such calls at once on pool threads, and the
pool has no thread left (two on a 2-core machine), every pool thread waits for work queued
behind itself: the program stops with 0 % CPU, the main thread in `BlockUntilReady`.
`tests/test_xla_workaround.py` reproduces it with two independent batched 12×12 solves of
2048 members. Later jaxlib releases compile the fan-out out of open-source builds.

In atlasjax it hit the robust optimisation first: its per-part gradients vmap the coupled
vibration model (a matrix exponential and several solves per part) over starts × parts.

**The guard.** XLA's concurrency-optimised scheduler is what places the independent batched
calls side by side. With ``--xla_cpu_enable_concurrency_optimized_scheduler=false`` the
default scheduler orders them one after the other and the deadlock does not occur (the
reproduction test runs green with it and stops without it). Importing atlasjax adds that
flag to ``XLA_FLAGS`` when

- the installed jaxlib is one of the affected releases,
- JAX's backends are not yet initialised (XLA reads the flags once, at backend start), and
- neither the user's ``XLA_FLAGS`` already sets the flag nor ``ATLASJAX_XLA_GUARD=0`` is set.

`status()` says whether the guard is active. The flag changes only the order of independent
operations, not results (the suite's bit-exact reproducibility tests run with it).
"""

from __future__ import annotations

import os

FLAG = "--xla_cpu_enable_concurrency_optimized_scheduler=false"
_FLAG_NAME = FLAG.split("=")[0]
# releases whose lapack_kernels.cc schedules batch chunks on the pool and waits for them
AFFECTED = ((0, 10, 0), (0, 11, 1))  # [first, last] inclusive

_state = {"applied": False, "reason": "not evaluated"}


def _version(v: str) -> tuple[int, ...]:
    out = []
    for part in v.split(".")[:3]:
        digits = "".join(ch for ch in part if ch.isdigit())
        out.append(int(digits) if digits else 0)
    return tuple(out + [0] * (3 - len(out)))


def affected(jaxlib_version: str) -> bool:
    """Whether `jaxlib_version` is one of the releases with the batched-LAPACK deadlock."""
    lo, hi = AFFECTED
    return lo <= _version(jaxlib_version) <= hi


def apply() -> bool:
    """Add `FLAG` to ``XLA_FLAGS`` when needed and possible (module docstring). Idempotent.
    Returns whether the guard is active."""
    import jaxlib

    flags = os.environ.get("XLA_FLAGS", "")
    if _FLAG_NAME in flags:
        _state.update(applied=FLAG in flags.split(), reason="set in XLA_FLAGS by the user")
        return _state["applied"]
    if os.environ.get("ATLASJAX_XLA_GUARD", "1") == "0":
        _state.update(applied=False, reason="disabled by ATLASJAX_XLA_GUARD=0")
        return False
    if not affected(jaxlib.__version__):
        _state.update(applied=False, reason=f"jaxlib {jaxlib.__version__} is not affected")
        return False
    from jax._src import xla_bridge

    if xla_bridge.backends_are_initialized():
        _state.update(
            applied=False,
            reason="JAX's backends were initialised before atlasjax was imported; set "
            f"XLA_FLAGS={FLAG} yourself",
        )
        return False
    os.environ["XLA_FLAGS"] = (flags + " " + FLAG).strip()
    _state.update(applied=True, reason=f"jaxlib {jaxlib.__version__} is affected")
    return True


def xla_guard_status() -> dict:
    """{"applied": bool, "reason": str}: whether the batched-LAPACK deadlock guard is on."""
    return dict(_state)
