"""The reproduction items: one function per thesis result (chapters 2-4 and issue 7).

Every item function takes a `Context` and returns a dict (see `ItemSpec` and
docs/reproduction.md):

- `numbers`: our numbers (JSON scalars or short lists, SI units named in the key);
- `checks`: the comparisons with the thesis, each with our value, the thesis' value, the
  tolerance and whether they agree;
- `thesis_statement`: the thesis' words, quoted with figure or equation number;
- `agreement`: `True`, `False` or `"n/a"`, and `reason` when they disagree (or when the
  agreement rests on an interpretation);
- `assumptions`: values the thesis does not give, and where ours come from;
- `arrays`: data for the figures only (not written to summary.json).

Only the public API is used (`import atlasjax as aj`). Simulations go through `SimRunner`,
which compiles one `jax.jit` per static configuration and, in the full report, `jax.vmap`s
parameter sweeps in fixed-size chunks.
"""

from __future__ import annotations

import dataclasses
import itertools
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


# ================================================================ chapter 2
@item(
    "fig_2_7_dual_race",
    "Dual-race wheels: errors of the single-race Jacobian over Table 2.1",
    2,
    "Fig. 2.7, Table 2.1, eqs. 2.55-2.59, 2.77-2.78",
    {
        "step_peak_magnitude_error_pct": (N, "%", "peak |Ω| error, Table 2.1 as steps"),
        "step_peak_direction_error_deg": (N, "deg", "peak direction error ε (eq. 2.77), steps"),
        "linear_peak_magnitude_error_pct": (N, "%", "peak |Ω| error, Table 2.1 as ramps"),
        "linear_peak_direction_error_deg": (N, "deg", "peak ε, Table 2.1 as linear ramps"),
        "step_time_of_peak_magnitude_s": (N, "s", "time of the peak magnitude error (steps)"),
        "step_time_of_peak_direction_s": (N, "s", "time of the peak direction error (steps)"),
        "thesis_peak_magnitude_error_pct": (N, "%", "thesis value (3.8 %)"),
        "thesis_peak_direction_error_deg": (N, "deg", "thesis value (3.2°)"),
        "tolerance_pct": (N, "%", "agreement tolerance on the magnitude error"),
        "tolerance_deg": (N, "deg", "agreement tolerance on the direction error"),
        "sample_step_s": (N, "s", "time step of the race tracking"),
    },
)
def fig_2_7_dual_race(ctx: Context) -> dict:
    lay = aj.presets.atlas_demonstrator()
    tol_pct, tol_deg = 0.3, 0.3
    out, arrays = {}, {}
    table = np.asarray(aj.TABLE_2_1)

    def track(layout, speeds, interp):
        # Table 2.1 times stay concrete (they fix the sample grid), the rest is staged: one
        # XLA compilation instead of one per eager primitive.
        with jax.ensure_compile_time_eval():
            r = aj.race_tracking(layout, table[:, 0], speeds, interpolation=interp)
        return r.ts, r.magnitude_error_pct, r.direction_error_deg

    track = jax.jit(track, static_argnums=2)
    for interp in ("step", "linear"):
        ts, mag, ang = (np.asarray(x) for x in track(lay, jnp.asarray(table[:, 1:]), interp))
        out[interp] = (float(mag.max()), float(ang.max()), ts[mag.argmax()], ts[ang.argmax()])
        arrays[interp] = {"t": ts, "magnitude_pct": mag, "direction_deg": ang}
    ts = arrays["step"]["t"]
    numbers = {
        "step_peak_magnitude_error_pct": out["step"][0],
        "step_peak_direction_error_deg": out["step"][1],
        "linear_peak_magnitude_error_pct": out["linear"][0],
        "linear_peak_direction_error_deg": out["linear"][1],
        "step_time_of_peak_magnitude_s": float(out["step"][2]),
        "step_time_of_peak_direction_s": float(out["step"][3]),
        "thesis_peak_magnitude_error_pct": 3.8,
        "thesis_peak_direction_error_deg": 3.2,
        "tolerance_pct": tol_pct,
        "tolerance_deg": tol_deg,
        "sample_step_s": float(ts[1] - ts[0]),
    }
    checks = []
    for interp in ("step", "linear"):
        m, a = out[interp][0], out[interp][1]
        checks.append(
            _check(
                f"{interp}_magnitude",
                f"peak magnitude error, Table 2.1 as {interp}",
                m,
                3.8,
                abs(m - 3.8) <= tol_pct,
                tol_pct,
            )
        )
        checks.append(
            _check(
                f"{interp}_direction",
                f"peak direction error, Table 2.1 as {interp}",
                a,
                3.2,
                abs(a - 3.2) <= tol_deg,
                tol_deg,
            )
        )
    s, li = out["step"], out["linear"]
    return _result(
        checks,
        numbers,
        "“The magnitude error peaks at 3.8 %, for the selected input set. The angular "
        "deviation [...] (Equation 2.77) [...] peaks at an angle of 3.2°.” (§2.2.2, Fig. 2.7)",
        reason=(
            "Agreement to a few tenths, not to the digit: Table 2.1 does not say whether its "
            "inputs are steps or linear ramps (NOTES item 3). Read as steps (piecewise "
            f"constant) the peaks are {s[0]:.2f} % and {s[1]:.2f}°; as ramps {li[0]:.2f} % and "
            f"{li[1]:.2f}°. The step reading is the closer one for the magnitude."
        ),
        assumptions=[
            "Demonstrator of §2.2.2: R = 15 cm, r_r = 4.85 mm, d = 12.5 mm, r = 25 mm, 2N = 16, "
            "θ = 40° (aj.presets.atlas_demonstrator).",
            "Both readings of Table 2.1 are reported (steps and linear ramps).",
            f"Race tracking sampled every {numbers['sample_step_s'] * 1e3:.1f} ms.",
        ],
        arrays=arrays,
        headline=f"{s[0]:.2f} % / {s[1]:.2f}° (steps), {li[0]:.2f} % / {li[1]:.2f}° (ramps)",
        thesis_headline="3.8 % / 3.2°",
    )


@item(
    "singularity_maps",
    "Singularity maps: determinant against elevation and roller angle",
    2,
    "eqs. 2.48, 2.127, 2.132",
    {
        "eq_2_48_max_abs_error": (N, "1", "max |det[A] − (3√3/2) sin²θ cos θ| over the θ grid"),
        "eq_2_48_det_at_40deg": (N, "1", "det at θ = 40° (Atlas demonstrator)"),
        "eq_2_48_det_at_0deg": (N, "1", "det at θ = 0°"),
        "eq_2_48_det_at_90deg": (N, "1", "det at θ = 90°"),
        "eq_2_48_min_abs_det_interior": (N, "1", "min |det| for 0° < θ < 90° on the grid"),
        "eq_2_48_argmax_deg": (N, "deg", "θ of the largest |det| on the grid"),
        "eq_2_127_max_abs_error": (N, "1", "max |det[A] − (cot³α − 1)| (orthogonal layout)"),
        "eq_2_127_det_at_45deg": (N, "1", "det at α = 45° (Mecanum)"),
        "eq_2_127_zero_crossings_deg": (NL, "deg", "roller angles where det changes sign"),
        "eq_2_132_max_abs_error": (N, "1", "max |det − (3√3/2) cos θ (sin²θ + cot²α)|"),
        "eq_2_132_max_rel_error": (N, "1", "same, relative to max(1, |closed form|)"),
        "eq_2_132_min_abs_det_regular": (N, "1", "min |det| off θ = 90° and (0°, 90°)"),
        "eq_2_132_det_at_40deg_45deg": (N, "1", "det at θ = 40°, α = 45° (Mecanum Atlas)"),
        "grid_points": (I, "1", "number of (θ, α) points of the eq. 2.132 map"),
    },
)
def singularity_maps(ctx: Context) -> dict:
    atlas_det = jax.jit(
        jax.vmap(
            lambda th, al: aj.no_slip_condition(aj.presets.atlas(th, roller_angle=al)).determinant
        )
    )
    ortho_det = jax.jit(
        jax.vmap(
            lambda al: aj.no_slip_condition(aj.presets.orthogonal(roller_angle=al)).determinant
        )
    )
    c = 1.5 * math.sqrt(3.0)
    th_deg = np.linspace(0.0, 90.0, 181)
    th = np.radians(th_deg)
    d48 = np.asarray(atlas_det(jnp.asarray(th), jnp.full(th.shape, math.pi / 2)))
    c48 = c * np.sin(th) ** 2 * np.cos(th)
    al_deg = np.arange(5.25, 175.0, 0.5)  # 45° lies between two grid points
    al = np.radians(al_deg)
    d127 = np.asarray(ortho_det(jnp.asarray(al)))
    c127 = np.cos(al) ** 3 / np.sin(al) ** 3 - 1.0
    sgn = np.sign(d127)
    cross = [float(0.5 * (al_deg[i] + al_deg[i + 1])) for i in np.nonzero(sgn[:-1] != sgn[1:])[0]]
    tg, ag = np.meshgrid(np.linspace(0.0, 90.0, 91), np.linspace(5.0, 175.0, 69), indexing="ij")
    TH, AL = np.radians(tg), np.radians(ag)
    d132 = np.asarray(atlas_det(jnp.asarray(TH.ravel()), jnp.asarray(AL.ravel()))).reshape(TH.shape)
    c132 = c * np.cos(TH) * (np.sin(TH) ** 2 + (np.cos(AL) / np.sin(AL)) ** 2)
    regular = (tg < 90.0) & ~((tg == 0.0) & (ag == 90.0))
    d_ref = np.asarray(atlas_det(jnp.radians(jnp.array([40.0])), jnp.radians(jnp.array([45.0]))))
    d_45 = np.asarray(ortho_det(jnp.radians(jnp.array([45.0]))))
    interior = (th_deg > 0.0) & (th_deg < 90.0)
    e48 = float(np.max(np.abs(d48 - c48)))
    e127 = float(np.max(np.abs(d127 - c127)))
    e132 = float(np.max(np.abs(d132 - c132)))
    r132 = float(np.max(np.abs(d132 - c132) / np.maximum(1.0, np.abs(c132))))
    numbers = {
        "eq_2_48_max_abs_error": e48,
        "eq_2_48_det_at_40deg": float(d48[np.argmin(np.abs(th_deg - 40.0))]),
        "eq_2_48_det_at_0deg": float(d48[0]),
        "eq_2_48_det_at_90deg": float(d48[-1]),
        "eq_2_48_min_abs_det_interior": float(np.min(np.abs(d48[interior]))),
        "eq_2_48_argmax_deg": float(th_deg[np.argmax(np.abs(d48))]),
        "eq_2_127_max_abs_error": e127,
        "eq_2_127_det_at_45deg": float(d_45[0]),
        "eq_2_127_zero_crossings_deg": cross,
        "eq_2_132_max_abs_error": e132,
        "eq_2_132_max_rel_error": r132,
        "eq_2_132_min_abs_det_regular": float(np.min(np.abs(d132[regular]))),
        "eq_2_132_det_at_40deg_45deg": float(d_ref[0]),
        "grid_points": int(TH.size),
    }
    tol = 1e-10
    checks = [
        _check("eq_2_48", "det[A] of the Atlas layout equals eq. 2.48", e48, 0.0, e48 < tol, tol),
        _check(
            "eq_2_48_zeros",
            "det = 0 only at θ = 0° and 90°",
            [numbers["eq_2_48_det_at_0deg"], numbers["eq_2_48_det_at_90deg"]],
            [0.0, 0.0],
            abs(d48[0]) < tol
            and abs(d48[-1]) < tol
            and numbers["eq_2_48_min_abs_det_interior"] > tol,
            tol,
        ),
        _check(
            "eq_2_127",
            "det[A] of the orthogonal layout equals eq. 2.127",
            e127,
            0.0,
            e127 < tol,
            tol,
        ),
        _check(
            "eq_2_127_zero",
            "the only singular roller angle is α = 45°",
            cross,
            [45.0],
            len(cross) == 1 and abs(cross[0] - 45.0) < 1.0 and abs(d_45[0]) < tol,
            1.0,
        ),
        _check(
            "eq_2_132",
            "det of the Atlas layout with roller angle α equals eq. 2.132",
            r132,
            0.0,
            r132 < tol,
            tol,
        ),
        _check(
            "eq_2_132_zeros",
            "det ≠ 0 except at θ = 90° or (θ = 0°, α = 90°)",
            numbers["eq_2_132_min_abs_det_regular"],
            "> 0",
            numbers["eq_2_132_min_abs_det_regular"] > tol,
        ),
    ]
    return _result(
        checks,
        numbers,
        "“The determinant of this matrix will yield zero for (3√3/2) sin²θ cos θ = 0 (2.48) "
        "and so, the only singularities would be for θ = 0 and θ = ±90°.” “1/tan³α − 1 ≠ 0 "
        "(2.127) which corresponds to the condition that α ≠ 45°.” “(3√3/2) cos θ (sin²θ + "
        "cot²α) ≠ 0 (2.132) [...] the determinant is zero only if θ = 90° or if θ = 0° and "
        "α = 90° simultaneously.” (§2.1.2, §2.2.4)",
        assumptions=[
            "Atlas layout in the eq. 2.44 convention (aj.presets.atlas), orthogonal layout of "
            "eqs. 2.37-2.39; the closed forms are compared signed, as printed.",
            "Grids: θ in [0°, 90°] (0.5° steps), α in [5°, 175°] (0.5° steps); the (θ, α) map "
            "uses 1° × 2.5°.",
        ],
        arrays={
            "theta_deg": th_deg,
            "det_2_48": d48,
            "closed_2_48": c48,
            "alpha_deg": al_deg,
            "det_2_127": d127,
            "closed_2_127": c127,
            "map_theta_deg": tg,
            "map_alpha_deg": ag,
            "det_2_132": d132,
            "closed_2_132": c132,
        },
        headline=f"closed forms reproduced to {max(e48, e127, r132):.1e}",
        thesis_headline="eqs. 2.48, 2.127, 2.132",
    )


@item(
    "six_wheel_slip",
    "Six-wheel orthogonal layout: slip factor",
    2,
    "eqs. 2.106-2.110",
    {
        "slip_factor": (N, "1", "S (eq. 2.36) for ω = (1, 1, 1, 1.5, 1.5, 1.5)"),
        "slip_ratios": (NL, "1", "Sᵢ (eq. 2.35), six wheels"),
        "slip_ratios_eq_2_108": (NL, "1", "Sᵢ from the closed form eq. 2.108"),
        "slip_ratio_max_abs_error": (N, "1", "max |Sᵢ − eq. 2.108|"),
        "jacobian_ls_max_abs_error": (N, "rad/s per rad/s", "max |J_ls − eq. 2.107|"),
        "master_slave_speeds_rad_s": (NL, "rad/s", "wheel speeds with wheels 4-6 enslaved"),
        "master_slave_slip_factor": (N, "1", "S of the master-slave speeds (eq. 2.109)"),
        "thesis_slip_factor": (N, "1", "thesis value (0.52)"),
        "tolerance": (N, "1", "agreement tolerance (the thesis rounds to 2 decimals)"),
    },
)
def six_wheel_slip(ctx: Context) -> dict:
    lay = aj.presets.orthogonal6()
    w = np.array([1.0, 1.0, 1.0, 1.5, 1.5, 1.5])

    @jax.jit
    def six(lay, w):
        ms, _ = aj.master_slave_speeds(lay, w[:3])
        return (
            aj.slip_indicator(lay, w),
            aj.slip_ratios(lay, w),
            aj.jacobian(lay),
            ms,
            aj.slip_indicator(lay, ms),
        )

    S, Si, J, ms, S_ms = (np.asarray(x) for x in six(lay, jnp.asarray(w)))
    S, S_ms = float(S), float(S_ms)
    Si_cf = np.array([0.5 * (1.0 - w[((i + 2) % 6)] / w[i - 1]) for i in range(1, 7)])
    r_over_R = float(np.asarray(lay.wheel_radii)[0] / np.asarray(lay.sphere_radius))
    J_cf = r_over_R * np.array(
        [[0, 0, -0.5, 0, 0, -0.5], [-0.5, 0, 0, -0.5, 0, 0], [0, -0.5, 0, 0, -0.5, 0]]
    )
    tol = 0.005
    numbers = {
        "slip_factor": S,
        "slip_ratios": _fl(Si),
        "slip_ratios_eq_2_108": _fl(Si_cf),
        "slip_ratio_max_abs_error": float(np.max(np.abs(Si - Si_cf))),
        "jacobian_ls_max_abs_error": float(np.max(np.abs(J - J_cf))),
        "master_slave_speeds_rad_s": _fl(ms),
        "master_slave_slip_factor": S_ms,
        "thesis_slip_factor": 0.52,
        "tolerance": tol,
    }
    checks = [
        _check("slip_factor", "S for eq. 2.110", S, 0.52, abs(S - 0.52) <= tol, tol),
        _check(
            "eq_2_108",
            "slip ratios equal eq. 2.108",
            numbers["slip_ratio_max_abs_error"],
            0.0,
            numbers["slip_ratio_max_abs_error"] < 1e-12,
            1e-12,
        ),
        _check(
            "eq_2_107",
            "least-squares Jacobian equals eq. 2.107",
            numbers["jacobian_ls_max_abs_error"],
            0.0,
            numbers["jacobian_ls_max_abs_error"] < 1e-12,
            1e-12,
        ),
        _check(
            "eq_2_109",
            "enslaving wheels 4-6 to 1-3 removes the slip",
            S_ms,
            0.0,
            S_ms < 1e-12,
            1e-12,
        ),
    ]
    return _result(
        checks,
        numbers,
        "“For example, consider ω₁ = ω₂ = ω₃ = 1, ω₄ = ω₅ = ω₆ = 1.5 (2.110) resulting in a "
        "slip factor of S = 0.52.” (§2.2.3, eqs. 2.107-2.110)",
        assumptions=["Six-wheel layout of eqs. 2.101-2.105 (aj.presets.orthogonal6)."],
        arrays={"speeds": w, "slip_ratios": Si, "slip_ratios_cf": Si_cf},
        headline=f"S = {S:.4f}",
        thesis_headline="S = 0.52",
    )


@item(
    "triple_race_collinear",
    "Triple-race wheels: the collinear slip-free example",
    2,
    "eqs. 2.83-2.86, 2.99-2.100",
    {
        "contact_dirs_max_abs_error": (N, "1", "max |R̂ᵢ − eq. 2.99|"),
        "induced_dirs_max_abs_error": (N, "1", "max |Ω̂ᵢ − eq. 2.100|"),
        "det_contact_dirs": (N, "1", "det[R̂ᵢ] (eq. 2.85), must vanish"),
        "det_rows": (N, "1", "det[Ω̂ᵢ] (eq. 2.86), must not vanish"),
        "collinear_no_slip": (B, "-", "both conditions met (collinear layout)"),
        "orthogonal_no_slip": (B, "-", "both conditions met (orthogonal layout)"),
        "atlas_no_slip": (B, "-", "both conditions met (Atlas layout, 40°)"),
        "slip_factor_consistent_speeds": (
            N,
            "1",
            "S with all outer races engaged, ω = (0, R/r, 0)",
        ),
        "slip_factor_generic_speeds": (N, "1", "S with all outer races engaged, ω = (1, 1, 1)"),
        "orthogonal_slip_factor_generic_speeds": (N, "1", "same, orthogonal layout"),
    },
)
def triple_race_collinear(ctx: Context) -> dict:
    lay = aj.presets.collinear()
    s = math.sqrt(0.5)
    Rh_cf = np.array([[1.0, 0, 0], [s, s, 0], [0, 1.0, 0]])
    Om_cf = np.array([[0.0, 1, 0], [0, 0, 1], [1, 0, 0]])

    @jax.jit
    def conditions(lay, ortho, atlas, speeds):
        outer = jnp.array([1, 1, 1], dtype=jnp.int32)
        motion = jax.vmap(
            lambda L, w: aj.triple_race_motion(L, w, outer).slip_indicator, in_axes=(None, 0)
        )
        return (
            aj.triple_race_condition(lay),
            aj.triple_race_condition(ortho),
            aj.triple_race_condition(atlas),
            motion(lay, speeds),
            motion(ortho, speeds),
        )

    ortho = aj.presets.orthogonal(race_type="triple", race_offsets=0.02, roller_radii=0.005)
    atlas = aj.presets.atlas(
        math.radians(40.0), race_type="triple", race_offsets=0.02, roller_radii=0.005
    )
    ratio = float(np.asarray(lay.sphere_radius) / np.asarray(lay.wheel_radii)[1])
    speeds = jnp.array([[0.0, ratio, 0.0], [1.0, 1.0, 1.0]])
    cond, c_o, c_a, s_col, s_ort = conditions(lay, ortho, atlas, speeds)
    numbers = {
        "contact_dirs_max_abs_error": float(np.max(np.abs(np.asarray(lay.contact_dirs) - Rh_cf))),
        "induced_dirs_max_abs_error": float(np.max(np.abs(np.asarray(lay.induced_dirs) - Om_cf))),
        "det_contact_dirs": _f(cond.det_contact_dirs),
        "det_rows": _f(cond.det_rows),
        "collinear_no_slip": bool(cond.no_slip),
        "orthogonal_no_slip": bool(c_o.no_slip),
        "atlas_no_slip": bool(c_a.no_slip),
        "slip_factor_consistent_speeds": _f(s_col[0]),
        "slip_factor_generic_speeds": _f(s_col[1]),
        "orthogonal_slip_factor_generic_speeds": _f(s_ort[1]),
    }
    checks = [
        _check(
            "eq_2_99_2_100",
            "collinear layout has the R̂ᵢ, Ω̂ᵢ of eqs. 2.99-2.100",
            max(numbers["contact_dirs_max_abs_error"], numbers["induced_dirs_max_abs_error"]),
            0.0,
            max(numbers["contact_dirs_max_abs_error"], numbers["induced_dirs_max_abs_error"])
            < 1e-12,
            1e-12,
        ),
        _check(
            "conditions",
            "R̂ᵢ dependent and Ω̂ᵢ independent (eqs. 2.85-2.86)",
            [numbers["det_contact_dirs"], numbers["det_rows"]],
            [0.0, "≠ 0"],
            bool(cond.no_slip),
        ),
        _check(
            "benchmarks_fail",
            "orthogonal and Atlas layouts do not meet the n = 6 condition",
            [bool(c_o.no_slip), bool(c_a.no_slip)],
            [False, False],
            not bool(c_o.no_slip) and not bool(c_a.no_slip),
        ),
        _check(
            "slip_free_motion",
            "with all outer races engaged a slip-free motion exists",
            numbers["slip_factor_consistent_speeds"],
            0.0,
            numbers["slip_factor_consistent_speeds"] < 1e-9,
            1e-9,
        ),
    ]
    return _result(
        checks,
        numbers,
        "“It is clear that the three induced angular velocities are linearly independent, "
        "while all position unit vectors lie in the XY plane, thus being linearly dependent.” "
        "(eqs. 2.99-2.100); the condition “denotes the need for R̂ᵢ to be linearly dependent "
        "while Ω̂ᵢ are linearly independent” (eq. 2.86), which the orthogonal and Atlas cases "
        "“do not simultaneously fulfill” (eqs. 2.93, 2.98).",
        reason=(
            "The condition is one of existence: with all outer races engaged a slip-free "
            "motion exists (Ω normal to the contact plane, ω = (0, R/r, 0) gives S = "
            f"{numbers['slip_factor_consistent_speeds']:.1e}), but generic wheel speeds still "
            f"slip (ω = (1, 1, 1): S = {numbers['slip_factor_generic_speeds']:.3f})."
        ),
        assumptions=[
            "Collinear layout of eqs. 2.99-2.100 (aj.presets.collinear: R = 1 m, r = 5 cm, "
            "race offset d = 2 cm, r_r = 5 mm; the thesis gives no dimensions)."
        ],
        arrays={
            "contact_dirs": np.asarray(lay.contact_dirs),
            "induced_dirs": np.asarray(lay.induced_dirs),
        },
        headline=f"det[R̂] = {numbers['det_contact_dirs']:.1e}, det[Ω̂] = {numbers['det_rows']:.3f}",
        thesis_headline="R̂ᵢ dependent, Ω̂ᵢ independent",
    )


# ================================================================ chapter 3
def _orth(eta, **kw):
    return aj.thesis_orthogonal_params(eta=float(eta), **kw)


@item(
    "fig_3_3_3_5_perfect_world",
    "“Perfect world”: Ω, q and R_l under constant torques and force",
    3,
    "Figs. 3.3-3.5, §3.2.1",
    {
        "duration_s": (N, "s", "simulated time"),
        "omega_slope_rad_s2": (NL, "rad/s²", "fitted dΩ/dt (x, y, z)"),
        "omega_slope_closed_form_rad_s2": (NL, "rad/s²", "(R/r) Σ Tᵢ Ω̂ᵢ / (I_s + I_w R²/r²)"),
        "omega_slope_max_rel_error": (N, "1", "max |fit − closed form| / |closed form|"),
        "omega_linearity_max_residual_rad_s": (N, "rad/s", "max residual of the linear fit"),
        "final_omega_rad_s": (NL, "rad/s", "Ω at the end of the run"),
        "quaternion_max_abs_error": (N, "1", "max |q − closed form (constant axis)|"),
        "quaternion_norm_max_error": (N, "1", "max ||q| − 1|"),
        "platform_acceleration_m_s2": (NL, "m/s²", "fitted R̈_l (x, y, z)"),
        "platform_acceleration_closed_form_m_s2": (NL, "m/s²", "P / M_T"),
        "platform_position_max_rel_error": (N, "1", "max |R_l − ½ (P/M_T) t²| / max|R_l|"),
        "max_relative_displacement_m": (N, "m", "max |ΔR| (sphere relative to the platform)"),
    },
)
def fig_3_3_3_5_perfect_world(ctx: Context) -> dict:
    st = ctx.settings
    T = np.array([0.1, 0.2, 0.3])
    P = np.array([0.1, 0.2, 0.3])
    p = _orth(0.0, rigid_contact=True, rigid_mount=True)
    drive = aj.constant_torque_drive(tuple(T), platform_force=tuple(P))
    (res,) = _run(ctx, "torque", [p], drive)
    tr = res.trajectory
    t, Om, q, Rl = tr.ts, tr.Omega, tr.q, tr.platform_position
    lay = p.layout
    R, r = float(lay.sphere_radius), float(np.asarray(lay.wheel_radii)[0])
    I_s, I_w = float(np.asarray(p.sphere_inertia)[0, 0]), float(np.asarray(p.wheel_inertias)[0])
    slope_cf = (R / r) * (np.asarray(lay.induced_dirs).T @ T) / (I_s + I_w * R**2 / r**2)
    fit = np.polyfit(t, Om, 1)
    slope = fit[0]
    resid = Om - (np.outer(t, fit[0]) + fit[1])
    u = slope_cf / np.linalg.norm(slope_cf)
    phi = 0.5 * np.linalg.norm(slope_cf) * t**2
    q_cf = np.concatenate([np.cos(phi / 2)[:, None], np.sin(phi / 2)[:, None] * u[None]], 1)
    a_cf = P / float(p.total_mass)
    acc = 2.0 * np.polyfit(t, Rl, 2)[0]
    Rl_cf = 0.5 * np.outer(t**2, a_cf)
    numbers = {
        "duration_s": float(st.t_ch3_s),
        "omega_slope_rad_s2": _fl(slope),
        "omega_slope_closed_form_rad_s2": _fl(slope_cf),
        "omega_slope_max_rel_error": float(
            np.max(np.abs(slope - slope_cf)) / np.max(np.abs(slope_cf))
        ),
        "omega_linearity_max_residual_rad_s": float(np.max(np.abs(resid))),
        "final_omega_rad_s": _fl(Om[-1]),
        "quaternion_max_abs_error": float(np.max(np.abs(q - q_cf))),
        "quaternion_norm_max_error": float(np.max(np.abs(np.linalg.norm(q, axis=1) - 1.0))),
        "platform_acceleration_m_s2": _fl(acc),
        "platform_acceleration_closed_form_m_s2": _fl(a_cf),
        "platform_position_max_rel_error": float(
            np.max(np.abs(Rl - Rl_cf)) / np.max(np.abs(Rl_cf))
        ),
        "max_relative_displacement_m": float(res.peak_displacement_m),
    }
    tol = 1e-6
    checks = [
        _check(
            "omega_linear",
            "Ω grows linearly (Fig. 3.3)",
            numbers["omega_linearity_max_residual_rad_s"],
            0.0,
            numbers["omega_linearity_max_residual_rad_s"] < tol * np.max(np.abs(Om)),
            tol,
        ),
        _check(
            "omega_slope",
            "slope equals the energy balance of eqs. 3.39-3.40",
            numbers["omega_slope_max_rel_error"],
            0.0,
            numbers["omega_slope_max_rel_error"] < tol,
            tol,
        ),
        _check(
            "quaternion",
            "q is harmonic, rotation about a constant axis (Fig. 3.4)",
            numbers["quaternion_max_abs_error"],
            0.0,
            numbers["quaternion_max_abs_error"] < 1e-5,
            1e-5,
        ),
        _check(
            "platform",
            "R_l is parabolic, ½ (P/M_T) t² (Fig. 3.5)",
            numbers["platform_position_max_rel_error"],
            0.0,
            numbers["platform_position_max_rel_error"] < tol,
            tol,
        ),
        _check(
            "no_relative_motion",
            "no relative motion sphere/platform",
            numbers["max_relative_displacement_m"],
            0.0,
            numbers["max_relative_displacement_m"] == 0.0,
            0.0,
        ),
    ]
    return _result(
        checks,
        numbers,
        "“Figure 3.3 shows the development of the angular velocity vector components of the "
        "sphere. Both the linear behaviour and the magnitudes behave as predicted [...]. The "
        "harmonic plots represent motion about a constant axis, and the increasing frequency "
        "indicates an increasing angular velocity [Fig. 3.4] [...] [R_l] is expected to develop "
        "in a parabolic fashion [Fig. 3.5] [...] there is no relative linear motion between the "
        "sphere and the linear platform.” (§3.2.1; T = 0.1/0.2/0.3 N·m, P = 0.1/0.2/0.3 N)",
        assumptions=[
            "Orthogonal §3.2.1 platform, η = 0, rigid contact and mount "
            "(aj.thesis_orthogonal_params).",
            f"Duration {st.t_ch3_s:g} s (the thesis does not state it); wheel inertia "
            "I_w = ½ m r² and sphere inertia ⅔ M_s R² (thin shell), NOTES item 9.",
        ],
        arrays={"t": t, "Omega": Om, "q": q, "Rl": Rl, "q_cf": q_cf},
        headline="Ω linear, q harmonic, R_l parabolic, ΔR ≡ 0 (errors < 1e-6)",
        thesis_headline="linear / harmonic / parabolic, no relative motion",
    )


def _rigid_orthogonal(ctx: Context, etas) -> dict:
    """Rigid (contact and mount) orthogonal runs at ω = (0.1, 1.2, 0.3), cached by η."""
    cache = ctx.cache.setdefault("rigid_orthogonal", {})
    todo = [float(e) for e in etas if float(e) not in cache]
    if todo:
        ps = [_orth(e, rigid_contact=True, rigid_mount=True) for e in todo]
        drive = aj.constant_speed_drive(W_311)
        cache.update(zip(todo, _run(ctx, "rigid", ps, drive)))
    return {float(e): cache[float(e)] for e in etas}


def _gap_runs(x, threshold):
    """Number of excursions of |x| above `threshold` (one per roller gap)."""
    above = np.abs(x) > threshold
    return int(np.sum(above[1:] & ~above[:-1]) + int(above[0]))


@item(
    "fig_3_6_3_9_rigid_displacement",
    "Imperfect wheels, rigid system: ΔR(t) for η = 0.3, 0.4, 0.4485, 0.6",
    3,
    "Figs. 3.6-3.9, eqs. 3.6-3.11",
    {
        "eta": (NL, "1", "roundness ratios of Figs. 3.6-3.9"),
        "peak_displacement_m": (NL, "m", "max |ΔR| per η"),
        "gap_depth_m": (NL, "m", "Δr (eq. 3.6) per η"),
        "peak_over_gap_depth": (NL, "1", "max |ΔR| / Δr (≤ √3 for three wheels)"),
        "gap_passes_wheel_2": (IL, "1", "roller gaps seen in ΔR_y (wheel 2) per η"),
        "gap_passes_expected": (I, "1", "⌊ω₂ t₁ n/2π⌋ + 1"),
        "gap_passing_frequency_hz": (N, "Hz", "n ω₂ / 2π"),
        "duration_s": (N, "s", "simulated time"),
    },
)
def fig_3_6_3_9_rigid_displacement(ctx: Context) -> dict:
    st = ctx.settings
    etas = (0.3, 0.4, 0.4485, 0.6)
    runs = _rigid_orthogonal(ctx, etas)
    peaks = np.array([float(runs[e].peak_displacement_m) for e in etas])
    depth = np.asarray(aj.gap_depth(N_STD, jnp.asarray(etas), R_B, R_CH3))
    passes = [
        _gap_runs(runs[e].trajectory.displacement[:, 1], 1e-6 * d) for e, d in zip(etas, depth)
    ]
    expected = int(math.floor(W_311[1] * st.t_ch3_s * N_STD / (2 * math.pi))) + 1
    numbers = {
        "eta": list(etas),
        "peak_displacement_m": _fl(peaks),
        "gap_depth_m": _fl(depth),
        "peak_over_gap_depth": _fl(peaks / depth),
        "gap_passes_wheel_2": passes,
        "gap_passes_expected": expected,
        "gap_passing_frequency_hz": N_STD * W_311[1] / (2 * math.pi),
        "duration_s": float(st.t_ch3_s),
    }
    grows = bool(np.all(np.diff(peaks) > 0))
    checks = [
        _check("grows_with_eta", "max |ΔR| grows with η", _fl(peaks), "increasing", grows),
        _check(
            "same_frequency",
            "no change in the frequency of the peaks",
            passes,
            [expected] * 4,
            all(p == expected for p in passes),
        ),
        _check(
            "input_magnitude",
            "ΔR has the magnitude of the wheel-shape input",
            _fl(peaks / depth),
            "1 ≤ ratio ≤ √3",
            bool(np.all((peaks / depth >= 1 - 1e-3) & (peaks / depth <= math.sqrt(3)))),
        ),
    ]
    return _result(
        checks,
        numbers,
        "“From Figures 3.6 through 3.9 it is observed that the lower the roundness ratio, the "
        "smoother the motion, as the magnitude grows with the roundness ratio [...]. Looking at "
        "the plots reveals also that there is no change in the frequency of the peaks observed "
        "in the plots.” Expected: relative motion “of the same magnitude as the input signal, "
        "that is, the shape of the omnidirectional wheel”. (§3.2.1)",
        assumptions=[
            "The thesis does not state the wheel speeds of Figs. 3.6-3.9; ω = (0.1, 1.2, 0.3) "
            "rad/s of its non-rigid case (§3.2.1) is used.",
            f"Printed wheel profile (eq. 3.11, a full sine period per gap, NOTES item 4); "
            f"14 rollers, r_b = 7.58 cm, R = 1.22 m; {st.t_ch3_s:g} s from θ = 0.",
        ],
        arrays={"etas": etas, "runs": {e: runs[e].trajectory for e in etas}, "depth": depth},
        headline=", ".join(f"{p * 1e3:.3f}" for p in peaks) + " mm",
        thesis_headline="grows with η, same peak frequency",
    )


@item(
    "fig_3_10_peak_vs_eta",
    "Peak displacement against the roundness ratio (rigid system)",
    3,
    "Fig. 3.10",
    {
        "eta": (NL, "1", "η grid"),
        "peak_displacement_m": (NL, "m", "max |ΔR| per η (rigid, ω = (0.1, 1.2, 0.3) rad/s)"),
        "gap_depth_m": (NL, "m", "Δr (eq. 3.6) per η"),
        "peak_at_eta_0_m": (N, "m", "max |ΔR| for a perfectly round wheel"),
        "increasing_steps": (I, "1", "grid steps where the peak increases"),
        "grid_steps": (I, "1", "number of grid steps"),
    },
)
def fig_3_10_peak_vs_eta(ctx: Context) -> dict:
    etas = tuple(float(e) for e in ctx.settings.eta_grid)
    runs = _rigid_orthogonal(ctx, etas)
    peaks = np.array([float(runs[e].peak_displacement_m) for e in etas])
    depth = np.asarray(aj.gap_depth(N_STD, jnp.asarray(etas), R_B, R_CH3))
    inc = int(np.sum(np.diff(peaks) > 0))
    numbers = {
        "eta": list(etas),
        "peak_displacement_m": _fl(peaks),
        "gap_depth_m": _fl(depth),
        "peak_at_eta_0_m": float(peaks[0]),
        "increasing_steps": inc,
        "grid_steps": len(etas) - 1,
    }
    checks = [
        _check(
            "monotonic",
            "max |ΔR| increases with η over the grid",
            inc,
            len(etas) - 1,
            inc == len(etas) - 1,
        ),
        _check(
            "round_wheel",
            "a perfectly round wheel (η = 0) gives no vibration",
            float(peaks[0]),
            0.0,
            float(peaks[0]) == 0.0,
            0.0,
        ),
    ]
    return _result(
        checks,
        numbers,
        "“[...] it was shown, as expected, that increasing the roundness ratio increases the "
        "maximal magnitude of the vibratory motion of the centre of the sphere.” (§3.2.1 "
        "Discussion; Fig. 3.10: “Maximum magnitude of ΔR as a function of η”)",
        assumptions=["As Figs. 3.6-3.9 (rigid, ω = (0.1, 1.2, 0.3) rad/s, printed profile)."],
        arrays={"eta": np.array(etas), "peak": peaks, "depth": depth},
        headline=f"{peaks[0] * 1e3:.2f} → {peaks[-1] * 1e3:.2f} mm, increasing",
        thesis_headline="increasing with η",
    )


def _hf_rms(x, dt, f_cut=15.0):
    """RMS of the part of x (T, 3) above `f_cut` Hz (the secondary vibration: the 22 Hz and
    200 Hz modes, well above the ≤ 6 Hz wheel-shape excitation)."""
    X = np.fft.rfft(x - x.mean(0), axis=0)
    f = np.fft.rfftfreq(x.shape[0], dt)
    X[f < f_cut] = 0.0
    xh = np.fft.irfft(X, n=x.shape[0], axis=0)
    return float(np.sqrt(np.mean(np.sum(xh**2, axis=1))))


@item(
    "fig_3_11_3_13_non_rigid",
    "Non-rigid sphere: total and elastic sphere-centre displacement for C = 0, 8500, 20000",
    3,
    "Figs. 3.11-3.13, eqs. 3.41-3.42",
    {
        "damping_n_s_per_m": (NL, "N s/m", "contact damping C of Figs. 3.11-3.13"),
        "total_peak_m": (NL, "m", "max |ΔR| total (Δ + δ + r_w − r_b) per C"),
        "elastic_peak_m": (NL, "m", "max |elastic part| (Δ + δ) per C"),
        "rigid_peak_m": (N, "m", "max |ΔR| of the rigid system (Fig. 3.8)"),
        "total_over_rigid": (NL, "1", "total peak / rigid peak"),
        "elastic_over_rigid": (NL, "1", "elastic peak / rigid peak"),
        "orders_of_magnitude_elastic": (NL, "1", "log10(rigid peak / elastic peak)"),
        "high_frequency_rms_m": (NL, "m", "RMS of the elastic part above 15 Hz per C"),
        "rigid_mount_elastic_peak_m": (NL, "m", "elastic peak with a rigid mount (Δ ≡ 0) per C"),
        "rigid_mount_total_peak_m": (NL, "m", "total peak with a rigid mount per C"),
        "mode_frequencies_hz": (NL, "Hz", "distinct natural frequencies (compliant mount)"),
        "rigid_mount_mode_frequency_hz": (N, "Hz", "natural frequency with a rigid mount"),
        "velocity_jump_m_per_s": (NL, "m/s", "slope jump ωᵢ Δr n/η at a gap edge, per wheel"),
        "estimate_rigid_mount_elastic_m": (NL, "m", "M_s Δv₂ / C for C > 0 (overdamped contact)"),
        "estimate_compliant_elastic_m": (N, "m", "Δv₂ / (2π f_low), undamped upper estimate"),
        "eq_3_3_total_peak_m": (
            NL + "|null",
            "m",
            "total peak with the printed eq. 3.3 forcing per C (null in quick mode)",
        ),
        "eq_3_3_elastic_peak_m": (
            NL + "|null",
            "m",
            "elastic peak, printed eq. 3.3 forcing, per C (null in quick mode)",
        ),
        "eq_3_3_rigid_mount_elastic_peak_m": (
            NL + "|null",
            "m",
            "elastic peak, printed eq. 3.3 forcing, rigid mount, per C (null in quick mode)",
        ),
        "notes_prototype_elastic_peak_m": (NL, "m", "NOTES prototype elastic peaks per C"),
        "notes_prototype_total_peak_c8500_m": (N, "m", "NOTES prototype total peak, C = 8500"),
        "scipy_reference_elastic_peak_c8500_m": (N, "m", "independent scipy solution, C = 8500"),
        "scipy_reference_total_peak_c8500_m": (N, "m", "same, total displacement"),
        "gap_passing_frequency_hz": (N, "Hz", "roller gaps per second of the fastest wheel"),
        "in_gap_frequency_hz": (N, "Hz", "frequency of the in-gap sine (eq. 3.11), fastest wheel"),
        "duration_s": (N, "s", "simulated time"),
        "time_step_s": (N, "s", "vibration time step"),
    },
)
def fig_3_11_3_13_non_rigid(ctx: Context) -> dict:
    st = ctx.settings
    Cs = (0.0, 8500.0, 20000.0)
    drive = aj.constant_speed_drive(W_311)
    ps = [_orth(ETA_ATLAS, contact_damping=C) for C in Cs]
    res = _run(ctx, "nonrigid", ps, drive)
    pm = [_orth(ETA_ATLAS, contact_damping=C, rigid_mount=True) for C in Cs]
    res_m = _run(ctx, "sweep", pm, drive)
    # the thesis' printed forcing −M_s r̈_w with r̈_w from eq. 3.3 (no gap-edge impulses);
    # full report only (two more compiled configurations)
    tot_p = el_p = el_pm = None
    if st.printed_forcing:
        pp = [_orth(ETA_ATLAS, contact_damping=C, excitation_form="eq_3_3") for C in Cs]
        ppm = [
            _orth(ETA_ATLAS, contact_damping=C, rigid_mount=True, excitation_form="eq_3_3")
            for C in Cs
        ]
        res_p, res_pm = _run(ctx, "sweep", pp, drive), _run(ctx, "sweep", ppm, drive)
        tot_p = np.array([float(r.peak_displacement_m) for r in res_p])
        el_p = np.array([float(r.peak_elastic_displacement_m) for r in res_p])
        el_pm = np.array([float(r.peak_elastic_displacement_m) for r in res_pm])
    rigid = float(_rigid_orthogonal(ctx, (ETA_ATLAS,))[ETA_ATLAS].peak_displacement_m)
    tot = np.array([float(r.peak_displacement_m) for r in res])
    el = np.array([float(r.peak_elastic_displacement_m) for r in res])
    el_m = np.array([float(r.peak_elastic_displacement_m) for r in res_m])
    tot_m = np.array([float(r.peak_displacement_m) for r in res_m])
    h = st.nonrigid_dt_s * st.nonrigid_substeps
    hf = np.array([_hf_rms(r.trajectory.elastic_displacement, h) for r in res])
    f_modes = np.unique(np.round(np.asarray(_modes_hz(_strong(ps[1]))[0]), 6))
    f_rm = float(np.asarray(_modes_hz(_strong(pm[1]))[0])[0])
    v_unit = float(np.asarray(aj.peak_excitation(ps[1].shape, R_CH3).velocity)[0])
    dv = v_unit * np.array(W_311)
    est_rm = [M_S * dv.max() / C for C in Cs[1:]]
    est_c = float(dv.max() / (2 * math.pi * f_modes[0]))
    numbers = {
        "damping_n_s_per_m": list(Cs),
        "total_peak_m": _fl(tot),
        "elastic_peak_m": _fl(el),
        "rigid_peak_m": rigid,
        "total_over_rigid": _fl(tot / rigid),
        "elastic_over_rigid": _fl(el / rigid),
        "orders_of_magnitude_elastic": _fl(np.log10(rigid / el)),
        "high_frequency_rms_m": _fl(hf),
        "rigid_mount_elastic_peak_m": _fl(el_m),
        "rigid_mount_total_peak_m": _fl(tot_m),
        "mode_frequencies_hz": _fl(f_modes),
        "rigid_mount_mode_frequency_hz": f_rm,
        "velocity_jump_m_per_s": _fl(dv),
        "estimate_rigid_mount_elastic_m": _fl(est_rm),
        "estimate_compliant_elastic_m": est_c,
        "eq_3_3_total_peak_m": None if tot_p is None else _fl(tot_p),
        "eq_3_3_elastic_peak_m": None if el_p is None else _fl(el_p),
        "eq_3_3_rigid_mount_elastic_peak_m": None if el_pm is None else _fl(el_pm),
        "notes_prototype_elastic_peak_m": list(NOTES_PROTOTYPE_ELASTIC),
        "notes_prototype_total_peak_c8500_m": NOTES_PROTOTYPE_TOTAL_C8500,
        "scipy_reference_elastic_peak_c8500_m": SCIPY_REFERENCE_ELASTIC_C8500,
        "scipy_reference_total_peak_c8500_m": SCIPY_REFERENCE_TOTAL_C8500,
        "gap_passing_frequency_hz": N_STD * max(W_311) / (2 * math.pi),
        "in_gap_frequency_hz": N_STD / ETA_ATLAS * max(W_311) / (2 * math.pi),
        "duration_s": float(st.t_ch3_s),
        "time_step_s": float(st.nonrigid_dt_s),
    }
    damped_change = (tot[1:] - tot[0]) / tot[0]
    have_p = tot_p is not None
    notes_dev = float(np.max(np.abs(el_pm - np.array(NOTES_PROTOTYPE_ELASTIC)))) if have_p else None
    checks = [
        _check(
            "orders_total",
            "total ΔR orders of magnitude below the rigid system",
            _fl(tot / rigid),
            "≤ 0.1",
            bool(np.all(tot / rigid <= 0.1)),
            0.1,
        ),
        _check(
            "orders_elastic",
            "elastic part orders of magnitude below the rigid system",
            _fl(el / rigid),
            "≤ 0.1",
            bool(np.all(el / rigid <= 0.1)),
            0.1,
        ),
        _check(
            "damping_slight",
            "damping: noticeable but very slight reduction of the total",
            _fl(damped_change),
            "−20 % < change < 0",
            bool(np.all((damped_change < 0) & (damped_change > -0.2))),
            0.2,
        ),
        _check(
            "damping_high_frequency",
            "damping removes the secondary high-frequency vibration",
            _fl(hf),
            "decreasing with C",
            bool(hf[1] < 0.5 * hf[0] and hf[2] < 0.5 * hf[0]),
        ),
        _check(
            "notes_total_printed_forcing",
            "printed eq. 3.3 forcing reproduces the NOTES prototype total (C = 8500)",
            float(tot_p[1]) if have_p else None,
            NOTES_PROTOTYPE_TOTAL_C8500,
            bool(abs(tot_p[1] / NOTES_PROTOTYPE_TOTAL_C8500 - 1) < 1e-4) if have_p else "n/a",
            1e-4,
        ),
        _check(
            "notes_elastic_printed_forcing",
            "printed forcing, rigid mount: NOTES prototype elastic peaks (2-digit rounding)",
            _fl(el_pm) if have_p else None,
            list(NOTES_PROTOTYPE_ELASTIC),
            bool(notes_dev <= 0.5e-6) if have_p else "n/a",
            0.5e-6,
        ),
    ]
    return _result(
        checks,
        numbers,
        "“Comparing with the previous examples that had a completely rigid sphere, we can see "
        "that the magnitude of the vibration is orders of magnitude lower than that of the rigid "
        "system.” (Fig. 3.11) “[...] adding damping to the system, shows a noticeable but very "
        "slight reduction in the magnitude of the vibration. It does appear, however to dampen "
        "the secondary higher frequency vibration.” (Figs. 3.12-3.13, §3.2.1)",
        reason=(
            "“Orders of magnitude lower” holds for neither quantity here. The total sphere-centre "
            f"displacement (Δ + δ + r_w) follows the wheel shape: {tot[1] * 1e3:.3f} mm at "
            f"C = 8500 against {rigid * 1e3:.3f} mm rigid (NOTES prototype 0.7172 mm, exact "
            "scipy solution 0.7140 mm), because the excitation (gap passes ≤ "
            f"{numbers['gap_passing_frequency_hz']:.1f} Hz, in-gap sine ≤ "
            f"{numbers['in_gap_frequency_hz']:.1f} Hz) is far below the {f_modes[0]:.0f} Hz and "
            f"{f_modes[-1]:.0f} Hz modes "
            "(NOTES item 7). The elastic part (Δ + δ) is smaller but only by about one order: "
            f"{el[1] * 1e3:.4f} mm at C = 8500 (NOTES prototype 0.009 mm; an independent scipy "
            "solution of the same equations gives 0.0763 mm). The printed profile's slope jumps "
            "at both gap edges (NOTES item 4) impose velocity jumps Δv = ω Δr n/η "
            f"(up to {dv.max() * 1e3:.1f} mm/s) on the contact, which excite the "
            f"{f_modes[0]:.0f} Hz / {f_modes[-1]:.0f} Hz modes (estimate Δv/(2π f) = "
            f"{est_c * 1e3:.3f} mm). With a rigid mount the contact is an overdamped "
            f"sphere-on-spring (ζ ≫ 1) and the elastic part drops to {el_m[1] * 1e3:.4f} mm "
            f"(estimate M_s Δv/C = {est_rm[0] * 1e3:.4f} mm), the order of the NOTES figure. "
            + (
                "The NOTES prototype figures are those of the thesis' printed forcing (−M_s r̈_w "
                "with r̈_w from eq. 3.3, which drops the gap-edge impulses; excitation_form="
                f"'eq_3_3'): total {tot_p[1] * 1e3:.4f} mm at C = 8500 (NOTES 0.7172 mm) and, "
                "with the mount held rigid, elastic "
                f"{', '.join(f'{x * 1e3:.4f}' for x in el_pm)} mm for C = 0/8500/20000 (NOTES "
                "0.018/0.009/0.005 mm); with the printed forcing and the compliant mount the "
                f"elastic part is {el_p[1] * 1e3:.4f} mm at C = 8500. "
                if have_p
                else "The full report also runs the printed eq. 3.3 forcing, which reproduces "
                "the NOTES prototype figures. "
            )
            + f"Damping lowers the total by {-damped_change[0] * 100:.1f} % (C = 0 → 8500), then "
            f"changes it by {(tot[2] / tot[1] - 1) * 100:+.1f} % (8500 → 20000), and removes "
            f"{(1 - hf[1] / hf[0]) * 100:.0f} % of the content above 15 Hz (the 22 Hz mode), as "
            "the thesis says."
        ),
        assumptions=[
            "Orthogonal §3.2.1 platform, η = 0.4485, K = 188208 N/m, ω = (0.1, 1.2, 0.3) rad/s "
            f"(Fig. 3.11), {st.t_ch3_s:g} s from rest.",
            "Mount k = 2·10⁵ N/m, c = 50 N s/m, K' = 0 (not in the thesis; NOTES prototype, "
            "NOTES item 9); per-contact model of §3.1.2; physical closure sign.",
            f"Vibration time step {st.nonrigid_dt_s:g} s; rigid-mount and printed-forcing "
            f"(excitation_form='eq_3_3') runs at {st.sweep_dt_s:g} s.",
        ],
        arrays={"C": Cs, "runs": [r.trajectory for r in res], "rigid": rigid},
        headline=f"total {tot[1] * 1e3:.3f} mm, elastic {el[1] * 1e3:.4f} mm (C = 8500)",
        thesis_headline="“orders of magnitude lower” than rigid",
    )


# ================================================================ chapter 4
def _profile(shape_fn, theta):
    """(e, e', e'') of a one-wheel shape over the angles `theta` (one pseudo-wheel each)."""
    f = jax.jit(lambda th: aj.radius_profile(shape_fn(th.shape[0]), th, R_CH3))
    r, dr, d2r = (np.asarray(x) for x in f(jnp.asarray(theta)))
    return r - R_B, dr, d2r


def _std_shape(n, eta=ETA_ATLAS):
    return aj.WheelShape.standard(N_STD, eta, R_B, num_wheels=n)


def _mec_shape(n, rr=R_R_MEC):
    return aj.WheelShape.mecanum(N_MEC, rr, R_B, num_wheels=n)


@item(
    "fig_4_4_4_6_excitation",
    "Excitation position, velocity and acceleration: standard against Mecanum",
    4,
    "Figs. 4.4-4.6, eqs. 3.11, 4.4-4.6",
    {
        "standard_peak_position_m": (N, "m", "max |e| (= Δr), standard wheel"),
        "standard_peak_velocity_m_s": (N, "m/s", "max |de/dt| at 1 rad/s, standard"),
        "standard_peak_acceleration_m_s2": (N, "m/s²", "max |d²e/dt²| at 1 rad/s (smooth part)"),
        "mecanum_peak_position_m": (N, "m", "max |e|, Mecanum wheel"),
        "mecanum_peak_velocity_m_s": (N, "m/s", "max |de/dt| at 1 rad/s, Mecanum"),
        "mecanum_peak_acceleration_m_s2": (N, "m/s²", "max |d²e/dt²| at 1 rad/s, Mecanum"),
        "ratio_position": (N, "1", "Mecanum / standard, position"),
        "ratio_velocity": (N, "1", "Mecanum / standard, velocity"),
        "ratio_acceleration": (N, "1", "Mecanum / standard, acceleration"),
        "sampled_max_rel_error": (N, "1", "max |sampled peak − closed form| / closed form"),
        "standard_roller_pass_hz": (N, "Hz", "roller passes per second at 1 rad/s (14/2π)"),
        "mecanum_roller_pass_hz": (N, "Hz", "roller passes per second at 1 rad/s (16/2π)"),
        "mecanum_roller_radius_m": (N, "m", "assumed Mecanum roller radius"),
    },
)
def fig_4_4_4_6_excitation(ctx: Context) -> dict:
    t = np.linspace(0.0, 1.0, 4001)  # θ = t at unit wheel speed
    es, vs, acs = _profile(_std_shape, t)
    em, vm, acm = _profile(_mec_shape, t)
    ps, pm = aj.peak_excitation(_std_shape(1), R_CH3), aj.peak_excitation(_mec_shape(1), R_CH3)
    cs = [_f(ps.position[0]), _f(ps.velocity[0]), _f(ps.acceleration[0])]
    cm = [_f(pm.position[0]), _f(pm.velocity[0]), _f(pm.acceleration[0])]
    sampled = [np.max(np.abs(x)) for x in (es, vs, acs, em, vm, acm)]
    rel = float(np.max(np.abs(np.array(sampled) - np.array(cs + cm)) / np.array(cs + cm)))
    numbers = {
        "standard_peak_position_m": cs[0],
        "standard_peak_velocity_m_s": cs[1],
        "standard_peak_acceleration_m_s2": cs[2],
        "mecanum_peak_position_m": cm[0],
        "mecanum_peak_velocity_m_s": cm[1],
        "mecanum_peak_acceleration_m_s2": cm[2],
        "ratio_position": cm[0] / cs[0],
        "ratio_velocity": cm[1] / cs[1],
        "ratio_acceleration": cm[2] / cs[2],
        "sampled_max_rel_error": rel,
        "standard_roller_pass_hz": N_STD / (2 * math.pi),
        "mecanum_roller_pass_hz": N_MEC / (2 * math.pi),
        "mecanum_roller_radius_m": R_R_MEC,
    }
    lower = [cm[i] < cs[i] for i in range(3)]
    checks = [
        _check(
            "lower_excitation",
            "Mecanum excitation significantly lower (e, ė, ë)",
            [numbers["ratio_position"], numbers["ratio_velocity"], numbers["ratio_acceleration"]],
            "< 1",
            all(lower),
        ),
        _check(
            "higher_frequency",
            "Mecanum roller-pass frequency slightly higher",
            [numbers["mecanum_roller_pass_hz"], numbers["standard_roller_pass_hz"]],
            "Mecanum > standard",
            N_MEC > N_STD,
        ),
        _check("closed_form", "sampled peaks equal aj.peak_excitation", rel, 0.0, rel < 1e-3, 1e-3),
    ]
    return _result(
        checks,
        numbers,
        "“The excitation magnitudes resulting from the shape of the Mecanum wheels are "
        "significantly lower than the excitation magnitudes resulting from the shape of the "
        "standard omnidirectional wheels. The drawback is that the excitation frequency is "
        "slightly higher due to the fact that one may fit more rollers on the circumference of "
        "a Mecanum wheel.” (§4.1, Figs. 4.4-4.6)",
        assumptions=[
            "Standard wheel: 14 rollers, η = 0.4485, r_b = 7.58 cm; Mecanum: 16 rollers, same "
            "diameter; sphere R = 1.22 m (the wheel dimensions are only in the missing Figs. "
            "4.1-4.2, NOTES item 8).",
            f"Mecanum roller radius r_r = {R_R_MEC * 1e3:g} mm (aj.thesis_atlas_params default, "
            "NOTES item 8).",
            "Accelerations are the smooth part (eq. 3.3); the standard profile's gap-edge "
            "impulses are not drawn.",
        ],
        arrays={"t": t, "std": (es, vs, acs), "mec": (em, vm, acm)},
        headline=f"Mecanum/standard = {cm[0] / cs[0]:.3f} (e), {cm[1] / cs[1]:.3f} (ė), "
        f"{cm[2] / cs[2]:.3f} (ë)",
        thesis_headline="Mecanum significantly lower",
    )


@item(
    "fig_4_7_transmission",
    "Transfer ratio ι and transmission effectiveness ξ: standard against Mecanum",
    4,
    "Fig. 4.7, eqs. 4.7-4.8",
    {
        "grid_step_rad_s": (N, "rad/s", "step of the ωᵢ grid over 0-2.5 rad/s"),
        "num_points": (I, "1", "grid points (ω ≠ 0)"),
        "iota_standard_min": (N, "1", "min ι, standard wheels"),
        "iota_standard_max": (N, "1", "max ι, standard wheels"),
        "iota_mecanum_min": (N, "1", "min ι, Mecanum wheels"),
        "iota_mecanum_max": (N, "1", "max ι, Mecanum wheels"),
        "xi_standard_min": (N, "1", "min ξ, standard"),
        "xi_standard_max": (N, "1", "max ξ, standard"),
        "xi_mecanum_min": (N, "1", "min ξ, Mecanum"),
        "xi_mecanum_max": (N, "1", "max ξ, Mecanum"),
        "min_difference_off_diagonal": (N, "1", "min (ι_std − ι_mec) where not ω₁ = ω₂ = ω₃"),
        "max_abs_difference_diagonal": (N, "1", "max |ι_std − ι_mec| on ω₁ = ω₂ = ω₃"),
        "worst_standard_minus_best_mecanum": (N, "1", "min ι_std − max ι_mec"),
    },
)
def fig_4_7_transmission(ctx: Context) -> dict:
    step = ctx.settings.omega_step
    g = np.arange(0.0, 2.5 + 1e-9, step)
    W = np.array([w for w in itertools.product(g, g, g) if np.linalg.norm(w) > 0])
    el = math.radians(ATLAS_ELEVATION)
    std = aj.presets.atlas(el, sphere_radius=R_CH3, wheel_radius=R_B)
    mec = aj.presets.atlas(el, sphere_radius=R_CH3, wheel_radius=R_B, roller_angle=math.pi / 4)
    f = jax.jit(
        jax.vmap(
            lambda lay, w: (aj.transfer_ratio(lay, w), aj.transmission_effectiveness(lay, w)),
            in_axes=(None, 0),
        )
    )
    i_s, x_s = (np.asarray(a) for a in f(std, jnp.asarray(W)))
    i_m, x_m = (np.asarray(a) for a in f(mec, jnp.asarray(W)))
    diag = (W[:, 0] == W[:, 1]) & (W[:, 1] == W[:, 2])
    d = i_s - i_m
    numbers = {
        "grid_step_rad_s": float(step),
        "num_points": int(W.shape[0]),
        "iota_standard_min": float(i_s.min()),
        "iota_standard_max": float(i_s.max()),
        "iota_mecanum_min": float(i_m.min()),
        "iota_mecanum_max": float(i_m.max()),
        "xi_standard_min": float(x_s.min()),
        "xi_standard_max": float(x_s.max()),
        "xi_mecanum_min": float(x_m.min()),
        "xi_mecanum_max": float(x_m.max()),
        "min_difference_off_diagonal": float(d[~diag].min()),
        "max_abs_difference_diagonal": float(np.abs(d[diag]).max()),
        "worst_standard_minus_best_mecanum": float(i_s.min() - i_m.max()),
    }
    tol = 1e-12
    checks = [
        _check(
            "higher_everywhere",
            "standard ι > Mecanum ι off ω₁ = ω₂ = ω₃ (equal on it)",
            [numbers["min_difference_off_diagonal"], numbers["max_abs_difference_diagonal"]],
            ["> 0", 0.0],
            numbers["min_difference_off_diagonal"] > 0
            and numbers["max_abs_difference_diagonal"] < tol,
            tol,
        ),
        _check(
            "worst_vs_best",
            "worst standard ι is the upper limit of the Mecanum ι",
            numbers["worst_standard_minus_best_mecanum"],
            "≥ 0",
            numbers["worst_standard_minus_best_mecanum"] >= -tol,
            tol,
        ),
        _check(
            "xi_higher",
            "ξ ordered as ι (same wheel radius)",
            float((x_s - x_m)[~diag].min()),
            "> 0",
            float((x_s - x_m)[~diag].min()) > 0,
        ),
    ]
    return _result(
        checks,
        numbers,
        "“[Figure 4.7] clearly shows that regular omnidirectional wheels, i.e., with α = 90° "
        "consistently have higher transmission ratio and transmission effectiveness, where the "
        "worst results for regular omnidirectional wheels are the upper limit for the Mecanum "
        "wheels.” (§4.2, ωᵢ in 0-2.5 rad/s)",
        reason=(
            "Equality holds exactly for equal wheel speeds (rotation about the vertical axis: "
            "the cot α v̂ᵢ terms of eq. 2.118 cancel), which is both the worst case of the "
            "standard wheels and the best case of the Mecanum wheels."
        ),
        assumptions=[
            "Atlas layout at 40°, R = 1.22 m, r = 7.58 cm for both wheel types (“same "
            "diameter”); Mecanum α = 45°.",
            f"Grid ωᵢ ∈ {{0, {step:g}, ..., 2.5}} rad/s, all combinations except ω = 0.",
        ],
        arrays={"norm": np.linalg.norm(W, axis=1), "iota": (i_s, i_m), "xi": (x_s, x_m)},
        headline=f"ι_std ∈ [{i_s.min():.4f}, {i_s.max():.4f}], ι_mec ∈ [{i_m.min():.4f}, "
        f"{i_m.max():.4f}]",
        thesis_headline="standard always higher; worst standard ≥ best Mecanum",
    )


@item(
    "fig_4_8_4_9_natural_frequency",
    "Natural frequency against K, k and K′: printed eq. 4.9 and physical sign",
    4,
    "Figs. 4.8-4.9, eq. 4.9",
    {
        "thesis_case_frequencies_hz": (NL, "Hz", "(low, high) at K = 188208, k = 2·10⁵, K' = 0"),
        "fig_4_8_mount_stiffness_n_per_m": (NL, "N/m", "k values of Fig. 4.8"),
        "fig_4_8_increasing_in_K": (B, "-", "both roots increase with K for every k"),
        "fig_4_8_increasing_in_k": (B, "-", "both roots increase with k at every K"),
        "fig_4_9_closure_stiffness_n_per_m": (NL, "N/m", "K' values of Fig. 4.9"),
        "printed_high_hz": (NL, "Hz", "high root at K = 188208, k = 0 per K' (printed sign)"),
        "physical_high_hz": (NL, "Hz", "same, physical sign"),
        "printed_trend_hz_per_n_per_m": (N, "Hz/(N/m)", "d f_high / dK' (printed)"),
        "physical_trend_hz_per_n_per_m": (N, "Hz/(N/m)", "d f_high / dK' (physical)"),
        "printed_unstable_with_closure": (B, "-", "printed model has a negative-stiffness mode"),
        "modal_vs_eq_4_9_max_rel_error": (N, "1", "aj.modal_analysis vs eq. 4.9 (both signs)"),
    },
)
def fig_4_8_4_9_natural_frequency(ctx: Context) -> dict:
    n = 121 if ctx.settings.quick else 401
    Kg = np.linspace(1e3, 5e5, n)
    ks = (2e4, 1e5, 2e5, 1e6)
    Kps = (0.0, 1e3, 1e4, 5e4, 1e5)
    nf = aj.natural_frequencies_eq_4_9

    f = jax.jit(nf, static_argnames=("closure_sign",))

    def roots(K, k, Kp, sign):
        b = np.broadcast_arrays(np.asarray(K, float), np.asarray(k, float), np.asarray(Kp, float))
        lo, hi = f(*(jnp.asarray(x) for x in b), M_S, M_W, closure_sign=sign)
        return np.asarray(lo), np.asarray(hi)

    f48 = {k: roots(Kg, k, 0.0, "printed") for k in ks}
    inc_K = all(bool(np.all(np.diff(f48[k][0]) > 0) and np.all(np.diff(f48[k][1]) > 0)) for k in ks)
    inc_k = all(
        bool(
            np.all(f48[ks[i + 1]][0] > f48[ks[i]][0]) and np.all(f48[ks[i + 1]][1] > f48[ks[i]][1])
        )
        for i in range(len(ks) - 1)
    )
    f49 = {s: {Kp: roots(Kg, 0.0, Kp, s) for Kp in Kps} for s in ("printed", "physical")}
    Kp_arr = jnp.asarray(np.array(Kps))
    hi_pr = roots(K_CH3, 0.0, Kp_arr, "printed")[1]
    hi_ph = roots(K_CH3, 0.0, Kp_arr, "physical")[1]
    tr_pr = float(np.polyfit(np.array(Kps), hi_pr, 1)[0])
    tr_ph = float(np.polyfit(np.array(Kps), hi_ph, 1)[0])
    errs = []
    unstable = False
    for sign in ("printed", "physical"):
        for Kp in (0.0, 1e4):
            p = _orth(ETA_ATLAS, closure_stiffness=Kp, closure_sign=sign)
            f_modal = np.asarray(_modes_hz(_strong(p))[0])
            lo, hi = roots(K_CH3, 2e5, Kp, sign)
            errs.append(abs(f_modal[0] - float(lo)) / float(lo))
            errs.append(abs(f_modal[-1] - float(hi)) / float(hi))
    p0 = _orth(ETA_ATLAS, closure_stiffness=1e3, closure_sign="printed", mount_stiffness=0.0)
    unstable = bool(np.any(np.asarray(_modes_hz(_strong(p0))[1])))
    lo0, hi0 = roots(K_CH3, 2e5, 0.0, "printed")
    numbers = {
        "thesis_case_frequencies_hz": [float(lo0), float(hi0)],
        "fig_4_8_mount_stiffness_n_per_m": list(ks),
        "fig_4_8_increasing_in_K": inc_K,
        "fig_4_8_increasing_in_k": inc_k,
        "fig_4_9_closure_stiffness_n_per_m": list(Kps),
        "printed_high_hz": _fl(hi_pr),
        "physical_high_hz": _fl(hi_ph),
        "printed_trend_hz_per_n_per_m": tr_pr,
        "physical_trend_hz_per_n_per_m": tr_ph,
        "printed_unstable_with_closure": unstable,
        "modal_vs_eq_4_9_max_rel_error": float(max(errs)),
    }
    checks = [
        _check(
            "fig_4_8",
            "f increases with K and with k (Fig. 4.8)",
            [inc_K, inc_k],
            [True, True],
            inc_K and inc_k,
        ),
        _check(
            "fig_4_9_printed",
            "printed eq. 4.9: larger K' lowers the frequency",
            tr_pr,
            "< 0",
            tr_pr < 0,
        ),
        _check(
            "fig_4_9_physical",
            "physical sign: larger K' raises the frequency (opposite)",
            tr_ph,
            "thesis: < 0",
            "n/a",
        ),
        _check(
            "modal",
            "eq. 4.9 equals the modal analysis of the per-contact model",
            numbers["modal_vs_eq_4_9_max_rel_error"],
            0.0,
            numbers["modal_vs_eq_4_9_max_rel_error"] < 1e-9,
            1e-9,
        ),
    ]
    return _result(
        checks,
        numbers,
        "“It is clear that increasing both these parameters [K and k] increases the natural "
        "frequency of the system” (Fig. 4.8, K′ = 0). “[...] increasing K′ decreases the "
        "natural frequency of the system.” (Fig. 4.9, k = 0; eq. 4.9)",
        reason=(
            "The K′ finding follows from the printed sign of eq. 3.41/4.9 (NOTES item 5): with "
            f"it, f_high falls by {tr_pr:.2e} Hz per N/m; with the physical sign (a closure "
            f"spring pushing the sphere back onto the wheels) it rises by {tr_ph:.2e} Hz per "
            "N/m, and the printed model with k = 0 has a negative-stiffness (unstable) mode."
        ),
        assumptions=[
            "M_s = 5 kg, m = 0.25 kg (§3.2.1); K in 1·10³-5·10⁵ N/m; k and K′ values chosen "
            "(the figures are missing, NOTES item 8)."
        ],
        arrays={"K": Kg, "f48": f48, "f49": f49},
        headline=f"printed dF/dK′ = {tr_pr:.1e}, physical {tr_ph:+.1e} Hz/(N/m)",
        thesis_headline="f ↑ with K, k; f ↓ with K′",
    )


def _atlas(kind, K, *, k=None, Kp=None, C=None, rr=R_R_MEC):
    kw = {} if C is None else {"contact_damping": float(C)}
    if K == 0.0:
        kw["rigid_contact"] = True  # "K = 0" is the rigid sphere (NOTES item 6)
    else:
        kw["contact_stiffness"] = float(K)
    if k is not None:
        kw["mount_stiffness"] = float(k)
    if Kp is not None:
        kw["closure_stiffness"] = float(Kp)
    return aj.thesis_atlas_params(ATLAS_ELEVATION, wheel=kind, mecanum_roller_radius=rr, **kw)


def _atlas_peaks(ctx: Context, cases):
    """Peaks (total, elastic) for `cases` = [(kind, K, k, K', C, ω)] (None = default), cached."""
    cache = ctx.cache.setdefault("atlas", {})
    todo = [c for c in dict.fromkeys(cases) if c not in cache]
    if todo:
        ps = [_atlas(kind, K, k=k, Kp=Kp, C=C) for kind, K, k, Kp, C, _ in todo]
        ds = [aj.constant_speed_drive(w) for *_, w in todo]
        for c, r in zip(todo, _run(ctx, "sweep", ps, ds)):
            cache[c] = (float(r.peak_displacement_m), float(r.peak_elastic_displacement_m))
    return [cache[c] for c in cases]


def _roller_radius_for(kappa, target):
    """Roller radius giving `target` when κ = `kappa` at r_r = R_R_MEC: the Mecanum response
    is linear in Δr (eq. 4.4), so Δr* = Δr(R_R_MEC) target/κ; r_r = Δr + √(2 R Δr)."""
    dr = _f(aj.mecanum_depth(R_R_MEC, R_CH3)) * target / kappa
    rr = dr + math.sqrt(2.0 * R_CH3 * dr)
    assert abs(_f(aj.mecanum_depth(rr, R_CH3)) - dr) <= 1e-9 * dr  # inverse of eq. 4.4
    return rr


@item(
    "fig_4_10_4_11_peak_vs_stiffness",
    "Peak displacement against K, standard against Mecanum, and κ (eq. 4.10)",
    4,
    "Figs. 4.10-4.11, eq. 4.10",
    {
        "contact_stiffness_n_per_m": (NL, "N/m", "K grid; 0 = rigid sphere (NOTES item 6)"),
        "fig_4_10_standard_total_m": (NL, "m", "max |ΔR| total, standard, ω = (0.1, 1.2, 0.9)"),
        "fig_4_10_mecanum_total_m": (NL, "m", "max |ΔR| total, Mecanum, same speeds"),
        "fig_4_10_standard_elastic_m": (NL, "m", "elastic peak, standard"),
        "fig_4_10_mecanum_elastic_m": (NL, "m", "elastic peak, Mecanum"),
        "fig_4_10_kappa_total": (NL, "1", "κ of the total displacement per K"),
        "fig_4_10_kappa_elastic": (NL, "1", "κ of the elastic part per K (K > 0)"),
        "fig_4_11_standard_total_m": (NL, "m", "as Fig. 4.10, ω = (2, 2, 2) rad/s"),
        "fig_4_11_mecanum_total_m": (NL, "m", "as Fig. 4.10, ω = (2, 2, 2) rad/s"),
        "fig_4_11_standard_elastic_m": (NL, "m", "as Fig. 4.10, ω = (2, 2, 2) rad/s"),
        "fig_4_11_mecanum_elastic_m": (NL, "m", "as Fig. 4.10, ω = (2, 2, 2) rad/s"),
        "fig_4_11_kappa_total": (NL, "1", "as Fig. 4.10, ω = (2, 2, 2) rad/s"),
        "fig_4_11_kappa_elastic": (NL, "1", "as Fig. 4.10, ω = (2, 2, 2) rad/s"),
        "lowest_mode_hz": (NL, "Hz", "lowest natural frequency per K (standard wheels)"),
        "c8500_lock_frequency_hz": (N, "Hz", "K/(2π C) for K = 188208 N/m, C = 8500 N s/m"),
        "fig_4_10_kappa_total_c8500": (NL, "1", "κ (total) per K > 0 with C = 8500 N s/m"),
        "fig_4_11_kappa_total_c8500": (NL, "1", "κ (total) per K > 0 with C = 8500 N s/m"),
        "fig_4_10_standard_elastic_over_rigid": (NL, "1", "elastic peak (K > 0) / rigid peak"),
        "fig_4_10_standard_total_over_rigid": (NL, "1", "total peak (K > 0) / rigid peak"),
        "mecanum_roller_radius_m": (N, "m", "roller radius used"),
        "fig_4_10_median_kappa_total": (N, "1", "median κ (total) over K"),
        "fig_4_11_median_kappa_total": (N, "1", "median κ (total) over K"),
        "fig_4_10_roller_radius_mid_range_m": (N, "m", "r_r putting the median κ at 0.075"),
        "fig_4_11_roller_radius_mid_range_m": (N, "m", "r_r putting the median κ at 0.09"),
        "duration_s": (N, "s", "simulated time"),
    },
)
def fig_4_10_4_11_peak_vs_stiffness(ctx: Context) -> dict:
    Ks = (0.0,) + tuple(float(k) for k in ctx.settings.stiffness_grid)
    numbers = {"contact_stiffness_n_per_m": list(Ks)}
    arrays = {"K": np.array(Ks)}
    checks = []
    for fig, w, rng in (("fig_4_10", W_410, KAPPA_410), ("fig_4_11", W_411, KAPPA_411)):
        cases = [(kind, K, None, None, None, w) for kind in ("standard", "mecanum") for K in Ks]
        pk = np.array(_atlas_peaks(ctx, cases)).reshape(2, len(Ks), 2)
        kap_t = pk[1, :, 0] / pk[0, :, 0]
        kap_e = pk[1, 1:, 1] / pk[0, 1:, 1]
        numbers[f"{fig}_standard_total_m"] = _fl(pk[0, :, 0])
        numbers[f"{fig}_mecanum_total_m"] = _fl(pk[1, :, 0])
        numbers[f"{fig}_standard_elastic_m"] = _fl(pk[0, :, 1])
        numbers[f"{fig}_mecanum_elastic_m"] = _fl(pk[1, :, 1])
        numbers[f"{fig}_kappa_total"] = _fl(kap_t)
        numbers[f"{fig}_kappa_elastic"] = _fl(kap_e)
        med = float(np.median(kap_t))
        numbers[f"{fig}_median_kappa_total"] = med
        numbers[f"{fig}_roller_radius_mid_range_m"] = _roller_radius_for(med, 0.5 * sum(rng))
        damped = [
            (kind, K, None, None, 8500.0, w) for kind in ("standard", "mecanum") for K in Ks[1:]
        ]
        pd = np.array(_atlas_peaks(ctx, damped)).reshape(2, len(Ks) - 1, 2)
        numbers[f"{fig}_kappa_total_c8500"] = _fl(pd[1, :, 0] / pd[0, :, 0])
        arrays[fig] = pk
        arrays[f"{fig}_kappa_c8500"] = pd[1, :, 0] / pd[0, :, 0]
        lo, hi = rng
        checks.append(
            _check(
                f"{fig}_kappa_total",
                f"κ (total) in {lo} < κ < {hi}",
                _fl(kap_t),
                list(rng),
                bool(np.all((kap_t > lo) & (kap_t < hi))),
            )
        )
        checks.append(
            _check(
                f"{fig}_kappa_elastic",
                f"κ (elastic part) in {lo} < κ < {hi}",
                _fl(kap_e),
                list(rng),
                bool(np.all((kap_e > lo) & (kap_e < hi))),
            )
        )
        checks.append(
            _check(
                f"{fig}_mecanum_lower",
                "Mecanum below standard at every K",
                float(kap_t.max()),
                "< 1",
                bool(kap_t.max() < 1),
            )
        )
    modes = [_f(_modes_hz(_strong(_atlas("standard", K)))[0][0]) for K in Ks]
    numbers["lowest_mode_hz"] = modes
    numbers["c8500_lock_frequency_hz"] = K_CH3 / 8500.0 / (2 * math.pi)
    pk = arrays["fig_4_10"]
    el_r, tot_r = pk[0, 1:, 1] / pk[0, 0, 0], pk[0, 1:, 0] / pk[0, 0, 0]
    numbers["fig_4_10_standard_elastic_over_rigid"] = _fl(el_r)
    numbers["fig_4_10_standard_total_over_rigid"] = _fl(tot_r)
    numbers["mecanum_roller_radius_m"] = R_R_MEC
    numbers["duration_s"] = float(ctx.settings.sweep_t_s)
    checks.append(
        _check(
            "reduction_total",
            "significant reduction from K = 0 (total ΔR)",
            _fl(tot_r),
            "< 0.5",
            bool(np.all(tot_r < 0.5)),
            0.5,
        )
    )
    checks.append(
        _check(
            "reduction_elastic",
            "significant reduction from K = 0 (elastic part)",
            _fl(el_r),
            "< 0.5",
            bool(np.all(el_r < 0.5)),
            0.5,
        )
    )
    k10, k11 = numbers["fig_4_10_kappa_total"], numbers["fig_4_11_kappa_total"]
    return _result(
        checks,
        numbers,
        "“The rigid body case can be viewed at the K = 0 point on the left hand side plot and "
        "the significant reduction of the maximum magnitude for various stiffness coefficients "
        "for the sphere. [...] The values for κ for this case, were all in the range of "
        "0.04 < κ < 0.11” (Fig. 4.10, ω = (0.1, 1.2, 0.9) rad/s). “Similarly, the ratio κ for "
        "this case was in the range of 0.06 < κ < 0.12.” (Fig. 4.11, ω = (2, 2, 2) rad/s)",
        reason=(
            "κ depends on the Mecanum roller radius, which exists only in the missing Fig. 4.2 "
            f"(NOTES item 8). With r_r = {R_R_MEC * 1e3:g} mm, κ (total) spans "
            f"{min(k10):.3f}-{max(k10):.3f} (Fig. 4.10 speeds) and {min(k11):.3f}-{max(k11):.3f} "
            "(Fig. 4.11). The Mecanum response is linear in Δr ∝ r_r² (eq. 4.4), so κ scales "
            "as Δr(r_r): r_r = "
            f"{numbers['fig_4_10_roller_radius_mid_range_m'] * 1e3:.2f} mm would put the median κ "
            "mid-range for Fig. 4.10 and "
            f"{numbers['fig_4_11_roller_radius_mid_range_m'] * 1e3:.2f} mm for Fig. 4.11 (a "
            "sensitivity, not a calibration). The “significant reduction” with K holds for the "
            "elastic part only; the total sphere-centre displacement follows the wheel shape at "
            "these speeds (NOTES item 7). Without contact damping (C is not given for chapter 4) "
            f"the softest contacts resonate: at K = {Ks[1]:.3g} N/m the lowest mode "
            f"({numbers['lowest_mode_hz'][1]:.1f} Hz) meets the harmonics of the gap-edge kinks, "
            "which pulls κ down. With C = 8500 N s/m (§3.2.1) the damper locks the contact above "
            f"K/(2π C) ≈ {numbers['c8500_lock_frequency_hz']:.1f} Hz: κ is "
            f"{_span(numbers['fig_4_10_kappa_total_c8500'])} (Fig. 4.10 speeds) and "
            f"{_span(numbers['fig_4_11_kappa_total_c8500'])} (Fig. 4.11) at every K, but the "
            "peak no longer depends on K."
        ),
        assumptions=[
            "Atlas layout 40°, R = 1.22 m, per-contact model, mount k = 2·10⁵ N/m, "
            "c = 50 N s/m, C = 0, K' = 0 (chapter 4 gives none of these, NOTES item 9).",
            f"Mecanum roller radius {R_R_MEC * 1e3:g} mm (NOTES item 8).",
            "K = 0 is the rigid sphere (rigid contact constraint, NOTES item 6).",
            f"{ctx.settings.sweep_t_s:g} s from rest at θ = 0 (the thesis does not state it).",
        ],
        arrays=arrays,
        headline=f"κ {min(k10):.3f}-{max(k10):.3f} (4.10), {min(k11):.3f}-{max(k11):.3f} (4.11), "
        "C = 0",
        thesis_headline="0.04 < κ < 0.11; 0.06 < κ < 0.12",
    )


@item(
    "eq_4_12_kappa_sweep",
    "κ over random wheel speeds 0 < ωᵢ < 12 rad/s",
    4,
    "eqs. 4.11-4.12",
    {
        "num_speed_sets": (I, "1", "random speed sets (seed 412)"),
        "contact_stiffness_n_per_m": (NL, "N/m", "K values (0 = rigid sphere)"),
        "kappa_total_min": (N, "1", "min κ (total) over all sets and K"),
        "kappa_total_max": (N, "1", "max κ (total)"),
        "kappa_total_median": (N, "1", "median κ (total)"),
        "kappa_total_fraction_in_range": (N, "1", "fraction of κ (total) in 0.04-0.12"),
        "kappa_elastic_min": (N, "1", "min κ (elastic part, K > 0)"),
        "kappa_elastic_max": (N, "1", "max κ (elastic part, K > 0)"),
        "kappa_elastic_fraction_in_range": (N, "1", "fraction of κ (elastic) in 0.04-0.12"),
        "roller_radius_mid_range_m": (N, "m", "r_r putting the median κ (total) at 0.08"),
        "kappa_total_c8500_min": (N, "1", "min κ (total), K > 0, C = 8500 N s/m"),
        "kappa_total_c8500_max": (N, "1", "max κ (total), K > 0, C = 8500 N s/m"),
        "kappa_total_c8500_fraction_in_range": (N, "1", "fraction in 0.04-0.12, C = 8500"),
        "kappa_total_argmax_speeds_rad_s": (NL, "rad/s", "wheel speeds of the largest κ"),
        "kappa_total_argmax_stiffness_n_per_m": (N, "N/m", "K of the largest κ (0 = rigid)"),
        "kappa_total_argmax_mecanum_roller_pass_hz": (NL, "Hz", "N ωᵢ/2π of that case"),
        "kappa_total_argmax_nearest_mode_hz": (N, "Hz", "natural frequency nearest to them"),
        "lowest_mode_hz": (NL, "Hz", "lowest natural frequency per K"),
        "duration_s": (N, "s", "simulated time"),
    },
)
def eq_4_12_kappa_sweep(ctx: Context) -> dict:
    st = ctx.settings
    W = np.random.default_rng(412).uniform(0.0, 12.0, (st.kappa_sets, 3))
    Ks = tuple(float(k) for k in st.kappa_stiffness)
    cases = [
        (kind, K, None, None, None, tuple(float(x) for x in w))
        for kind in ("standard", "mecanum")
        for K in Ks
        for w in W
    ]
    pk = np.array(_atlas_peaks(ctx, cases)).reshape(2, len(Ks), len(W), 2)
    kt = (pk[1, :, :, 0] / pk[0, :, :, 0]).ravel()
    Kd = [K for K in Ks if K > 0.0]
    damped = [
        (kind, K, None, None, 8500.0, tuple(float(x) for x in w))
        for kind in ("standard", "mecanum")
        for K in Kd
        for w in W
    ]
    pd = np.array(_atlas_peaks(ctx, damped)).reshape(2, len(Kd), len(W), 2)
    kd = (pd[1, :, :, 0] / pd[0, :, :, 0]).ravel()
    rigid = np.array([K == 0.0 for K in Ks])
    ke = (pk[1, ~rigid, :, 1] / pk[0, ~rigid, :, 1]).ravel()
    lo, hi = KAPPA_412
    inr = lambda k: float(np.mean((k > lo) & (k < hi))) if k.size else float("nan")
    med = float(np.median(kt))
    iK, iW = np.unravel_index(int(np.argmax(kt)), (len(Ks), len(W)))
    modes = [np.asarray(_modes_hz(_strong(_atlas("standard", K)))[0]) for K in Ks]
    f_mec = N_MEC * W[iW] / (2 * math.pi)
    near = modes[iK][np.argmin(np.abs(modes[iK][:, None] - f_mec[None, :]).min(1))]
    numbers = {
        "num_speed_sets": int(st.kappa_sets),
        "contact_stiffness_n_per_m": list(Ks),
        "kappa_total_min": float(kt.min()),
        "kappa_total_max": float(kt.max()),
        "kappa_total_median": med,
        "kappa_total_fraction_in_range": inr(kt),
        "kappa_elastic_min": float(ke.min()),
        "kappa_elastic_max": float(ke.max()),
        "kappa_elastic_fraction_in_range": inr(ke),
        "roller_radius_mid_range_m": _roller_radius_for(med, 0.5 * (lo + hi)),
        "kappa_total_c8500_min": float(kd.min()),
        "kappa_total_c8500_max": float(kd.max()),
        "kappa_total_c8500_fraction_in_range": inr(kd),
        "kappa_total_argmax_speeds_rad_s": _fl(W[iW]),
        "kappa_total_argmax_stiffness_n_per_m": float(Ks[iK]),
        "kappa_total_argmax_mecanum_roller_pass_hz": _fl(f_mec),
        "kappa_total_argmax_nearest_mode_hz": float(near),
        "lowest_mode_hz": [float(m[0]) for m in modes],
        "duration_s": float(st.sweep_t_s),
    }
    checks = [
        _check(
            "kappa_total",
            "κ (total) in 0.04 < κ < 0.12 for all speed sets",
            [numbers["kappa_total_min"], numbers["kappa_total_max"]],
            list(KAPPA_412),
            numbers["kappa_total_fraction_in_range"] == 1.0,
        ),
        _check(
            "kappa_elastic",
            "κ (elastic part) in 0.04 < κ < 0.12 for all speed sets",
            [numbers["kappa_elastic_min"], numbers["kappa_elastic_max"]],
            list(KAPPA_412),
            numbers["kappa_elastic_fraction_in_range"] == 1.0,
        ),
    ]
    return _result(
        checks,
        numbers,
        "“A variety of input angular speeds was used with similar results where the input "
        "angular speed was in the range 0 < ωᵢ < 12 rad/s (4.11) resulting in ratios in the "
        "range 0.04 < κ < 0.12 (4.12)”. (§4.3.2)",
        reason=(
            f"With r_r = {R_R_MEC * 1e3:g} mm, κ (total) lies in {kt.min():.3f}-{kt.max():.3f} "
            f"(median {med:.3f}); r_r = {numbers['roller_radius_mid_range_m'] * 1e3:.2f} mm would "
            "centre the median in the thesis range (κ ∝ Δr(r_r), eq. 4.4; NOTES item 8). The "
            "outliers are resonances: the Mecanum excitation is a pure sine at N ωᵢ/2π, and the "
            f"largest κ ({kt.max():.3f}) occurs for ω = ({', '.join(f'{x:.2f}' for x in W[iW])}) "
            f"rad/s, whose roller-pass frequencies "
            f"({', '.join(f'{x:.1f}' for x in f_mec)} Hz) include one close to the "
            f"{near:.1f} Hz mode of the lightly damped system (C = 0, mount c = 50 N s/m); the "
            "standard wheel's broadband kink excitation does not single out that speed. With "
            f"C = 8500 N s/m the elastic contacts give κ {_span([kd.min(), kd.max()])} "
            f"({inr(kd) * 100:.0f} % of the sets in range)."
        ),
        assumptions=[
            "Speed sets drawn uniformly from 0-12 rad/s per wheel (NumPy seed 412); the thesis "
            "does not list its sets.",
            "Atlas 40°, as Figs. 4.10-4.11; K values listed (0 = rigid sphere).",
        ],
        arrays={
            "norm": np.tile(np.linalg.norm(W, axis=1), len(Ks)),
            "kappa_total": kt,
            "kappa_elastic": ke,
            "norm_elastic": np.tile(np.linalg.norm(W, axis=1), int((~rigid).sum())),
            "K_total": np.repeat(np.array(Ks), len(W)),
        },
        headline=f"κ {kt.min():.3f}-{kt.max():.3f} (median {med:.3f})",
        thesis_headline="0.04 < κ < 0.12",
    )


@item(
    "fig_4_12_4_15_mount_closure",
    "Effects of the mount stiffness k and the closure stiffness K′",
    4,
    "Figs. 4.12-4.15",
    {
        "fig_4_12_mount_stiffness_n_per_m": (NL, "N/m", "k grid (K = 190000 N/m)"),
        "fig_4_12_standard_total_m": (NL, "m", "max |ΔR| total, standard, per k"),
        "fig_4_12_mecanum_total_m": (NL, "m", "max |ΔR| total, Mecanum, per k"),
        "fig_4_12_standard_elastic_m": (NL, "m", "elastic peak, standard, per k"),
        "fig_4_12_mecanum_elastic_m": (NL, "m", "elastic peak, Mecanum, per k"),
        "fig_4_12_kappa_total": (NL, "1", "κ (total) per k"),
        "closure_stiffness_n_per_m": (NL, "N/m", "K' grid of Figs. 4.13-4.15"),
        "fig_4_13_standard_total_m": (NL, "m", "K = 0 (rigid), ω = (2, 2, 2), per K'"),
        "fig_4_13_mecanum_total_m": (NL, "m", "same, Mecanum"),
        "fig_4_14_standard_total_m": (NL, "m", "K = 0 (rigid), ω = (0.1, 1.2, 0.9), per K'"),
        "fig_4_14_mecanum_total_m": (NL, "m", "same, Mecanum"),
        "fig_4_15_standard_total_m": (NL, "m", "K = 170000, ω = (0.1, 1.2, 0.9), per K'"),
        "fig_4_15_mecanum_total_m": (NL, "m", "same, Mecanum"),
        "fig_4_15_standard_elastic_m": (NL, "m", "elastic peak, standard, per K'"),
        "fig_4_12_lowest_mode_hz": (
            NL,
            "Hz",
            "lowest natural frequency (standard, K = 190000) per k",
        ),
        "fig_4_14_standard_total_over_closure_0": (
            NL,
            "1",
            "Fig. 4.14 standard peak / peak at K' = 0",
        ),
        "closure_quasi_static_factor": (NL, "1", "k/(k + K') per K' (k = 2·10⁵ N/m)"),
        "closure_small_relative_spread": (
            NL,
            "1",
            "per Fig. 4.13, 4.14, 4.15: max over wheels of (max − min)/mean, K' ≤ 0.1 k only",
        ),
        "closure_max_relative_spread": (
            N,
            "1",
            "max over Figs. 4.13-4.15 and wheels of (max − min)/mean of the total peak over K'",
        ),
        "mount_relative_change_standard_total": (N, "1", "(last − first)/first over the k grid"),
        "mount_relative_change_standard_elastic": (N, "1", "same, elastic part"),
        "duration_s": (N, "s", "simulated time"),
    },
)
def fig_4_12_4_15_mount_closure(ctx: Context) -> dict:
    st = ctx.settings
    kg = tuple(float(k) for k in st.mount_grid)
    Kpg = tuple(float(k) for k in st.closure_grid)
    kinds = ("standard", "mecanum")
    k_default = 2e5  # mount stiffness of the other chapter 4 items
    c412 = [(kind, 190000.0, k, None, None, W_410) for kind in kinds for k in kg]
    p412 = np.array(_atlas_peaks(ctx, c412)).reshape(2, len(kg), 2)
    f_low = [_f(_modes_hz(_strong(_atlas("standard", 190000.0, k=k)))[0][0]) for k in kg]
    numbers = {
        "fig_4_12_mount_stiffness_n_per_m": list(kg),
        "fig_4_12_standard_total_m": _fl(p412[0, :, 0]),
        "fig_4_12_mecanum_total_m": _fl(p412[1, :, 0]),
        "fig_4_12_standard_elastic_m": _fl(p412[0, :, 1]),
        "fig_4_12_mecanum_elastic_m": _fl(p412[1, :, 1]),
        "fig_4_12_kappa_total": _fl(p412[1, :, 0] / p412[0, :, 0]),
        "fig_4_12_lowest_mode_hz": f_low,
        "closure_stiffness_n_per_m": list(Kpg),
    }
    arrays = {"k": np.array(kg), "Kp": np.array(Kpg), "fig_4_12": p412}
    small = np.array(Kpg) <= 0.1 * k_default
    spread_small, spread_all = [], []
    for fig, K, w in (
        ("fig_4_13", 0.0, W_411),
        ("fig_4_14", 0.0, W_410),
        ("fig_4_15", 170000.0, W_410),
    ):
        cs = [(kind, K, None, Kp, None, w) for kind in kinds for Kp in Kpg]
        pk = np.array(_atlas_peaks(ctx, cs)).reshape(2, len(Kpg), 2)
        numbers[f"{fig}_standard_total_m"] = _fl(pk[0, :, 0])
        numbers[f"{fig}_mecanum_total_m"] = _fl(pk[1, :, 0])
        if fig == "fig_4_15":
            numbers[f"{fig}_standard_elastic_m"] = _fl(pk[0, :, 1])
        if fig == "fig_4_14":
            numbers[f"{fig}_standard_total_over_closure_0"] = _fl(pk[0, :, 0] / pk[0, 0, 0])
        arrays[fig] = pk
        tot = pk[:, :, 0]
        spread_all.append(float(np.max((tot.max(1) - tot.min(1)) / tot.mean(1))))
        ts = tot[:, small]
        spread_small.append(float(np.max((ts.max(1) - ts.min(1)) / ts.mean(1))))
    qs = k_default / (k_default + np.array(Kpg))
    spread = max(spread_all)
    spread_s = max(spread_small[:2])  # rigid sphere, Figs. 4.13-4.14
    ch_t = float((p412[0, -1, 0] - p412[0, 0, 0]) / p412[0, 0, 0])
    ch_e = float((p412[0, -1, 1] - p412[0, 0, 1]) / p412[0, 0, 1])
    numbers["closure_quasi_static_factor"] = _fl(qs)
    numbers["closure_small_relative_spread"] = spread_small
    numbers["closure_max_relative_spread"] = spread
    numbers["mount_relative_change_standard_total"] = ch_t
    numbers["mount_relative_change_standard_elastic"] = ch_e
    numbers["duration_s"] = float(st.sweep_t_s)
    kap = p412[1, :, 0] / p412[0, :, 0]
    ratio14 = np.array(numbers["fig_4_14_standard_total_over_closure_0"])
    checks = [
        _check(
            "fig_4_12_increase",
            "larger k increases the maximum magnitude (total)",
            ch_t,
            "> 0",
            ch_t > 0,
        ),
        _check(
            "fig_4_12_increase_elastic",
            "larger k increases the maximum magnitude (elastic)",
            ch_e,
            "> 0",
            ch_e > 0,
        ),
        _check(
            "fig_4_12_mecanum_lower",
            "Mecanum significantly lower at every k",
            float(kap.max()),
            "< 1",
            bool(kap.max() < 1),
        ),
        _check(
            "closure_small_rigid",
            "K′ ≤ 0.1 k: insignificant effect, rigid sphere (Figs. 4.13-4.14)",
            spread_s,
            "< 0.1",
            spread_s < 0.1,
            0.1,
        ),
        _check(
            "closure_small_elastic",
            "K′ ≤ 0.1 k: insignificant effect, K = 170000 N/m (Fig. 4.15)",
            spread_small[2],
            "< 0.1",
            spread_small[2] < 0.1,
            0.1,
        ),
        _check(
            "closure_all",
            "K′ insignificant over the whole K′ grid",
            spread,
            "< 0.1",
            spread < 0.1,
            0.1,
        ),
        _check(
            "closure_quasi_static",
            "Fig. 4.14 peaks follow k/(k + K′) (physical sign)",
            _fl(ratio14),
            _fl(qs),
            bool(np.max(np.abs(ratio14 - qs)) < 0.1),
            0.1,
        ),
    ]
    return _result(
        checks,
        numbers,
        "“[...] increasing kᵢ increases the maximum magnitude of the sphere centre motion; yet, "
        "once again, it stands out that the maximum magnitude for the Mecanum wheel is "
        "significantly lower” (Fig. 4.12, K = 190000 N/m). “[...] the effects of the kinematic "
        "closure mounting stiffness are insignificant, as the maximum magnitude of the "
        "vibration of the centre of the sphere remains the same, regardless of the value of K′ "
        "and regardless of the omnidirectional wheel type.” (Figs. 4.13-4.15) (§4.3.3-4.3.4)",
        reason=(
            f"Mount stiffness: over k = {kg[0]:.0e}-{kg[-1]:.0e} N/m the total peak changes by "
            f"{ch_t * 100:+.1f} % and the elastic part by {ch_e * 100:+.1f} %: a softer mount "
            f"lowers the lowest mode ({f_low[0]:.1f} Hz at the softest k, {f_low[-1]:.1f} Hz at "
            "the stiffest) towards the excitation harmonics, so in this base-excited linear "
            "system the response grows as k falls, the opposite of the thesis' explanation "
            "(“the magnitude of the vibration increases with the natural frequency”). Mecanum "
            "stays far below the standard wheel, as the thesis says. Closure stiffness: with "
            f"K′ ≤ 0.1 k the rigid-sphere peaks move by {spread_small[0] * 100:.1f} % (Fig. "
            f"4.13) and {spread_small[1] * 100:.1f} % (Fig. 4.14), close to insignificant, but "
            f"the K = 170000 N/m peak by {spread_small[2] * 100:.0f} %: without contact damping "
            "that case sits near a resonance that a small K′ detunes. A closure spring "
            "comparable to the mount carries part of the sphere and the peak scales "
            "quasi-statically as k/(k + K′) with the "
            f"physical sign (spread {spread * 100:.0f} % over the grid; NOTES item 5)."
        ),
        assumptions=[
            "Fig. 4.12 wheel speeds are not given; ω = (0.1, 1.2, 0.9) rad/s is used.",
            "Fig. 4.15: K = 170000 N/m as in the text (the caption prints 1700000).",
            "K′ with the physical sign (NOTES item 5), along each contact normal; k and K′ "
            "ranges chosen (the figures are missing, NOTES item 8); K = 0 is the rigid sphere.",
            "Other parameters as Figs. 4.10-4.11 (k = 2·10⁵ N/m where k is not swept, C = 0).",
        ],
        arrays=arrays,
        headline=f"k: {ch_t * 100:+.1f} % (total), {ch_e * 100:+.1f} % (elastic); "
        f"K′ ≤ 0.1 k: {spread_s * 100:.1f} % (rigid sphere)",
        thesis_headline="k ↑ → peak ↑; K′ insignificant",
    )


def _mecanum_roller_radius(n):
    """Roller radius of an N-roller 45° Mecanum wheel of radius r_b whose elliptical roller
    sections (semi-axis a = √2 r_r, eq. 4.1) just touch around the perimeter: 2 N a = 2π r_b."""
    return math.pi * R_B / (math.sqrt(2.0) * np.asarray(n, dtype=float))


@item(
    "fig_4_16_4_18_excitation_potential",
    "Excitation potential: standard wheel against η, Mecanum wheel against roller count",
    4,
    "Figs. 4.16-4.18",
    {
        "standard_eta": (NL, "1", "η grid (standard wheel, 14 rollers)"),
        "mecanum_rollers": (NL, "1", "roller counts N (Mecanum)"),
        "mecanum_roller_radius_16_m": (N, "m", "r_r(16) from the touching-ellipse rule"),
        "standard_position_at_0_4485_m": (N, "m", "max |e| at η = 0.4485"),
        "mecanum_position_at_16_m": (N, "m", "max |e| at N = 16"),
        "standard_velocity_at_0_4485_m_s": (N, "m/s", "max |ė| at 1 rad/s, η = 0.4485"),
        "mecanum_velocity_at_16_m_s": (N, "m/s", "max |ė| at 1 rad/s, N = 16"),
        "standard_acceleration_at_0_4485_m_s2": (N, "m/s²", "max |ë| at 1 rad/s, η = 0.4485"),
        "mecanum_acceleration_at_16_m_s2": (N, "m/s²", "max |ë| at 1 rad/s, N = 16"),
        "best_mecanum_position_m": (N, "m", "min over N of max |e|"),
        "eta_crossing_position": (N, "1", "η below which the standard wheel beats every Mecanum"),
        "eta_crossing_velocity": (N, "1", "same for the velocity"),
        "standard_min_acceleration_m_s2": (N, "m/s²", "min over η of max |ë| (standard)"),
        "mecanum_max_acceleration_m_s2": (N, "m/s²", "max over N of max |ë| (Mecanum)"),
    },
)
def fig_4_16_4_18_excitation_potential(ctx: Context) -> dict:
    n = ctx.settings.potential_points
    eta = np.logspace(-3.0, 0.0, n)
    Nm = np.unique(np.round(np.logspace(math.log10(4.0), math.log10(200.0), n)))
    rr = _mecanum_roller_radius(Nm)
    peaks = jax.jit(aj.peak_excitation)
    ps = peaks(aj.WheelShape.standard(N_STD, eta, R_B), R_CH3)
    pm = peaks(aj.WheelShape.mecanum(Nm, rr, R_B), R_CH3)
    std = [np.asarray(x) for x in ps]
    mec = [np.asarray(x) for x in pm]
    ref_s = aj.peak_excitation(_std_shape(1), R_CH3)
    rr16 = float(_mecanum_roller_radius(16.0))
    ref_m = aj.peak_excitation(_mec_shape(1, rr16), R_CH3)
    best = [float(m.min()) for m in mec]

    def crossing(s, target):
        below = np.nonzero(s < target)[0]
        return float(eta[below[-1]]) if below.size else 0.0

    numbers = {
        "standard_eta": _fl(eta),
        "mecanum_rollers": _fl(Nm),
        "mecanum_roller_radius_16_m": rr16,
        "standard_position_at_0_4485_m": _f(ref_s.position[0]),
        "mecanum_position_at_16_m": _f(ref_m.position[0]),
        "standard_velocity_at_0_4485_m_s": _f(ref_s.velocity[0]),
        "mecanum_velocity_at_16_m_s": _f(ref_m.velocity[0]),
        "standard_acceleration_at_0_4485_m_s2": _f(ref_s.acceleration[0]),
        "mecanum_acceleration_at_16_m_s2": _f(ref_m.acceleration[0]),
        "best_mecanum_position_m": best[0],
        "eta_crossing_position": crossing(std[0], best[0]),
        "eta_crossing_velocity": crossing(std[1], best[1]),
        "standard_min_acceleration_m_s2": float(std[2].min()),
        "mecanum_max_acceleration_m_s2": float(mec[2].max()),
    }
    at_ref = [
        numbers[f"mecanum_{q}_at_16_{u}"] < numbers[f"standard_{q}_at_0_4485_{u}"]
        for q, u in (("position", "m"), ("velocity", "m_s"), ("acceleration", "m_s2"))
    ]
    cp, cv = numbers["eta_crossing_position"], numbers["eta_crossing_velocity"]
    acc_m = numbers["mecanum_max_acceleration_m_s2"]
    acc_s = numbers["standard_min_acceleration_m_s2"]
    checks = [
        _check(
            "reference_point",
            "Mecanum superior at η = 0.4485 / N = 16 (e, ė, ë)",
            at_ref,
            [True] * 3,
            all(at_ref),
        ),
        _check(
            "low_eta_position",
            "very low η beats the best Mecanum (N up to 200) in |e|",
            cp,
            "0 < η* ≪ 1",
            0.0 < cp < 0.1,
        ),
        _check(
            "velocity_less_pronounced",
            "same for |ė|, less pronounced (smaller η*)",
            cv,
            f"0 < η* < {cp:.3g}",
            0.0 < cv < cp,
        ),
        _check(
            "acceleration_always",
            "Mecanum always superior in |ë|",
            [numbers["mecanum_max_acceleration_m_s2"], numbers["standard_min_acceleration_m_s2"]],
            "max Mecanum < min standard",
            numbers["mecanum_max_acceleration_m_s2"] < numbers["standard_min_acceleration_m_s2"],
        ),
    ]
    return _result(
        checks,
        numbers,
        "“[...] for very low values of η, standard omnidirectional wheels have lower maximal "
        "excitation magnitudes than the best that Mecanum wheels can obtain even for a very "
        "large number of rollers (N > 100)” (Fig. 4.16). “Similar observations may be obtained "
        "from Figure 4.17 regarding the velocity of the excitation, though less pronounced. "
        "The maximal excitation acceleration though shows a different picture, where it is "
        "clear that the Mecanum wheel is always superior” (Fig. 4.18). (§4.3.5)",
        reason=(
            "Closed forms (aj.peak_excitation): the standard wheel's Δr ∝ η², its velocity "
            "∝ η and its acceleration n²Δr/η² is nearly independent of η; the Mecanum wheel's "
            "Δr ≈ r_r²/2R with r_r ∝ 1/N, so its acceleration N²Δr is nearly constant too, "
            f"about {acc_m / acc_s:.2f} of the standard one."
        ),
        assumptions=[
            "Mecanum roller radius tied to the roller count by the touching-ellipse rule "
            "r_r = π r_b/(√2 N) (eq. 4.1 ellipses of semi-axis √2 r_r filling the perimeter); "
            f"it gives r_r = {rr16 * 1e3:.2f} mm at N = 16 (the thesis' rule is in the missing "
            "figures, NOTES item 8).",
            "Standard wheel: 14 rollers, r_b = 7.58 cm, η from 10⁻³ to 1; R = 1.22 m; "
            "accelerations are the smooth part (eq. 3.3).",
        ],
        arrays={"eta": eta, "N": Nm, "std": std, "mec": mec},
        headline=f"η* = {cp:.3g} (|e|), {cv:.3g} (|ė|); Mecanum ë ≤ {acc_m:.3g} < {acc_s:.3g} m/s²",
        thesis_headline="low η beats Mecanum in e, ė; Mecanum always better in ë",
    )


# ================================================================ issue 7
@item(
    "issue_7_thesis_vs_coupled",
    "Rigid Atlas layout: per-contact vector sum (thesis) against the exact coupled model",
    3,
    "§3.1.2 (vector sum), NOTES item 13",
    {
        "elevation_deg": (NL, "deg", "Atlas elevation grid"),
        "thesis_peak_m": (NL, "m", "max |ΔR|, vibration_model = 'thesis' (vector sum)"),
        "coupled_peak_m": (NL, "m", "max |ΔR|, vibration_model = 'coupled' (exact)"),
        "relative_change": (NL, "1", "coupled / thesis − 1"),
        "gram_eigenvalue_common": (NL, "1", "3 sin²θ: eigenvalue of N Nᵀ, common (vertical) mode"),
        "gram_eigenvalue_differential": (NL, "1", "1.5 cos²θ: differential (horizontal) modes"),
        "ratio_lower_bound": (NL, "1", "√(λmin/λmax): bound on coupled/thesis"),
        "ratio_upper_bound": (NL, "1", "√(λmax/λmin)"),
        "orthonormal_elevation_deg": (N, "deg", "arcsin(1/√3), where both models coincide"),
        "orthonormal_max_rel_difference": (N, "1", "|coupled/thesis − 1| at that elevation"),
        "notes_elevation_deg": (NL, "deg", "elevations of the NOTES item 13 table"),
        "notes_thesis_peak_m": (NL, "m", "NOTES vector-sum peaks"),
        "notes_coupled_peak_m": (NL, "m", "NOTES exact peaks"),
        "ours_at_notes_thesis_peak_m": (NL, "m", "our vector-sum peaks at those elevations"),
        "ours_at_notes_coupled_peak_m": (NL, "m", "our exact peaks at those elevations"),
        "tolerance_m": (N, "m", "agreement tolerance with the NOTES table (2-decimal mm)"),
        "duration_s": (N, "s", "simulated time"),
    },
)
def issue_7_thesis_vs_coupled(ctx: Context) -> dict:
    st = ctx.settings
    els = tuple(float(e) for e in st.elevations_deg)
    drive = aj.constant_speed_drive(W_410)
    peaks = {}
    for model in ("thesis", "coupled"):
        ps = [
            aj.thesis_atlas_params(e, rigid_contact=True, rigid_mount=True, vibration_model=model)
            for e in els
        ]
        peaks[model] = np.array(
            [float(r.peak_displacement_m) for r in _run(ctx, "rigid", ps, drive)]
        )
    th = np.radians(np.array(els))
    lam_c, lam_d = 3 * np.sin(th) ** 2, 1.5 * np.cos(th) ** 2
    lmin, lmax = np.minimum(lam_c, lam_d), np.maximum(lam_c, lam_d)
    ratio = peaks["coupled"] / peaks["thesis"]
    i_on = int(np.argmin(np.abs(np.array(els) - ORTHONORMAL_ELEVATION)))
    notes_el = sorted(NOTES_ITEM_13)
    idx = [int(np.argmin(np.abs(np.array(els) - e))) for e in notes_el]
    have = [abs(els[i] - e) < 1e-9 for i, e in zip(idx, notes_el)]
    tol = 0.01e-3
    numbers = {
        "elevation_deg": list(els),
        "thesis_peak_m": _fl(peaks["thesis"]),
        "coupled_peak_m": _fl(peaks["coupled"]),
        "relative_change": _fl(ratio - 1.0),
        "gram_eigenvalue_common": _fl(lam_c),
        "gram_eigenvalue_differential": _fl(lam_d),
        "ratio_lower_bound": _fl(np.sqrt(lmin / lmax)),
        "ratio_upper_bound": _fl(np.sqrt(lmax / lmin)),
        "orthonormal_elevation_deg": ORTHONORMAL_ELEVATION,
        "orthonormal_max_rel_difference": float(abs(ratio[i_on] - 1.0)),
        "notes_elevation_deg": notes_el,
        "notes_thesis_peak_m": [NOTES_ITEM_13[e][0] for e in notes_el],
        "notes_coupled_peak_m": [NOTES_ITEM_13[e][1] for e in notes_el],
        "ours_at_notes_thesis_peak_m": [float(peaks["thesis"][i]) for i in idx],
        "ours_at_notes_coupled_peak_m": [float(peaks["coupled"][i]) for i in idx],
        "tolerance_m": tol,
        "duration_s": float(st.t_ch3_s),
    }
    dev = [
        max(
            abs(peaks["thesis"][i] - NOTES_ITEM_13[e][0]),
            abs(peaks["coupled"][i] - NOTES_ITEM_13[e][1]),
        )
        for i, e in zip(idx, notes_el)
    ]
    lb, ub = np.sqrt(lmin / lmax), np.sqrt(lmax / lmin)
    checks = [
        _check(
            "notes_table",
            "peaks equal the NOTES item 13 table (20°, 40°, 60°)",
            _fl(dev),
            0.0,
            all(have) and max(dev) <= tol,
            tol,
        ),
        _check(
            "orthonormal",
            "models coincide at θ = 35.26° (orthonormal normals)",
            numbers["orthonormal_max_rel_difference"],
            0.0,
            numbers["orthonormal_max_rel_difference"] < 1e-9,
            1e-9,
        ),
        _check(
            "bounds",
            "coupled/thesis within the Gram-eigenvalue bounds",
            _fl(ratio),
            "√(λmin/λmax) ≤ ratio ≤ √(λmax/λmin)",
            bool(np.all((ratio >= lb - 1e-9) & (ratio <= ub + 1e-9))),
        ),
        _check(
            "placement_dependent",
            "the error depends on the wheel placement",
            float(np.ptp(ratio)),
            "> 0.05",
            float(np.ptp(ratio)) > 0.05,
        ),
    ]
    expl = (
        "The per-contact model (§3.1.2) moves the sphere centre by the vector sum "
        "ΔR = Σᵢ eᵢ n̂ᵢ of the contact-wise responses (n̂ᵢ = −R̂ᵢ). A rigid sphere on rigid "
        "wheels must instead satisfy all three contact constraints n̂ᵢ·ΔR = eᵢ at once, "
        "ΔR = N⁻¹e, where N has the n̂ᵢ as rows (NOTES item 13). With the Gram matrix G = N Nᵀ, "
        "|ΔR_sum|² = eᵀGe while |ΔR_exact|² = eᵀG⁻¹e, so the two agree only when G = I, i.e. "
        "for orthonormal contact normals (the orthogonal layout). For the symmetric Atlas "
        "tripod G has the eigenvalue 3 sin²θ for the common mode (all wheels in a gap together, "
        "vertical motion) and 1.5 cos²θ, twice, for the differential modes (horizontal motion). "
        "Both equal 1 only at θ = arcsin(1/√3) = 35.26°, where the tripod is an orthogonal "
        f"triad and the models coincide (here to {numbers['orthonormal_max_rel_difference']:.0e}). "
        "Away from it the vector sum scales each mode by √λ where the constraint scales it by "
        "1/√λ. Below 35.26° the vertical common mode is the soft one (3 sin²θ < 1), above it "
        "the horizontal modes are (1.5 cos²θ < 1), and the exact constraint amplifies whatever "
        "part of the excitation falls into the soft mode, so the peak ratio lies between "
        "√(λmin/λmax) and √(λmax/λmin); which way it goes depends on the wheel-phase "
        "combination that produces the peak. Here the exact peak is larger at most elevations "
        f"(up to {(ratio.max() - 1) * 100:+.0f} % at {els[int(np.argmax(ratio))]:g}°)"
        + (
            f" and smaller at {', '.join(f'{e:g}°' for e, r in zip(els, ratio) if r < 1 - 1e-6)}"
            f" (down to {(ratio.min() - 1) * 100:+.0f} %)"
            if ratio.min() < 1 - 1e-6
            else ""
        )
        + ". The error depends on the wheel placement, so an optimiser over placement that "
        "uses the vector sum optimises the wrong function; the coupled model is the physical one."
    )
    return _result(
        checks,
        numbers,
        "“[...] the radial motion of each contact point is analyzed independent of the other "
        "contact points, and their contributions to the overall translation of the centre of "
        "the sphere is then vectorially summed” (§3.1.2); NOTES item 13: 0.77/0.66/0.88 mm "
        "(vector sum) against 0.99/0.73/1.08 mm (exact) at 20°/40°/60°.",
        reason=expl,
        assumptions=[
            "Rigid contact and rigid mount, Atlas layout (eq. 2.44 convention) with the "
            "chapter 3/4 wheel (14 rollers, η = 0.4485, r_b = 7.58 cm, R = 1.22 m), "
            f"ω = (0.1, 1.2, 0.9) rad/s, {st.t_ch3_s:g} s from θ = 0 (as NOTES item 13).",
        ],
        arrays={
            "el": np.array(els),
            "thesis": peaks["thesis"],
            "coupled": peaks["coupled"],
            "lb": lb,
            "ub": ub,
        },
        headline=", ".join(
            f"{e:g}°: {peaks['thesis'][i] * 1e3:.2f}/{peaks['coupled'][i] * 1e3:.2f} mm"
            for e, i in zip(notes_el, idx)
        ),
        thesis_headline="NOTES: 0.77/0.99, 0.66/0.73, 0.88/1.08 mm",
        explanation=expl,
    )


#: Items in report order.
ITEM_ORDER = (
    "fig_2_7_dual_race",
    "singularity_maps",
    "six_wheel_slip",
    "triple_race_collinear",
    "fig_3_3_3_5_perfect_world",
    "fig_3_6_3_9_rigid_displacement",
    "fig_3_10_peak_vs_eta",
    "fig_3_11_3_13_non_rigid",
    "issue_7_thesis_vs_coupled",
    "fig_4_4_4_6_excitation",
    "fig_4_7_transmission",
    "fig_4_8_4_9_natural_frequency",
    "fig_4_10_4_11_peak_vs_stiffness",
    "eq_4_12_kappa_sweep",
    "fig_4_12_4_15_mount_closure",
    "fig_4_16_4_18_excitation_potential",
)
assert set(ITEM_ORDER) == set(ITEMS), "every registered item must be in ITEM_ORDER"
