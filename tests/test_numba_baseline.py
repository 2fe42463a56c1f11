"""The benchmark's compiled-loop baseline (benchmarks/_numba_loop.py) is the simulator's own
discretisation: on the same fine step it gives the simulator's peaks."""

import jax.numpy as jnp
import numpy as np
import pytest

import atlasjax as aj

numba = pytest.importorskip("numba")


def test_the_loop_is_the_simulators_first_order_hold():
    from atlasjax._reproduce._common import profile_kw
    from benchmarks._numba_loop import model_arrays, run_member

    p = aj.thesis_orthogonal_params(
        contact_damping=8500.0, **profile_kw(aj.thesis_orthogonal_params)
    )
    w = np.array([0.1, 1.2, 0.3])
    h, t1 = 1e-4, 0.3
    res = aj.simulate(p, aj.constant_speed_drive(jnp.asarray(w)), t1, dt=h, substeps=1)
    peak, elastic = run_member(model_arrays(p), w, h, t1)
    np.testing.assert_allclose(peak, float(res.peak_displacement_m), rtol=1e-9)
    np.testing.assert_allclose(elastic, float(res.peak_elastic_displacement_m), rtol=1e-9)
    # and a coarser step moves the peaks: the comparison can fail
    coarse = run_member(model_arrays(p), w, 4e-4, t1)
    assert abs(coarse[1] / elastic - 1) > 1e-6
