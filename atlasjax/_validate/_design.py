"""A design against its starting point, in MuJoCo and in atlasjax (`atlasjax validate
--design`).

Both platforms (PlatformParams, e.g. from a `design.toml` and the config or preset it started
from) run the same constant-speed duty motions, the vibration motions of the flagship study:
sphere rates Ω = |Ω| ẑ, |Ω| x̂ and |Ω| ŷ (|Ω| = 1 rad/s), wheel speeds ω = J⁻¹ Ω (eq. 2.27),
from every wheel on a roller middle. Per motion the check compares the improvement ratio
start/design of the peak |ΔR| that MuJoCo measures with the one atlasjax predicts, and calls
the improvement *confirmed* when they agree within `TOLERANCE` (10 %) with every contact
pressed. The comparison is made like for like:

- **Load.** MuJoCo's contacts are unilateral, atlasjax's linear springs also pull; a sphere
  that lifts off its wheels moves differently in the two. Both platforms carry the same
  preload P along their default direction û = Σ R̂ᵢ/|Σ R̂ᵢ| (on top of their own load):
  `auto` (the default) sizes it from atlasjax's own runs, the smallest P for which every
  normal force of both platforms on every motion stays ≥ 0 (`required_preload`), times
  `PRELOAD_SAFETY`, rounded up to `PRELOAD_STEP`. The linear model does not depend on the
  preload (it only shifts the static normal forces), so its ratios are the prediction
  whatever P; `preload_effect_m` measures that.
- **Contact.** MuJoCo runs the roller-level model with the platform's contact compliance
  (`to_mjcf(contact="compliant")`: spring K, dashpot C of eq. 3.41 on each contact) and, for
  parameters with `rigid_mount=False`, its mounts (eq. 3.42). The springs carry the static
  normal forces at zero overlap (`preload_margin`): with a preload the static deflection
  N⁰/K exceeds the gap depth, and a sphere pressed that far into its rollers would straddle
  the gaps on two rollers. Each wheel is one spring on the roller under its contact line
  (`run_mujoco(envelope_contacts=True)`), the contact of eq. 3.41; rollers meshed with
  `MJ_FACETS` vertices around their axis (the faceted corners of spinning rollers add a
  dashpot noise that makes the peak differ from one roller pass to the next, less so the
  finer the facets). The sphere is a rigid body with its inertia, so MuJoCo has the
  rolling added mass of the centre's motion; atlasjax runs with `rolling_inertia=True` for the
  prediction (docs/model.md F20) and, where the parameters say otherwise, also as given
  (`atlasjax_as_given`, reported beside, not judged).
- **Time.** MuJoCo settles under that load before the wheels turn (damped, 0.2 s); both
  engines then run `t_end` seconds and their metrics are taken over the same window
  [`settle`, `t_end`], after the start transient: `settle` (default `settle_time`) is the
  time in which the slowest mode of either platform decays by `SETTLE_DECAY`. One MuJoCo
  time step for both platforms (≤ 0.2 ms, a round fraction of it, what the stiffer
  contacts need, `compliant_timestep_limit`, and what keeps the dashpots accurate,
  `DAMPING_ACCURACY`); atlasjax samples every 0.2 ms, MuJoCo's
  samples are taken at the same instants.

Per platform, motion and engine: the peak of |ΔR| and the per-axis peak-to-peak of the
sphere-centre displacement and the mean sphere rate against J ω over the window
(`displacement_metrics`, `rate_metrics`), MuJoCo's share of samples in contact and normal
forces, atlasjax's minimum normal force; per motion the improvement ratios and the verdict.
"""

from __future__ import annotations

import dataclasses
import math
import time

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._dynamics import static_normal_forces
from .._export.mjcf import compliant_timestep_limit, mjcf_info
from .._kinematics import inverse_kinematics
from .._params import PlatformParams
from .._vibration import settle_time
from ._atlasjax import run_atlasjax
from ._compare import displacement_metrics, rate_metrics
from ._mujoco import run_mujoco

#: MuJoCo's longest step [s] (the harness's) and atlasjax's sample step [s]
MJ_DT = 2.0e-4
AJ_DT = 2.0e-4
#: the sphere rate of the motions [rad/s] and their axes (the flagship's vibration motions:
#: yaw, roll and pitch)
DESIGN_SPEED = 1.0
DESIGN_AXES = {"about_z": (0.0, 0.0, 1.0), "about_x": (1.0, 0.0, 0.0), "about_y": (0.0, 1.0, 0.0)}
#: the verdict's tolerance on |ratio_MuJoCo / ratio_atlasjax − 1|
TOLERANCE = 0.10
#: the auto preload: the smallest one that keeps atlasjax's normal forces ≥ 0, times this,
#: rounded up to a multiple of `PRELOAD_STEP` [N]
PRELOAD_SAFETY = 1.5
PRELOAD_STEP = 10.0
#: the measurement window after the settle time when `t_end` is not given [s]
WINDOW_S = 1.0
#: MuJoCo's share of samples in contact that counts as "every contact pressed": the
#: dashpot on the faceted corners of spinning rollers zeroes a contact force for a step
#: now and then (a few samples per 10⁴ on the flagship's start, C = 8500 N s/m)
MIN_CONTACT_FRACTION = 0.999
#: MuJoCo's step keeps Cᵢ dt/M_s ≤ this on every contact (`mujoco_timestep`): MuJoCo integrates
#: the dashpot explicitly, and the stability limit alone leaves the fast contact pole's rate
#: up to 50 % off (docs/validation.md, "Compliant dynamics, untuned": the kept measurement)
DAMPING_ACCURACY = 0.02
#: MuJoCo: vertices around a barrel roller's axis, and the settle before the wheels turn [s]
MJ_FACETS = 768
MJ_SETTLE_S = 0.2


def design_motions(speed: float = DESIGN_SPEED) -> dict[str, np.ndarray]:
    """The constant sphere rates Ω [rad/s] of the design check, by name."""
    return {k: speed * np.asarray(v, dtype=float) for k, v in DESIGN_AXES.items()}


def mujoco_timestep(*platforms: PlatformParams, damping_accuracy: float | None = None) -> float:
    """The MuJoCo step of the check [s]: the longest round fraction MJ_DT/k that the compliant
    contacts (and mounts) of every platform allow (`compliant_timestep_limit`) and, with
    `damping_accuracy` ε, that also keeps Cᵢ dt/M_s ≤ ε on every contact (M_s the sphere's
    mass). MuJoCo integrates a contact's dashpot explicitly: the fast, overdamped contact
    pole C/M_s then decays by 1 − (C/M_s) dt per step instead of e^{−(C/M_s) dt}, a rate error
    of about ε/2, which stability alone (ε = 1) leaves at up to 50 % (docs/validation.md,
    "Compliant dynamics, untuned": the measured convergence). A wheel on a compliant mount
    has a faster pole, C/m_w, which this holds to the stability limit only."""
    limit = min(compliant_timestep_limit(p, compliant_mounts=not p.rigid_mount) for p in platforms)
    if damping_accuracy is not None:
        if not (math.isfinite(damping_accuracy) and 0.0 < damping_accuracy <= 1.0):
            raise ValueError(f"`damping_accuracy` must lie in (0, 1], got {damping_accuracy!r}.")
        for p in platforms:
            # the sphere's pole C/M_s, where the step error was measured; a wheel on a
            # compliant mount has a faster one, C/m_w, held to the stability limit only
            # (resolving it would take steps of about a microsecond)
            m = float(p.sphere_mass)
            C = np.asarray(p.contact_damping, dtype=float)
            if np.any(C > 0):
                limit = min(limit, damping_accuracy * m / float(np.max(C)))
    return MJ_DT if limit >= MJ_DT else MJ_DT / math.ceil(MJ_DT / limit * (1.0 - 1e-12))


def mujoco_options(params: PlatformParams, timestep: float | None = None) -> dict:
    """`to_mjcf` options of the check: compliant contacts carrying the static load at zero
    overlap, compliant mounts where the parameters have them, `MJ_FACETS` facets, and the
    step `timestep` (default `mujoco_timestep(params)`)."""
    dt = mujoco_timestep(params) if timestep is None else float(timestep)
    return dict(
        contact="compliant",
        compliant_mounts=not params.rigid_mount,
        timestep=dt,
        contact_timeconst=max(1.0e-3, 2.0 * dt),
        preload_margin=True,
        facets=MJ_FACETS,
    )


def preload_direction(params: PlatformParams) -> np.ndarray:
    """û = Σ R̂ᵢ/|Σ R̂ᵢ|: the preload presses the sphere onto its wheels."""
    s = np.sum(np.asarray(params.layout.contact_dirs, dtype=float), 0)
    return s / np.linalg.norm(s)


def with_preload(params: PlatformParams, preload: float) -> PlatformParams:
    """`params` with P [N] along `preload_direction` added to its own preload."""
    F = np.asarray(params.preload, dtype=float) + float(preload) * preload_direction(params)
    return eqx.tree_at(lambda p: p.preload, params, jnp.asarray(F))


def normal_force_per_newton(params: PlatformParams) -> np.ndarray:
    """(wheels,) the static normal forces per newton of preload along `preload_direction`."""
    n0 = np.asarray(static_normal_forces(params))
    return np.asarray(static_normal_forces(with_preload(params, 1.0))) - n0


def required_preload(params: PlatformParams, min_normal_forces) -> float:
    """The smallest preload P ≥ 0 [N] along `preload_direction` that lifts the (wheels,)
    minimum normal forces of runs of `params` to ≥ 0 (exact for the linear model, whose
    normal forces shift by P times `normal_force_per_newton`)."""
    n = normal_force_per_newton(params)
    N = np.asarray(min_normal_forces, dtype=float)
    need = np.where(N < 0.0, -N / np.where(n > 0, n, np.nan), 0.0)
    if np.any(np.isnan(need)):
        raise ValueError(
            "a preload along the contact directions does not press every contact of this "
            "platform: give `preload` explicitly."
        )
    return float(np.max(need))


def auto_preload(needed: float) -> float:
    """The check's preload [N] for the required one `needed` (`required_preload`): times
    `PRELOAD_SAFETY`, rounded up to a multiple of `PRELOAD_STEP`."""
    return PRELOAD_STEP * math.ceil(PRELOAD_SAFETY * needed / PRELOAD_STEP - 1e-9)


def _window(t: np.ndarray, settle: float) -> np.ndarray:
    return t >= settle - 1e-9


def _atlasjax_run(params, w, angles, t_end, settle, dt=AJ_DT):
    aj = run_atlasjax(params, w, angles, t_end, dt)
    win = _window(aj.t, settle)
    return aj, {
        "displacement": displacement_metrics(aj.displacement[win]),
        "rate": rate_metrics(aj.omega[win], aj.omega_kinematic[win]),
        "min_normal_force_n": np.min(aj.normal_forces, 0),
    }


def both_engines(params, Om, t_end, settle, opts, aj_dt: float = AJ_DT):
    """MuJoCo (`opts`: `mujoco_options`) and atlasjax with the rolling added mass on one
    platform (carrying the check's preload) and constant sphere rate Ω, sampled at the same
    instants every `aj_dt` [s] (a multiple of MuJoCo's step). Returns `(w, info, mj, mj_x,
    aj, aj_metrics)`: the wheel speeds, the export's `MjcfInfo`, the `MujocoRun`, MuJoCo's
    displacement on atlasjax's reference, the atlasjax run and its metrics over the window
    [settle, t_end]."""
    w = np.asarray(inverse_kinematics(params.layout, Om), dtype=float)
    info = mjcf_info(params, **opts)
    stride = int(round(aj_dt / opts["timestep"]))
    if stride < 1 or abs(stride * opts["timestep"] - aj_dt) > 1e-9 * aj_dt:
        raise ValueError(
            f"the sample step {aj_dt:g} s must be a multiple of MuJoCo's {opts['timestep']:g} s."
        )
    K = float(np.sum(np.asarray(params.contact_stiffness)))
    c_settle = 2.0 * math.sqrt(K * float(params.sphere_mass))  # critical on the contacts
    mj = run_mujoco(
        params,
        w,
        t_end,
        settle_s=MJ_SETTLE_S,
        stride=stride,
        settle_damping=c_settle,
        envelope_contacts=True,
        **opts,
    )
    predicted = dataclasses.replace(params, rolling_inertia=True)
    aj, aj_m = _atlasjax_run(predicted, w, info.reference_angles, t_end, settle, aj_dt)
    # MuJoCo's displacement is relative to its settled state on roller middles: add the
    # model's own displacement at those wheel angles (as `atlasjax validate` does)
    mj_x = mj.position + aj.displacement[0]
    return w, info, mj, mj_x, aj, aj_m


def _one(params, Om, t_end, settle, opts, aj0=None) -> dict:
    """Both engines on one platform and motion (`params` carries the check's preload); `aj0`
    the atlasjax run of the sizing (the platform's own load), for `preload_effect_m`."""
    t0 = time.perf_counter()
    w, info, mj, mj_x, aj, aj_m = both_engines(params, Om, t_end, settle, opts)
    win = _window(mj.t, settle)
    Jw = np.broadcast_to(aj.omega_kinematic[0], mj.omega[win].shape)
    out = {
        "sphere_rate_rad_s": Om,
        "wheel_speeds_rad_s": w,
        "static_normal_forces_n": np.asarray(static_normal_forces(params)),
        "contact_margin_m": info.contact_margin,
        "gap_depth_m": info.depth,
        "mujoco_steps": mj.steps,
        "mujoco_settle_speed_m_s": mj.settle_speed,
        "mujoco": {
            "displacement": displacement_metrics(mj_x[win]),
            "rate": rate_metrics(mj.omega[win], Jw),
            "contact_fraction": mj.contact_fraction,
            "min_normal_force_n": np.min(mj.normal_forces, 0),
        },
        "atlasjax": aj_m,
    }
    if aj0 is not None:
        out["preload_effect_m"] = float(np.max(np.abs(aj.displacement - aj0.displacement)))
    if not params.rolling_inertia:
        out["atlasjax_as_given"] = _atlasjax_run(params, w, info.reference_angles, t_end, settle)[1]
    out["contacts_pressed"] = bool(
        np.min(mj.contact_fraction) >= MIN_CONTACT_FRACTION and np.min(aj.normal_forces) > 0.0
    )
    out["wall_s"] = time.perf_counter() - t0
    return out


def _ratio(a: float, b: float) -> float:
    return float(a / b) if b > 0 else float("inf")


def _improvement(runs: dict, eng: str) -> dict:
    a, b = (runs[k][eng]["displacement"] for k in ("start", "design"))
    return {
        "peak": _ratio(a["peak_m"], b["peak_m"]),
        "p2p_worst": _ratio(float(np.max(a["p2p_axis_m"])), float(np.max(b["p2p_axis_m"]))),
    }


def motion_verdict(name: str, runs: dict, tolerance: float = TOLERANCE) -> dict:
    """The verdict on one motion, from its runs: MuJoCo's improvement ratio of the peak
    |ΔR| against atlasjax's, |ratio_MuJoCo/ratio_atlasjax − 1| ≤ `tolerance` with every
    contact pressed (`contacts_pressed` of both platforms)."""
    r_mj = runs["improvement"]["mujoco"]["peak"]
    r_aj = runs["improvement"]["atlasjax"]["peak"]
    rel = r_mj / r_aj - 1.0 if math.isfinite(r_aj) and r_aj > 0 else float("inf")
    pressed = bool(runs["start"]["contacts_pressed"] and runs["design"]["contacts_pressed"])
    ok = bool(pressed and math.isfinite(rel) and abs(rel) <= tolerance)
    if ok:
        word = "confirmed"
    elif not pressed:
        word = "NOT comparable (a contact lifted off)"
    else:
        word = "NOT confirmed"
    sentence = (
        f"{name}: improvement start/design of the peak |dR| MuJoCo {r_mj:.4g}x, atlasjax "
        f"{r_aj:.4g}x, MuJoCo/atlasjax - 1 = {100 * rel:+.2f} %: {word} within "
        f"{100 * tolerance:g} %."
    )
    return {
        "motion": name,
        "metric": "peak",
        "ratio_mujoco": r_mj,
        "ratio_atlasjax": r_aj,
        "relative_difference": rel,
        "tolerance": tolerance,
        "contacts_pressed": pressed,
        "confirmed": ok,
        "sentence": sentence,
    }


def _parse(value, name: str, auto_ok: bool = True):
    if auto_ok and (value is None or value == "auto"):
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"`{name}` must be 'auto' or a number, got {value!r}.") from None
    if not (math.isfinite(v) and v >= 0):
        raise ValueError(f"`{name}` must be a non-negative number, got {value!r}.")
    return v


def validate_design(
    design: PlatformParams,
    start: PlatformParams,
    *,
    t_end: float | None = None,
    settle="auto",
    preload="auto",
    speed: float = DESIGN_SPEED,
    motions=None,
    damping_accuracy: float | None = DAMPING_ACCURACY,
    progress=None,
) -> dict:
    """Run the start and the design on every motion of `design_motions(speed)` in both
    engines, like for like, and judge each motion's improvement (module docstring).

    **Arguments:** `settle` [s] ("auto": `settle_time`) and `t_end` [s] (default `settle` +
    `WINDOW_S`): the metrics' window [settle, t_end]; `preload` [N] along each platform's
    `preload_direction`, on top of its own load ("auto": sized from atlasjax's runs of
    these motions); `motions`: names of `design_motions` to run (default all);
    `damping_accuracy`: MuJoCo's step keeps Cᵢ dt/M_s ≤ this on every contact
    (`mujoco_timestep`; None: the stability limits only).

    **Returns:** the summary dict: `motions` {name: {"start": run, "design": run,
    "improvement": {engine: {"peak", "p2p_worst"}}, "verdict"}} with each run's metrics
    (keys carry their units), `verdicts`, `all_confirmed`, the `preload_n` applied and how it
    was chosen, `settle_s`, `t_end_s`, `mujoco_timestep_s`, `wall_s`.

    **Raises:** `ValueError` for a bad `t_end`, `settle`, `preload`, `speed` or `motions`, a
    rigid-contact platform (it has no compliance to export), or platforms with different
    wheel counts.
    """
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"`speed` must be a positive sphere rate [rad/s], got {speed!r}.")
    for name, p in (("design", design), ("start", start)):
        if p.rigid_contact:
            raise ValueError(
                f"the {name} platform has rigid contacts (rigid_contact=True): the design check "
                "exports the contact compliance K, C; give it compliant contacts."
            )
    if design.num_wheels != start.num_wheels:
        raise ValueError(
            f"the design has {design.num_wheels} wheels and the start {start.num_wheels}."
        )
    settle_v = _parse(settle, "settle")
    preload_v = _parse(preload, "preload")
    t0 = time.perf_counter()
    platforms = {"start": start, "design": design}
    # the prediction's model: the sphere's rotational inertia seen by its centre's motion in
    predicted = {k: dataclasses.replace(p, rolling_inertia=True) for k, p in platforms.items()}
    settle_s = settle_time(*predicted.values()) if settle_v is None else settle_v
    if t_end is None:
        t_end = settle_s + WINDOW_S
    if not (isinstance(t_end, int | float) and math.isfinite(t_end) and t_end > settle_s):
        raise ValueError(
            f"`t_end` must be a number of seconds longer than the settle time "
            f"({settle_s:g} s), got {t_end!r}."
        )
    motions_om = design_motions(speed)
    if motions is not None:
        unknown = sorted(set(motions) - set(motions_om))
        if unknown or not motions:
            raise ValueError(f"`motions` must name some of {list(motions_om)}, got {motions!r}.")
        motions_om = {k: v for k, v in motions_om.items() if k in motions}
    dt = mujoco_timestep(design, start, damping_accuracy=damping_accuracy)
    # the sizing: atlasjax on the platforms' own load (the prediction's model)
    sizing, need, own_min = {}, {}, {}
    for label, p in platforms.items():
        q = predicted[label]
        angles = mjcf_info(p, **mujoco_options(p, dt)).reference_angles
        mins = []
        for name, Om in motions_om.items():
            w = np.asarray(inverse_kinematics(p.layout, Om), dtype=float)
            sizing[label, name] = aj = run_atlasjax(q, w, angles, t_end, AJ_DT)
            mins.append(np.min(aj.normal_forces, 0))
        own_min[label] = np.min(np.stack(mins), 0)
        need[label] = required_preload(p, own_min[label])
    needed = max(need.values())
    if preload_v is None:
        P = auto_preload(needed)
    else:
        P = preload_v
    loaded = {k: with_preload(p, P) for k, p in platforms.items()}
    motions = {}
    for name, Om in motions_om.items():
        runs = {}
        for label, p in loaded.items():
            runs[label] = _one(p, Om, t_end, settle_s, mujoco_options(p, dt), sizing[label, name])
            if progress is not None:
                progress(f"{name}/{label}")
        runs["improvement"] = {eng: _improvement(runs, eng) for eng in ("mujoco", "atlasjax")}
        if all("atlasjax_as_given" in runs[k] for k in ("start", "design")):
            runs["improvement"]["atlasjax_as_given"] = _improvement(runs, "atlasjax_as_given")
        runs["verdict"] = motion_verdict(name, runs)
        motions[name] = runs
    verdicts = [m["verdict"] for m in motions.values()]
    described = {
        label: {
            "contact_dirs": np.asarray(p.layout.contact_dirs),
            "actuation_dirs": np.asarray(p.layout.actuation_dirs),
            "contact_stiffness_n_per_m": np.asarray(p.contact_stiffness),
            "contact_damping_n_s_per_m": np.asarray(p.contact_damping),
            "rolling_inertia": bool(p.rolling_inertia),
        }
        for label, p in platforms.items()
    }
    return {
        "platforms": described,
        "speed_rad_s": float(speed),
        "t_end_s": float(t_end),
        "settle_s": float(settle_s),
        "settle_source": "auto" if settle_v is None else "set",
        "window_s": float(t_end - settle_s),
        "preload_n": float(P),
        "preload_source": "auto" if preload_v is None else "set",
        "preload_required_n": {**need, "both": needed},
        "own_load_min_normal_force_n": own_min,
        "preload_safety": PRELOAD_SAFETY,
        "mujoco_timestep_s": dt,
        "mujoco_facets": MJ_FACETS,
        "atlasjax_sample_step_s": AJ_DT,
        "tolerance": TOLERANCE,
        "motions": motions,
        "verdicts": verdicts,
        "all_confirmed": all(v["confirmed"] for v in verdicts),
        "wall_s": time.perf_counter() - t0,
    }


def summary_lines(summary: dict) -> list[str]:
    """The check's setup, one line per motion and platform, then per motion the improvement
    ratios and the verdict (all from `summary`)."""
    out = [
        f"preload {summary['preload_n']:.4g} N ({summary['preload_source']}; atlasjax needs "
        f"{summary['preload_required_n']['both']:.4g} N to keep every contact pressed); "
        f"settle {summary['settle_s']:.3g} s ({summary['settle_source']}), metrics over "
        f"[{summary['settle_s']:.3g}, {summary['t_end_s']:.3g}] s; MuJoCo step "
        f"{1e6 * summary['mujoco_timestep_s']:.4g} us"
    ]
    for name, runs in summary["motions"].items():
        for label in ("start", "design"):
            r = runs[label]
            mj, aj = r["mujoco"], r["atlasjax"]
            out.append(
                f"{name} {label}: peak |dR| MuJoCo {1e6 * mj['displacement']['peak_m']:.4g} um, "
                f"atlasjax {1e6 * aj['displacement']['peak_m']:.4g} um; p2p x,y,z MuJoCo "
                + ", ".join(f"{1e6 * v:.4g}" for v in mj["displacement"]["p2p_axis_m"])
                + " um, atlasjax "
                + ", ".join(f"{1e6 * v:.4g}" for v in aj["displacement"]["p2p_axis_m"])
                + " um; MuJoCo in contact "
                + ", ".join(f"{100 * v:.2f}" for v in mj["contact_fraction"])
                + " % of the time; min normal force MuJoCo "
                + ", ".join(f"{v:.3g}" for v in mj["min_normal_force_n"])
                + " N, atlasjax "
                + ", ".join(f"{v:.3g}" for v in aj["min_normal_force_n"])
                + " N"
                + ("" if r["contacts_pressed"] else " (CONTACT LOST)")
            )
        imp = runs["improvement"]
        line = (
            f"{name} improvement start/design: peak MuJoCo {imp['mujoco']['peak']:.4g}x, "
            f"atlasjax {imp['atlasjax']['peak']:.4g}x; worst-axis p2p MuJoCo "
            f"{imp['mujoco']['p2p_worst']:.4g}x, atlasjax {imp['atlasjax']['p2p_worst']:.4g}x"
        )
        if "atlasjax_as_given" in imp:
            line += (
                f"; atlasjax as given (no rolling added mass) peak "
                f"{imp['atlasjax_as_given']['peak']:.4g}x"
            )
        out.append(line)
    out += [v["sentence"] for v in summary["verdicts"]]
    return out
