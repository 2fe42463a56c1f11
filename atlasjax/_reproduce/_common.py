"""Shared parts of the reproduction items: thesis constants, settings, the simulation runner,
the item registry and the result helpers (see `items.py`)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np

import atlasjax as aj

# ---------------------------------------------------------------- thesis constants
R_CH3 = 1.22  # sphere radius [m], §3.2.1 (also used in chapter 4)
R_B = 0.0758  # wheel radius r_b [m], §3.2.1
N_STD = 14.0  # rollers of the standard wheel (§3.2.1, Fig. 4.1)
ETA_ATLAS = 0.4485  # roundness ratio of the demonstrator wheel (§3.2.1)
N_MEC = 16.0  # rollers of the chapter 4 Mecanum wheel (§4, Fig. 4.2)
R_R_MEC = 9.0e-3  # Mecanum roller radius [m]: default of aj.thesis_atlas_params (docs/model.md F8)
M_S, M_W = 5.0, 0.25  # sphere and wheel masses [kg], §3.2.1
K_CH3 = 188208.0  # contact stiffness [N/m], §3.2.1
W_311 = (0.1, 1.2, 0.3)  # wheel speeds of Fig. 3.11 [rad/s]
W_410 = (0.1, 1.2, 0.9)  # Fig. 4.10 [rad/s]
W_411 = (2.0, 2.0, 2.0)  # Fig. 4.11 [rad/s]
KAPPA_410 = (0.04, 0.11)
KAPPA_411 = (0.06, 0.12)
KAPPA_412 = (0.04, 0.12)
ATLAS_ELEVATION = 40.0  # [deg]
ORTHONORMAL_ELEVATION = math.degrees(math.asin(1.0 / math.sqrt(3.0)))  # 35.26°
# Figures of the earlier prototypes (not in the thesis); where each comes from is stated in
# `ORIGIN` and in the docs/model.md findings. They are `reference` checks, never `thesis`.
# Vector sum against exact constraint, rigid Atlas, ω = (0.1, 1.2, 0.9) rad/s, 10 s:
# elevation -> (vector sum, exact) [m], quoted to 2 decimals in mm (docs/model.md F13)
PROTOTYPE_VECTOR_SUM_TABLE = {
    20.0: (0.77e-3, 0.99e-3),
    40.0: (0.66e-3, 0.73e-3),
    60.0: (0.88e-3, 1.08e-3),
}
# Orthogonal vibration case with the printed eq. 3.3 forcing (docs/model.md F14): elastic
# peaks for C = 0 / 8500 / 20000 N s/m with the mount held rigid [m] (2 significant digits)
# and the total peak at C = 8500 N s/m [m] (4 significant digits)
PROTOTYPE_ELASTIC = (0.018e-3, 0.009e-3, 0.005e-3)
PROTOTYPE_TOTAL_C8500 = 0.7172e-3
ORIGIN = {
    "vector_sum_table": "prototype of the rigid Atlas vibration case (vector sum against exact "
    "constraint, 10 s), documented in docs/model.md finding F13",
    "printed_forcing": "prototype of the orthogonal vibration model with the printed eq. 3.3 "
    "forcing, documented in docs/model.md finding F14",
}


#: the vibration model every item that reproduces a thesis figure runs: the per-contact
#: vector sum of §3.1.2, pinned whatever the library's default ("coupled", docs/model.md F13)
THESIS_MODEL = {"vibration_model": "thesis"}


def profile_kw(fn) -> dict:
    """`{"profile": "thesis"}` when `fn` takes a `profile` keyword: every item that reproduces
    a thesis figure pins the printed eq. 3.11 profile, whatever the library's default."""
    import inspect

    try:
        params = inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return {}
    return {"profile": "thesis"} if "profile" in params else {}


# ---------------------------------------------------------------- settings and runner
@dataclasses.dataclass(frozen=True)
class Settings:
    """Grids and durations of one report mode (quick or full)."""

    quick: bool
    t_ch3_s: float
    rigid_dt_s: float
    rigid_substeps: int
    nonrigid_dt_s: float
    nonrigid_substeps: int
    sweep_t_s: float
    sweep_dt_s: float
    sweep_substeps: int
    eta_grid: tuple
    stiffness_grid: tuple  # K [N/m] of Figs. 4.10-4.11 (the rigid point K = 0 is added)
    mount_grid: tuple  # k [N/m], Fig. 4.12
    closure_grid: tuple  # K' [N/m], Figs. 4.13-4.15
    kappa_sets: int
    kappa_stiffness: tuple  # K [N/m] of the eq. 4.12 sweep, 0 = rigid sphere
    omega_step: float  # Fig. 4.7 grid step [rad/s]
    elevations_deg: tuple
    potential_points: int
    printed_forcing: bool  # also run the printed eq. 3.3 forcing (two more compilations)
    reference_dt_s: float  # sampling step of the live independent (scipy) solution
    batch: int | None  # vmap chunk size; None = one jitted simulation per member


def settings(quick: bool) -> Settings:
    if quick:
        return Settings(
            quick=True,
            t_ch3_s=10.0,
            rigid_dt_s=1e-3,
            rigid_substeps=2,
            nonrigid_dt_s=1e-3,
            nonrigid_substeps=10,
            sweep_t_s=10.0,
            sweep_dt_s=1e-3,
            sweep_substeps=10,
            eta_grid=tuple(np.linspace(0.0, 1.0, 11)),
            stiffness_grid=(2.5e4, 1e5, K_CH3, 1e6),
            mount_grid=(2e4, 2e5, 2e6),
            closure_grid=(0.0, 1e4, 1e5),
            kappa_sets=6,
            kappa_stiffness=(0.0, K_CH3),
            omega_step=0.5,
            elevations_deg=(10.0, 20.0, 30.0, ORTHONORMAL_ELEVATION, 40.0, 50.0, 60.0, 70.0, 80.0),
            potential_points=60,
            printed_forcing=False,
            # the elastic peak sampled every 1e-4 s is within 4e-5 of the 2e-5 s value
            reference_dt_s=1e-4,
            batch=None,
        )
    K = tuple(sorted(set(np.round(np.logspace(4.0, 6.3, 11), -2)) | {K_CH3}))
    return Settings(
        quick=False,
        t_ch3_s=10.0,
        rigid_dt_s=1e-3,
        rigid_substeps=2,
        nonrigid_dt_s=2.5e-4,
        nonrigid_substeps=4,
        sweep_t_s=10.0,
        sweep_dt_s=1e-3,
        sweep_substeps=10,
        eta_grid=tuple(np.linspace(0.0, 1.0, 41)),
        stiffness_grid=K,
        mount_grid=tuple(np.logspace(4.0, 7.0, 10)),
        closure_grid=(0.0,) + tuple(np.logspace(3.0, 6.0, 7)),
        kappa_sets=40,
        kappa_stiffness=(0.0, 1e5, K_CH3, 5e5),
        omega_step=0.125,
        elevations_deg=tuple(sorted(set(np.arange(10.0, 80.1, 5.0)) | {ORTHONORMAL_ELEVATION})),
        potential_points=200,
        printed_forcing=True,
        reference_dt_s=2e-5,
        batch=8,
    )


def _strong(tree):
    """Give every array leaf an explicit dtype (no weak types, so jit never retraces)."""
    return jax.tree_util.tree_map(
        lambda x: jnp.asarray(x, dtype=jnp.asarray(x).dtype) if hasattr(x, "dtype") else x, tree
    )


def _stack(trees):
    return jax.tree_util.tree_map(lambda *x: jnp.stack(x), *trees)


class SimRunner:
    """Runs `aj.simulate` for lists of (params, drive), compiling once per configuration.

    `batch=None` jits one simulation and loops (cheapest when compilation dominates, as in
    the quick report); an integer `batch` `jax.vmap`s fixed-size chunks (members with the
    same static fields), padding the last chunk, so each configuration compiles once.
    """

    def __init__(self, batch: int | None = None):
        self.batch = batch
        self._fns: dict = {}
        self._configs: set = set()
        self.num_simulations = 0

    @property
    def num_compiled(self) -> int:
        """Distinct compiled simulation configurations (static fields, durations, steps)."""
        return len(self._configs)

    def _fn(self, t1, dt, substeps, hist, batched):
        key = (float(t1), float(dt), int(substeps), bool(hist), batched)
        if key not in self._fns:

            def one(p, d):
                return aj.simulate(
                    p, d, float(t1), dt=float(dt), substeps=int(substeps), save_history=bool(hist)
                )

            self._fns[key] = jax.jit(jax.vmap(one) if batched else one)
        return key, self._fns[key]

    def _call(self, key, f, p, d):
        self._configs.add((key, jax.tree_util.tree_structure((p, d))))
        return jax.tree_util.tree_map(np.asarray, f(p, d))

    def run(self, params, drives, t1, *, dt=1e-3, substeps=10, save_history=False):
        """Simulate every `params[i]` with `drives[i]` (or one shared drive) for `t1` s.

        **Returns:** a list of `aj.SimulationResult` with NumPy leaves.
        """
        params = [_strong(p) for p in params]
        if not isinstance(drives, (list, tuple)):
            drives = [drives] * len(params)
        drives = [_strong(d) for d in drives]
        self.num_simulations += len(params)
        batched = self.batch is not None and len(params) > 1
        key, f = self._fn(t1, dt, substeps, save_history, batched)
        if not batched:
            return [self._call(key, f, p, d) for p, d in zip(params, drives)]
        out: list = [None] * len(params)
        groups: dict = {}
        for i, (p, d) in enumerate(zip(params, drives)):
            groups.setdefault(jax.tree_util.tree_structure((p, d)), []).append(i)
        for idx in groups.values():
            for start in range(0, len(idx), self.batch):
                chunk = idx[start : start + self.batch]
                pad = chunk + [chunk[-1]] * (self.batch - len(chunk))
                P = _stack([params[i] for i in pad])
                D = _stack([drives[i] for i in pad])
                res = self._call(key, f, P, D)
                for j, i in enumerate(chunk):
                    out[i] = jax.tree_util.tree_map(lambda x, j=j: x[j], res)
        return out


@dataclasses.dataclass
class Context:
    """What every item receives: the mode's settings, the simulation runner, a cache."""

    settings: Settings
    runner: SimRunner
    cache: dict = dataclasses.field(default_factory=dict)

    @classmethod
    def create(cls, quick: bool, **overrides) -> Context:
        """The mode's settings, with `overrides` (field -> value) replaced: the tests run
        the items at reduced size this way."""
        s = dataclasses.replace(settings(quick), **overrides)
        return cls(s, SimRunner(s.batch))


def _config(st: Settings, name: str):
    """(t1, dt, substeps, save_history) of the four kinds of simulation the items run."""
    return {
        "torque": (st.t_ch3_s, 1e-3, 10, True),
        "rigid": (st.t_ch3_s, st.rigid_dt_s, st.rigid_substeps, True),
        "nonrigid": (st.t_ch3_s, st.nonrigid_dt_s, st.nonrigid_substeps, True),
        "sweep": (st.sweep_t_s, st.sweep_dt_s, st.sweep_substeps, True),
    }[name]


def _run(ctx: Context, name: str, params, drives):
    t1, dt, substeps, hist = _config(ctx.settings, name)
    return ctx.runner.run(params, drives, t1, dt=dt, substeps=substeps, save_history=hist)


# ---------------------------------------------------------------- item registry
@dataclasses.dataclass(frozen=True)
class ItemSpec:
    """An item: `id`, `title`, `chapter`, `thesis_ref`, the schema of its `numbers`
    (key -> (type, unit, description)) and the function computing it."""

    id: str
    title: str
    chapter: int
    thesis_ref: str
    numbers: dict
    func: Callable


ITEMS: dict[str, ItemSpec] = {}


def item(id, title, chapter, thesis_ref, numbers):
    def register(fn):
        ITEMS[id] = ItemSpec(id, title, chapter, thesis_ref, numbers, fn)
        return fn

    return register


def _f(x) -> float:
    return float(np.asarray(x))


def _fl(x) -> list:
    return [float(v) for v in np.asarray(x, dtype=float).ravel()]


@jax.jit
def _modes_hz(params):
    """Natural frequencies and stability flags (`aj.modal_analysis`), jitted: one compile
    per static configuration instead of one per eager primitive."""
    m = aj.modal_analysis(params)
    return m.frequencies_hz, m.unstable


def _span(values, digits=3) -> str:
    """'a-b' for a range of values, or '≈ a' when they agree to the shown digits."""
    lo, hi = min(values), max(values)
    if round(lo, digits) == round(hi, digits):
        return f"≈ {lo:.{digits}f}"
    return f"{lo:.{digits}f}-{hi:.{digits}f}"


#: Where a check's expected value comes from (docs/reproduction.md, "Sources"):
#: `thesis` only what the thesis states (with the quoted words), `reference` figures of
#: earlier prototypes (with their origin), `independent` the project's own independent
#: model or closed form, `identity` a comparison that holds by construction (reported,
#: never counted in the agreement).
SOURCES = ("thesis", "reference", "independent", "identity")


def _check(
    id,
    description,
    ours,
    expected,
    agree,
    tolerance=None,
    *,
    source,
    basis=None,
    quote=None,
    origin=None,
):
    """One comparison. `source` is one of `SOURCES`; a `thesis` check carries `quote` (the
    thesis' words that state `expected`), a `reference` check its `origin`; every numeric
    `tolerance` carries its `basis` (printed rounding, measured discretisation error, or
    the reading of a qualitative claim)."""
    if source not in SOURCES:
        raise ValueError(f"check {id!r}: unknown source {source!r}")
    if source == "thesis" and not quote:
        raise ValueError(f"check {id!r}: a thesis check needs the quoted words")
    if source == "reference" and not origin:
        raise ValueError(f"check {id!r}: a reference check needs its origin")
    if tolerance is not None and not basis:
        raise ValueError(f"check {id!r}: a tolerance needs its basis")
    if isinstance(agree, (np.bool_, bool)):
        agree = bool(agree)
    return {
        "id": id,
        "description": description,
        "source": source,
        "ours": ours,
        "expected": expected,
        "tolerance": tolerance,
        "basis": basis,
        "quote": quote,
        "origin": origin,
        "agree": agree,
    }


def _overall(checks) -> bool | str:
    """Item agreement: all counted checks agree (`identity` checks are not counted)."""
    flags = [c["agree"] for c in checks if c["agree"] != "n/a" and c["source"] != "identity"]
    return "n/a" if not flags else bool(all(flags))


def holds_for(pairs) -> str:
    """Wording from comparisons: `pairs` = [(label, holds)] -> "both", "neither",
    "<label> only", or a list of those that hold."""
    yes = [label for label, ok in pairs if ok]
    if len(yes) == len(pairs):
        return "both" if len(pairs) == 2 else "all of " + ", ".join(label for label, _ in pairs)
    if not yes:
        return "neither" if len(pairs) == 2 else "none of " + ", ".join(lb for lb, _ in pairs)
    return " and ".join(yes) + " only"


def pick(cond, yes: str, no: str) -> str:
    """`yes` when `cond` holds, else `no` (prose that follows a computed comparison)."""
    return yes if bool(cond) else no


def _result(
    checks,
    numbers,
    statement,
    *,
    reason=None,
    assumptions=(),
    arrays=None,
    headline="",
    thesis_headline="",
    agreement=None,
    explanation=None,
):
    return {
        "thesis_statement": statement,
        "explanation": explanation,
        "agreement": _overall(checks) if agreement is None else agreement,
        "reason": reason,
        "assumptions": list(assumptions),
        "numbers": numbers,
        "checks": checks,
        "headline": headline,
        "thesis_headline": thesis_headline,
        "arrays": arrays or {},
    }


N = "number"
NL = "number[]"
B = "boolean"
I = "integer"
IL = "integer[]"
