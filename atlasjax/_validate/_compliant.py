"""Validation of the compliant dynamics, untuned: the thesis Atlas at the thesis' contact
stiffness and dampings, in MuJoCo with the same springs and dashpots.

The rigid cases of `atlasjax validate` (`_cases`) check the envelope: there the displacement
is the algebraic map [R̂]⁻ᵀ (r_b − r_w), and no stiffness, damping or mass enters. These cases
check the dynamics that the thesis' vibration model adds (eqs. 3.41-3.42): the three-wheel
Atlas of chapter 4 (40°, K = 188 208 N/m per contact, rigid mounts) with the contact damping
C = 0, 8500 and 20 000 N s/m, driven at constant sphere rates about z (yaw: every wheel at
one speed, so the sphere moves vertically) and x (roll: the wheels at different speeds, so it
also moves sideways, where the rolling added mass of docs/model.md F20 acts). Nothing is
changed to make a case pass: the parameters are the thesis', and the like-for-like set-up is
that of `atlasjax validate --design` (`_design`):

- **Load.** A preload P along Σ R̂ᵢ keeps every contact pressed (MuJoCo's contacts are
  unilateral, the model's springs also pull): the smallest P for which atlasjax's normal
  forces on the platform's own load stay ≥ 0 (`required_preload`), times 1.5, rounded up to
  10 N. The linear model does not depend on P.
- **Contact.** `to_mjcf(contact="compliant", preload_margin=True)`: each contact is the
  spring K and the dashpot C of eq. 3.41, carrying its static load at zero overlap; each
  wheel touches through the roller under its contact line only (`envelope_contacts`).
- **Time.** MuJoCo integrates each contact's dashpot explicitly, so its step is chosen for
  accuracy, not only for stability (`_design.mujoco_timestep(..., damping_accuracy=...)`).
  Both engines start from MuJoCo's settled state on roller middles with the rigid
  kinematics' velocities; the metrics are taken after the slowest mode has decayed to
  10⁻³ (`settle_time`), or from the start for C = 0, where no mode decays: then both
  engines ring from the same initial state.

Targets: the same as the rigid cases (peak |ΔR| and worst-axis peak-to-peak within 3 % of
MuJoCo's).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .._export.mjcf import mjcf_info
from .._kinematics import inverse_kinematics
from .._params import PlatformParams, thesis_atlas_params
from .._vibration import settle_time
from ._compare import compare, displacement_metrics, rate_metrics
from ._design import (
    AJ_DT,
    _atlasjax_run,
    _window,
    auto_preload,
    both_engines,
    mujoco_options,
    mujoco_timestep,
    required_preload,
    with_preload,
)

#: the contact dampings of the cases [N s/m]: none, the thesis' 8500 and a stiff 20 000
DAMPINGS = (0.0, 8500.0, 20000.0)
#: the motions: sphere rates [rad/s]
MOTIONS = {"yaw": (0.0, 0.0, 1.0), "roll": (1.0, 0.0, 0.0)}
#: the quick set's compliant case: the thesis damping on roll (the lateral motion, where the
#: rolling added mass acts and the agreement is closest to its target)
QUICK = (("roll", 8500.0),)
#: the measurement window [s] after the settle time
WINDOW_S = 1.0
#: atlasjax's sample step is the largest multiple of MuJoCo's step at most this [s]
SAMPLE_STEP = 5.0e-5
#: the label of the atlasjax model in the summary ("profiles" of a case)
LABEL = "compliant"


@dataclass
class CompliantCase:
    name: str
    title: str
    params: PlatformParams
    omega: np.ndarray
    damping: float
    #: what is known to keep a case at the thesis' values from its targets (printed by the
    #: report beside the verdicts; nothing is tuned away)
    known_miss: str = ""


#: the undamped cases' known limit (docs/validation.md, "Undamped contacts (C = 0) resonate")
UNDAMPED = (
    "with no damping anywhere the gap frequencies drive the contact modes at resonance, so the "
    "amplitude grows for as long as the run lasts and depends on how exactly the forcing meets "
    "each mode; MuJoCo's sphere also leaks energy into the axis that the symmetric linear model "
    "keeps still; the natural frequencies agree (docs/compliant_convergence.json)"
)


def build_compliant_cases(quick: bool) -> list[CompliantCase]:
    """The compliant cases (quick: `QUICK` only)."""
    out = []
    for C in DAMPINGS:
        for motion, axis in MOTIONS.items():
            if quick and (motion, C) not in QUICK:
                continue
            p = thesis_atlas_params(
                elevation_deg=40.0,
                vibration_model="coupled",
                rigid_contact=False,
                rigid_mount=True,
                contact_damping=C,
                rolling_inertia=True,
            )
            K = float(np.asarray(p.contact_stiffness)[0])
            out.append(
                CompliantCase(
                    f"atlas40_compliant_c{int(C)}_{motion}",
                    f"Atlas 40°, compliant contacts K = {K:.6g} N/m, C = {C:g} N s/m, rigid "
                    f"mounts, {motion} at 1 rad/s (ω = J⁻¹ Ω)",
                    p,
                    np.asarray(axis, dtype=float),
                    C,
                    UNDAMPED if C == 0.0 else "",
                )
            )
    return out


def _settle(params: PlatformParams) -> float:
    """The window's start [s]: `settle_time`, or 0 when no mode decays (C = 0)."""
    try:
        return settle_time(params)
    except ValueError:
        return 0.0


def own_load_preload(
    params: PlatformParams, omega, t_end: float, settle: float, opts: dict
) -> tuple[float, float]:
    """`(P, need)` [N]: the preload of the check (`auto_preload`) and the one atlasjax needs
    to keep every contact pressed (`required_preload`), from its run of `params` on their own
    load at the constant sphere rate `omega` from the export's (`opts`) roller middles."""
    angles = mjcf_info(params, **opts).reference_angles
    w = np.asarray(inverse_kinematics(params.layout, omega), dtype=float)
    own, _ = _atlasjax_run(params, w, angles, t_end, settle, AJ_DT)
    need = required_preload(params, np.min(own.normal_forces, 0))
    return auto_preload(need), need


def run_compliant_case(
    case: CompliantCase, damping_accuracy: float, window_s: float = WINDOW_S
) -> tuple[dict, tuple]:
    """Both engines on one case, the metrics over `window_s` [s] after the settle time;
    returns its summary entry (the shape of the rigid cases', with the profile label `LABEL`)
    and the traces `(aj, mj_x, mj)` for the plots."""
    t0 = time.perf_counter()
    p = case.params
    settle = _settle(p)
    t_end = settle + window_s
    dt = mujoco_timestep(p, damping_accuracy=damping_accuracy)
    stride = max(int(math.floor(SAMPLE_STEP / dt * (1.0 + 1e-9))), 1)
    aj_dt = stride * dt
    opts = mujoco_options(p, dt)
    P, need = own_load_preload(p, case.omega, t_end, settle, opts)
    loaded = with_preload(p, P)
    w, info, mj, mj_x, aj, _ = both_engines(loaded, case.omega, t_end, settle, opts, aj_dt)
    win_mj = _window(mj.t, settle)
    win_aj = _window(aj.t, settle)
    cmp = compare(mj.t[win_mj], mj_x[win_mj], aj.t[win_aj], aj.displacement[win_aj])
    pressed = bool(np.min(mj.contact_fraction) >= 0.999 and np.min(aj.normal_forces) > 0.0)
    entry = {
        "title": case.title,
        "wheel_speeds_rad_s": w,
        "sphere_rate_rad_s": case.omega,
        "contact_damping_n_s_per_m": case.damping,
        "preload_n": float(P),
        "preload_required_n": float(need),
        "settle_s": float(settle),
        "t_end_s": float(t_end),
        "mujoco_timestep_s": float(dt),
        "damping_accuracy": float(damping_accuracy),
        "sample_step_s": float(aj_dt),
        "mujoco_steps": mj.steps,
        "mujoco_wall_s": mj.wall_s,
        "mujoco_contact_fraction": mj.contact_fraction,
        "min_normal_force_n": {
            "mujoco": np.min(mj.normal_forces[win_mj], 0),
            "atlasjax": np.min(aj.normal_forces[win_aj], 0),
        },
        "contacts_pressed": pressed,
        "gap_depth_m": info.depth,
        **({"known_miss": case.known_miss} if case.known_miss else {}),
        "profiles": {
            LABEL: {
                "atlasjax_rate": rate_metrics(aj.omega[win_aj], aj.omega_kinematic[win_aj]),
                "atlasjax_rate_is_rolling": aj.rolling,
                "atlasjax_displacement": displacement_metrics(aj.displacement[win_aj]),
                "mujoco_displacement": displacement_metrics(mj_x[win_mj]),
                "comparison": cmp,
                "atlasjax_wall_s": aj.wall_s,
            }
        },
        "mujoco_rate": rate_metrics(
            mj.omega[win_mj], np.broadcast_to(aj.omega_kinematic[0], mj.omega[win_mj].shape)
        ),
    }
    entry["case_wall_s"] = time.perf_counter() - t0
    return entry, (aj, mj_x, mj)
