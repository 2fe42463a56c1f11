"""Unit quaternions for the sphere attitude (eq. 2.21), scalar-first q = (w, x, y, z).

q maps body to inertial coordinates; Ω is the angular velocity in the inertial frame, so
q̇ = ½ (0, Ω) ∘ q (eq. 2.21, Hamilton product).
"""

from __future__ import annotations

import jax.numpy as jnp

from ._metrics import safe_norm


def quat_mul(p, q):
    """Hamilton product p ∘ q (broadcasts over leading axes)."""
    pw, px, py, pz = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    qw, qx, qy, qz = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return jnp.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


def quat_conj(q):
    return q * jnp.array([1.0, -1.0, -1.0, -1.0], dtype=q.dtype)


def quat_derivative(q, Omega):
    """q̇ = ½ (0, Ω) ∘ q (eq. 2.21)."""
    zero = jnp.zeros(Omega.shape[:-1] + (1,), Omega.dtype)
    return 0.5 * quat_mul(jnp.concatenate([zero, Omega], -1), q)


def quat_exp(v):
    """exp of the pure quaternion (0, v): (cos|v|, sin|v| v/|v|), smooth at v = 0."""
    th = safe_norm(v)
    small = th < 1e-8
    ths = jnp.where(small, 1.0, th)
    sinc = jnp.where(small, 1.0 - th**2 / 6.0, jnp.sin(ths) / ths)
    return jnp.concatenate([jnp.cos(th)[..., None], sinc[..., None] * v], -1)


def quat_step(q, Omega, dt):
    """Advance q by a constant inertial-frame Ω over dt exactly: exp(½ Ω dt) ∘ q; unit-norm."""
    return quat_mul(quat_exp(0.5 * dt * Omega), q)


def quat_to_matrix(q):
    """Rotation matrix (body → inertial) of a unit quaternion."""
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return jnp.stack(
        [
            jnp.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            jnp.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            jnp.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def angular_velocity_from_quat(q, q_dot):
    """Invert eq. 2.21: Ω = 2 (q̇ ∘ q*) vector part (inertial frame)."""
    return 2.0 * quat_mul(q_dot, quat_conj(q))[..., 1:]
