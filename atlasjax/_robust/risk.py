"""Risk measures of a sampled quantity: smooth versions for gradients, exact ones for reports.

Every function takes the sample values `v` (S,) and non-negative weights `w` (S,) (1 for a
real sample, 0 for chunk padding; normalised inside), and describes the *upper* tail: large
values are bad. A term that is maximised enters as −v (see `RobustProblem`).

Smooth forms (docs/robust.md):

- quantile q_β: the root t of F_h(t) = Σ wᵢ σ((t − vᵢ)/h) / Σ wᵢ = β, the β-quantile of the
  samples smoothed by a logistic kernel of width h; its gradient follows from the implicit
  function theorem, ∂t/∂vᵢ = wᵢ σ′ᵢ / Σ wⱼ σ′ⱼ.
- CVaR_β: the Rockafellar-Uryasev form min_t t + E[(v − t)₊]/(1 − β) with (·)₊ replaced by
  h softplus(·/h); its minimiser is the smooth quantile above, and by the envelope theorem
  the gradient needs no derivative of t.
- mean + k·std, and the smooth probability P_h(v < c) = Σ wᵢ σ((c − vᵢ)/h) / Σ wᵢ.

As h → 0 each tends to its empirical counterpart (`empirical_quantile`, `empirical_cvar`,
`empirical_probability`, tested).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

_BISECTIONS = 80


def _normalise(w):
    return w / jnp.sum(w)


def weighted_mean_std(v, w):
    """Weighted mean and standard deviation (population form) with a finite gradient at
    zero spread (double-where)."""
    p = _normalise(w)
    m = jnp.sum(p * v)
    var = jnp.sum(p * (v - m) ** 2)
    pos = var > 0
    return m, jnp.where(pos, jnp.sqrt(jnp.where(pos, var, 1.0)), 0.0)


def mean_plus_std(v, w, k):
    """mean + k · std of the weighted samples."""
    m, s = weighted_mean_std(v, w)
    return m + k * s


def smoothing_width(v, w, width):
    """The kernel width h = `width` × (the samples' std), floored so that a quantity that
    does not vary still gets a finite kernel. It is differentiated like everything else, so
    a smooth measure's gradient is the exact derivative of its value."""
    m, s = weighted_mean_std(v, w)
    return width * s + 1e-9 * (jnp.abs(jax.lax.stop_gradient(m)) + 1e-12)


def _cdf(t, v, p, h):
    return jnp.sum(p * jax.nn.sigmoid((t - v) / h))


def smooth_quantile(v, w, beta, h):
    """The β-quantile of the logistic-smoothed sample distribution (kernel width h)."""
    p = _normalise(w)
    vs, hs = jax.lax.stop_gradient(v), jax.lax.stop_gradient(h)
    big = jnp.where(p > 0, vs, -jnp.inf).max()
    small = jnp.where(p > 0, vs, jnp.inf).min()
    lo0, hi0 = small - 40.0 * hs, big + 40.0 * hs

    def bisect(_, lohi):
        lo, hi = lohi
        mid = 0.5 * (lo + hi)
        below = _cdf(mid, vs, p, hs) < beta
        return jnp.where(below, mid, lo), jnp.where(below, hi, mid)

    lo, hi = jax.lax.fori_loop(0, _BISECTIONS, bisect, (lo0, hi0))
    t0 = jax.lax.stop_gradient(0.5 * (lo + hi))
    # one implicit-function step: value t0, gradient -dF/dv / dF/dt at the root
    dens = jax.lax.stop_gradient(
        jnp.sum(p * jax.nn.sigmoid((t0 - vs) / hs) * jax.nn.sigmoid((vs - t0) / hs)) / hs
    )
    return t0 - (_cdf(t0, v, p, h) - jax.lax.stop_gradient(_cdf(t0, v, p, h))) / dens


def smooth_cvar(v, w, beta, h):
    """Smooth conditional value at risk CVaR_β (mean of the worst 1 − β share)."""
    p = _normalise(w)
    t = jax.lax.stop_gradient(smooth_quantile(v, w, beta, h))
    return t + jnp.sum(p * h * jax.nn.softplus((v - t) / h)) / (1.0 - beta)


def smooth_probability_below(v, w, threshold, h):
    """P_h(v < threshold): the logistic-smoothed share of samples below `threshold`."""
    p = _normalise(w)
    return jnp.sum(p * jax.nn.sigmoid((threshold - v) / h))


# ---- exact (empirical) counterparts, for reports (NumPy, unweighted)


def empirical_quantile(v, beta):
    """The β-quantile of the samples (linear interpolation, NumPy's default)."""
    return float(np.quantile(np.asarray(v, dtype=float), beta))


def empirical_cvar(v, beta):
    """Rockafellar-Uryasev CVaR_β of the samples: t + mean((v − t)₊)/(1 − β) at the
    β-quantile t (the mean of the worst 1 − β share when (1 − β) S is an integer). The
    samples lie on the last axis (a float for one sample set, an array for a stack)."""
    v = np.asarray(v, dtype=float)
    t = np.sort(v, axis=-1)[..., int(np.ceil(beta * v.shape[-1])) - 1]
    c = t + np.mean(np.maximum(v - t[..., None], 0.0), axis=-1) / (1.0 - beta)
    return float(c) if v.ndim == 1 else c


def empirical_probability_below(v, threshold):
    """Share of samples strictly below `threshold`."""
    return float(np.mean(np.asarray(v, dtype=float) < threshold))
