"""What a specification asks of a platform: the motion envelope and the candidate layouts.

**The envelope** is quasi-static: a set of load cases (Ω, Ω̇), every sphere speed
Ω = |Ω| d_j paired with every acceleration Ω̇ = |Ω̇| d_k (the sphere may accelerate about
any axis while it turns about any other), and the accelerations from rest (Ω = 0). Each
case is a rigid-body state of eqs. 3.39-3.40; the attitude is the identity (the inertia
[I_s] is taken about the centre, isotropic unless the file says otherwise).

**The layouts** are closed-form: n wheels equally spaced in azimuth below the equator at
latitude −θ, actuation along the local east, roller angle α. Their kinematic rows
Ω̂ᵢ + cot α v̂ᵢ (eq. 2.118) have Σ aᵢaᵢᵀ = n/2 (sin²θ + cot²α)(e_x e_xᵀ + e_y e_yᵀ) +
n cos²θ e_z e_zᵀ for any n ≥ 3, so the Jacobian is isotropic (condition number 1, the
optimum of the optimiser's `isotropy` term) at sin²θ = (2 − cot²α)/3: θ = 54.74° for
standard wheels (α = 90°), 35.26° for Mecanum wheels (α = 45°).
"""

from __future__ import annotations

import itertools
import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._custom_types import Array
from .._layout import Layout, contact_frame

#: Roller angle α [deg] of each wheel type a specification may choose.
WHEEL_TYPES = {"standard": 90.0, "mecanum": 45.0}


def cube_directions(count: int = 26) -> np.ndarray:
    """Unit directions of a cube's faces (6), faces and corners (14), or faces, edges and
    corners (26)."""
    if count not in (6, 14, 26):
        raise ValueError(f"`directions` must be 6, 14 or 26, got {count}.")
    nnz = {6: (1,), 14: (1, 3), 26: (1, 2, 3)}[count]
    pts = [np.array(p, float) for p in itertools.product((-1, 0, 1), repeat=3)]
    pts = [p for p in pts if int(np.count_nonzero(p)) in nnz]
    return np.array([p / np.linalg.norm(p) for p in pts])


class Envelope(eqx.Module):
    """Load cases (C of them): sphere angular velocity Ω [rad/s] and acceleration Ω̇
    [rad/s²] (C, 3), inertial frame; `com_offset_max` [m]: the payload's centre of mass
    lies anywhere within this distance of the sphere centre (the sphere turns without
    limit, so the offset takes every direction)."""

    omega: Array
    omega_dot: Array
    com_offset_max: Array

    @property
    def num_cases(self) -> int:
        return int(self.omega.shape[0])


def motion_envelope(speed, acceleration, directions, com_offset_max=0.0) -> Envelope:
    """Every Ω = `speed` d_j with every Ω̇ = `acceleration` d_k, and Ω̇ = `acceleration` d_k
    from rest, over the unit `directions` (D, 3): D² + D cases."""
    d = np.asarray(directions, dtype=float)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    om = np.concatenate([np.repeat(speed * d, len(d), 0), np.zeros_like(d)])
    omd = np.concatenate([np.tile(acceleration * d, (len(d), 1)), acceleration * d])
    return Envelope(jnp.asarray(om), jnp.asarray(omd), jnp.asarray(float(com_offset_max)))


def isotropic_latitude(roller_angle_deg: float) -> float:
    """Latitude −θ [rad] of the isotropic equally spaced layout (module docstring).

    **Raises:** `ValueError` when no latitude is isotropic (cot²α ≥ 2)."""
    cot2 = 1.0 / math.tan(math.radians(roller_angle_deg)) ** 2
    s2 = (2.0 - cot2) / 3.0
    if not 0.0 < s2 < 1.0:
        raise ValueError(f"no isotropic latitude for roller angle {roller_angle_deg} deg.")
    return -math.asin(math.sqrt(s2))


def isotropic_layout(
    num_wheels: int, wheel_type: str, *, sphere_radius: float, wheel_radius: float
) -> Layout:
    """n wheels of `wheel_type` at azimuths 360°·i/n, the isotropic latitude, tilt 0."""
    if wheel_type not in WHEEL_TYPES:
        raise ValueError(f"unknown wheel type {wheel_type!r}; choose from {list(WHEEL_TYPES)}.")
    if num_wheels < 3:
        raise ValueError(f"a layout needs at least 3 wheels, got {num_wheels}.")
    alpha = WHEEL_TYPES[wheel_type]
    az = jnp.arange(num_wheels, dtype=float) * (2 * math.pi / num_wheels)
    lat = jnp.full((num_wheels,), isotropic_latitude(alpha))
    Rh, vh = contact_frame(az, lat, jnp.zeros(num_wheels))
    return Layout.from_vectors(
        Rh,
        vh,
        sphere_radius=sphere_radius,
        wheel_radii=wheel_radius,
        roller_angles=math.radians(alpha),
    )


def preload_direction(layout: Layout) -> Array:
    """û = Σ R̂ᵢ / |Σ R̂ᵢ|: the preload presses the sphere onto its wheels (the default
    direction of `preload_response`)."""
    s = jnp.sum(layout.contact_dirs, 0)
    return s / jnp.linalg.norm(s)
