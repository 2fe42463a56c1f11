"""Strict test configuration: x64, strict dtype promotion, warnings as errors (pyproject)."""

import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")
# in-process CLI runs leave the user's persistent compilation cache alone (its own test,
# tests/test_config.py, runs the CLI in a subprocess with a fresh cache folder)
os.environ.setdefault("ATLASJAX_NO_COMPILE_CACHE", "1")

# The test programs are compiled with LLVM's lowest optimisation level. The suite is
# compile-bound (most programs run for milliseconds and compile for seconds): level 0 cut
# the whole run by 18 % on 2 cores (930 -> 765 s) and a single simulation's compile from
# 5.8 to 3.6 s. It changes the machine code XLA emits, not the HLO program or its
# operations, and every tolerance in the suite holds at both levels (both were run in full);
# set ATLASJAX_TEST_XLA_OPT=default to compile as users do.
#
# With it, XLA's CPU fusions are emitted by its older element-wise emitters instead of the
# MLIR fusion emitters (`--xla_cpu_use_fusion_emitters=false`): the same HLO program and
# operations, about half the compile time (a simulation 3.0 -> 1.9 s, its gradient 2.3 ->
# 1.3 s; the default suite 12 min 48 s -> 6 min 30 s on 2 cores). The two emitters round
# some fused expressions differently: programs that give equal bits under the users'
# compiler (a batch of 7 against one of 8) then agree to a few ulp. The checks of such
# equalities use `same_bits` below, exact when ATLASJAX_TEST_XLA_OPT=default.
USER_CODEGEN = os.environ.get("ATLASJAX_TEST_XLA_OPT", "0") == "default"
if not USER_CODEGEN:
    os.environ["XLA_FLAGS"] = (
        os.environ.get("XLA_FLAGS", "")
        + " --xla_backend_optimization_level=0 --xla_cpu_use_fusion_emitters=false"
    ).strip()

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


def assert_same_bits(a, b, *, rtol=1e-15, atol=0.0):
    """Equal bit for bit when the suite compiles as users do (`USER_CODEGEN`); under the
    suite's fast compiler flags, within `rtol` (default: a few ulp) and `atol`: the two
    emitters round some fused expressions differently (see the flags above). A caller
    that widens `rtol` says in a comment what the difference propagates through."""
    a, b = np.asarray(a), np.asarray(b)
    if USER_CODEGEN or not np.issubdtype(a.dtype, np.floating):
        np.testing.assert_array_equal(a, b)
    else:
        assert a.shape == b.shape
        np.testing.assert_allclose(a, b, rtol=rtol, atol=atol)


@pytest.fixture
def same_bits():
    """`assert_same_bits` as a fixture."""
    return assert_same_bits


_ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _load_script(relpath: str):
    """A repository script (docs/scripts/…, optimize/…) imported as a module, by its path."""
    import importlib.util

    name = os.path.splitext(os.path.basename(relpath))[0]
    spec = importlib.util.spec_from_file_location(name, os.path.join(_ROOT, relpath))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="session")
def load_script():
    """`load_script("docs/scripts/x.py")`: the script as a module (not a package module)."""
    return _load_script


def pytest_collection_modifyitems(config, items):
    """Under xdist (`--dist loadgroup`), tests are spread over the workers one by one, so
    that the heaviest file does not run alone at the end (with whole files as units, the
    2-core run spent minutes on test_simulate.py with one worker idle); the tests that share
    a module-scoped fixture (the reduced reproduction report, the Monte Carlo reference
    runs, ...) stay on one worker, so each such fixture is computed once."""
    for item in items:
        defs = getattr(item, "_fixtureinfo", None)
        defs = {} if defs is None else defs.name2fixturedefs
        if any(
            d and d[-1].scope == "module" and d[-1].baseid.endswith(".py") for d in defs.values()
        ):
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))