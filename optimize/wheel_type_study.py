"""Wheel-type study (in the spirit of thesis §4.3.5): roller angle α and roundness ratio η
against vibration and transmission effectiveness ξ, on the Atlas layout (40°, coupled model).

Part 1 (sweep): ξ (worst case and mean over the 26-direction duty cycle) and the peak
sphere-centre vibration (smooth surrogate and true peak over yaw and roll motions at 1 rad/s
from 8 roller phases) for standard-shaped wheels with α ∈ {90, 75, 60, 45}° and
η ∈ {0.1, 0.2, 0.3, 0.4485, 0.6}, and for the chapter 4 Mecanum wheel (α = 45°, 16 rollers,
r_r = 9 mm). ξ depends on α only (eq. 4.8 with eq. 2.118); the vibration on η (gap depth,
eq. 3.6) and, through the wheel speeds of the inverse kinematics, on α.

Part 2 (optimisation): α and η free (tied over the wheels), objective w_v · vibration − mean ξ
(normalised), for a sweep of the vibration weight w_v. It shows that in (α, η) the two
objectives separate (optimize/README.md). The sweep reuses one compiled loss (weights are an
argument of `optimize`).

    python optimize/wheel_type_study.py [--steps N] [--out DIR] [--no-sweep]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp

import atlasjax as aj

ALPHAS = (90.0, 75.0, 60.0, 45.0)
ETAS = (0.1, 0.2, 0.3, 0.4485, 0.6)


def standard(alpha_deg, eta):
    p = aj.thesis_atlas_params(eta=eta, vibration_model="coupled", contact_damping=8500.0)
    return eqx.tree_at(lambda q: q.layout.roller_angles, p, jnp.full(3, math.radians(alpha_deg)))


def sweep(duty):
    @jax.jit
    def metrics(p):
        xi, dx = aj.optimize.xi_term(p, duty)
        vib, dv = aj.optimize.vibration_term(p, duty)
        return xi, dx["xi_mean"], vib, dv["vibration_true_peak"]

    rows = []
    for a in ALPHAS:
        for eta in ETAS:
            xi, xm, v, pk = (float(t) for t in metrics(standard(a, eta)))
            rows.append(
                {
                    "wheel": "standard",
                    "alpha_deg": a,
                    "eta": eta,
                    "xi_worst": xi,
                    "xi_mean": xm,
                    "vibration_smooth_mm": 1e3 * v,
                    "true_peak_mm": 1e3 * pk,
                }
            )
    mec = aj.thesis_atlas_params(wheel="mecanum", vibration_model="coupled", contact_damping=8500.0)
    xi, xm, v, pk = (float(t) for t in metrics(mec))  # retraced: the wheel kind is static
    rows.append(
        {
            "wheel": "mecanum (16 rollers, r_r = 9 mm)",
            "alpha_deg": 45.0,
            "eta": 1.0,
            "xi_worst": xi,
            "xi_mean": xm,
            "vibration_smooth_mm": 1e3 * v,
            "true_peak_mm": 1e3 * pk,
        }
    )
    print("\nwheel      alpha   eta     xi_worst  xi_mean  vib_smooth[mm]  true_peak[mm]")
    for r in rows:
        print(
            f"{r['wheel'][:8]:8s} {r['alpha_deg']:6.1f} {r['eta']:6.4f} {r['xi_worst']:9.4f} "
            f"{r['xi_mean']:8.4f} {r['vibration_smooth_mm']:14.4f} {r['true_peak_mm']:13.4f}"
        )
    return rows


def pareto(duty, steps):
    base = standard(75.0, 0.4485)
    space = aj.optimize.DesignSpace(
        base,
        free={"roller_angle": "tied", "roundness": "tied"},
        bounds={
            "roller_angle": (math.radians(30.0), math.radians(150.0)),
            "roundness": (0.05, 0.95),
        },
    )
    objective = aj.optimize.Objective(
        {"vibration": 1.0, "xi": 1.0}, duty, options={"xi": {"mode": "mean"}}
    )
    problem = aj.optimize.Problem(space, objective, aj.optimize.Constraints())
    cfg = aj.optimize.OptimizeConfig(steps=steps, learning_rate=0.2)
    front = []
    for wv in (0.2, 1.0, 5.0):
        res = aj.optimize.optimize(problem, cfg, weights={"vibration": wv, "xi": 1.0})
        d = space.describe(res.x)
        front.append(
            {
                "w_vibration": wv,
                "alpha_deg": math.degrees(d["roller_angle[0,1,2]"]),
                "eta": d["roundness[0,1,2]"],
                "xi_mean": res.terms_after["xi"],
                "vibration_smooth_mm": 1e3 * res.terms_after["vibration"],
                "true_peak_mm": 1e3 * res.diagnostics_after["vibration_true_peak"],
            }
        )
    print("\nPareto sweep (start alpha = 75 deg, eta = 0.4485)")
    print("w_vib   alpha[deg]   eta      xi_mean    vib_smooth[mm]   true_peak[mm]")
    for r in front:
        print(
            f"{r['w_vibration']:5.2f} {r['alpha_deg']:10.3f} {r['eta']:8.4f} {r['xi_mean']:10.4f} "
            f"{r['vibration_smooth_mm']:14.4f} {r['true_peak_mm']:14.4f}"
        )
    return front


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=150)
    ap.add_argument("--out", default="optimize_out/wheel_type")
    ap.add_argument("--no-sweep", action="store_true")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    duty = aj.optimize.DutyCycle.default(3, num_phases=8, t1=0.25)
    result = {}
    if not args.no_sweep:
        result["sweep"] = sweep(duty)
    result["pareto"] = pareto(duty, args.steps)
    result["wall_time_s"] = time.perf_counter() - t0
    (out / "result.json").write_text(json.dumps(result, indent=2) + "\n")
    print(f"\nwall time {result['wall_time_s']:.1f} s; outputs in {out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
