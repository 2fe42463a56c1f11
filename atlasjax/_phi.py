"""The matrix exponential and its first two φ-functions for the exact first-order-hold step.

For a step h of Ẋ = A X + (inputs), the exact discretisation needs

    Φ  = e^{Ah},   Γ₁ = ∫₀ʰ e^{Aσ} dσ = h φ₁(Ah),   Γ₂ = ∫₀ʰ e^{A(h−τ)} τ dτ = h² φ₂(Ah),

with φ₁(X) = Σ X^k/(k+1)!, φ₂(X) = Σ X^k/(k+2)!. They are the blocks of the exponential of
Van Loan's 3N × 3N block matrix [[Ah, hI, 0], [0, 0, hI], [0, 0, 0]]; this module computes
them in N × N arithmetic instead, by scaling and *modified* squaring (Skaflestad & Wright,
"The scaling and modified squaring method for matrix functions related to the exponential",
Appl. Numer. Math. 59, 2009):

1. scale: h₀ = h / 2^s with ‖A h₀‖₁ ≤ θ = 1/2;
2. Taylor series of degree 14 at h₀ (truncation error θ¹⁵/15! ≈ 2·10⁻¹⁷ relative);
3. s doublings of the step, exact identities of the three integrals:

       Φ(2h) = Φ(h)²,  Γ₁(2h) = Γ₁(h) + Φ(h) Γ₁(h),  Γ₂(2h) = Γ₂(h) + Φ(h) Γ₂(h) + h Γ₁(h).

Why not `jax.scipy.linalg.expm` of the block matrix: under `vmap` (every Monte Carlo or
batch member has its own model) its `switch` over five Padé orders and its conditional
squarings become selects, so each member computes all five Padé approximants and all 16
squarings of a 36 × 36 matrix (about 36 products of 36 × 36, ≈ 970 products of 12 × 12),
against 13 + 3·s products of 12 × 12 here (s ≈ 11 for the Monte Carlo study's step). The
result agrees with SciPy's `expm` of the block matrix to ~1e-14 (tests/test_phi.py).

Pure, jit/vmap-able, differentiable in both modes (a `scan` over the doublings, each a
`cond`, so a single call skips the doublings it does not need).
"""

from __future__ import annotations

import math

import jax.numpy as jnp
from jax import lax

#: scaled norm bound ‖A h₀‖₁ ≤ THETA and the Taylor degree that makes its truncation error
#: THETA^(DEGREE+1)/(DEGREE+1)! < 2^-53 (0.5^15/15! = 2.3e-17)
THETA = 0.5
DEGREE = 14
#: most doublings: ‖A h‖₁ up to THETA · 2^MAX_DOUBLINGS ≈ 8·10⁶ (beyond it: NaN, like
#: `jax.scipy.linalg.expm` beyond its `max_squarings`, so the member's status reports it)
MAX_DOUBLINGS = 24


def phi_step(A, h):
    """(Φ, Γ₁, Γ₂) of the exact step h of Ẋ = A X + ... (module docstring).

    **Arguments:** `A` (N, N), `h` a scalar step [s].
    **Returns:** three (N, N) arrays.
    """
    A = jnp.asarray(A)
    n = A.shape[-1]
    h = jnp.asarray(h, dtype=A.dtype)
    norm = jnp.max(jnp.sum(jnp.abs(A), axis=0)) * jnp.abs(h)
    # doublings needed; the double-where keeps log2's gradient finite at norm = 0
    safe = jnp.where(norm > THETA, norm, 2 * THETA)
    s = jnp.where(norm > THETA, jnp.ceil(jnp.log2(safe / THETA)), 0.0)
    s = lax.stop_gradient(s)
    h0 = h / 2.0**s
    X = A * h0
    eye = jnp.eye(n, dtype=A.dtype)
    # Taylor: Φ = Σ X^k/k!, φ₁ = Σ X^k/(k+1)!, φ₂ = Σ X^k/(k+2)!
    P = X
    phi0, phi1, phi2 = eye + X, eye + X / 2.0, eye * 0.5 + X / 6.0
    for k in range(2, DEGREE + 1):
        P = P @ X
        phi0 = phi0 + P / math.factorial(k)
        phi1 = phi1 + P / math.factorial(k + 1)
        phi2 = phi2 + P / math.factorial(k + 2)
    carry0 = (phi0, h0 * phi1, h0 * h0 * phi2, h0)

    def double(c):
        F, G1, G2, hk = c
        return F @ F, G1 + F @ G1, G2 + F @ G2 + hk * G1, 2.0 * hk

    def body(c, i):
        return lax.cond(i < s, double, lambda c: c, c), None

    (F, G1, G2, _), _ = lax.scan(body, carry0, jnp.arange(MAX_DOUBLINGS, dtype=s.dtype))
    bad = s > MAX_DOUBLINGS
    nan = jnp.full_like(F, jnp.nan)
    return tuple(jnp.where(bad, nan, M) for M in (F, G1, G2))


def phi_substeps(A, h, count: int):
    """(Φ, Γ₁, Γ₂) at the steps k h / `count`, k = 1..count, each stacked (count, N, N): one
    `phi_step` at τ = h / count, then the exact identities of the three integrals for two
    steps a and b in a row,

        Φ(a+b) = Φ(a) Φ(b),  Γ₁(a+b) = Γ₁(a) + Φ(a) Γ₁(b),  Γ₂(a+b) = Γ₂(a) + Φ(a) Γ₂(b) + b Γ₁(a)

    (Γ₂'s from splitting ∫₀^{a+b} e^{A(a+b−σ)} σ dσ at σ = b), with a = b for an even k:
    the doublings of `phi_step`, so that for `count` a power of two the last entry has the
    arithmetic of `phi_step(A, h)` itself whenever that takes two or more doublings. One
    scaling-and-squaring for a node step and all its sub-steps (`periodic_response`'s
    `refine`). `count` is a Python int >= 1."""
    count = int(count)
    if count < 1:
        raise ValueError(f"`count` must be >= 1, got {count}.")
    h = jnp.asarray(h, dtype=jnp.asarray(A).dtype)
    tau = h / count
    out = [phi_step(A, tau)]
    for k in range(2, count + 1):
        if k % 2 == 0:
            F, G1, G2 = out[k // 2 - 1]
            b = (k // 2) * tau
            out.append((F @ F, G1 + F @ G1, G2 + F @ G2 + b * G1))
        else:
            Fa, G1a, G2a = out[k - 2]
            Fb, G1b, G2b = out[0]
            out.append((Fa @ Fb, G1a + Fa @ G1b, G2a + Fa @ G2b + tau * G1a))
    return tuple(jnp.stack([o[i] for o in out]) for i in range(3))


__all__ = ["phi_step", "phi_substeps"]
