"""JSON conversion, the one atomic file writer and output folders."""

from __future__ import annotations

import json
import math
import os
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


def write_atomic(path, data: bytes | str) -> Path:
    """Write `data` to `path` through a temporary file and a rename (readers never see a
    partial file; a kill leaves the old file or the new one)."""
    p = Path(path)
    tmp = p.with_name(p.name + ".tmp")
    with open(tmp, "wb") as f:
        f.write(data.encode() if isinstance(data, str) else data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, p)
    return p


def dump_json(obj, path=None) -> str:
    """`obj` as indented JSON (see `to_jsonable`); written atomically to `path` if given."""
    s = json.dumps(to_jsonable(obj), indent=2)
    if path is not None:
        write_atomic(path, s + "\n")
    return s


def ensure_dir(path) -> Path:
    p = Path(path)
    p.mkdir(parents=True, exist_ok=True)
    return p
