"""Traced programs kept across processes (`atlasjax._trace_cache`): a kept program is loaded
without tracing and gives the traced program's numbers; anything that changes the program
(the closure's content, the argument shapes, the code) is a miss; what has no content hash
runs as a plain `jax.jit` and keeps nothing; a bad file is replaced; a passed structural
check is not traced again, a failed one always is."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import atlasjax as aj
from atlasjax import _trace_cache as tc


@pytest.fixture
def cache(tmp_path):
    before = jax.config.jax_compilation_cache_dir
    jax.config.update("jax_compilation_cache_dir", str(tmp_path))
    try:
        yield tmp_path / tc.SUBDIR
    finally:
        jax.config.update("jax_compilation_cache_dir", before)


def _counted(c):
    calls = {"n": 0}

    def f(x, d):
        calls["n"] += 1  # runs only while tracing
        return {"a": jnp.sin(x) @ c, "b": (d["y"] * 2.0, jnp.sum(x))}

    return f, calls


ARGS = (jnp.linspace(0.0, 1.0, 6).reshape(2, 3), {"y": jnp.arange(2.0)})


def test_a_kept_program_is_loaded_untraced_and_equals_jit(cache):
    c = np.array([1.0, -2.0, 0.5])
    f, calls = _counted(c)
    first = tc.cached_jit(f, name="t", closure=c)
    out1 = first(*ARGS)
    assert first.last == "exported" and calls["n"] == 1
    assert len(list(cache.glob("t-*.jaxexport"))) == 1
    second = tc.cached_jit(f, name="t", closure=c)  # as a new process would
    out2 = second(*ARGS)
    assert second.last == "loaded" and calls["n"] == 1  # not traced again
    ref = jax.jit(f)(*ARGS)
    for a, b in zip(jax.tree_util.tree_leaves((out1, out2)), 2 * jax.tree_util.tree_leaves(ref)):
        np.testing.assert_allclose(a, b, rtol=1e-15, atol=0)
    assert jax.tree_util.tree_structure(out2) == jax.tree_util.tree_structure(ref)
    # committed arguments (results of an earlier call) run the same executable
    x2 = jnp.asarray(out2["b"][1]) * ARGS[0]
    np.testing.assert_allclose(second(x2, ARGS[1])["a"], jax.jit(f)(x2, ARGS[1])["a"], rtol=1e-15)


def test_what_changes_the_program_is_a_miss(cache, monkeypatch):
    c = np.array([1.0, -2.0, 0.5])
    f, _ = _counted(c)
    tc.cached_jit(f, name="t", closure=c)(*ARGS)
    c2 = c.copy()
    c2[1] = 3.0  # other closure content: another program, and its own numbers
    f2, _ = _counted(c2)
    g = tc.cached_jit(f2, name="t", closure=c2)
    np.testing.assert_allclose(g(*ARGS)["a"], jax.jit(f2)(*ARGS)["a"], rtol=1e-15)
    assert g.last == "exported"
    g(jnp.ones((4, 3)), ARGS[1])  # other shapes
    assert g.last == "exported"
    assert len(list(cache.glob("t-*.jaxexport"))) == 3
    monkeypatch.setitem(tc._code, "v", "another version of atlasjax")
    h = tc.cached_jit(f, name="t", closure=c)
    h(*ARGS)
    assert h.last == "exported"  # a code change is a miss


def test_no_content_hash_or_no_cache_means_plain_jit(cache):
    f, calls = _counted(np.ones(3))
    g = tc.cached_jit(f, name="t", closure=(np.ones(3), lambda x: x))  # a function
    g(*ARGS)
    assert g.last == "plain" and not cache.exists()
    jax.config.update("jax_compilation_cache_dir", None)
    h = tc.cached_jit(f, name="t", closure=np.ones(3))
    h(*ARGS)
    assert h.last is None and not cache.exists()  # cache off: jax.jit itself
    # under an outer transformation the arguments are tracers: plain jit, still correct
    jax.config.update("jax_compilation_cache_dir", str(cache.parent))
    k = tc.cached_jit(lambda x: jnp.sum(jnp.sin(x)), name="u", closure=None)
    np.testing.assert_allclose(jax.grad(k)(ARGS[0]), jnp.cos(ARGS[0]), rtol=1e-15)
    assert k.last is None


def test_a_bad_file_is_traced_again_and_replaced(cache):
    c = np.array([1.0, -2.0, 0.5])
    f, calls = _counted(c)
    tc.cached_jit(f, name="t", closure=c)(*ARGS)
    (path,) = cache.glob("t-*.jaxexport")
    path.write_bytes(b"not an exported program")
    g = tc.cached_jit(f, name="t", closure=c)
    out = g(*ARGS)
    assert g.last == "exported" and calls["n"] == 2
    h = tc.cached_jit(f, name="t", closure=c)
    np.testing.assert_allclose(h(*ARGS)["a"], out["a"], rtol=1e-15)
    assert h.last == "loaded" and calls["n"] == 2  # the replaced file loads
    np.testing.assert_allclose(out["a"], jax.jit(f)(*ARGS)["a"], rtol=1e-15)


def test_content_hash_covers_atlasjax_objects_field_by_field():
    lay = aj.preset("atlas")
    empty = jax.tree_util.tree_structure(0)
    k1 = tc.program_key("t", lay, empty, ())
    assert k1 is not None
    assert tc.program_key("t", aj.preset("atlas"), empty, ()) == k1  # content, not identity
    leaves, tree = jax.tree_util.tree_flatten(lay)
    leaves[0] = np.asarray(leaves[0]) + 1e-12
    assert tc.program_key("t", jax.tree_util.tree_unflatten(tree, leaves), empty, ()) != k1
    assert tc.program_key("t", aj.preset("orthogonal"), empty, ()) != k1
    assert tc.program_key("other", lay, empty, ()) != k1
    assert tc.program_key("t", object(), empty, ()) is None  # no content hash: no key


def test_a_passed_check_is_remembered_a_failed_one_never(cache):
    seen = {"n": 0}

    def check(x, bad):
        seen["n"] += 1
        if bad:
            raise ValueError("structure")
        return x

    tc.check_once(lambda x: check(x, False), jnp.ones(3), name="c", closure=1.0)
    tc.check_once(lambda x: check(x, False), jnp.ones(3), name="c", closure=1.0)
    assert seen["n"] == 1
    for _ in range(2):
        with pytest.raises(ValueError, match="structure"):
            tc.check_once(lambda x: check(x, True), jnp.ones(3), name="c", closure=2.0)
    assert seen["n"] == 3


def test_the_optimisers_loss_gradient_is_kept_and_equals_the_traced_one(cache, monkeypatch):
    """A `Problem` keeps its vmapped loss gradient: a fresh `Problem` of equal content (a new
    process's) loads it without tracing its loss or its structural check, and its values and
    gradients are those of the plain program; another design space is another program."""
    from atlasjax._optimize.constraints import Constraints
    from atlasjax._optimize.design import DesignSpace
    from atlasjax._optimize.objectives import DutyCycle, Objective
    from atlasjax._optimize.run import Problem

    def problem(elevation_deg=40.0):
        base = aj.thesis_atlas_params(gravity=(0.0, 0.0, -9.81))
        space = DesignSpace(base, free={"elevation": "tied", "tilt": "tied"})
        return Problem(space, Objective({"isotropy": 1.0, "xi": 0.5}, DutyCycle.default(3)),
                       Constraints())  # fmt: skip

    p1 = problem()
    X = jnp.stack([p1.space.initial_vector(), p1.space.initial_vector() + 0.01])
    c = jnp.asarray(p1.unit_coefficients())
    (v1, aux1), g1 = p1.value_and_grad(X, c)
    assert p1._vg.last == "exported"
    traced = {"n": 0}
    loss = Problem.loss

    def counting(self, x, coeffs):
        traced["n"] += 1
        return loss(self, x, coeffs)

    monkeypatch.setattr(Problem, "loss", counting)
    evaluate = Objective.evaluate
    monkeypatch.setattr(Objective, "evaluate", lambda s, p: (traced.update(n=traced["n"] + 1),
                                                            evaluate(s, p))[1])  # fmt: skip
    p2 = problem()
    (v2, aux2), g2 = p2.value_and_grad(X, c)
    assert p2._vg.last == "loaded" and traced["n"] == 0  # neither the check nor the loss traced
    monkeypatch.setattr(Problem, "loss", loss)
    monkeypatch.setattr(Objective, "evaluate", evaluate)
    (v0, aux0), g0 = jax.jit(jax.vmap(jax.value_and_grad(p1.loss, has_aux=True), (0, None)))(X, c)
    for a, b in ((v1, v0), (v2, v0), (g1, g0), (g2, g0), (aux2["terms"], aux0["terms"])):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-15)
    assert np.all(np.isfinite(np.asarray(g0))) and np.any(np.asarray(g0) != 0)
    p3 = problem()
    p3.space = DesignSpace(
        aj.thesis_atlas_params(gravity=(0.0, 0.0, -9.81), elevation_deg=35.0),
        free={"elevation": "tied", "tilt": "tied"},
    )
    p3.__init__(p3.space, p3.objective, p3.constraints)
    p3.value_and_grad(X, c)
    assert p3._vg.last == "exported"  # other base parameters: another program


def test_a_program_that_cannot_be_written_runs_as_plain_jit(cache, monkeypatch):
    """Without jax.export's serialiser (flatbuffers missing) or for a program it cannot
    serialise, the call is a plain `jax.jit`, with its numbers, and nothing is kept."""

    def no_serialiser(self, *a, **k):
        raise ImportError("Please install 'flatbuffers' in order to use Exported serialization")

    monkeypatch.setattr(jax.export.Exported, "serialize", no_serialiser)
    f, _ = _counted(np.ones(3))
    g = tc.cached_jit(f, name="t", closure=np.ones(3))
    np.testing.assert_allclose(g(*ARGS)["a"], jax.jit(f)(*ARGS)["a"], rtol=1e-15)
    assert g.last == "plain"
    assert not cache.exists() or not list(cache.glob("*.jaxexport"))


def test_lower_then_compile_makes_the_call_ready_in_both_modes(cache, monkeypatch):
    """`cached_jit.lower` traces (or loads) on the caller's thread and its `.compile()` makes
    the program of that call signature: the later call neither traces nor builds a program,
    with the cache on (kept programs) and off (plain `jax.jit`), and gives jit's numbers."""
    c = np.array([1.0, -2.0, 0.5])
    ref = jax.jit(_counted(c)[0])(*ARGS)
    for mode in ("kept", "loaded", "off"):
        if mode == "off":
            jax.config.update("jax_compilation_cache_dir", None)
        f, calls = _counted(c)
        g = tc.cached_jit(f, name="t", closure=c)
        lowered = g.lower(*ARGS)
        assert lowered is not None and calls["n"] == (0 if mode == "loaded" else 1)
        lowered.compile()
        if mode != "off":
            assert g.lower(*ARGS) is None  # already made ready

        def refuse(*a, **k):
            raise AssertionError("the call built its program again")

        monkeypatch.setattr(tc.cached_jit, "_program", refuse)
        out = g(*ARGS)
        monkeypatch.undo()
        assert calls["n"] == (0 if mode == "loaded" else 1)  # not traced by the call
        for a, b in zip(jax.tree_util.tree_leaves(out), jax.tree_util.tree_leaves(ref)):
            np.testing.assert_allclose(a, b, rtol=1e-15, atol=0)


def test_a_kept_array_is_loaded_and_equals_the_computed_one(cache, monkeypatch):
    """The optimiser's scrambled Halton points: scipy's, computed once with the cache on and
    then read back (the second call does not compute); other parts are another array; with
    the cache off they are computed every time."""
    from scipy.stats import qmc

    from atlasjax._optimize.design import scrambled_halton

    ref = qmc.Halton(d=4, scramble=True, seed=3).random(5)
    np.testing.assert_array_equal(scrambled_halton(4, 5, 3), ref)
    assert len(list(cache.glob("halton-*.npy"))) == 1

    def refuse(*a, **k):
        raise AssertionError("computed again")

    monkeypatch.setattr(qmc, "Halton", refuse)
    np.testing.assert_array_equal(scrambled_halton(4, 5, 3), ref)  # read, not computed
    with pytest.raises(AssertionError, match="computed again"):
        scrambled_halton(4, 5, 4)  # another seed: another array
    jax.config.update("jax_compilation_cache_dir", None)
    with pytest.raises(AssertionError, match="computed again"):
        scrambled_halton(4, 5, 3)  # cache off: computed every time
