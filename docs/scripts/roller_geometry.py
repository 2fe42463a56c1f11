"""Figures of the roller-geometry finding in docs/model.md: the printed eq. 3.11 profile
against the roller-level contact envelope (the default), and what changes in the thesis'
conclusions (Fig. 3.10, Figs. 4.16-4.18, the κ ranges of eq. 4.12).

Run: ``python docs/scripts/roller_geometry.py [--quick] [--json out.json]``; prints a table.
"""

from __future__ import annotations

import argparse
import json

import jax
import numpy as np

import atlasjax as aj
from atlasjax._profiles import profile_names

#: the standard-wheel profiles, from the profile registry
PROFILES = profile_names("standard")


def rigid_motion(t1: float) -> dict:
    """Rigid Atlas 40° (coupled, exact constraints), ω = (0.1, 1.2, 0.9) rad/s (Fig. 4.10's
    speeds): peak |ΔR| and per-axis peak-to-peak [mm]."""
    out = {}
    for prof in PROFILES:
        p = aj.thesis_atlas_params(
            40.0, profile=prof, vibration_model="coupled", rigid_contact=True, rigid_mount=True
        )
        r = aj.simulate(p, aj.constant_speed_drive([0.1, 1.2, 0.9]), t1, dt=1e-3, substeps=1)
        d = np.asarray(r.trajectory.displacement) * 1e3
        out[prof] = {
            "peak_mm": float(r.peak_displacement_m) * 1e3,
            "p2p_mm": np.ptp(d, 0).tolist(),
            "mean_rate_error_percent": 100 * float(r.mean_rate_error),
            "rate_ripple_peak_percent": 100 * float(r.rate_ripple_peak),
        }
    return out


def fig_3_10(t1: float) -> dict:
    """Fig. 3.10: rigid orthogonal case (ω = (0.1, 1.2, 0.3)), peak |ΔR| [mm] against η."""
    etas = [0.1, 0.2, 0.3, 0.4, 0.4485, 0.6, 0.8]
    out = {"eta": etas}
    for prof in PROFILES:
        peaks = []
        for eta in etas:
            p = aj.thesis_orthogonal_params(
                eta=eta, profile=prof, rigid_contact=True, rigid_mount=True
            )
            r = aj.simulate(
                p,
                aj.constant_speed_drive([0.1, 1.2, 0.3]),
                t1,
                dt=1e-3,
                substeps=1,
                save_history=False,
            )
            peaks.append(float(r.peak_displacement_m) * 1e3)
        out[prof] = peaks
    return out


def figs_4_16_to_4_18() -> dict:
    """Peak excitation (position, velocity, acceleration at 1 rad/s) of the standard wheel
    against η, per profile, and the η below which it beats a Mecanum wheel of N rollers."""
    etas = np.linspace(0.0025, 1.0, 400)
    rr = {16: 9.0e-3, 32: 4.5e-3, 128: 9.0e-3 * 16 / 128}  # r_r ∝ 1/N at fixed diameter
    mec = {
        N: aj.peak_excitation(aj.WheelShape.mecanum(float(N), r, 0.0758, num_wheels=1), 1.22)
        for N, r in rr.items()
    }
    out = {}
    for prof in PROFILES:
        peaks = jax.vmap(
            lambda e: aj.peak_excitation(
                aj.WheelShape.standard(14.0, e, 0.0758, profile=prof, num_wheels=1), 1.22
            )
        )(etas)
        res = {}
        for q in ("position", "velocity", "acceleration"):
            s = np.asarray(getattr(peaks, q))[:, 0]
            res[q] = {
                f"eta_below_which_standard_beats_mecanum_N{N}": (
                    float(etas[np.nonzero(s < float(getattr(m, q)[0]))[0].max()])
                    if np.any(s < float(getattr(m, q)[0]))
                    else 0.0
                )
                for N, m in mec.items()
            }
            res[q]["at_eta_0.4485"] = float(np.interp(0.4485, etas, s))
        out[prof] = res
    out["mecanum"] = {
        N: {q: float(getattr(m, q)[0]) for q in ("position", "velocity", "acceleration")}
        for N, m in mec.items()
    }
    return out


#: the thesis' per-contact vibration model, pinned where its chapter-4 κ is reproduced
THESIS = {"vibration_model": "thesis"}


def kappa(t1: float) -> dict:
    """κ = peak Mecanum / peak standard (eq. 4.10) over K, Figs. 4.10-4.11 speeds, per profile
    of the standard wheel (thesis per-contact model, as the thesis)."""
    Ks = [5e4, 1e5, 1.9e5, 5e5]
    cases = {"fig_4_10": (0.1, 1.2, 0.9), "fig_4_11": (2.0, 2.0, 2.0)}
    out = {}
    run = jax.jit(
        lambda p, w: (
            aj.simulate(
                p, aj.constant_speed_drive(w), t1, dt=5e-4, substeps=20, save_history=False
            ).peak_displacement_m
        )
    )
    for name, w in cases.items():
        w = np.asarray(w)
        mec = [
            float(
                run(aj.thesis_atlas_params(40.0, wheel="mecanum", contact_stiffness=K, **THESIS), w)
            )
            for K in Ks
        ]
        out[name] = {"K_n_per_m": Ks, "mecanum_mm": [1e3 * m for m in mec]}
        for prof in PROFILES:
            std = [
                float(
                    run(
                        aj.thesis_atlas_params(40.0, profile=prof, contact_stiffness=K, **THESIS), w
                    )
                )
                for K in Ks
            ]
            k = [m / s for m, s in zip(mec, std)]
            out[name][prof] = {
                "standard_mm": [1e3 * s for s in std],
                "kappa_min": min(k),
                "kappa_max": max(k),
            }
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="2-s runs instead of 10 s")
    ap.add_argument("--json", help="write the figures as JSON")
    a = ap.parse_args()
    t1 = 2.0 if a.quick else 10.0
    res = {
        "t_end_s": t1,
        "rigid_atlas_40deg": rigid_motion(t1),
        "fig_3_10": fig_3_10(t1),
        "figs_4_16_4_18": figs_4_16_to_4_18(),
        "kappa": kappa(t1),
    }
    print(json.dumps(res, indent=1, default=float))
    if a.json:
        with open(a.json, "w") as f:
            json.dump(res, f, indent=1, default=float)


if __name__ == "__main__":
    main()
