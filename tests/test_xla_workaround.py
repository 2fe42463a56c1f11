"""The guard against jaxlib 0.10.x's batched-LAPACK deadlock (atlasjax/_xla_workaround.py).

The reproduction: two independent batched 12x12 solves of 2048 members in one jitted
function. On an affected jaxlib with a thread pool of two or more threads it stops (0 % CPU)
without the guard; with it, it finishes. Each runs in a subprocess with a timeout, because
XLA reads its flags once per process.
"""

import os
import subprocess
import sys
import textwrap

import jaxlib
import pytest

from atlasjax import _xla_workaround as guard

REPRO = textwrap.dedent(
    """
    import atlasjax  # applies the guard (or not, per ATLASJAX_XLA_GUARD)
    import jax, jax.numpy as jnp

    def f(a):
        x1 = jnp.linalg.solve(a + jnp.eye(12), jnp.ones(12))
        x2 = jnp.linalg.solve(a + 2.0 * jnp.eye(12), jnp.ones(12))
        return x1.sum() + x2.sum()

    g = jax.jit(jax.vmap(f))
    for i in range(40):
        a = jax.random.normal(jax.random.key(i), (2048, 12, 12))
        g(a).block_until_ready()
    print("finished", atlasjax.xla_guard_status()["applied"])
    """
)

AFFECTED_HERE = guard.affected(jaxlib.__version__) and (os.cpu_count() or 1) >= 2


def _run(env_extra, timeout):
    env = dict(os.environ)
    env.pop("XLA_FLAGS", None)
    env.update(env_extra)
    return subprocess.run(
        [sys.executable, "-c", REPRO], env=env, capture_output=True, text=True, timeout=timeout
    )


def test_batched_solves_finish_with_the_guard():
    # 40 calls take about a second; 240 s leaves room for a loaded CI machine and would only
    # be reached by the deadlock
    r = _run({}, timeout=240)
    assert r.returncode == 0, r.stderr[-2000:]
    assert r.stdout.split()[0] == "finished"
    assert r.stdout.split()[1] == str(guard.affected(jaxlib.__version__))


@pytest.mark.slow
@pytest.mark.skipif(not AFFECTED_HERE, reason="needs an affected jaxlib and >= 2 cores")
def test_the_reproduction_deadlocks_without_the_guard():
    """Proves that the test above can fail: without the guard the same program stops."""
    with pytest.raises(subprocess.TimeoutExpired):
        _run({"ATLASJAX_XLA_GUARD": "0"}, timeout=45)


def test_affected_releases():
    assert guard.affected("0.10.2") and guard.affected("0.10.0") and guard.affected("0.11.0")
    assert not guard.affected("0.9.2") and not guard.affected("0.11.2")
    assert not guard.affected("0.12.0.dev20270101")


def test_the_guard_respects_user_flags_and_the_opt_out(monkeypatch):
    monkeypatch.setattr(guard, "_state", dict(guard._state))  # this process's status stays
    monkeypatch.setenv("XLA_FLAGS", "--xla_cpu_enable_concurrency_optimized_scheduler=true")
    assert guard.apply() is False
    assert "user" in guard.xla_guard_status()["reason"]
    monkeypatch.setenv("XLA_FLAGS", guard.FLAG)
    assert guard.apply() is True
    monkeypatch.delenv("XLA_FLAGS")
    monkeypatch.setenv("ATLASJAX_XLA_GUARD", "0")
    assert guard.apply() is False and "ATLASJAX_XLA_GUARD" in guard.xla_guard_status()["reason"]


def test_the_guard_is_on_in_this_process():
    """The suite itself runs with the guard (conftest imports atlasjax before any compile)."""
    if guard.affected(jaxlib.__version__):
        assert guard.FLAG in os.environ.get("XLA_FLAGS", "").split() or (
            "user" in guard.xla_guard_status()["reason"]
        )
