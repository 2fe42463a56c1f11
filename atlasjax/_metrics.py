"""Transmission metrics (thesis §4.2): transfer ratio ι (eq. 4.7) and transmission
effectiveness ξ (eq. 4.8), plus a safe vector norm.
"""

from __future__ import annotations

import jax.numpy as jnp

from ._kinematics import forward_kinematics
from ._layout import Layout


def safe_norm(x, axis=-1):
    """Euclidean norm with a finite (zero) gradient at the zero vector (double-where)."""
    ss = jnp.sum(x * x, axis=axis)
    pos = ss > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, ss, 1.0)), 0.0)


def transfer_ratio(layout: Layout, wheel_speeds, Omega=None):
    """ι = |Ω| / |ω| (eq. 4.7); 0 when all wheels are stopped."""
    w = jnp.asarray(wheel_speeds)
    if Omega is None:
        Omega = forward_kinematics(layout, w)
    nw = safe_norm(w)
    pos = nw > 0
    return jnp.where(pos, safe_norm(Omega) / jnp.where(pos, nw, 1.0), 0.0)


def transmission_effectiveness(layout: Layout, wheel_speeds, Omega=None):
    """ξ = (R / r) ι (eq. 4.8), with r the mean wheel radius (identical wheels in the thesis)."""
    r = jnp.mean(layout.wheel_radii)
    return layout.sphere_radius / r * transfer_ratio(layout, wheel_speeds, Omega)
