"""Helpers for the two kinds of errors (docs/model.md F16): structural ``ValueError`` at trace time,
and value checks that only run when the values are concrete (never inside jit/vmap, where
per-member status codes report problems instead)."""

from __future__ import annotations

import jax
import numpy as np


def concrete(x) -> np.ndarray | None:
    """Return ``x`` as a NumPy array when it is concrete, ``None`` when it is a tracer."""
    if isinstance(x, jax.core.Tracer):
        return None
    try:
        return np.asarray(x)
    except (jax.errors.TracerArrayConversionError, jax.errors.ConcretizationTypeError):
        return None


def check_shape(name: str, x, shape: tuple) -> None:
    """Raise ``ValueError`` naming ``name`` unless ``x.shape == shape`` (``None`` = any)."""
    xs = tuple(np.shape(x))
    ok = len(xs) == len(shape) and all(s is None or s == t for s, t in zip(shape, xs))
    if not ok:
        want = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"`{name}` must have shape {want}, got {xs}.")


def check_finite(name: str, x) -> None:
    v = concrete(x)
    if v is not None and not np.all(np.isfinite(v)):
        raise ValueError(f"`{name}` contains NaN or infinite values: {v!r}.")


def check_positive(name: str, x, *, allow_zero: bool = False) -> None:
    v = concrete(x)
    if v is None:
        return
    check_finite(name, v)
    bad = v < 0 if allow_zero else v <= 0
    if np.any(bad):
        what = "non-negative" if allow_zero else "positive"
        raise ValueError(f"`{name}` must be {what}, got {v!r}.")


def check_range(name: str, x, lo: float, hi: float) -> None:
    v = concrete(x)
    if v is None:
        return
    check_finite(name, v)
    if np.any(v < lo) or np.any(v > hi):
        raise ValueError(f"`{name}` must lie in [{lo}, {hi}], got {v!r}.")


def check_choice(name: str, value, choices) -> None:
    if value not in choices:
        raise ValueError(f"`{name}` must be one of {sorted(choices)}, got {value!r}.")
