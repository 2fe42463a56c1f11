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
R_R_MEC = 9.0e-3  # Mecanum roller radius [m]: default of aj.thesis_atlas_params (NOTES item 8)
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
# NOTES item 13 (rigid Atlas, ω = (0.1, 1.2, 0.9) rad/s, 10 s): elevation -> (sum, exact) [m]
NOTES_ITEM_13 = {20.0: (0.77e-3, 0.99e-3), 40.0: (0.66e-3, 0.73e-3), 60.0: (0.88e-3, 1.08e-3)}
# NOTES prototype (orthogonal, C = 0 / 8500 / 20000 N s/m): elastic peaks [m]
NOTES_PROTOTYPE_ELASTIC = (0.018e-3, 0.009e-3, 0.005e-3)
NOTES_PROTOTYPE_TOTAL_C8500 = 0.7172e-3
# tests/reference_scipy.py `simulate_exact` (independent numpy/scipy implementation), same case
SCIPY_REFERENCE_ELASTIC_C8500 = 0.0763e-3
SCIPY_REFERENCE_TOTAL_C8500 = 0.7140e-3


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
    def create(cls, quick: bool) -> Context:
        s = settings(quick)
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


def _check(id, description, ours, thesis, agree, tolerance=None):
    if isinstance(agree, (np.bool_, bool)):
        agree = bool(agree)
    return {
        "id": id,
        "description": description,
        "ours": ours,
        "thesis": thesis,
        "tolerance": tolerance,
        "agree": agree,
    }


def _overall(checks) -> bool | str:
    flags = [c["agree"] for c in checks if c["agree"] != "n/a"]
    return "n/a" if not flags else bool(all(flags))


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
