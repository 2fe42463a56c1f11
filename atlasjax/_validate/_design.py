"""A design against its starting point, in MuJoCo and in atlasjax (`atlasjax validate
--design`).

Both platforms (PlatformParams, e.g. from a `design.toml` and the config or preset it started
from) run the same constant-speed duty motions, the vibration motions of the
flagship study: sphere rates Ω = |Ω| ẑ, |Ω| x̂ and |Ω| ŷ (|Ω| = 1 rad/s), wheel speeds
ω = J⁻¹ Ω (eq. 2.27). MuJoCo runs the roller-level model with the platform's own contact
compliance (`to_mjcf(contact="compliant")`: spring K, dashpot C of eq. 3.41 on each
contact) and, for parameters with `rigid_mount=False`, its mounts (eq. 3.42); its time step
is the harness's 0.2 ms or shorter where the contacts need it
(`compliant_timestep_limit`). atlasjax runs `simulate` on the same parameters (their own
vibration model) from the same wheel angles. Per platform, motion and engine: the peak of
|ΔR| and the per-axis peak-to-peak of the sphere-centre displacement, and the mean sphere
rate against J ω (`displacement_metrics`, `rate_metrics`); per motion and engine the
improvement ratio start/design of the peak |ΔR| and of the worst-axis peak-to-peak.

Contact loss is reported, not hidden: MuJoCo's contacts are unilateral, so at the gaps'
cusps a fast or lightly loaded sphere lifts off its wheels (`contact_fraction` < 1), while
atlasjax's linear contact springs also pull (its `min_normal_force_n` < 0 marks the same
event); where either happens the two engines describe different motions and their figures
should not be compared.
"""

from __future__ import annotations

import math
import time

import numpy as np

from .._export.mjcf import compliant_timestep_limit, mjcf_info
from .._kinematics import inverse_kinematics
from .._params import PlatformParams
from ._atlasjax import run_atlasjax
from ._compare import displacement_metrics, rate_metrics
from ._mujoco import run_mujoco

#: MuJoCo's default step [s] (the harness's) and atlasjax's sample step [s]
MJ_DT = 2.0e-4
AJ_DT = 2.0e-4
#: the sphere rate of the motions [rad/s] and their axes (the flagship's vibration motions:
#: yaw, roll and pitch)
DESIGN_SPEED = 1.0
DESIGN_AXES = {"about_z": (0.0, 0.0, 1.0), "about_x": (1.0, 0.0, 0.0), "about_y": (0.0, 1.0, 0.0)}


def design_motions(speed: float = DESIGN_SPEED) -> dict[str, np.ndarray]:
    """The constant sphere rates Ω [rad/s] of the design check, by name."""
    return {k: speed * np.asarray(v, dtype=float) for k, v in DESIGN_AXES.items()}


def mujoco_options(params: PlatformParams) -> dict:
    """`to_mjcf` options of the check: compliant contacts, compliant mounts where the
    parameters have them, and the longest step (≤ 0.2 ms, a round fraction of it) that
    the compliant contacts allow."""
    limit = compliant_timestep_limit(params, compliant_mounts=not params.rigid_mount)
    dt = MJ_DT if limit >= MJ_DT else MJ_DT / math.ceil(MJ_DT / limit)
    return dict(
        contact="compliant",
        compliant_mounts=not params.rigid_mount,
        timestep=dt,
        contact_timeconst=max(1.0e-3, 2.0 * dt),
    )


def _one(params: PlatformParams, Om: np.ndarray, t_end: float) -> dict:
    opts = mujoco_options(params)
    w = np.asarray(inverse_kinematics(params.layout, Om), dtype=float)
    info = mjcf_info(params, **opts)
    t0 = time.perf_counter()
    mj = run_mujoco(params, w, t_end, **opts)
    aj = run_atlasjax(params, w, info.reference_angles, t_end, AJ_DT)
    # MuJoCo's displacement is relative to its settled state on roller middles: add the
    # model's own displacement at those wheel angles (as `atlasjax validate` does)
    mj_x = mj.position + aj.displacement[0]
    Jw = np.broadcast_to(aj.omega_kinematic[0], mj.omega.shape)
    return {
        "sphere_rate_rad_s": Om,
        "wheel_speeds_rad_s": w,
        "mujoco_timestep_s": opts["timestep"],
        "mujoco_steps": mj.steps,
        "static_penetration_m": mj.penetration,
        "mujoco": {
            "displacement": displacement_metrics(mj_x),
            "rate": rate_metrics(mj.omega, Jw),
            "contact_fraction": mj.contact_fraction,
        },
        "atlasjax": {
            "displacement": displacement_metrics(aj.displacement),
            "rate": rate_metrics(aj.omega, aj.omega_kinematic),
            "min_normal_force_n": np.min(aj.normal_forces, 0),
        },
        "contact_lost": bool(np.min(mj.contact_fraction) < 1.0 or np.min(aj.normal_forces) < 0.0),
        "wall_s": time.perf_counter() - t0,
    }


def _ratio(a: float, b: float) -> float:
    return float(a / b) if b > 0 else float("inf")


def validate_design(
    design: PlatformParams,
    start: PlatformParams,
    *,
    t_end: float = 1.0,
    speed: float = DESIGN_SPEED,
    progress=None,
) -> dict:
    """Run the start and the design on every motion of `design_motions(speed)` for `t_end`
    seconds in both engines.

    **Returns:** the summary dict: `motions` {name: {"start": run, "design": run,
    "improvement": {engine: {"peak", "p2p_worst"}}}} with each run's metrics (keys carry
    their units), `t_end_s`, `wall_s`.

    **Raises:** `ValueError` for a non-positive `t_end` or `speed`, a rigid-contact
    platform (it has no compliance to export) or platforms with different wheel counts.
    """
    if not (math.isfinite(t_end) and t_end > 0):
        raise ValueError(f"`t_end` must be a positive number of seconds, got {t_end!r}.")
    if not (math.isfinite(speed) and speed > 0):
        raise ValueError(f"`speed` must be a positive sphere rate [rad/s], got {speed!r}.")
    for name, p in (("design", design), ("start", start)):
        if p.rigid_contact:
            raise ValueError(
                f"the {name} platform has rigid contacts (rigid_contact=True): the design check "
                "exports the contact compliance K, C; give it compliant contacts."
            )
    t0 = time.perf_counter()
    motions = {}
    for name, Om in design_motions(speed).items():
        runs = {}
        for label, p in (("start", start), ("design", design)):
            runs[label] = _one(p, Om, t_end)
            if progress is not None:
                progress(f"{name}/{label}")
        runs["improvement"] = {
            eng: {
                "peak": _ratio(
                    runs["start"][eng]["displacement"]["peak_m"],
                    runs["design"][eng]["displacement"]["peak_m"],
                ),
                "p2p_worst": _ratio(
                    float(np.max(runs["start"][eng]["displacement"]["p2p_axis_m"])),
                    float(np.max(runs["design"][eng]["displacement"]["p2p_axis_m"])),
                ),
            }
            for eng in ("mujoco", "atlasjax")
        }
        motions[name] = runs
    return {"t_end_s": float(t_end), "motions": motions, "wall_s": time.perf_counter() - t0}


def summary_lines(summary: dict) -> list[str]:
    """One line per motion and platform, then the improvement ratios (all from `summary`)."""
    out = []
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
                + f" um; mean rate error vs J w MuJoCo {mj['rate']['mean_rate_error_pct']:.3g} %"
                f", atlasjax {aj['rate']['mean_rate_error_pct']:.3g} %"
                + (
                    "; CONTACT LOST (MuJoCo in contact "
                    + ", ".join(f"{100 * v:.0f}" for v in mj["contact_fraction"])
                    + " % of the time; atlasjax min normal force "
                    + ", ".join(f"{v:.3g}" for v in aj["min_normal_force_n"])
                    + " N)"
                    if r["contact_lost"]
                    else ""
                )
            )
        imp = runs["improvement"]
        out.append(
            f"{name} improvement start/design: peak MuJoCo {imp['mujoco']['peak']:.3g}x, "
            f"atlasjax {imp['atlasjax']['peak']:.3g}x; worst-axis p2p MuJoCo "
            f"{imp['mujoco']['p2p_worst']:.3g}x, atlasjax {imp['atlasjax']['p2p_worst']:.3g}x"
        )
    return out
