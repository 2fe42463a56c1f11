"""Robust layout optimisation: the objective terms taken over the tolerance model.

`RobustProblem` wraps a nominal `Problem` (design space, objective, constraints) and the
parameter spreads of the Monte Carlo (`make_spread`, the same `[montecarlo]` tolerances).
Its loss replaces every objective term by a risk measure of that term over S sampled parts:

    loss(x) = Σₖ cₖ · sₖ ρₖ(sₖ vₖ(x, u₁), …, sₖ vₖ(x, u_S)) + c_pen (penalty(x) + chance(x))

with sₖ = +1 for a minimised term and −1 for a maximised one (so that ρ always measures the
bad tail), ρₖ one of mean, mean + k·std, smooth CVaR_β or smooth β-quantile (`risk.py`), and
vₖ(x, u) the nominal term evaluated on the part with standard variates u. The variates are
common random numbers: sample i of epoch e draws from `fold_in(fold_in(key, e), i)` through
`UncertaintyModel.draw`, independent of the design, of the chunking and of the number of
starts; the epoch is fixed for the whole run (`resample_every = 0`, sample-average
approximation) or advances every `resample_every` steps. Samples are evaluated in chunks
(`lax.map` over vmaps), and the gradient is assembled by the chain rule from per-part
gradients, chunk by chunk, so its memory grows with the chunk, not with S. Chance
constraints P(vₖ < c) ≤ α enter through the smooth probability P_h
(`risk.smooth_probability_below`) as ρ_c Σ max(0, P_h − α)² / α².

Because the optimiser loop, its checkpoints and resume are the nominal ones (`optimize`),
a robust run is resumable exactly like a nominal one; the fingerprint covers the spreads and
the robust settings.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Mapping, Sequence

import jax
import jax.numpy as jnp
import numpy as np

from .._montecarlo.model import UncertaintyModel, apply_deviations
from .._optimize.constraints import penalty
from .._optimize.objectives import start_motion_scales
from .._optimize.run import Problem, _hash_tree
from . import risk

MEASURES = ("nominal", "mean", "mean_std", "cvar", "quantile")


@dataclasses.dataclass(frozen=True)
class ChanceConstraint:
    """P(`term` < `threshold`) ≤ `max_probability` over the sampled parts (e.g. the slip
    margin: P(margin < 0 N) ≤ 1 %). `term` must be a term of the objective (weight 0 is
    allowed: it is evaluated all the same)."""

    term: str
    threshold: float = 0.0
    max_probability: float = 0.01

    def __post_init__(self):
        if not (0.0 < float(self.max_probability) < 1.0):
            raise ValueError(
                f"chance constraint on {self.term!r}: `max_probability` must lie in (0, 1), "
                f"got {self.max_probability!r}."
            )
        if not math.isfinite(float(self.threshold)):
            raise ValueError(f"chance constraint on {self.term!r}: `threshold` must be finite.")


@dataclasses.dataclass(frozen=True)
class RobustSpec:
    """Settings of a robust objective.

    **Fields:**

    - `samples` S ≥ 2: parts per step; `chunk_size`: parts evaluated at once (memory);
      `seed`: the common random numbers' key; `resample_every`: 0 keeps one sample set for
      the run, n > 0 draws a new set every n steps.
    - `measure`: the default risk measure of every term, one of "nominal" (the term at the
      nominal design only), "mean", "mean_std" (mean + `k`·std), "cvar" (smooth CVaR_`beta`),
      "quantile" (smooth `beta`-quantile); `terms`: per-term overrides
      {name: {"measure": …, "beta": …, "k": …}}.
    - `width`: the smoothing kernel's width as a fraction of the samples' std (smaller:
      closer to the empirical measure, rougher gradient).
    - `chance`: `ChanceConstraint`s; `chance_weight` ρ_c their penalty weight.
    """

    samples: int = 64
    chunk_size: int = 32
    seed: int = 0
    resample_every: int = 0
    measure: str = "cvar"
    beta: float = 0.95
    k: float = 2.0
    width: float = 0.1
    terms: Mapping[str, Mapping[str, object]] = dataclasses.field(default_factory=dict)
    chance: Sequence[ChanceConstraint] = ()
    chance_weight: float = 100.0

    def __post_init__(self):
        if int(self.samples) < 2:
            raise ValueError(f"`samples` must be >= 2, got {self.samples!r}.")
        if int(self.chunk_size) < 1:
            raise ValueError(f"`chunk_size` must be >= 1, got {self.chunk_size!r}.")
        if int(self.resample_every) < 0:
            raise ValueError(f"`resample_every` must be >= 0, got {self.resample_every!r}.")
        if not (float(self.width) > 0 and math.isfinite(float(self.width))):
            raise ValueError(f"`width` must be positive, got {self.width!r}.")
        if not (float(self.chance_weight) >= 0):
            raise ValueError(f"`chance_weight` must be >= 0, got {self.chance_weight!r}.")
        _check_measure("measure", self.measure, self.beta, self.k)
        for name, o in self.terms.items():
            bad = sorted(set(o) - {"measure", "beta", "k"})
            if bad:
                raise ValueError(
                    f"`terms.{name}`: unknown key(s) {bad}; allowed: measure, beta, k."
                )
            _check_measure(
                f"terms.{name}.measure",
                o.get("measure", self.measure),
                o.get("beta", self.beta),
                o.get("k", self.k),
            )

    def term_measure(self, name) -> tuple[str, float, float]:
        o = self.terms.get(name, {})
        return (
            str(o.get("measure", self.measure)),
            float(o.get("beta", self.beta)),
            float(o.get("k", self.k)),
        )


def _check_measure(where, measure, beta, k):
    if measure not in MEASURES:
        raise ValueError(f"`{where}` must be one of {', '.join(MEASURES)}, got {measure!r}.")
    if measure in ("cvar", "quantile") and not (0.0 < float(beta) < 1.0):
        raise ValueError(f"`{where}` {measure}: `beta` must lie in (0, 1), got {beta!r}.")
    if measure == "mean_std" and not math.isfinite(float(k)):
        raise ValueError(f"`{where}` mean_std: `k` must be finite, got {k!r}.")


def _apply_measure(measure, beta, k, v, w, width):
    if measure == "mean":
        return jnp.sum(w * v) / jnp.sum(w)
    if measure == "mean_std":
        return risk.mean_plus_std(v, w, k)
    h = risk.smoothing_width(v, w, width)
    if measure == "cvar":
        return risk.smooth_cvar(v, w, beta, h)
    return risk.smooth_quantile(v, w, beta, h)


class RobustProblem(Problem):
    """A `Problem` whose terms are risk measures over sampled parts (module docstring).

    **Arguments:** `problem` (the nominal `Problem`: its design space, objective and
    constraints), `spreads` (a sequence of `ParameterSpread`, as for `UncertaintyModel`),
    `spec` (`RobustSpec`).

    **Raises:** `ValueError` for a chance constraint or a per-term setting naming a term the
    objective does not have, and no spreads.
    """

    def __init__(self, problem: Problem, spreads, spec: RobustSpec | None = None):
        spec = spec or RobustSpec()
        spreads = tuple(spreads)
        if not spreads:
            raise ValueError("a robust problem needs at least one parameter spread.")
        names = tuple(problem.objective.names)
        for c in spec.chance:
            if c.term not in names:
                raise ValueError(
                    f"chance constraint on {c.term!r}, which is not a term of the objective "
                    f"({', '.join(names)}); add it with weight 0."
                )
        for t in spec.terms:
            if t not in names:
                raise ValueError(
                    f"`terms.{t}` is not a term of the objective ({', '.join(names)})."
                )
        self.spec = spec
        self.model = UncertaintyModel(problem.space.base, spreads)
        self.nominal_problem = problem
        S, C = int(spec.samples), int(spec.chunk_size)
        C = min(C, S)
        self._chunk = C
        self._num_chunks = -(-S // C)
        self._key = jax.random.key(int(spec.seed))
        objective = problem.objective
        if problem.num_motion_scales:  # fixed numbers: every sampled part reads them
            if problem.needs_motion_scales:  # the nominal loss is not compiled here
                start = problem.space.to_params(problem.space.initial_vector())
                problem.set_motion_scales(start_motion_scales(objective, start))
            objective = objective.with_motion_scales(problem.motion_scales())
        super().__init__(problem.space, objective, problem.constraints)
        self._vg = jax.jit(jax.vmap(self._value_and_grad, in_axes=(0, None)))

    # ---- coefficients: the nominal ones, then the sample epoch
    def unit_coefficients(self, term=None, penalty_on=True):
        return jnp.concatenate([super().unit_coefficients(term, penalty_on), jnp.zeros(1)])

    def coefficients(self, scales, weights=None):
        return jnp.concatenate([super().coefficients(scales, weights), jnp.zeros(1)])

    def step_coefficients(self, coeffs, step: int):
        n = int(self.spec.resample_every)
        epoch = step // n if n > 0 else 0
        return jnp.asarray(coeffs).at[-1].set(float(epoch))

    def calibration_terms(self, aux0):
        """The *nominal* terms of the start design: a robust objective weighs its terms
        exactly as the nominal objective does, so that the two differ only in the measure
        (normalising by the start's tail measures would reweigh the terms)."""
        d = aux0["diagnostics"]
        return np.array([np.asarray(d[f"nominal_{k}"])[0] for k in self.term_names])

    # ---- the samples
    def variates(self, epoch=0, num=None, key=None):
        """Standard variates (num, draws) of sample set `epoch` (`num` defaults to S)."""
        num = int(self.spec.samples if num is None else num)
        k = jax.random.fold_in(self._key if key is None else key, epoch)
        return jax.vmap(self.model.draw, in_axes=(None, 0))(k, jnp.arange(num))

    def sample_terms(self, params, U, chunk_size=None):
        """Term values (num, terms) of the parts with variates U (num, draws), evaluated in
        chunks; padded samples repeat the first and are dropped."""
        C = int(self._chunk if chunk_size is None else chunk_size)
        num = U.shape[0]
        nch = -(-num // C)
        pad = nch * C - num
        Up = jnp.concatenate([U, jnp.broadcast_to(U[:1], (pad,) + U.shape[1:])], 0)

        chunk = jax.vmap(lambda u: self._one(params, u))
        V = jax.lax.map(chunk, Up.reshape((nch, C) + U.shape[1:]))
        return V.reshape((nch * C, -1))[:num]

    def robust_terms(self, V, w):
        """Risk measure of each term column of V (num, terms) with sample weights w."""
        out = []
        for j, name in enumerate(self.term_names):
            measure, beta, k = self.spec.term_measure(name)
            s = self.objective.sense(name)
            if measure == "nominal":
                out.append(None)
                continue
            out.append(s * _apply_measure(measure, beta, k, s * V[:, j], w, self.spec.width))
        return out

    def _one(self, params, u):
        """The term values (terms,) of one part: variates u applied to `params`."""
        p = apply_deviations(params, self.model.spreads, self.model.deviations(u))
        vals, _ = self.objective.evaluate(p)
        return jnp.stack([vals[k] for k in self.term_names])

    def _aggregate(self, V, x, coeffs):
        """The loss and its aux from the sample values V (num, terms) and the design x (the
        nominal terms, the constraint penalty)."""
        params = self.space.to_params(x)
        c = coeffs[:-1]
        w = jnp.ones(V.shape[0], V.dtype)
        nom_vals, diag = self.objective.evaluate(params)
        diag = dict(diag)
        rob = self.robust_terms(V, w)
        terms = jnp.stack(
            [nom_vals[k] if r is None else r for k, r in zip(self.term_names, rob)]
        )
        pen, worst = penalty(params, self.constraints)
        chance = jnp.asarray(0.0)
        for cc in self.spec.chance:
            j = self.term_names.index(cc.term)
            v = V[:, j]
            p = risk.smooth_probability_below(
                v, w, cc.threshold, risk.smoothing_width(v, w, self.spec.width)
            )
            alpha = float(cc.max_probability)
            chance = chance + self.spec.chance_weight * jnp.maximum(p - alpha, 0.0) ** 2 / alpha**2
            diag[f"chance_{cc.term}_smooth_probability"] = p
            diag[f"chance_{cc.term}_sample_probability"] = jnp.mean(v < cc.threshold)
        for j, k in enumerate(self.term_names):
            diag[f"nominal_{k}"] = nom_vals[k]
            diag[f"sample_mean_{k}"] = jnp.mean(V[:, j])
        total = jnp.sum(c[:-1] * terms) + c[-1] * (pen + chance)
        return total, {
            "terms": terms,
            "penalty": pen + chance,
            "diagnostics": diag,
            "violations": worst,
        }

    def loss(self, x, coeffs):
        epoch = jnp.asarray(coeffs[-1]).astype(jnp.uint32)
        V = self.sample_terms(self.space.to_params(x), self.variates(epoch))
        return self._aggregate(V, x, coeffs)

    def _value_and_grad(self, x, coeffs):
        """`value_and_grad(loss)` by the chain rule through the samples: the loss's gradient
        with respect to the sample values, then one vmapped per-part gradient of the
        weighted terms Σₖ ∂loss/∂Vᵢₖ Vᵢₖ(x) per chunk. (Reverse mode through a vmap over
        parts of the simulator is avoided on purpose: per-part gradients are what the
        nominal optimiser already batches, and they keep memory per chunk.)"""
        epoch = jnp.asarray(coeffs[-1]).astype(jnp.uint32)
        U = self.variates(epoch)
        params = self.space.to_params(x)
        V = jax.lax.stop_gradient(self.sample_terms(params, U))
        (total, aux), (gV, gx) = jax.value_and_grad(
            self._aggregate, argnums=(0, 1), has_aux=True
        )(V, x, coeffs)
        C = self._chunk
        nch = -(-U.shape[0] // C)
        pad = nch * C - U.shape[0]
        Up = jnp.concatenate([U, jnp.broadcast_to(U[:1], (pad,) + U.shape[1:])], 0)
        gVp = jnp.concatenate([gV, jnp.zeros((pad, gV.shape[1]), gV.dtype)], 0)

        def weighted(xx, u, gv):
            return jnp.sum(gv * self._one(self.space.to_params(xx), u))

        per_part = jax.vmap(jax.grad(weighted), in_axes=(None, 0, 0))

        def chunk(args):
            return jnp.sum(per_part(x, *args), 0)

        gs = jax.lax.map(
            chunk,
            (Up.reshape((nch, C) + U.shape[1:]), gVp.reshape((nch, C) + gV.shape[1:])),
        )
        return (total, aux), gx + jnp.sum(gs, 0)

    def fingerprint(self, config, weights=None) -> str:
        base = super().fingerprint(config, weights)
        spec = dataclasses.asdict(self.spec)
        blob = json.dumps(
            {"nominal": base, "spreads": _hash_tree(self.model.spreads), "spec": spec},
            sort_keys=True,
            default=str,
        )
        return hashlib.sha256(blob.encode()).hexdigest()[:16]


def evaluate_design(problem: RobustProblem, x, num_samples, *, seed, chunk_size=256):
    """The objective terms of design `x` on `num_samples` fresh parts drawn with `seed`
    (an independent Monte Carlo when `seed` differs from the optimisation's), forward only.

    **Returns:** `(names, values (num_samples, terms) NumPy array, nominal {term: value})`.
    """
    params = problem.space.to_params(jnp.asarray(x))
    U = problem.variates(0, num_samples, key=jax.random.key(int(seed)))
    cache = problem.__dict__.setdefault("_evaluate_cache", {})
    if chunk_size not in cache:  # one compilation per problem and chunk size
        cache[chunk_size] = jax.jit(lambda p, u: problem.sample_terms(p, u, chunk_size))
    V = np.asarray(cache[chunk_size](params, U))
    nom, _ = problem.objective.evaluate(params)
    return problem.term_names, V, {k: float(v) for k, v in nom.items()}
