"""Printing helpers of the CLI: matrices and comma-separated option values."""

from __future__ import annotations

import math

import numpy as np

from .._errors import ConfigError
from .._io.output import dump_json as dump_json
from .._io.output import ensure_dir as ensure_dir


def format_matrix(name: str, m, fmt="{:>12.6g}") -> str:
    a = np.atleast_2d(np.asarray(m, dtype=float))
    rows = [name + ":"] + ["  " + " ".join(fmt.format(v) for v in row) for row in a]
    return "\n".join(rows)


def parse_float_list(text: str, name: str) -> list[float]:
    try:
        vals = [float(t) for t in text.replace(" ", "").split(",") if t != ""]
    except ValueError as e:
        raise ConfigError(
            f"`{name}` must be a comma-separated list of numbers, got {text!r}."
        ) from e
    if not vals or not all(math.isfinite(v) for v in vals):
        raise ConfigError(f"`{name}` must contain finite numbers, got {text!r}.")
    return vals
