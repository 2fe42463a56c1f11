"""The exact first-order-hold step (Φ, Γ₁, Γ₂) by scaling and modified squaring, against
SciPy's matrix exponential of Van Loan's block matrix (an independent algorithm: Al-Mohy &
Higham's Padé scaling and squaring)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.linalg import expm

import atlasjax as aj
from atlasjax._phi import MAX_DOUBLINGS, THETA, phi_step, phi_substeps
from atlasjax._vibration import build_linear_model, discretise, state_space


def block_reference(A, h):
    """(Φ, Γ₁, Γ₂) from SciPy's expm of [[Ah, hI, 0], [0, 0, hI], [0, 0, 0]]."""
    n = A.shape[0]
    Z, eye = np.zeros((n, n)), np.eye(n)
    big = np.block([[A * h, eye * h, Z], [Z, Z, eye * h], [Z, Z, Z]])
    E = expm(big)
    return E[:n, :n], E[:n, n : 2 * n], E[:n, 2 * n :]


def rel(a, b):
    return float(np.max(np.abs(np.asarray(a) - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("scale", [0.0, 1e-3, 1.0, 300.0, 3e4, 1e6])
def test_phi_step_matches_the_block_exponential(scale):
    """Random stable 12 × 12 matrices (a skew-symmetric part, i.e. oscillatory modes, with
    light damping) from ‖A h‖ = 0 (no doubling) to ~10⁴ (15 doublings); asserted 1e-12 (the
    reference itself has ~1e-15 relative error)."""
    rng = np.random.default_rng(int(scale) + 1)
    G = rng.normal(size=(12, 12))
    A = (G - G.T - 0.1 * np.eye(12) - 0.05 * G @ G.T) * scale
    h = 1e-3
    got = jax.jit(phi_step)(A, h)
    if scale == 0.0:
        np.testing.assert_allclose(got[0], np.eye(12), atol=0)
        np.testing.assert_allclose(got[1], h * np.eye(12), rtol=1e-15)
        np.testing.assert_allclose(got[2], h * h / 2 * np.eye(12), rtol=1e-15)
        return
    for M, ref in zip(got, block_reference(A, h)):
        assert rel(M, ref) < 1e-12


def _models():
    out = {
        "orthogonal per-contact": aj.thesis_orthogonal_params(),
        "atlas coupled": aj.thesis_atlas_params(vibration_model="coupled", contact_damping=8500),
    }
    return out


@pytest.mark.parametrize("name", list(_models()))
@pytest.mark.parametrize("dt", [1e-5, 2.5e-4, 1e-3, 1e-2])
def test_discretisation_of_the_platform_models_matches_the_block_exponential(name, dt):
    """The stiff platform models (contact mode near −C/m ≈ −3·10⁴ s⁻¹) at the steps the
    studies use and beyond: Φ, Γ₁, Γ₂ and the FOH input maps to 1e-11 (measured ≤ 1e-13)."""
    ss = state_space(build_linear_model(_models()[name]))
    A = np.asarray(ss.A)
    Phi, G1, G2 = block_reference(A, dt)
    got = phi_step(ss.A, dt)
    for M, ref in zip(got, (Phi, G1, G2)):
        assert rel(M, ref) < 1e-11
    disc = discretise(ss, dt)
    B = np.concatenate([ss.B_e, ss.B_a], 1)
    Bv = np.concatenate([ss.B_v, np.zeros_like(ss.B_a)], 1)
    W1 = G2 @ B / dt + G1 @ Bv / dt
    assert rel(disc.W1, W1) < 1e-11
    assert rel(disc.Phi, Phi) < 1e-11


def test_phi_step_gradient_matches_the_block_exponential_gradient():
    """Reverse mode through the doublings equals reverse mode through JAX's `expm` of the
    block matrix (a different algorithm) for a stiff model's A, to 1e-9."""
    A0 = np.asarray(state_space(build_linear_model(aj.thesis_orthogonal_params())).A)
    rng = np.random.default_rng(0)
    W = [rng.normal(size=A0.shape) for _ in range(3)]
    h = 2.5e-4

    def ours(s):
        return sum(jnp.sum(w * M) for w, M in zip(W, phi_step(A0 * s, h)))

    def block(s):
        n = A0.shape[0]
        Z, eye = jnp.zeros((n, n)), jnp.eye(n)
        big = jnp.block([[A0 * s * h, eye * h, Z], [Z, Z, eye * h], [Z, Z, Z]])
        E = jax.scipy.linalg.expm(big)
        Ms = (E[:n, :n], E[:n, n : 2 * n], E[:n, 2 * n :])
        return sum(jnp.sum(w * M) for w, M in zip(W, Ms))

    g, g_ref = jax.grad(ours)(1.0), jax.grad(block)(1.0)
    assert np.isfinite(g) and abs(g - g_ref) <= 1e-9 * abs(g_ref)
    # forward mode (the Monte Carlo sensitivities) agrees with reverse mode
    assert abs(jax.jvp(ours, (1.0,), (1.0,))[1] - g) <= 1e-9 * abs(g)


def test_phi_step_is_finite_and_differentiable_at_a_zero_matrix():
    """‖A h‖ = 0 takes no doubling; the guarded log₂ keeps the gradient finite."""
    g = jax.grad(lambda s: jnp.sum(phi_step(s * jnp.ones((3, 3)), 1e-3)[1]))(0.0)
    assert np.isfinite(g) and g > 0


def test_phi_step_under_vmap_equals_per_member_calls():
    """Members of different norms take different numbers of doublings."""
    rng = np.random.default_rng(3)
    As = rng.normal(size=(5, 6, 6)) * np.array([0.1, 10, 1e3, 1e4, 1e5])[:, None, None]
    got = jax.vmap(phi_step, in_axes=(0, None))(As, 1e-3)
    for i in range(5):
        one = phi_step(As[i], 1e-3)
        for M, m in zip(got, one):
            np.testing.assert_allclose(M[i], m, rtol=1e-14, atol=0)


def test_phi_step_beyond_its_range_is_nan():
    """‖A h‖₁ above THETA · 2^MAX_DOUBLINGS is out of range: NaN (as JAX's expm beyond its
    squarings), so the simulation's status reports a non-finite member."""
    big = np.eye(4) * (THETA * 2.0 ** (MAX_DOUBLINGS + 1)) / 1e-3
    assert all(np.all(np.isnan(M)) for M in phi_step(-big, 1e-3))
    ok = np.eye(4) * (THETA * 2.0 ** (MAX_DOUBLINGS - 1)) / 1e-3
    assert all(np.all(np.isfinite(M)) for M in phi_step(-ok, 1e-3))


def test_a_step_beyond_the_exponential_range_is_a_nonfinite_member_not_an_error():
    """A contact stiffness so large that ‖A dt‖₁ exceeds the φ step's range gives NaN maps;
    `simulate` reports the run as non-finite (`Status.NONFINITE`) instead of raising, so a
    batch member with it is flagged like any other non-finite member (the per-member
    status under vmap is tested in tests/test_run_limits.py)."""
    import equinox as eqx

    p0 = aj.thesis_orthogonal_params()
    drive = aj.constant_speed_drive(jnp.asarray([0.1, 1.2, 0.3]))

    @jax.jit
    def run(K):
        p = eqx.tree_at(lambda p: p.contact_stiffness, p0, K)
        return aj.simulate(p, drive, 0.05, dt=1e-3, substeps=10, save_history=False)

    ok, bad = run(p0.contact_stiffness), run(p0.contact_stiffness * 0 + 1e16)
    assert int(ok.status) == int(aj.Status.OK)
    assert np.isfinite(float(ok.peak_displacement_m))
    assert int(bad.status) == int(aj.Status.NONFINITE)


@pytest.mark.parametrize("count", [1, 3, 4, 8])
@pytest.mark.parametrize("scale", [1e-3, 300.0, 3e4])
def test_sub_steps_by_composition_match_the_block_exponential(count, scale):
    """`phi_substeps`: (Φ, Γ₁, Γ₂) at k h / count, k = 1..count, by composing one φ-step of
    h / count, against SciPy's block exponential at each step (1e-12, as the φ-step's own
    test); for a power-of-two count the last is the φ-step of h itself to rounding (its
    doublings are the φ-step's: up to the rounding of a differently fused program), the
    other counts compose odd steps."""
    rng = np.random.default_rng(int(scale) + count)
    G = rng.normal(size=(12, 12))
    A = (G - G.T - 0.1 * np.eye(12) - 0.05 * G @ G.T) * scale
    h = 1e-3
    F, G1, G2 = jax.jit(phi_substeps, static_argnums=2)(A, h, count)
    assert F.shape == (count, 12, 12)
    for k in range(1, count + 1):
        for M, ref in zip((F[k - 1], G1[k - 1], G2[k - 1]), block_reference(A, k * h / count)):
            assert rel(M, ref) < 1e-12, (k, count)
    if count in (1, 4, 8):  # the same doublings; XLA may fuse them differently: 6e-14 seen
        for M, ref in zip((F[-1], G1[-1], G2[-1]), phi_step(A, h)):
            assert rel(M, ref) < 1e-13
    with pytest.raises(ValueError, match="count"):
        phi_substeps(A, h, 0)
