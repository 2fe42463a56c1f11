"""Shared output helpers for the CLI: JSON conversion, tables, output folders."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np


def to_jsonable(x):
    """Convert arrays/scalars/pytrees of dicts to plain JSON types (inf/nan → None)."""
    if isinstance(x, dict):
        return {str(k): to_jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [to_jsonable(v) for v in x]
    if hasattr(x, "shape") or isinstance(x, (np.generic,)):
        a = np.asarray(x)
        if a.dtype == bool:
            return a.tolist()
        if np.issubdtype(a.dtype, np.integer):
            return a.tolist()
        a = a.astype(float)
        if a.ndim == 0:
            v = float(a)
            return v if math.isfinite(v) else None
        return [to_jsonable(v) for v in a]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def dump_json(obj, path=None) -> str:
    s = json.dumps(to_jsonable(obj), indent=2)
    if path is not None:
        Path(path).write_text(s + "\n")
    return s


def ensure_dir(path) -> Path:
    p = Path(path)
    p.mkdir(parents=True, exist_ok=True)
    return p


def format_matrix(name: str, m, fmt="{:>12.6g}") -> str:
    a = np.atleast_2d(np.asarray(m, dtype=float))
    rows = [name + ":"] + ["  " + " ".join(fmt.format(v) for v in row) for row in a]
    return "\n".join(rows)


def parse_float_list(text: str, name: str) -> list[float]:
    from ._layout_io import ConfigError

    try:
        vals = [float(t) for t in text.replace(" ", "").split(",") if t != ""]
    except ValueError as e:
        raise ConfigError(
            f"`{name}` must be a comma-separated list of numbers, got {text!r}."
        ) from e
    if not vals or not all(math.isfinite(v) for v in vals):
        raise ConfigError(f"`{name}` must contain finite numbers, got {text!r}.")
    return vals
