"""Redundant-wheel study (n > 3): where should a fourth wheel go, and how should four wheels
be laid out, when the wheel speeds carry small errors and every error becomes slip?

With n > 3 wheels the no-slip system [A]Ω = [r]ω/R is over-determined (eq. 2.31): wheel
speeds from the inverse kinematics are consistent, but any speed error ε (tracking,
wheel-radius tolerance) leaves a residual that the contacts must absorb as slip
(eqs. 2.33-2.36). Objective (optimize/README.md): the RMS speed-normalised slip under 1 %
Gaussian speed errors over the 26-direction duty cycle, plus isotropy and worst-case ξ, under
the collision, rest-on-wheels and σ_min constraints. Start: four wheels in a ring at 40°
elevation, 90° apart. Free: each wheel's elevation and tilt, and the azimuths of wheels 2-4
(wheel 1 fixes the rotation about z). Four starts under vmap.

    python optimize/redundant_wheels.py [--steps N] [--starts S] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import jax.numpy as jnp
import numpy as np

import atlasjax as aj


def ring(n=4, elevation_deg=40.0):
    az = jnp.arange(n, dtype=float) * (2 * jnp.pi / n)
    lat = jnp.full(n, -math.radians(elevation_deg))
    lay = aj.Layout.from_angles(az, lat, jnp.zeros(n), sphere_radius=1.22, wheel_radii=0.0758)
    return aj.make_params(
        lay, vibration_model="coupled", contact_damping=8500.0, gravity=(0, 0, -9.81)
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--starts", type=int, default=4)
    ap.add_argument("--out", default="optimize_out/redundant_wheels")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    params = ring(4)
    duty = aj.optimize.DutyCycle.default(4, num_speed_errors=16, speed_error=0.01)
    space = aj.optimize.DesignSpace(
        params,
        free={"elevation": "all", "tilt": "all", "azimuth": [1, 2, 3]},
        bounds={"elevation": (math.radians(5.0), math.radians(80.0))},
    )
    objective = aj.optimize.Objective({"slip": 1.0, "isotropy": 0.5, "xi": 0.5}, duty)
    problem = aj.optimize.Problem(space, objective, aj.optimize.Constraints(sigma_min=0.2))
    cfg = aj.optimize.OptimizeConfig(
        steps=args.steps, learning_rate=0.05, num_starts=args.starts, seed=0
    )
    res = aj.optimize.optimize(problem, cfg, out_dir=out, progress=True)
    aj.optimize.write_history_csv(res, out / "history.csv")
    x0 = space.initial_vector()
    summary = {
        "terms_before": res.terms_before,
        "terms_after": res.terms_after,
        "diagnostics_before": res.diagnostics_before,
        "diagnostics_after": res.diagnostics_after,
        "variables_before_deg": {k: math.degrees(v) for k, v in space.describe(x0).items()},
        "variables_after_deg": {k: math.degrees(v) for k, v in space.describe(res.x).items()},
        "best_start": res.best_start,
        "values_per_start": res.values_starts.tolist(),
        "wall_time_s": time.perf_counter() - t0,
    }
    (out / "result.json").write_text(json.dumps(summary, indent=2) + "\n")
    print("\nterm          before       after")
    for k in res.term_names:
        print(f"{k:12s} {res.terms_before[k]:10.5g} {res.terms_after[k]:10.5g}")
    print("\nlayout after (deg):", space.format(res.x))
    print(f"objective per start: {np.round(res.values_starts, 5)}; best start {res.best_start}")
    print(f"wall time {summary['wall_time_s']:.1f} s; outputs in {out}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
