"""Distribution-free statistics of the chance constraints: order-statistic confidence
bounds on a quantile and the Clopper–Pearson interval of a probability.

A quantile bound by order statistics needs no model of the distribution: for n independent
draws X₁…Xₙ of a continuous quantity with q-quantile ξ_q, the number B of draws below ξ_q
is Binomial(n, q), and the k-th smallest draw X₍ₖ₎ lies at or above ξ_q exactly when
B ≤ k − 1. So X₍ₖ₎ with the smallest k such that P(Bin(n, q) ≤ k − 1) ≥ c is an upper
c-confidence bound on ξ_q (ties and atoms, e.g. many parts needing no preload, only make
it conservative). A preload set to it keeps P(slip) = 1 − F(X₍ₖ₎) ≤ 1 − q with
confidence c.
"""

from __future__ import annotations

import math

import numpy as np


def _stats():
    # here, not at the top: scipy.stats costs 0.6 s of every command's start (the package
    # is imported by the CLI, and only `atlasjax design` computes these intervals)
    from scipy import stats

    return stats


def upper_rank(n: int, q: float, confidence: float) -> int | None:
    """The smallest rank k (1-based) with P(Bin(n, q) ≤ k − 1) ≥ `confidence`: X₍ₖ₎ is an
    upper `confidence` bound on the q-quantile. None when even X₍ₙ₎ is not (too few draws:
    n < log(1 − confidence) / log(q))."""
    k = int(_stats().binom.ppf(confidence, n, q)) + 1
    while k > 1 and _stats().binom.cdf(k - 2, n, q) >= confidence:  # ppf's rounding, made exact
        k -= 1
    while k <= n and _stats().binom.cdf(k - 1, n, q) < confidence:
        k += 1
    return k if k <= n else None


def lower_rank(n: int, q: float, confidence: float) -> int | None:
    """The largest rank k with P(Bin(n, q) ≥ k) ≥ `confidence`: X₍ₖ₎ is a lower
    `confidence` bound on the q-quantile (None when even X₍₁₎ is not)."""
    k = int(_stats().binom.ppf(1.0 - confidence, n, q))
    while k < n and _stats().binom.sf(k, n, q) >= confidence:  # P(B ≥ k + 1)
        k += 1
    while k >= 1 and _stats().binom.sf(k - 1, n, q) < confidence:
        k -= 1
    return k if k >= 1 else None


def minimum_samples(q: float, confidence: float) -> int:
    """The fewest draws for which an upper `confidence` bound on the q-quantile exists
    (q^n ≤ 1 − confidence)."""
    return int(math.ceil(math.log(1.0 - confidence) / math.log(q)))


def quantile_bound(x, q: float, confidence: float) -> dict:
    """The q-quantile of the draws `x` and its distribution-free upper `confidence` bound.

    **Returns:** {"estimate": the empirical quantile, "upper": X₍ₖ₎ (None when n is too
    small), "rank": k, "samples": n}.
    """
    x = np.sort(np.asarray(x, dtype=float))
    n = x.size
    k = upper_rank(n, q, confidence)
    est = float(x[min(n - 1, max(0, int(math.ceil(q * n)) - 1))])
    return {
        "estimate": est,
        "upper": None if k is None else float(x[k - 1]),
        "rank": k,
        "samples": int(n),
    }


def clopper_pearson(count: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The exact (Clopper–Pearson) two-sided `confidence` interval of a binomial
    probability from `count` successes in `n` trials."""
    a = 1.0 - confidence
    lo = 0.0 if count == 0 else float(_stats().beta.ppf(a / 2, count, n - count + 1))
    hi = 1.0 if count == n else float(_stats().beta.ppf(1 - a / 2, count + 1, n - count))
    return lo, hi


def share(flags, confidence: float = 0.95) -> dict:
    """The share of true `flags` with its Clopper–Pearson interval."""
    f = np.asarray(flags, dtype=bool)
    c, n = int(f.sum()), int(f.size)
    lo, hi = clopper_pearson(c, n, confidence)
    return {
        "count": c,
        "samples": n,
        "share": c / n if n else float("nan"),
        "low": lo,
        "high": hi,
        "confidence": confidence,
    }
