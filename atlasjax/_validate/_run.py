"""Run every validation case on both sides and collect the numbers."""

from __future__ import annotations

import math
import time

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._dynamics import static_normal_forces
from .._export.mjcf import _load, mjcf_info
from .._params import thesis_atlas_params
from ._atlasjax import run_atlasjax
from ._cases import EQ46, RIGID, SPEED_SETS, build_cases, is_target, with_profile
from ._compare import TARGETS, compare, displacement_metrics, rate_metrics, verdict
from ._compliant import LABEL, build_compliant_cases, run_compliant_case
from ._design import DAMPING_ACCURACY
from ._mujoco import run_mujoco

MJ_DT = 2.0e-4
MJ_TAU = 1.0e-3


def _elastic(params, mj):
    """Contacts of MuJoCo's static stiffness K = N/penetration (same model), damping
    2 √(K M_s)."""
    F = _load(params)
    N = np.asarray(static_normal_forces(eqx.tree_at(lambda p: p.preload, params, jnp.asarray(F))))
    K = float(np.mean(N / mj.penetration))
    C = 2.0 * math.sqrt(K * float(params.sphere_mass))
    n = params.num_wheels
    p = eqx.tree_at(
        lambda q: (q.contact_stiffness, q.contact_damping),
        params,
        (jnp.full(n, K), jnp.full(n, C)),
    )
    return p, K, C


def run_cases(quick: bool, progress=None) -> dict:
    """Both simulators on every case of `build_cases(quick)`; returns the summary dict."""
    t_end = 2.5 if quick else 4.0
    cases = build_cases(quick)
    out = {"t_end_s": t_end, "mujoco_timestep_s": MJ_DT, "contact_timeconst_s": MJ_TAU}
    results, traces, verdicts = {}, {}, []
    for case in cases:
        t0 = time.perf_counter()
        info = mjcf_info(case.params, timestep=MJ_DT, contact_timeconst=MJ_TAU, **case.extra)
        mj = run_mujoco(
            case.params,
            case.wheel_speeds,
            t_end,
            timestep=MJ_DT,
            contact_timeconst=MJ_TAU,
            **case.extra,
        )
        J_w = None
        entry = {
            "title": case.title,
            "wheel_speeds_rad_s": case.wheel_speeds,
            "static_penetration_m": mj.penetration,
            "equilibrium_offset_m": mj.equilibrium,
            "mujoco_wall_s": mj.wall_s,
            "mujoco_steps": mj.steps,
            "facet_error_bound_m": info.facet_error,
            "gap_depth_m": info.depth,
            "profiles": {},
        }
        if case.known_miss:
            entry["known_miss"] = case.known_miss
        params = case.params
        if case.elastic:
            params, K, C = _elastic(params, mj)
            entry["contact_stiffness_n_per_m"] = K
            entry["contact_damping_n_s_per_m"] = C
        traces[case.name] = {"mujoco": mj, "profiles": {}}
        for prof in case.profiles:
            p = with_profile(params, prof) if prof != EQ46 else params
            aj = run_atlasjax(p, case.wheel_speeds, info.reference_angles, t_end, MJ_DT)
            # MuJoCo's displacement is relative to its settled state on roller middles:
            # add the model's own displacement at those wheel angles (0 on a roller for the
            # standard profiles; eq. 4.6's −Δr maximum for Mecanum wheels).
            mj_x = mj.position + aj.displacement[0]
            J_w = aj.omega_kinematic
            cmp = compare(mj.t, mj_x, aj.t, aj.displacement)
            entry["profiles"][prof] = {
                "atlasjax_rate": rate_metrics(aj.omega, aj.omega_kinematic),
                "atlasjax_rate_is_rolling": aj.rolling,
                "atlasjax_displacement": displacement_metrics(aj.displacement),
                "mujoco_displacement": displacement_metrics(mj_x),
                "comparison": cmp,
                "atlasjax_wall_s": aj.wall_s,
            }
            traces[case.name]["profiles"][prof] = (aj, mj_x)
            kind = case.params.shape.kind
            if is_target(kind, prof):
                for what, val, key in (
                    ("peak |ΔR|", cmp["peak_error_pct"], "peak_displacement_error_pct"),
                    (
                        "worst-axis peak-to-peak",
                        cmp["p2p_worst_error_pct"],
                        "p2p_displacement_error_pct",
                    ),
                ):
                    verdicts.append(
                        _verdict_entry(
                            case.name,
                            key,
                            val,
                            f"{case.name}, {prof} profile, {what} vs MuJoCo",
                            profile=prof,
                        )
                    )
            if progress is not None:
                progress(f"{case.name}/{prof}")
        entry["mujoco_rate"] = rate_metrics(mj.omega, np.broadcast_to(J_w[0], mj.omega.shape))
        val = entry["mujoco_rate"]["mean_rate_error_pct"]
        # a case gets the rate verdict where one of its profiles is a target, or where it is
        # Mecanum (the kinematics of eq. 2.118's rows hold on cylinder rollers too)
        kind = case.params.shape.kind
        if any(is_target(kind, prof) for prof in case.profiles) or kind == "mecanum":
            what = f"{case.name}, MuJoCo mean sphere rate vs J ω"
            verdicts.append(_verdict_entry(case.name, "mean_rate_error_pct", val, what))
        entry["case_wall_s"] = time.perf_counter() - t0
        results[case.name] = entry
    for case in build_compliant_cases(quick):
        entry, (aj, mj_x, mj) = run_compliant_case(case, DAMPING_ACCURACY)
        results[case.name] = entry
        traces[case.name] = {"mujoco": mj, "profiles": {LABEL: (aj, mj_x)}}
        cmp = entry["profiles"][LABEL]["comparison"]
        pressed = "" if entry["contacts_pressed"] else " (a contact lifted off)"
        for what, val, key in (
            ("peak |ΔR|", cmp["peak_error_pct"], "peak_displacement_error_pct"),
            ("worst-axis peak-to-peak", cmp["p2p_worst_error_pct"], "p2p_displacement_error_pct"),
        ):
            v = _verdict_entry(
                case.name, key, val, f"{case.name}, {what} vs MuJoCo{pressed}", profile=LABEL
            )
            # unpressed contacts: the engines describe different motions, no agreement claimed
            v["contacts_pressed"] = entry["contacts_pressed"]
            v["passed"] = bool(v["passed"] and entry["contacts_pressed"])
            verdicts.append(v)
        if progress is not None:
            progress(case.name)
    out["cases"] = results
    out["verdicts"] = verdicts
    return out, traces


def convergence(quick: bool, progress=None) -> list[dict]:
    """MuJoCo's agreement with the rigid geometric model against its time step and contact
    time constant (case atlas40_s1): relative errors [%] of peak |ΔR|, worst-axis p2p and the
    RMS trace difference [m]."""
    t_end = 2.0 if quick else 3.0
    p = with_profile(thesis_atlas_params(elevation_deg=40.0, **RIGID), "geometric")
    w = np.asarray(SPEED_SETS["s1"])
    grid = (
        [(2e-4, 2e-3), (2e-4, 1e-3), (2e-4, 5e-4)]
        if quick
        else [
            (2e-4, 4e-3),
            (2e-4, 2e-3),
            (2e-4, 1e-3),
            (2e-4, 5e-4),
            (4e-4, 1e-3),
            (1e-4, 1e-3),
            (1e-4, 5e-4),
            (1e-4, 2.5e-4),
        ]
    )
    info = mjcf_info(p, timestep=2e-4, contact_timeconst=1e-3)
    aj = run_atlasjax(p, w, info.reference_angles, t_end, 1e-4)
    rows = []
    for dt, tau in grid:
        mj = run_mujoco(p, w, t_end, timestep=dt, contact_timeconst=tau)
        c = compare(mj.t, mj.position, aj.t, aj.displacement)
        r = rate_metrics(mj.omega, np.broadcast_to(aj.omega_kinematic[0], mj.omega.shape))
        rows.append(
            {
                "timestep_s": dt,
                "contact_timeconst_s": tau,
                "peak_error_pct": c["peak_error_pct"],
                "p2p_worst_error_pct": c["p2p_worst_error_pct"],
                "rms_difference_m": float(np.linalg.norm(c["rms_difference_m"])),
                "static_penetration_m": float(np.max(mj.penetration)),
                "mean_rate_error_pct": r["mean_rate_error_pct"],
                "mujoco_wall_s": mj.wall_s,
            }
        )
        if progress is not None:
            progress(f"sweep dt={dt:g} tau={tau:g}")
    return rows


def _verdict_entry(case: str, key: str, value, what: str, profile: str | None = None) -> dict:
    """One verdict of the summary: `value` against `TARGETS[key]`, with its sentence
    (`profile`: the atlasjax profile the value is of; None for MuJoCo's own rate)."""
    ok, sentence = verdict(what, value, TARGETS[key])
    return {
        "case": case,
        "profile": profile,
        "metric": key,
        "value": value,
        "target": TARGETS[key],
        "passed": ok,
        "sentence": sentence,
    }
