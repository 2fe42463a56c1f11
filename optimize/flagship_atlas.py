"""Flagship study: optimise the three-wheel Atlas layout of thesis ch. 4, R = 1.22 m
(optimize/README.md).

Runs exactly `atlasjax optimize` (no arguments: examples/optimize_flagship.toml), then, with
`--validate`, re-evaluates the start and the optimised design on runs the optimiser never
saw: 8 sphere motions (yaw, roll and 6 random directions), 32 initial roller phases, 2 s
each at dt = 0.5 ms, reporting the true peak |ΔR| (max over time and phases) per motion.

    python optimize/flagship_atlas.py [--out DIR] [--config F.toml] [--steps N] [--validate]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import tomllib
from pathlib import Path

import numpy as np


def validate(out: Path) -> dict:
    import jax
    import jax.numpy as jnp

    import atlasjax as aj

    cfg = tomllib.loads((out / "config_used.toml").read_text())
    result = json.loads((out / "result.json").read_text())
    problem, *_ = aj.optimize.build_study(cfg)
    space = problem.space
    designs = {
        "before": space.to_params(jnp.asarray(result["design_vector"]["before"])),
        "after": space.to_params(jnp.asarray(result["design_vector"]["after"])),
    }
    rng = np.random.default_rng(2024)
    dirs = rng.standard_normal((6, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    omegas = np.concatenate([[[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]], dirs])
    phases = jnp.asarray(aj.optimize.phase_samples(32, 3))

    def peaks(params, Om):
        pitch = 2 * jnp.pi / params.shape.num_rollers

        def one(ph):
            w = aj.inverse_kinematics(params.layout, Om)
            drive = aj.constant_speed_drive(w, wheel_angles0=ph * pitch)
            r = aj.simulate(params, drive, 2.0, dt=5e-4, substeps=20, save_history=False)
            return r.peak_displacement_m

        return jnp.max(jax.vmap(one)(phases))

    f = jax.jit(peaks)
    table = {}
    for name, p in designs.items():
        table[name] = [float(f(p, jnp.asarray(Om))) for Om in omegas]
    table["omegas_rad_s"] = omegas.tolist()
    print("\nvalidation: true peak |dR| [mm], 2 s, 32 phases, per motion")
    for k, Om in enumerate(omegas):
        b, a = 1e3 * table["before"][k], 1e3 * table["after"][k]
        print(f"  Omega = {np.round(Om, 3)}: {b:.4f} -> {a:.4f} ({100 * (a - b) / b:+.1f} %)")
    (out / "validation.json").write_text(json.dumps(table, indent=2) + "\n")
    return table


def main(argv=None) -> int:
    import atlasjax as aj

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="optimize_out/flagship")
    ap.add_argument("--config", default=None, help="a study file (default: the flagship)")
    ap.add_argument("--steps", type=int, default=None, help="optimiser steps")
    ap.add_argument("--validate", action="store_true")
    args = ap.parse_args(argv)
    study = aj.config.load_config(args.config) if args.config else aj.optimize.FLAGSHIP
    t0 = time.perf_counter()
    try:
        aj.optimize.run_study(study, args.out, steps=args.steps)
    except aj.optimize.NonFiniteObjectiveError as e:
        print(f"flagship study: non-finite objective: {e}", file=sys.stderr)
        return 3
    print((Path(args.out) / "report.md").read_text())
    print(f"flagship study: {time.perf_counter() - t0:.1f} s wall (including compilation)")
    if args.validate:
        validate(Path(args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
