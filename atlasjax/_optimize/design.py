"""Design space of a layout optimisation: an unconstrained vector ↔ `PlatformParams`.

Every design variable *kind* is one per-wheel quantity of the platform:

| kind | physical quantity | transform (unconstrained u → value) | default bounds |
|---|---|---|---|
| `azimuth` | contact azimuth λᵢ [rad] (`Layout.from_angles`) | identity | none |
| `elevation` | elevation θᵢ = −latitude [rad] (Atlas θ) | sigmoid onto [lo, hi] | [5°, 85°] |
| `tilt` | actuation tilt τᵢ [rad] (0 = local east, eq. 2.45) | identity | none |
| `roller_angle` | roller angle αᵢ [rad] (eq. 2.113) | sigmoid onto [lo, hi] | [10°, 170°] |
| `wheel_radius` | wheel radius rᵢ = r_b [m] | sigmoid in log space | [r₀/2, 2r₀] |
| `contact_stiffness` | Kᵢ [N/m] (eq. 3.41) | sigmoid in log space | [K₀/10, 10K₀] |
| `contact_damping` | Cᵢ [N s/m] (eq. 3.41) | sigmoid in log space | [C₀/10, 10C₀] |
| `mount_stiffness` | kᵢ [N/m] (eq. 3.42) | sigmoid in log space | [k₀/10, 10k₀] |
| `mount_damping` | cᵢ [N s/m] (eq. 3.42) | sigmoid in log space | [c₀/10, 10c₀] |
| `roundness` | roundness ratio ηᵢ (eq. 3.10) | sigmoid onto [lo, hi] | [0.05, 0.95] |
| `num_rollers` | rollers per wheel nᵢ, relaxed (eqs. 3.4-3.11) | sigmoid | [n₀/2, 2n₀] |

Bounds are therefore enforced **by the parameterisation**: every value the optimiser can
reach lies strictly inside its bounds, and the optimum on a bound is approached
asymptotically. A bound of `None` selects the unbounded transform (identity for angles,
`exp` for the log-space quantities: positivity is still guaranteed).

Any subset of (kind, wheel) entries is free; the rest stay at the start values exactly.
Symmetry is imposed by *ties*: the wheels of one group share one unconstrained variable.
For unbounded transforms the start offsets inside a group are kept (so three azimuths tied
at 0°, 120°, 240° rotate rigidly, and tied log-stiffnesses keep their ratios); for bounded
transforms the tied wheels share one value, so they must start at the same value.

The design vector is a flat float64 array, one entry per free group, so it vmaps for
multi-start runs; `DesignSpace.to_params` is differentiable and jit/vmap-safe.

Consistency rules when geometry changes (documented assumptions):
- a changed wheel radius also changes the wheel-shape base radius r_b and scales the wheel
  inertia with r² (the solid-disc law I = ½ m r² used by `make_params`);
- a changed contact point or tilt rebuilds R̂ᵢ and v̂ᵢ with `contact_frame` (eq. 2.45);
- the roller count is relaxed to a real number: the gap profile, its period 2π/nᵢ and the
  worst-phase metric are smooth in nᵢ (a built wheel rounds it, and the report says so).
"""

from __future__ import annotations

import importlib.metadata
import math
from collections.abc import Mapping, Sequence

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._layout import contact_frame, layout_angles
from .._params import PlatformParams
from .._trace_cache import kept_array

#: Design-variable kinds in the order they appear in the design vector.
KINDS = (
    "azimuth",
    "elevation",
    "tilt",
    "roller_angle",
    "wheel_radius",
    "contact_stiffness",
    "contact_damping",
    "mount_stiffness",
    "mount_damping",
    "roundness",
    "num_rollers",
)
ANGLE_KINDS = ("azimuth", "elevation", "tilt", "roller_angle")
LOG_KINDS = (
    "wheel_radius",
    "contact_stiffness",
    "contact_damping",
    "mount_stiffness",
    "mount_damping",
)
UNITS = {
    "azimuth": "rad",
    "elevation": "rad",
    "tilt": "rad",
    "roller_angle": "rad",
    "wheel_radius": "m",
    "contact_stiffness": "N/m",
    "contact_damping": "N s/m",
    "mount_stiffness": "N/m",
    "mount_damping": "N s/m",
    "roundness": "-",
    "num_rollers": "-",
}
#: Default bounds: absolute pairs, or ("relative", lo_factor, hi_factor) of the start value.
DEFAULT_BOUNDS = {
    "azimuth": None,
    "elevation": (math.radians(5.0), math.radians(85.0)),
    "tilt": None,
    "roller_angle": (math.radians(10.0), math.radians(170.0)),
    "wheel_radius": ("relative", 0.5, 2.0),
    "contact_stiffness": ("relative", 0.1, 10.0),
    "contact_damping": ("relative", 0.1, 10.0),
    "mount_stiffness": ("relative", 0.1, 10.0),
    "mount_damping": ("relative", 0.1, 10.0),
    "roundness": (0.05, 0.95),
    "num_rollers": ("relative", 0.5, 2.0),
}
#: Physical domain of each kind (open interval); bounds must lie inside it.
DOMAIN = {
    "azimuth": (-math.inf, math.inf),
    "elevation": (-math.pi / 2, math.pi / 2),
    "tilt": (-math.inf, math.inf),
    "roller_angle": (0.0, math.pi),
    "wheel_radius": (0.0, math.inf),
    "contact_stiffness": (0.0, math.inf),
    "contact_damping": (0.0, math.inf),
    "mount_stiffness": (0.0, math.inf),
    "mount_damping": (0.0, math.inf),
    "roundness": (0.0, 1.0),
    "num_rollers": (1.0, math.inf),
}


def unknown_kind_error(name, where="") -> ValueError:
    return ValueError(
        f"unknown design variable {name!r}{where}; known design variables: {', '.join(KINDS)}."
    )


def _fmt(kind, v) -> str:
    if kind in ANGLE_KINDS:
        return f"{math.degrees(v):.6g} deg"
    return f"{v:.6g} {UNITS[kind]}".rstrip(" -")


def _logit(p):
    return np.log(p) - np.log1p(-p)


def _expit(u):
    """σ(u) = 1/(1 + e^−u), without overflow warnings for large |u|."""
    u = np.asarray(u, dtype=float)
    e = np.exp(-np.abs(u))
    return np.where(u >= 0, 1 / (1 + e), e / (1 + e))


LN10 = math.log(10.0)


class _Kind:
    """Static description of one kind: bounds per wheel and the transform."""

    def __init__(self, kind: str, start: np.ndarray, bounds):
        self.kind = kind
        self.log = kind in LOG_KINDS
        n = start.shape[0]
        if bounds is not None and bounds[0] == "relative":
            lo, hi = bounds[1] * start, bounds[2] * start
        elif bounds is not None:
            if len(bounds) != 2:
                raise ValueError(
                    f"bounds for `{kind}` must be a (lower, upper) pair, got {bounds!r}."
                )
            lo = np.broadcast_to(np.asarray(bounds[0], dtype=float), (n,)).copy()
            hi = np.broadcast_to(np.asarray(bounds[1], dtype=float), (n,)).copy()
        else:
            lo = hi = None
        self.lo, self.hi = lo, hi
        self.bounded = lo is not None

    def forward(self, u, i):
        """Physical value of wheel(s) `i` (numpy index array) from unconstrained u (jnp)."""
        if self.bounded:
            lo, hi = self.lo[i], self.hi[i]
            if self.log:
                llo, lhi = np.log(lo), np.log(hi)
                return jnp.exp(llo + (lhi - llo) * jax.nn.sigmoid(u))
            return lo + (hi - lo) * jax.nn.sigmoid(u)
        return jnp.exp(u) if self.log else u

    def inverse(self, v, i):
        """Unconstrained u (numpy) of physical values v at wheels i (strictly inside bounds)."""
        v = np.asarray(v, dtype=float)
        if self.bounded:
            lo, hi = self.lo[i], self.hi[i]
            if self.log:
                return _logit((np.log(v) - np.log(lo)) / (np.log(hi) - np.log(lo)))
            return _logit((v - lo) / (hi - lo))
        return np.log(v) if self.log else v


def _wheel_list(kind, spec, n, what) -> list[int]:
    if spec is True or (isinstance(spec, str) and spec in ("all", "tied")):
        return list(range(n))
    if spec is False or spec is None:
        return []
    if isinstance(spec, str):
        raise ValueError(
            f"`{what}[{kind!r}]` must be 'all', true/false or a list of wheel indices, "
            f"got {spec!r}."
        )
    idx = [int(i) for i in spec]
    bad = [i for i in idx if i < 0 or i >= n]
    if bad:
        raise ValueError(f"`{what}[{kind!r}]`: wheel indices {bad} out of range for {n} wheels.")
    if len(set(idx)) != len(idx):
        raise ValueError(f"`{what}[{kind!r}]`: repeated wheel indices {idx}.")
    return sorted(idx)


class DesignSpace:
    """Map between an unconstrained design vector and `PlatformParams` (see module docstring).

    **Arguments:**

    - `base`: the start `PlatformParams`; frozen quantities keep its values exactly.
    - `free`: mapping kind → `"all"` | `True` | list of wheel indices. A kind given as
      `"tied"` is free on all wheels and tied into one group (three wheels at 120° sharing one
      elevation: `free={"elevation": "tied"}`).
    - `ties`: mapping kind → `"all"` or a list of groups (lists of wheel indices); wheels of
      a group share one variable. Wheels not in any group are independent.
    - `bounds`: mapping kind → `(lo, hi)` (SI units, scalars or per wheel), `None`
      (unbounded transform) or `("relative", f_lo, f_hi)`; missing kinds use
      `DEFAULT_BOUNDS`.

    **Raises:** `ValueError` naming the culprit for an unknown kind, wheel indices out of
    range, bounds outside the physical domain or with lower ≥ upper, a free start value
    outside its bounds, tied bounded wheels starting at different values, a log-space kind
    starting at 0, a free `roundness` on Mecanum wheels, and a problem with nothing free.
    """

    def __init__(
        self,
        base: PlatformParams,
        free: Mapping[str, object],
        ties: Mapping[str, object] | None = None,
        bounds: Mapping[str, object] | None = None,
    ):
        ties = dict(ties or {})
        bounds = dict(bounds or {})
        free = dict(free)
        for where, table in (("free", free), ("ties", ties), ("bounds", bounds)):
            for name in table:
                if name not in KINDS:
                    raise unknown_kind_error(name, f" in `{where}`")
        for kind, spec in free.items():
            if isinstance(spec, str) and spec == "tied":
                ties.setdefault(kind, "all")
        self.base = base
        n = base.num_wheels
        self.num_wheels = n
        self.start = start_values(base)
        self.kinds: dict[str, _Kind] = {}
        self.slots: dict[str, np.ndarray] = {}
        self.offsets: dict[str, np.ndarray] = {}
        names, x0, owners = [], [], []
        for kind in KINDS:
            start = self.start[kind]
            b = bounds.get(kind, DEFAULT_BOUNDS[kind])
            spec = _Kind(kind, start, b)
            self.kinds[kind] = spec
            wheels = _wheel_list(kind, free.get(kind, False), n, "free")
            slot = np.full(n, -1, dtype=np.int64)
            offset = np.zeros(n)
            self.slots[kind] = slot
            self.offsets[kind] = offset
            if kind in ties and kind not in free:
                raise ValueError(
                    f"`ties[{kind!r}]` ties wheels of a frozen design variable; make "
                    f"`{kind}` free (free = {{{kind!r}: 'all'}}) or drop the tie."
                )
            if not wheels:
                continue
            if kind == "roundness" and base.shape.kind == "mecanum":
                raise ValueError(
                    "`roundness` cannot be a design variable of Mecanum wheels (η = 1 by "
                    "construction, eq. 4.6); vary `wheel_radius` or the roller angle instead."
                )
            if kind == "num_rollers" and int(base.shape.races) > 1:
                raise ValueError(
                    "`num_rollers` cannot be a design variable of multi-race wheels (their "
                    "rollers per race come from the layout, docs/model.md F23)."
                )
            if spec.log and np.any(start[wheels] <= 0):
                i = wheels[int(np.argmin(start[wheels]))]
                raise ValueError(
                    f"`{kind}[{i}]` starts at {start[i]:g}: a log-space design variable needs "
                    "a positive start value."
                )
            self._check_bounds(kind, spec, wheels)
            groups = self._groups(kind, ties.get(kind), wheels)
            u_start = spec.inverse(start[wheels], np.asarray(wheels))
            u_of = dict(zip(wheels, u_start))
            for g in groups:
                k = len(x0)
                first = g[0]
                if spec.bounded:
                    vals = start[g]
                    if np.ptp(vals) > 1e-9 * max(1.0, float(np.max(np.abs(vals)))):
                        raise ValueError(
                            f"tied wheels {g} of `{kind}` start at different values "
                            f"({', '.join(_fmt(kind, v) for v in vals)}); tied bounded "
                            "variables share one value: start them equal or drop the tie."
                        )
                for i in g:
                    slot[i] = k
                    offset[i] = 0.0 if spec.bounded else u_of[i] - u_of[first]
                x0.append(u_of[first])
                names.append(f"{kind}[{','.join(str(i) for i in g)}]")
                owners.append((kind, tuple(g)))
        if not x0:
            raise ValueError(
                "nothing to optimise: every design variable is frozen (give at least one of "
                f"{', '.join(KINDS)} in `free`)."
            )
        self.names: tuple[str, ...] = tuple(names)
        self.owners: tuple[tuple[str, tuple[int, ...]], ...] = tuple(owners)
        self._x0 = np.asarray(x0, dtype=float)
        self.free_kinds = tuple(k for k in KINDS if np.any(self.slots[k] >= 0))

    # ---------------------------------------------------------------- construction helpers
    def _check_bounds(self, kind, spec: _Kind, wheels):
        if not spec.bounded:
            return
        dlo, dhi = DOMAIN[kind]
        for i in wheels:
            lo, hi = float(spec.lo[i]), float(spec.hi[i])
            if not (math.isfinite(lo) and math.isfinite(hi)):
                raise ValueError(f"bounds for `{kind}[{i}]` must be finite, got [{lo}, {hi}].")
            if lo >= hi:
                raise ValueError(
                    f"contradictory bounds for `{kind}[{i}]`: lower {_fmt(kind, lo)} >= "
                    f"upper {_fmt(kind, hi)}."
                )
            if lo < dlo or hi > dhi or (lo == dlo and kind in LOG_KINDS):
                raise ValueError(
                    f"bounds [{_fmt(kind, lo)}, {_fmt(kind, hi)}] for `{kind}[{i}]` leave the "
                    f"physical range ({_fmt(kind, dlo)}, {_fmt(kind, dhi)})."
                )
            v = float(self.start[kind][i])
            if not (lo < v < hi):
                raise ValueError(
                    f"start value of `{kind}[{i}]` = {_fmt(kind, v)} is not strictly inside its "
                    f"bounds [{_fmt(kind, lo)}, {_fmt(kind, hi)}]."
                )

    def _groups(self, kind, tie, wheels) -> list[list[int]]:
        if tie is None:
            return [[i] for i in wheels]
        if isinstance(tie, str):
            if tie != "all":
                raise ValueError(
                    f"`ties[{kind!r}]` must be 'all' or a list of groups, got {tie!r}."
                )
            return [list(wheels)]
        groups = [_wheel_list(kind, g, self.num_wheels, "ties") for g in tie]
        seen = [i for g in groups for i in g]
        if len(set(seen)) != len(seen):
            raise ValueError(f"`ties[{kind!r}]`: a wheel appears in two groups: {tie!r}.")
        frozen = sorted(set(seen) - set(wheels))
        if frozen:
            raise ValueError(f"`ties[{kind!r}]` ties frozen wheels {frozen}; make them free.")
        rest = [[i] for i in wheels if i not in seen]
        return sorted([g for g in groups if g] + rest, key=lambda g: g[0])

    # ---------------------------------------------------------------- public interface
    @property
    def size(self) -> int:
        return int(self._x0.shape[0])

    def initial_vector(self) -> jax.Array:
        """The design vector of the start parameters (flat float64)."""
        return jnp.asarray(self._x0)

    def values(self, x) -> dict[str, jax.Array]:
        """Physical value of every kind on every wheel, shape (wheels,) each (SI units)."""
        x = jnp.asarray(x)
        out = {}
        for kind in KINDS:
            slot = self.slots[kind]
            base = jnp.asarray(self.start[kind])
            if not np.any(slot >= 0):
                out[kind] = base
                continue
            i = np.nonzero(slot >= 0)[0]
            u = x[slot[i]] + jnp.asarray(self.offsets[kind][i])
            out[kind] = base.at[i].set(self.kinds[kind].forward(u, i))
        return out

    def to_params(self, x) -> PlatformParams:
        """`PlatformParams` of a design vector (differentiable, jit/vmap-safe)."""
        v = self.values(x)
        p = self.base
        lay = p.layout
        free = set(self.free_kinds)
        if free & {"azimuth", "elevation", "tilt"}:
            Rh, vh = contact_frame(v["azimuth"], -v["elevation"], v["tilt"])
            lay = eqx.tree_at(lambda l: (l.contact_dirs, l.actuation_dirs), lay, (Rh, vh))
        if "roller_angle" in free:
            lay = eqx.tree_at(lambda l: l.roller_angles, lay, v["roller_angle"])
        shape = p.shape
        wheel_inertias = p.wheel_inertias
        if "wheel_radius" in free:
            r = v["wheel_radius"]
            lay = eqx.tree_at(lambda l: l.wheel_radii, lay, r)
            shape = eqx.tree_at(lambda s: s.base_radius, shape, r)
            wheel_inertias = p.wheel_inertias * (r / jnp.asarray(self.start["wheel_radius"])) ** 2
        if "roundness" in free:
            shape = eqx.tree_at(lambda s: s.roundness, shape, v["roundness"])
        if "num_rollers" in free:
            shape = eqx.tree_at(lambda s: s.num_rollers, shape, v["num_rollers"])
        fields = ("contact_stiffness", "contact_damping", "mount_stiffness", "mount_damping")
        new = [v[f] if f in free else getattr(p, f) for f in fields]
        return eqx.tree_at(
            lambda q: (
                q.layout,
                q.shape,
                q.wheel_inertias,
                q.contact_stiffness,
                q.contact_damping,
                q.mount_stiffness,
                q.mount_damping,
            ),
            p,
            (lay, shape, wheel_inertias, *new),
        )

    def describe(self, x) -> dict[str, float]:
        """Free design variables by name → physical value (SI units, angles in rad)."""
        v = {k: np.asarray(a) for k, a in self.values(x).items()}
        return {name: float(v[kind][g[0]]) for name, (kind, g) in zip(self.names, self.owners)}

    def format(self, x, limit: int | None = None) -> str:
        """Human-readable `name = value` list of the free variables (degrees for angles)."""
        items = [
            f"{name} = {_fmt(kind, val)}"
            for (name, val), (kind, _) in zip(self.describe(x).items(), self.owners)
        ]
        if limit is not None and len(items) > limit:
            items = items[:limit] + [f"... ({len(items) - limit} more)"]
        return ", ".join(items)

    def random_starts(self, key, num_starts: int, scale: float = 0.5) -> jax.Array:
        """`num_starts` design vectors: the start itself, then Gaussian perturbations of
        standard deviation `scale` in the unconstrained coordinates (deterministic in `key`).
        """
        x0 = self.initial_vector()
        if num_starts < 1:
            raise ValueError(f"`num_starts` must be >= 1, got {num_starts}.")
        noise = scale * jax.random.normal(key, (num_starts - 1, self.size), dtype=x0.dtype)
        return jnp.concatenate([x0[None], x0[None] + noise], 0)

    # ---------------------------------------------------------------- scaled variables
    def _scaled_kinds(self) -> np.ndarray:
        """Per design variable: 0 bounded (sigmoid), 1 unbounded angle, 2 unbounded log."""
        return np.array(
            [0 if self.kinds[k].bounded else (2 if k in LOG_KINDS else 1) for k, _ in self.owners]
        )

    def scaled(self, x) -> np.ndarray:
        """The design's **scaled variables** s (numpy, any leading batch shape): the position
        σ(u) ∈ (0, 1) inside the box for a bounded variable (in log space for the positive
        quantities), turns u/2π for an unbounded angle and decades u/ln 10 for an unbounded
        log-space quantity. Stopping rule, multi-start and clustering work in them."""
        u = np.asarray(x, dtype=float)
        k = self._scaled_kinds()
        return np.where(k == 0, _expit(u), np.where(k == 1, u / (2 * math.pi), u / LN10))

    def scaled_gradient(self, x, g) -> np.ndarray:
        """∂f/∂s from the gradient g = ∂f/∂u of the design vector x (chain rule:
        ∂u/∂s = 1/(σ(u) σ(−u)), 2π or ln 10); inf where σ(u) σ(−u) underflows."""
        u, g = np.asarray(x, dtype=float), np.asarray(g, dtype=float)
        k = self._scaled_kinds()
        with np.errstate(divide="ignore", invalid="ignore"):
            dsdu = np.where(
                k == 0, _expit(u) * _expit(-u), np.where(k == 1, 1 / (2 * math.pi), 1 / LN10)
            )
            return np.where(g == 0, 0.0, g / dsdu)

    def projected_gradient(self, x, g) -> np.ndarray:
        """The projected gradient over the box bounds in the scaled variables,
        pgᵢ = sᵢ − clip(sᵢ − ∂f/∂sᵢ, 0, 1) for a bounded variable (the measure of
        L-BFGS-B, Byrd, Lu, Nocedal & Zhu 1995: a component that pushes against a bound
        counts only the distance left to it, so it vanishes at an active bound) and
        ∂f/∂sᵢ for an unbounded one. Zero exactly at a stationary point inside the box and
        at a bound the gradient pushes against."""
        s = self.scaled(x)
        gs = self.scaled_gradient(x, g)
        k = self._scaled_kinds()
        with np.errstate(invalid="ignore"):
            boxed = s - np.clip(s - gs, 0.0, 1.0)
        return np.where(k == 0, np.where(np.isfinite(boxed), boxed, 0.0), gs)

    def active_bounds(self, x, g, tol: float = 1e-3) -> list[dict]:
        """The bounds that the design `x` sits on, with their multipliers (numpy, one design).

        A bounded variable is *at* a bound when its scaled position σ(u) is within `tol` of
        0 or 1 (the parameterisation approaches a bound only asymptotically), and the bound
        is *binding* when the gradient g = ∂f/∂u pushes against it (∂f/∂s > 0 at the lower
        bound, < 0 at the upper one). For each such variable the entry gives:

        - `multiplier`: the Lagrange multiplier of the bound, μ = |∂f/∂b| ≥ 0 when binding,
          i.e. the rate at which the loss would fall if the bound were moved outwards, per
          SI unit of the variable (per radian for angles) or, for the log-space kinds, per
          unit of ln b (∂f/∂ln b = ∂f/∂s / ln(hi/lo)); negative when the design is near the
          bound but the gradient points inwards (the bound does not bind);
        - `relax_step` and `relax_gain`: a stated relaxation (1° for an angle, a factor 1.1
          for a log-space quantity, 0.01 for the roundness) and the first-order loss decrease
          μ · step it would buy. First order only: the true gain of a larger relaxation can
          be smaller (the loss is curved) or the optimum may leave the bound.

        A variable driven so far onto its bound that σ(u)σ(−u) < 10⁻¹² and the gradient
        underflows to 0 is *saturated*: `binding`, `multiplier` and `relax_gain` are None (the
        optimiser pushed it there, but its multiplier is not resolved in float64).
        """
        s = self.scaled(x)
        gs = self.scaled_gradient(x, g)
        out = []
        for j, (kind, wheels) in enumerate(self.owners):
            spec = self.kinds[kind]
            if not spec.bounded:
                continue
            i = wheels[0]
            lo, hi = float(spec.lo[i]), float(spec.hi[i])
            if s[j] <= tol:
                side, bound, mu = "lower", lo, float(gs[j])
            elif s[j] >= 1.0 - tol:
                side, bound, mu = "upper", hi, -float(gs[j])
            else:
                continue
            entry = {
                "name": self.names[j],
                "kind": kind,
                "side": side,
                "bound": bound,
                "unit": UNITS[kind],
                "scaled": float(s[j]),
                "multiplier_per": "ln" if spec.log else UNITS[kind],
            }
            u = float(np.asarray(x, dtype=float)[j])
            if float(_expit(u) * _expit(-u)) < 1e-12 and (g[j] == 0 or not math.isfinite(mu)):
                # the sigmoid has saturated: ∂f/∂u underflows to 0 and ∂f/∂s is not resolved
                entry.update(binding=None, multiplier=None, relax_step=None, relax_gain=None)
                out.append(entry)
                continue
            if spec.log:
                mu /= math.log(hi / lo)
                step, step_text = math.log(1.1), "×1.1" if side == "upper" else "÷1.1"
            else:
                mu /= hi - lo
                step, step_text = (
                    (math.radians(1.0), "1 deg") if kind in ANGLE_KINDS else (0.01, "0.01")
                )
            entry.update(
                binding=bool(mu > 0),
                multiplier=mu,
                relax_step=step_text,
                relax_gain=max(mu, 0.0) * step,
            )
            out.append(entry)
        return out

    def from_scaled(self, s) -> np.ndarray:
        """Design vector u of scaled variables s (inverse of `scaled`; a bounded s is
        clipped into [10⁻⁹, 1 − 10⁻⁹] so u stays finite)."""
        s = np.asarray(s, dtype=float)
        k = self._scaled_kinds()
        sc = np.clip(s, 1e-9, 1 - 1e-9)
        return np.where(k == 0, _logit(sc), np.where(k == 1, s * 2 * math.pi, s * LN10))

    def scaled_distance(self, a, b) -> np.ndarray:
        """Euclidean distance of design vectors in the scaled variables (unbounded angles
        wrapped: a full turn is the same design)."""
        d = self.scaled(a) - self.scaled(b)
        k = self._scaled_kinds()
        d = np.where(k == 1, d - np.round(d), d)
        return np.sqrt(np.sum(d * d, axis=-1))

    def halton_starts(self, num_starts: int, seed: int = 0, margin: float = 0.02) -> np.ndarray:
        """`num_starts` design vectors (numpy): the start design, then the points of a
        scrambled Halton sequence (`scipy.stats.qmc.Halton`, seeded) in the scaled
        variables: uniform in the box of a bounded variable (the box shrunk by `margin` at
        each end, so that no start sits where the sigmoid is flat), within half a turn of
        the start for an unbounded angle and within a decade of it for an unbounded
        log-space quantity. Deterministic in `seed`."""
        if num_starts < 1:
            raise ValueError(f"`num_starts` must be >= 1, got {num_starts}.")
        x0 = np.asarray(self._x0)
        if num_starts == 1:
            return x0[None].copy()
        h = scrambled_halton(self.size, num_starts - 1, int(seed))
        k = self._scaled_kinds()
        s0 = self.scaled(x0)
        s = np.where(
            k == 0,
            margin + (1 - 2 * margin) * h,
            np.where(k == 1, s0 + (h - 0.5), s0 + (2 * h - 1)),
        )
        return np.concatenate([x0[None], self.from_scaled(s)], 0)

    def depends(self, kinds: Sequence[str]) -> bool:
        """True when any of `kinds` is free on some wheel."""
        return any(k in self.free_kinds for k in kinds)


def scrambled_halton(dim: int, count: int, seed: int) -> np.ndarray:
    """`count` points (count, dim) of `scipy.stats.qmc.Halton(d=dim, scramble=True,
    seed=seed)`, kept beside the traced programs when the persistent cache is on
    (`kept_array`): importing `scipy.stats` takes longer than a warm run's loss, and the
    points depend only on the three numbers and scipy's version."""

    def compute():
        from scipy.stats import qmc

        return qmc.Halton(d=dim, scramble=True, seed=seed).random(count)

    parts = (int(dim), int(count), int(seed), importlib.metadata.version("scipy"))
    return kept_array("halton", parts, compute)


_layout_angles = jax.jit(layout_angles)  # one compiled call instead of eager ops


def start_values(params: PlatformParams) -> dict[str, np.ndarray]:
    """Physical values of every design-variable kind in `params`, (wheels,) each."""
    lay = params.layout
    az, lat, tilt = (np.asarray(a, dtype=float) for a in _layout_angles(lay))
    return {
        "azimuth": az,
        "elevation": -lat,
        "tilt": tilt,
        "roller_angle": np.asarray(lay.roller_angles, dtype=float),
        "wheel_radius": np.asarray(lay.wheel_radii, dtype=float),
        "contact_stiffness": np.asarray(params.contact_stiffness, dtype=float),
        "contact_damping": np.asarray(params.contact_damping, dtype=float),
        "mount_stiffness": np.asarray(params.mount_stiffness, dtype=float),
        "mount_damping": np.asarray(params.mount_damping, dtype=float),
        "roundness": np.asarray(params.shape.roundness, dtype=float),
        "num_rollers": np.asarray(params.shape.num_rollers, dtype=float),
    }


__all__ = ["DesignSpace", "KINDS", "DEFAULT_BOUNDS", "start_values"]
