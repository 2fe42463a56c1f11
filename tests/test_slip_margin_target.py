"""The slip-margin term as a requirement: with `target_n`, a margin above the target earns
nothing, so the optimiser cannot buy margin by wedging the sphere between low contacts."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import pytest

import atlasjax as aj
from atlasjax._optimize.design import DesignSpace
from atlasjax._optimize.objectives import DutyCycle, Objective, slip_margin_term

TAU = 0.5  # the term's default temperature [N]


def _params():
    return aj.thesis_atlas_params(gravity=(0.0, 0.0, -9.81))


def test_target_far_below_saturates_and_has_no_gradient():
    duty = DutyCycle.default(3, directions=6)
    p = _params()
    free, d = slip_margin_term(p, duty)
    m = float(d["slip_margin_min"])
    assert m > 5.0  # the Atlas layout holds at the default duty cycle
    t = m - 60 * TAU
    val, _ = slip_margin_term(p, duty, target_n=t)
    # soft-min over the margins and the target, the target weighing 1/(wheels + 1) of the
    # total: far below the margins it is t − τ ln(1/(n+1)) up to exp(−60)
    assert float(val) == pytest.approx(t + TAU * math.log(4.0), abs=1e-9)

    space = DesignSpace(p, free={"elevation": "tied"})
    x0 = jnp.asarray(space.initial_vector())
    # jitted: an eager gradient dispatches op by op (docs/testing.md)
    g = jax.jit(jax.grad(lambda x: slip_margin_term(space.to_params(x), duty, target_n=t)[0]))(x0)
    g_free = jax.jit(jax.grad(lambda x: slip_margin_term(space.to_params(x), duty)[0]))(x0)
    g, g_free = float(g[0]), float(g_free[0])
    assert abs(g_free) > 1.0  # without a target, moving the contacts earns margin
    assert abs(g) < 1e-12 * abs(g_free)


def test_target_far_above_is_the_free_term_shifted():
    duty = DutyCycle.default(3, directions=6)
    p = _params()
    free, _ = slip_margin_term(p, duty)
    val, _ = slip_margin_term(p, duty, target_n=float(free) + 60 * TAU)
    # the margins keep n/(n+1) of the weight: −τ ln(n/(n+1)) above the free soft-min
    assert float(val) == pytest.approx(float(free) + TAU * math.log(4.0 / 3.0), abs=1e-9)


def test_bad_target_and_option_names():
    duty = DutyCycle.default(3, directions=6)
    with pytest.raises(ValueError, match="target_n"):
        slip_margin_term(_params(), duty, target_n=float("nan"))
    Objective({"slip_margin": 1.0}, duty, {"slip_margin": {"target_n": 10.0}})  # accepted
    with pytest.raises(ValueError, match="target"):
        Objective({"slip_margin": 1.0}, duty, {"slip_margin": {"target": 10.0}})
