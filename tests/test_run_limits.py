"""`aj.simulate` itself refuses runs out of reach and flags unresolved roller passes (the
config layer's checks, `tests/test_config.py`, apply the same rules before a file is built)."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import atlasjax as aj
from atlasjax._limits import MIN_STEPS_PER_PASS

DT = 2.5e-4
N_ROLLERS = 14.0  # the thesis orthogonal case


def _limit_speed(dt=DT, n=N_ROLLERS):
    """|ω| at which one roller pass takes exactly MIN_STEPS_PER_PASS steps of dt."""
    return 2 * math.pi / (n * dt * MIN_STEPS_PER_PASS)


def test_simulate_refuses_a_run_out_of_reach_naming_t1():
    p = aj.thesis_orthogonal_params()
    d = aj.constant_speed_drive([0.1, 1.2, 0.3])
    # 1e9 s at 0.25 ms: 4e12 fine steps, over the 1e11 a run may take; refused while
    # tracing (before XLA sees a program), also under jit and without the history
    with pytest.raises(ValueError, match=r"`t1` = 1e\+09 s asks for 4e\+12 steps"):
        aj.simulate(p, d, 1e9)
    with pytest.raises(ValueError, match=r"`t1` = 1e\+09 s asks for 4e\+12 steps"):
        jax.jit(lambda p_: aj.simulate(p_, d, 1e9, save_history=False).peak_displacement_m)(p)


def test_simulate_refuses_a_run_beyond_the_memory_limit(monkeypatch):
    p = aj.thesis_orthogonal_params()
    d = aj.constant_speed_drive([0.1, 1.2, 0.3])
    # 1 s with the history: 4000 steps, 100 samples, about 2.7e4 B of the calibrated model
    monkeypatch.setenv("ATLASJAX_MEMORY_LIMIT_BYTES", "1e4")
    with pytest.raises(ValueError, match=r"`t1` = 1 s asks for 4000 steps .*more than the 10 kB"):
        aj.simulate(p, d, 1.0)
    monkeypatch.setenv("ATLASJAX_MEMORY_LIMIT_BYTES", "1e6")
    # within the limit the run is traced (eval_shape: traced, not run)
    out = jax.eval_shape(lambda: aj.simulate(p, d, 1.0, save_history=False).status)
    assert out.shape == ()


@pytest.mark.parametrize("recurrence", ["sequential", "blocked"])
def test_simulate_flags_unresolved_roller_passes_per_member(recurrence):
    """Speed drives: status 5 exactly when the fastest wheel's roller pass takes fewer than
    MIN_STEPS_PER_PASS steps; the numbers are the closed form n |ω| / 2π and 1 / (f dt);
    in a batch only the unresolved member is flagged."""
    p = aj.thesis_orthogonal_params(contact_damping=8500.0)
    w_lim = _limit_speed()
    speeds = jnp.array([[0.1, 1.2, 0.3], [0.0, 0.999 * w_lim, 0.0], [0.0, 0.0, -1.001 * w_lim]])

    def run(w):
        r = aj.simulate(
            p,
            aj.constant_speed_drive(w),
            0.02,
            dt=DT,
            substeps=40,
            save_history=False,
            recurrence=recurrence,
        )
        return r.status, r.roller_pass_hz, r.steps_per_roller_pass

    status, f, per = jax.jit(jax.vmap(run))(speeds)
    f_exp = N_ROLLERS * np.max(np.abs(np.asarray(speeds)), 1) / (2 * np.pi)
    np.testing.assert_allclose(f, f_exp, rtol=1e-12)
    np.testing.assert_allclose(per, 1 / (f_exp * DT), rtol=1e-12)
    assert status.tolist() == [0, 0, int(aj.Status.UNRESOLVED)]


def test_simulate_flags_unresolved_roller_passes_in_torque_mode():
    """Torque drives: the wheels speed up during the run; the reported pass rate is the
    fastest over the macro steps (= the history's), and the status flips only for a run
    long enough to pass the limit."""
    p = aj.thesis_orthogonal_params(eta=0.0, rigid_contact=True, rigid_mount=True)
    d = aj.constant_torque_drive(jnp.array([0.5, 1.0, 1.5]))
    dt = 1e-3
    w_lim = _limit_speed(dt)
    short = jax.jit(lambda p_: aj.simulate(p_, d, 0.5, dt=dt, substeps=20))(p)
    w = np.abs(np.asarray(short.trajectory.wheel_speeds))
    assert w.max() > 0 and np.argmax(w.max(1)) == w.shape[0] - 1  # still speeding up
    np.testing.assert_allclose(short.roller_pass_hz, N_ROLLERS * w.max() / (2 * np.pi), rtol=1e-12)
    assert w.max() < w_lim and int(short.status) == 0
    # the speeds grow linearly: a run long enough to pass w_lim is flagged
    t_long = 1.2 * 0.5 * w_lim / w.max()
    long = jax.jit(lambda p_: aj.simulate(p_, d, t_long, dt=dt, substeps=20, save_history=False))(p)
    assert float(long.steps_per_roller_pass) < MIN_STEPS_PER_PASS
    assert int(long.status) == aj.Status.UNRESOLVED


def test_wheels_at_rest_resolve_every_roller_pass():
    """No roller passes at all (the wheels rest): infinitely many steps per pass, status ok
    (the gradient at rest stays finite: test_simulate.py::test_gradient_finite_at_rest_and_t0)."""
    d0 = aj.constant_speed_drive([0.0, 0.0, 0.0])
    r = jax.jit(lambda p_: aj.simulate(p_, d0, 0.05, dt=1e-3, substeps=10, save_history=False))(
        aj.thesis_orthogonal_params()
    )
    assert float(r.roller_pass_hz) == 0.0 and math.isinf(float(r.steps_per_roller_pass))
    assert int(r.status) == 0


def test_simulate_refuses_a_step_longer_than_the_run():
    """dt > t1 is a structural error naming both (it overflowed the Hermite basis at
    dt = 1e300 before, and at ordinary values ran one step past t1)."""
    p = aj.thesis_orthogonal_params()
    drive = aj.constant_speed_drive(jnp.array([0.1, 1.2, 0.3]))
    for dt in (0.2, 1e300):
        with pytest.raises(ValueError, match=r"`dt` = .* must not exceed `t1` = 0.1 s"):
            aj.simulate(p, drive, 0.1, dt=dt)
