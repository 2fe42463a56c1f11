"""Strict test configuration: x64, strict dtype promotion, warnings as errors (pyproject)."""

import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")
# in-process CLI runs leave the user's persistent compilation cache alone (its own test,
# tests/test_config.py, runs the CLI in a subprocess with a fresh cache folder)
os.environ.setdefault("ATLASJAX_NO_COMPILE_CACHE", "1")

import tempfile  # noqa: E402

# One persistent compilation cache for the whole run, shared by the xdist workers (they
# inherit this environment from the controller): many tests compile the same programs from
# fresh closures, and a cache hit replaces a multi-second XLA compile by a file read. The
# folder is new for every run (a clean checkout gains only from within-run repeats); set
# ATLASJAX_TEST_COMPILE_CACHE=0 to compile everything afresh.
_TEST_CACHE = os.environ.setdefault(
    "ATLASJAX_TEST_COMPILE_CACHE", tempfile.mkdtemp(prefix="atlasjax-test-xla-")
)

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import atlasjax  # noqa: E402,F401  (enables float64 in its one documented place)

jax.config.update("jax_numpy_dtype_promotion", "strict")
if _TEST_CACHE != "0":
    jax.config.update("jax_compilation_cache_dir", _TEST_CACHE)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.3)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)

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
