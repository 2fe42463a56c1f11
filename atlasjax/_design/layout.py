"""A candidate's layout from the converged optimiser (`[spec.choices] layout = "optimized"`).

The closed-form ring (`envelope.isotropic_layout`) is the optimum of the kinematic
isotropy term, not of what the design sizes. Here every wheel's azimuth, latitude and tilt
is free (wheel 0's azimuth stays: turning the whole layout about the vertical changes
nothing under a vertical gravity), and `optimize`'s L-BFGS with its stopping rule and
multi-start (the ring is start 0) minimises the **tail of the motor torque the parts
need** over a fixed sample of parts from the tolerance model (common random numbers, so
the loss is a deterministic function of the layout):

- each part's critical preload P* (`sizing.critical_preload`) is smoothed: the largest
  lower end of its slip inequalities and 0, by a log-sum-exp at `PRELOAD_TEMPERATURE_N`;
- its torque T*(P*) (`sizing.torque_and_speed`, eq. 3.39) likewise, at
  `TORQUE_TEMPERATURE_N_M`, with |T| smoothed at 10⁻⁶ N m;
- the loss is the entropic tail of the `LAYOUT_PARTS` parts' torques (`layout_loss`) at
  a temperature of `TAIL_TEMPERATURE` of their mean at the ring: the parts that size the
  motor count most, and the loss stays smooth.

Why the torque and not the preload (docs/design.md): a preload minimiser wedges the
sphere between wheels near the equator, where gravity alone presses them hard (there a
ring of three carries several times the isotropic ring's normal force, and the nominal part
needs no preload at all); the preload it saves is paid in bearing load and rolling
resistance, which the torque prices (Nᵢ l_r) and the preload does not. The optimiser's
constraints hold as in `atlasjax optimize` (wheel separation, every wheel carrying at
least 10 % of the weight share, σ_min of the Jacobian ≥ 0.2). The design then sizes both
layouts, the ring and the optimum, under the tolerances (`study.size_candidate`) and keeps
the one better by `rank_by`.
"""

from __future__ import annotations

import time

import jax
import jax.numpy as jnp
import numpy as np

from .._layout import layout_angles
from .._montecarlo.model import UncertaintyModel
from .._optimize.constraints import Constraints
from .._optimize.design import DesignSpace
from .._optimize.objectives import DutyCycle, Objective
from .._optimize.run import OptimizeConfig, Problem, optimize
from .._params import PlatformParams
from . import sizing
from .envelope import Envelope, preload_direction

#: parts of the fixed sample the layout loss is taken over (seed `spec.seed` + 1)
LAYOUT_PARTS = 128
#: the entropic tail's temperature, as a fraction of the ring's mean part torque
TAIL_TEMPERATURE = 0.02
#: log-sum-exp temperatures of the smoothed critical preload [N] and torque [N m]
PRELOAD_TEMPERATURE_N = 0.5
TORQUE_TEMPERATURE_N_M = 0.01
#: the optimiser: L-BFGS from the ring and one Halton start, `optimize`'s stopping rule
#: (20-100 s a candidate on 2 cores for the built-in envelope's 210 cases)
LAYOUT_CONFIG = OptimizeConfig(method="lbfgs", steps=300, num_starts=2, gtol=1e-6, ftol=1e-7)


def smooth_critical_preload(params: PlatformParams, loads: sizing.PartLoads, temperature):
    """A smooth upper surrogate of P* (`sizing.critical_preload` without its feasibility
    test): the log-sum-exp at `temperature` [N] of 0 and the lower ends of the slip
    inequalities; within temperature · log(count) of max(0, max lower end)."""
    coef, rhs = (x.ravel() for x in sizing.slip_inequalities(params, loads))
    pos = coef > 1e-9
    lo = jnp.where(pos, rhs / jnp.where(pos, coef, 1.0), -1e9)
    x = jnp.concatenate([lo, jnp.zeros(1, dtype=lo.dtype)])
    return temperature * jax.nn.logsumexp(x / temperature)


def smooth_torque(params: PlatformParams, loads: sizing.PartLoads, preload, temperature):
    """A smooth surrogate of T* (`sizing.torque_and_speed`) at `preload` [N]."""
    N = jax.nn.softplus((loads.Ng + preload * loads.nc) / 1e-3) * 1e-3
    T = sizing.wheel_torques_at(params, loads, preload, N)
    mag = jnp.sqrt(T * T + 1e-12) + params.layout.wheel_radii * loads.e
    return temperature * jax.nn.logsumexp(mag.ravel() / temperature)


def part_torques(params: PlatformParams, spreads, env: Envelope, U):
    """(parts,) [N m]: each part's smoothed torque T*(P*) (module docstring), the parts of
    standard variates `U` (parts, draws) applied to `params`."""
    model = UncertaintyModel(params, tuple(spreads))
    u = preload_direction(params.layout)

    def one(ui):
        p = model.apply(ui)
        loads = sizing.part_loads(p, env, u)
        P = smooth_critical_preload(p, loads, PRELOAD_TEMPERATURE_N)
        return smooth_torque(p, loads, P, TORQUE_TEMPERATURE_N_M)

    return jax.vmap(one)(U)


def layout_loss(spreads, env: Envelope, U, temperature):
    """`fn(params) -> scalar` [N m]: the entropic tail of the parts' torques,
    τ log((1/m) Σᵢ exp(Tᵢ/τ)), at `temperature` τ [N m]: between their mean and their
    largest, weighting each part by exp(Tᵢ/τ), so the parts that size the motor count
    most. It is smooth in the layout (a top-k mean over the sorted torques has a kink
    wherever two parts swap ranks, which stalled L-BFGS on it)."""

    def fn(params):
        T = part_torques(params, spreads, env, U)
        return temperature * (jax.nn.logsumexp(T / temperature) - jnp.log(T.shape[0]))

    return fn


def optimise_layout(
    nominal: PlatformParams,
    spreads,
    spec,
    config: OptimizeConfig | None = None,
    parts: int = LAYOUT_PARTS,
):
    """The optimised layout of a candidate (module docstring), over `parts` parts.

    **Returns:** `(params, info)`: the optimum's platform (the nominal's other values), and
    {reason, steps, starts, distinct optima, losses at the ring and the optimum, the
    optimum's penalty, wall time} for the design sheet."""
    t0 = time.perf_counter()
    config = config or LAYOUT_CONFIG
    n = nominal.num_wheels
    model = UncertaintyModel(nominal, tuple(spreads))
    key = jax.random.PRNGKey(spec.seed + 1)
    U = jax.vmap(lambda i: model.draw(key, i))(jnp.arange(parts))
    tau = TAIL_TEMPERATURE * float(jnp.mean(part_torques(nominal, spreads, spec.envelope, U)))
    space = DesignSpace(
        nominal,
        free={"azimuth": list(range(1, n)), "elevation": "all", "tilt": "all"},
    )
    obj = Objective(
        {"torque_tail": 1.0},
        DutyCycle.default(n, directions=6),
        custom_terms={"torque_tail": layout_loss(spreads, spec.envelope, U, tau)},
    )
    problem = Problem(space, obj, Constraints())
    res = optimize(problem, config)
    info = {
        "method": config.method,
        "reason": res.reason,
        "steps": int(res.num_steps),
        "num_starts": int(config.num_starts),
        "distinct_optima": len(res.optima),
        "best_start": int(res.best_start),
        "parts": parts,
        "tail_temperature_n_m": tau,
        "loss_ring_n_m": float(res.terms_before["torque_tail"]),
        "loss_optimum_n_m": float(res.terms_after["torque_tail"]),
        "penalty": float(res.penalty_after),
        "wall_s": time.perf_counter() - t0,
    }
    return res.params, info


def layout_table(params: PlatformParams) -> list[dict]:
    """Per wheel: azimuth, latitude and tilt [deg] of a layout (the design sheet's)."""
    az, lat, tilt = (np.degrees(np.asarray(a)) for a in layout_angles(params.layout))
    return [
        {"azimuth_deg": float(a), "latitude_deg": float(b), "tilt_deg": float(c)}
        for a, b, c in zip(az, lat, tilt)
    ]
