"""Motion commands (inverse kinematics along trajectories) and attitude integration.

- From a desired attitude trajectory q(t): Ω(t) = 2 (q̇ ∘ q*)_vec (eq. 2.21 inverted), then
  ω(t) = J⁻¹ Ω(t) (eq. 2.23).
- Forward: integrate q̇ = ½ Ω ∘ q (eq. 2.21) with the exponential-midpoint rule, which keeps
  q exactly unit and is second-order accurate.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ._kinematics import forward_kinematics, inverse_jacobian
from ._layout import Layout
from ._quaternion import angular_velocity_from_quat, quat_step


def angular_velocity_from_attitude(q_fn, t):
    """Ω(t) [rad/s] of a differentiable attitude trajectory `q_fn(t) -> (4,)` (any norm)."""

    def unit_q(s):
        q = q_fn(s)
        return q / jnp.sqrt(jnp.sum(q * q))

    q, q_dot = jax.jvp(unit_q, (t,), (jnp.ones_like(t),))
    return angular_velocity_from_quat(q, q_dot)


def wheel_speeds_from_attitude(layout: Layout, q_fn, ts):
    """Wheel-speed commands ω(tₖ) (time, wheels) that make the sphere follow q(t) (eq. 2.23)."""
    Om = jax.vmap(lambda t: angular_velocity_from_attitude(q_fn, t))(jnp.asarray(ts))
    return Om @ inverse_jacobian(layout).T


def wheel_speeds_from_angular_velocity(layout: Layout, Omega_ts):
    """Wheel-speed commands for sampled Ω(tₖ) (time, 3) → (time, wheels) (eq. 2.23)."""
    return jnp.asarray(Omega_ts) @ inverse_jacobian(layout).T


def integrate_attitude(q0, Omega_ts, ts):
    """Integrate q̇ = ½ Ω ∘ q (eq. 2.21) through samples Ω(tₖ) (time, 3) at times `ts`.

    Uses q_{k+1} = exp(½ Ω̄ₖ Δtₖ) ∘ qₖ with Ω̄ₖ the midpoint average (second order; exact for
    constant Ω). **Returns** q (time, 4), unit to round-off.
    """
    ts = jnp.asarray(ts)
    Om = jnp.asarray(Omega_ts)
    q0 = jnp.asarray(q0, dtype=Om.dtype)

    def step(q, inp):
        om_mid, dt = inp
        qn = quat_step(q, om_mid, dt)
        return qn, qn

    om_mid = 0.5 * (Om[1:] + Om[:-1])
    _, qs = jax.lax.scan(step, q0, (om_mid, jnp.diff(ts)))
    return jnp.concatenate([q0[None], qs], 0)


def attitude_from_wheel_speeds(layout: Layout, q0, wheel_speeds_ts, ts):
    """Forward direction: sampled wheel speeds (time, wheels) → Ω(t) (time, 3) and q(t)."""
    Om = jax.vmap(lambda w: forward_kinematics(layout, w))(jnp.asarray(wheel_speeds_ts))
    return Om, integrate_attitude(q0, Om, ts)
