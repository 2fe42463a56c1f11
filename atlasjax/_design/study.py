"""From a specification to a design: for each candidate (wheel type × count) a layout, the
preload and motor torque sized under the tolerances, checked on an independent sample.

The chance constraint P(slip) ≤ t is resolved by order statistics (`statistics.py`):
n parts are drawn from the tolerance model, each part's critical preload P*ᵢ is computed
exactly (`sizing.critical_preload`), and the design preload is the k-th smallest P*, the
distribution-free upper `confidence` bound on the (1 − t)-quantile of P*. So, with that
confidence, a part drawn from the model slips with probability at most t. The wheel torque
is sized the same way: the k-th smallest of the parts' torques T*ᵢ at the design preload.
A second sample with another seed then measures P(slip) and P(T* > torque) with
Clopper–Pearson intervals; the nominal design (the preload and torque the drawing's part
needs, no tolerances) is judged on the same sample.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._dynamics import preload_response
from .._kinematics import inverse_kinematics, jacobian
from .._montecarlo.model import UncertaintyModel
from .._params import PlatformParams, make_params
from .._steady_state import QUASI_STATIC_NORM, worst_phase_vibration
from .._vibration import state_matrix
from .._wheel_shape import WheelShape
from . import sizing
from .envelope import (
    WHEEL_TYPES,
    Envelope,
    isotropic_latitude,
    isotropic_layout,
    preload_direction,
)
from .layout import layout_table, optimise_layout
from .statistics import minimum_samples, quantile_bound, share, upper_rank

#: How a candidate's layout is chosen (`DesignSpec.layout`).
LAYOUTS = ("isotropic", "optimized")


@dataclasses.dataclass(frozen=True)
class DesignSpec:
    """A specification, in SI units (the `[spec]` section, docs/design.md).

    - `payload_mass` [kg], `payload_inertia` [kg m², isotropic, about the centre] add to
      the base platform's sphere; `envelope` holds the load cases and the centre-of-mass
      range.
    - `slip_probability_max` t ∈ (0, 1); `confidence` of the sizing bounds.
    - `motor_torque_max` [N m], `motor_speed_max` [rad/s]: None when not known.
    - `vibration_peak_max` [m]: the largest worst-phase steady-state sphere-centre
      displacement (`worst_phase_vibration`) of the nominal design at the envelope's speeds;
      None: not checked.
    - `vibration_probability_max` t_v ∈ (0, 1): with `vibration_peak_max`, the requirement
      is on the built parts, not on the nominal one: the distribution-free `confidence`
      upper bound on the (1 − t_v)-quantile of the parts' worst-phase peaks (driven at the
      nominal design's wheel speeds) must not exceed `vibration_peak_max`; None: the
      nominal part only. `vibration_samples` parts (seed `seed`) decide it, as many with
      `verify_seed` check it.
    - `vibration_ripple`: the slip test also survives the nominal design's worst-phase
      normal-force drop per wheel at the envelope's speeds (`normal_force_ripple`).
    - `wheel_types` (keys of `WHEEL_TYPES`), `wheel_counts` (≥ 3), `rank_by`
      ("preload" or "torque").
    - `layout`: "isotropic" (each candidate is the closed-form ring) or "optimized" (also
      the converged optimiser's layout, `layout.optimise_layout`; both are sized and the
      better by `rank_by` is kept).
    - `samples`, `seed`: the sizing sample; `verify_samples`, `verify_seed`: the
      independent check; `chunk_size`: parts per vmapped chunk.
    """

    envelope: Envelope
    payload_mass: float = 0.0
    payload_inertia: float = 0.0
    slip_probability_max: float = 0.01
    confidence: float = 0.95
    motor_torque_max: float | None = None
    motor_speed_max: float | None = None
    vibration_peak_max: float | None = None
    vibration_probability_max: float | None = None
    vibration_samples: int = 1000
    vibration_ripple: bool = False
    wheel_types: tuple[str, ...] = ("standard", "mecanum")
    wheel_counts: tuple[int, ...] = (3, 4)
    rank_by: str = "preload"
    layout: str = "isotropic"
    samples: int = 20000
    seed: int = 0
    verify_samples: int = 10000
    verify_seed: int = 1
    chunk_size: int = 1024

    def __post_init__(self):
        t = self.slip_probability_max
        if not 0.0 < t < 1.0:
            raise ValueError(f"`slip_probability_max` must lie in (0, 1), got {t}.")
        if not 0.0 < self.confidence < 1.0:
            raise ValueError(f"`confidence` must lie in (0, 1), got {self.confidence}.")
        for w in self.wheel_types:
            if w not in WHEEL_TYPES:
                raise ValueError(f"unknown wheel type {w!r}; choose from {list(WHEEL_TYPES)}.")
        if self.layout not in LAYOUTS:
            raise ValueError(f"`layout` must be one of {LAYOUTS}, got {self.layout!r}.")
        if any(n < 3 for n in self.wheel_counts):
            raise ValueError(f"`wheel_counts` must all be >= 3, got {list(self.wheel_counts)}.")
        tv = self.vibration_probability_max
        if tv is not None:
            if self.vibration_peak_max is None:
                raise ValueError("`vibration_probability_max` needs `vibration_peak_max`.")
            if not 0.0 < tv < 1.0:
                raise ValueError(f"`vibration_probability_max` must lie in (0, 1), got {tv}.")
            if upper_rank(self.vibration_samples, 1.0 - tv, self.confidence) is None:
                raise ValueError(
                    f"`vibration_samples` = {self.vibration_samples} parts cannot bound the "
                    f"{1 - tv:.4g}-quantile at {self.confidence:.0%} confidence; at least "
                    f"{minimum_samples(1.0 - tv, self.confidence)} are needed."
                )
        if upper_rank(self.samples, 1.0 - t, self.confidence) is None:
            raise ValueError(
                f"`samples` = {self.samples} parts cannot bound the {1 - t:.4g}-quantile at "
                f"{self.confidence:.0%} confidence; at least "
                f"{math.ceil(math.log(1 - self.confidence) / math.log(1 - t))} are needed."
            )


def candidate_params(base: PlatformParams, wheel_type: str, num_wheels: int, spec: DesignSpec):
    """The nominal platform of a candidate: the isotropic layout (`isotropic_layout`) on
    the base's sphere and wheel radius, the base's per-wheel values (its first wheel's) on
    every wheel, the payload added to the sphere, no preload yet."""
    R = float(base.layout.sphere_radius)
    r = float(base.layout.wheel_radii[0])
    lay = isotropic_layout(num_wheels, wheel_type, sphere_radius=R, wheel_radius=r)
    if wheel_type == "mecanum":
        shape = WheelShape.mecanum(16.0, 9.0e-3, r, num_wheels=num_wheels)
    else:
        shape = WheelShape.standard(14.0, 0.4485, r, num_wheels=num_wheels)

    def first(x):
        return float(np.asarray(x).ravel()[0])

    return make_params(
        lay,
        shape,
        sphere_mass=float(base.sphere_mass) + spec.payload_mass,
        platform_mass=float(base.platform_mass),
        wheel_mass=first(base.wheel_masses),
        wheel_inertia=first(base.wheel_inertias),
        sphere_inertia=np.asarray(base.sphere_inertia) + spec.payload_inertia * np.eye(3),
        contact_stiffness=first(base.contact_stiffness),
        contact_damping=first(base.contact_damping),
        mount_stiffness=first(base.mount_stiffness),
        mount_damping=first(base.mount_damping),
        closure_stiffness=first(base.closure_stiffness),
        closure_axis=np.asarray(base.closure_axis),
        closure_axis_stiffness=float(base.closure_axis_stiffness),
        friction=first(base.friction),
        rolling_arm=first(base.rolling_arm),
        spin_lever=first(base.spin_lever),
        gravity=np.asarray(base.gravity),
        sign_sharpness=float(base.sign_sharpness),
        rigid_contact=base.rigid_contact,
        rigid_mount=base.rigid_mount,
        closure_sign=base.closure_sign,
        vibration_model=base.vibration_model,
        excitation_form=base.excitation_form,
    )


def _f(x):
    x = float(x)
    return x if math.isfinite(x) else None


def size_candidate(nominal: PlatformParams, spreads, spec: DesignSpec, label: str = "") -> dict:
    """Size one candidate: the design preload and torque (module docstring), the nominal
    design's, the sizing sample's and the independent sample's probabilities. Every
    number is in the returned dict (what summary.json and report.md are written from)."""
    t0 = time.perf_counter()
    env = spec.envelope
    model = UncertaintyModel(nominal, tuple(spreads))
    u = preload_direction(nominal.layout)
    q = 1.0 - spec.slip_probability_max
    n, k = spec.samples, upper_rank(spec.samples, q, spec.confidence)
    key, vkey = jax.random.PRNGKey(spec.seed), jax.random.PRNGKey(spec.verify_seed)
    ch = spec.chunk_size
    ripple = normal_force_ripple(nominal, env) if spec.vibration_ripple else None
    rk = {} if ripple is None else {"ripple": jnp.asarray(ripple)}
    (P,) = sizing.chunked(sizing.sample_critical_preloads, n, ch, model, env, u, key, **rk)
    bound = quantile_bound(P, q, spec.confidence)
    P_design = bound["upper"]
    loads0 = sizing.part_loads(nominal, env, u, rk.get("ripple"))
    P_nom = float(sizing.critical_preload(nominal, loads0))
    out = {
        "label": label,
        "wheel_type": "mecanum" if float(nominal.layout.roller_angles[0]) < 1.5 else "standard",
        "num_wheels": nominal.num_wheels,
        "layout": "isotropic ring",
        "latitude_deg": math.degrees(
            isotropic_latitude(math.degrees(float(nominal.layout.roller_angles[0])))
        ),
        "wheels": layout_table(nominal),
        "condition_number": float(np.linalg.cond(np.asarray(jacobian(nominal.layout)))),
        "preload_direction": np.asarray(u).tolist(),
        "normal_force_per_newton_preload": np.asarray(preload_response(nominal)[1]).tolist(),
        "sizing": {
            "samples": n,
            "seed": spec.seed,
            "rank": k,
            "confidence": spec.confidence,
            "quantile_level": q,
        },
        "critical_preload_n": {
            "nominal_part": _f(P_nom),
            "median": _f(np.median(P)),
            "quantile_estimate": _f(bound["estimate"]),
            "infinite_parts": int(np.sum(~np.isfinite(P))),
        },
    }
    out["nominal"] = {"preload_n": _f(P_nom)}
    if ripple is not None:
        out["normal_force_ripple_n"] = np.asarray(ripple).tolist()
    if math.isfinite(P_nom):
        T0, W0 = sizing.torque_and_speed(nominal, loads0, P_nom)
        out["nominal"].update(motor_torque_n_m=float(T0), wheel_speed_rad_s=float(W0))
    if P_design is None or not math.isfinite(P_design):
        out.update(feasible=False, reason="preload", preload_n=None)
        out["wall_s"] = time.perf_counter() - t0
        return out
    T, W = sizing.chunked(sizing.sample_torques, n, ch, model, env, u, P_design, key)
    T_design = float(np.sort(T)[k - 1])
    W_design = float(np.sort(W)[k - 1])
    out.update(preload_n=P_design, motor_torque_n_m=T_design, wheel_speed_rad_s=W_design)
    out["sizing"]["slip"] = share(P > P_design, spec.confidence)
    out["sizing"]["torque_exceeded"] = share(T > T_design, spec.confidence)
    # the independent check: another seed, the design and the nominal design on it
    nv = spec.verify_samples
    (Pv,) = sizing.chunked(sizing.sample_critical_preloads, nv, ch, model, env, u, vkey, **rk)
    Tv, Wv = sizing.chunked(sizing.sample_torques, nv, ch, model, env, u, P_design, vkey)
    ver = {"samples": nv, "seed": spec.verify_seed, "confidence": spec.confidence}
    ver["slip"] = share(Pv > P_design, spec.confidence)
    ver["torque_exceeded"] = share(Tv > T_design, spec.confidence)
    ver["slip_or_torque_exceeded"] = share((Pv > P_design) | (Tv > T_design), spec.confidence)
    fails = Pv > P_design
    if spec.motor_torque_max is not None:
        ver["torque_over_motor_limit"] = share(Tv > spec.motor_torque_max, spec.confidence)
        fails = fails | (Tv > spec.motor_torque_max)
    if spec.motor_speed_max is not None:
        ver["speed_over_motor_limit"] = share(Wv > spec.motor_speed_max, spec.confidence)
        fails = fails | (Wv > spec.motor_speed_max)
    ver["any_requirement_failed"] = share(fails, spec.confidence)
    if math.isfinite(P_nom):
        ver["nominal_slip"] = share(Pv > P_nom, spec.confidence)
        Tn, _ = sizing.chunked(sizing.sample_torques, nv, ch, model, env, u, P_nom, vkey)
        ver["nominal_torque_exceeded"] = share(
            Tn > out["nominal"]["motor_torque_n_m"], spec.confidence
        )
    out["verification"] = ver
    reason = None
    if spec.motor_torque_max is not None and T_design > spec.motor_torque_max:
        reason = "torque"
    elif spec.motor_speed_max is not None and W_design > spec.motor_speed_max:
        reason = "speed"
    out.update(feasible=reason is None, reason=reason)
    out["wall_s"] = time.perf_counter() - t0
    return out


def run_design(
    base: PlatformParams,
    spreads_for: Callable[[PlatformParams], list],
    spec: DesignSpec,
    progress: Callable[[str], None] | None = None,
) -> dict:
    """Size every candidate of `spec` on the `base` platform and choose one.

    **Arguments:** `base`: the sphere, wheel radius, friction, resistances and gravity
    (its layout is replaced); `spreads_for(params)`: the tolerance model's spreads
    resolved against a candidate's nominal platform.

    **Returns:** {"candidates": sized candidates, best first (feasible ones ranked by
    `rank_by`, then by wheel count), "chosen": the first feasible one or None,
    "params": {label: nominal PlatformParams}}.
    """
    cands, params = [], {}
    key_name = "motor_torque_n_m" if spec.rank_by == "torque" else "preload_n"

    def rank(c):
        other = "preload_n" if key_name == "motor_torque_n_m" else "motor_torque_n_m"
        return (
            not c["feasible"],
            c.get(key_name) or math.inf,
            c.get(other) or math.inf,
            c["num_wheels"],
        )

    for wt in spec.wheel_types:
        for n in spec.wheel_counts:
            label = f"{n} {wt} wheels"
            if progress:
                progress(f"sizing {label}")
            p = candidate_params(base, wt, n, spec)
            sp = spreads_for(p)
            c = size_candidate(p, sp, spec, label)
            if spec.layout == "optimized":
                if progress:
                    progress(f"optimising the layout of {label}")
                q, info = optimise_layout(p, sp, spec)
                c_opt = size_candidate(q, spreads_for(q), spec, label)
                c_opt.update(layout="optimized", latitude_deg=None, optimizer=info)
                ring = {k: c.get(k) for k in ("preload_n", "motor_torque_n_m", "feasible")}
                c_opt["ring"] = ring
                c_opt["optimizer"]["kept"] = rank(c_opt) < rank(c)
                if c_opt["optimizer"]["kept"]:
                    c, p = c_opt, q
                else:
                    c["optimizer"] = c_opt["optimizer"]
                    c["optimized"] = {
                        k: c_opt.get(k)
                        for k in ("preload_n", "motor_torque_n_m", "feasible", "wheels")
                    }
            params[label] = p
            cands.append(c)

    cands.sort(key=rank)
    if spec.vibration_peak_max is not None:
        # the vibration check costs a compile per wheel count: candidates in rank order,
        # until one meets it
        for c in cands:
            if not c["feasible"]:
                continue
            if progress:
                progress(f"vibration of {c['label']}")
            p = design_params(params[c["label"]], c["preload_n"])
            c["vibration_peak_m"] = vibration_peak(p, spec.envelope)
            ok = c["vibration_peak_m"] <= spec.vibration_peak_max
            if ok and spec.vibration_probability_max is not None:
                if progress:
                    progress(f"vibration of the parts of {c['label']}")
                c["vibration_parts"] = vibration_over_parts(p, spreads_for(p), spec)
                ok = c["vibration_parts"]["meets"]
            if not ok:
                c.update(feasible=False, reason="vibration")
            else:
                break
        cands.sort(key=rank)
    chosen = cands[0] if cands and cands[0]["feasible"] else None
    return {"candidates": cands, "chosen": chosen, "params": params}


def _speeds(env: Envelope) -> np.ndarray:
    om = np.unique(np.round(np.asarray(env.omega), 12), axis=0)
    return om[np.linalg.norm(om, axis=1) > 0]


#: The resolution rule of the normal-force ripple (`ripple_samples_per_pitch`): the node
#: spacing in time of every moving wheel's table is at most this fraction of the fastest
#: time constant 1/|λ|max of the linear vibration model (docs/design.md; the second-order
#: hold's error in the drop falls as the square of this fraction,
#: tests/test_normal_force_resolution.py)
RIPPLE_NODE_SPACING = 0.125
#: nodes per roller pitch: at least `worst_phase_vibration`'s default, at most the cap that
#: bounds the tables' memory; powers of two, so the few resolutions a study meets share
#: their compiled programs
RIPPLE_MIN_NODES = 128
RIPPLE_MAX_NODES = 16384
#: points per node interval searched for the extremes (`worst_phase_vibration`'s default:
#: the error is the hold's, between the nodes, which sub-points do not reduce)
RIPPLE_REFINE = 4


def fastest_rate(params: PlatformParams) -> float:
    """The fastest rate [1/s] of the linear vibration model: the largest |λ| over the
    eigenvalues λ of its state matrix (with damped contacts the overdamped contact mode,
    about C/m; without, the stiffest oscillation); 0 without vibration states. `params`
    must be concrete."""
    A = state_matrix(params)
    return float(np.max(np.abs(np.linalg.eigvals(A)))) if A.size else 0.0


def ripple_samples_per_pitch(params: PlatformParams, wheel_speeds) -> int:
    """Nodes per roller pitch (a Python int, for `worst_phase_vibration`'s
    `samples_per_pitch`) that resolve the normal-force extremes at the wheel speeds
    (wheels,) or (speeds, wheels) [rad/s]: the smallest power of two, at least
    `RIPPLE_MIN_NODES`, whose node spacing in time P / (M |ωᵢ|) (P = 2π/Nᵢ the roller
    pitch) is at most `RIPPLE_NODE_SPACING` / `fastest_rate` for every moving wheel,
    capped at `RIPPLE_MAX_NODES`.

    Why: with damped contacts the normal force carries C ė, and the stiff contact mode
    (time constant 1/|λ|max, about m/C) follows its changes far faster than a node
    interval lasts at the envelope's speeds; the tables hold the excitation linearly
    between nodes, so a node spacing longer than that time constant misplaces the damper
    force, and the extremes of ΔN move with the resolution (docs/model.md F22). The rule
    makes the per-pitch grid finer as the speed falls (a pitch lasts longer) and as the
    damping rises (the mode gets faster); without damping it asks for few nodes. A wheel
    the tables treat as quasi-static even at the cap (`QUASI_STATIC_NORM`, as
    `periodic_response` decides) does not count. `params` must be concrete (the rule runs
    once, outside any trace)."""
    A = state_matrix(params)
    w = np.abs(np.atleast_2d(np.asarray(wheel_speeds, dtype=float)))
    if not A.size or w.size == 0:
        return RIPPLE_MIN_NODES
    lam = float(np.max(np.abs(np.linalg.eigvals(A))))
    n = params.num_wheels
    pitch = 2.0 * np.pi / np.broadcast_to(np.asarray(params.shape.num_rollers, float), (n,))
    norm_a = float(np.max(np.sum(np.abs(A), axis=0)))
    moving = w * (RIPPLE_MAX_NODES * QUASI_STATIC_NORM) > pitch * norm_a
    if not moving.any():
        return RIPPLE_MIN_NODES
    longest = float(np.max(np.where(moving, pitch / np.where(moving, w, 1.0), 0.0)))
    need = max(lam * longest / RIPPLE_NODE_SPACING, 1.0)
    return int(min(RIPPLE_MAX_NODES, max(RIPPLE_MIN_NODES, 2 ** math.ceil(math.log2(need)))))


@functools.partial(jax.jit, static_argnames=("samples_per_pitch", "refine"))
def _min_normal_force_change(params, wheel_speeds, *, samples_per_pitch, refine):
    return worst_phase_vibration(
        params, wheel_speeds, samples_per_pitch=samples_per_pitch, refine=refine
    ).min_normal_force_change_n


def normal_force_ripple(
    params: PlatformParams, env: Envelope, samples_per_pitch=None
) -> np.ndarray:
    """(wheels,) [N]: the largest drop of each wheel's normal force below its static value
    over every initial roller phase (`worst_phase_vibration`'s
    `min_normal_force_change_n`, docs/model.md F22), over the envelope's distinct non-zero
    speeds; 0 when the envelope has none. The vibration model is linear, so the drop does
    not depend on the preload. The tables have `ripple_samples_per_pitch` nodes per
    pitch at the envelope's wheel speeds (one resolution for all of them), or
    `samples_per_pitch` when given, and `RIPPLE_REFINE` points per node interval."""
    om = _speeds(env)
    if len(om) == 0:
        return np.zeros(params.num_wheels)
    W = np.stack([np.asarray(inverse_kinematics(params.layout, jnp.asarray(w))) for w in om])
    M = ripple_samples_per_pitch(params, W) if samples_per_pitch is None else samples_per_pitch
    drops = [
        -np.asarray(
            _min_normal_force_change(
                params, jnp.asarray(w), samples_per_pitch=int(M), refine=RIPPLE_REFINE
            )
        )
        for w in W
    ]
    return np.maximum(np.max(drops, axis=0), 0.0)


def vibration_peak(params: PlatformParams, env: Envelope) -> float:
    """The largest worst-phase steady-state sphere-centre displacement [m] over the
    envelope's distinct non-zero speeds Ω (`worst_phase_vibration`, docs/model.md F22: the
    maximum over every initial roller phase, at the wheel speeds of eq. 2.118)."""
    om = _speeds(env)
    peaks = [
        float(
            worst_phase_vibration(params, inverse_kinematics(params.layout, jnp.asarray(w))).peak_m
        )
        for w in om
    ]
    return max(peaks, default=0.0)


def vibration_over_parts(design: PlatformParams, spreads, spec: DesignSpec) -> dict:
    """The probabilistic vibration requirement (`DesignSpec.vibration_probability_max`):
    every part's worst-phase peak over the envelope's speeds at the nominal design's wheel
    speeds (`sizing.sample_vibration_peaks`), the distribution-free upper bound on their
    (1 − t_v)-quantile from the sizing parts (seed `seed`), which decides, and the share
    above `vibration_peak_max` with its interval on as many independent parts
    (`verify_seed`)."""
    model = UncertaintyModel(design, tuple(spreads))
    om = _speeds(spec.envelope)
    if len(om) == 0:
        w = jnp.zeros((1, design.num_wheels))
    else:
        w = jax.vmap(lambda o: inverse_kinematics(design.layout, o))(jnp.asarray(om))
    n, ch = spec.vibration_samples, spec.chunk_size
    q = 1.0 - spec.vibration_probability_max
    out = {"samples": n, "quantile_level": q, "confidence": spec.confidence}
    for name, seed in (("sizing", spec.seed), ("verification", spec.verify_seed)):
        (peaks,) = sizing.chunked(
            sizing.sample_vibration_peaks, n, ch, model, w, jax.random.PRNGKey(seed)
        )
        out[name] = {
            "seed": seed,
            "peak_m": quantile_bound(peaks, q, spec.confidence),
            "median_m": _f(np.median(peaks)),
            "above_max": share(peaks > spec.vibration_peak_max, spec.confidence),
        }
    upper = out["sizing"]["peak_m"]["upper"]
    out["meets"] = bool(upper is not None and upper <= spec.vibration_peak_max)
    return out


def design_params(nominal: PlatformParams, preload: float) -> PlatformParams:
    """The candidate's platform with its design preload F_ext = P û applied."""
    u = preload_direction(nominal.layout)
    return eqx.tree_at(lambda p: p.preload, nominal, jnp.asarray(preload) * u)
