"""Strict test configuration: x64, strict dtype promotion, warnings as errors (pyproject)."""

import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")
# in-process CLI runs leave the user's persistent compilation cache alone (its own test,
# tests/test_config.py, runs the CLI in a subprocess with a fresh cache folder)
os.environ.setdefault("ATLASJAX_NO_COMPILE_CACHE", "1")

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import atlasjax  # noqa: E402,F401  (enables float64 in its one documented place)

jax.config.update("jax_numpy_dtype_promotion", "strict")

_TOL = {jnp.float64: (1e-10, 1e-12), jnp.float32: (1e-5, 1e-6)}


def tree_allclose(a, b, *, rtol=None, atol=None):
    """True when every leaf of the two pytrees agrees to per-dtype tolerances."""
    la, ta = jax.tree_util.tree_flatten(a)
    lb, tb = jax.tree_util.tree_flatten(b)
    if ta != tb:
        return False
    for x, y in zip(la, lb):
        x = np.asarray(x)
        y = np.asarray(y)
        r, t = _TOL.get(x.dtype.type, (1e-10, 1e-12))
        if not np.allclose(
            x, y, rtol=rtol if rtol is not None else r, atol=atol if atol is not None else t
        ):
            return False
    return True


@pytest.fixture
def allclose():
    return tree_allclose
