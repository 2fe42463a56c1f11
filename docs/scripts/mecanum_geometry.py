"""Figures of the Mecanum-geometry finding in docs/model.md: the chapter-4 Mecanum wheel with
ideal 45° rollers (their 3-D contact envelope, `WheelShape.mecanum(profile="geometric")`)
against eq. 4.6, per wheel and on the rigid Atlas 40° validation case.

Run: ``python docs/scripts/mecanum_geometry.py [--no-simulation]``; prints the figures.
"""

from __future__ import annotations

import argparse
import math

import equinox as eqx
import numpy as np

import atlasjax as aj

R, R_B, R_R, N = 1.22, 0.0758, 9e-3, 16.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--no-simulation", action="store_true", help="skip the rigid Atlas run")
    args = ap.parse_args()
    shapes = {
        "eq. 4.6": aj.WheelShape.mecanum(N, R_R, R_B, num_wheels=3),
        "geometric": aj.WheelShape.mecanum(N, R_R, R_B, profile="geometric", num_wheels=3),
    }
    for name, shape in shapes.items():
        pk = aj.peak_excitation(shape, R)
        print(
            f"{name:10s} depth {float(pk.position[0]) * 1e6:7.2f} um   "
            f"max slope {float(pk.velocity[0]) * 1e3:6.3f} mm/rad   "
            f"max smooth curvature {float(pk.acceleration[0]):.4f} m/rad^2"
        )
    if args.no_simulation:
        return
    from atlasjax._validate._atlasjax import run_atlasjax
    from atlasjax._validate._cases import RIGID, SPEED_SETS

    base = aj.thesis_atlas_params(elevation_deg=40.0, wheel="mecanum", **RIGID)
    start = np.full(3, 1.5 * math.pi / N)  # roller middles, as the validation starts
    for name, shape in shapes.items():
        p = eqx.tree_at(lambda q: q.shape, base, shape)
        run = run_atlasjax(p, np.asarray(SPEED_SETS["s1"]), start, 2.5, 2e-4)
        x = run.displacement * 1e6
        p2p = ", ".join(f"{v:.1f}" for v in np.ptp(x, 0))
        print(
            f"rigid Atlas 40°, s1, 2.5 s, {name:10s}: peak |dR| "
            f"{np.max(np.linalg.norm(x, axis=1)):.1f} um, per-axis p2p {p2p} um"
        )


if __name__ == "__main__":
    main()
