"""`python docs/scripts/worst_phase_check.py A.toml B.toml ...`: the worst-phase steady-state
peak |ΔR| (docs/model.md F22) of each design at |Ω| = 1 rad/s about eight axes, as a table
(and JSON with --json FILE). Use it on an optimize run's config_used.toml (the start) and
design.toml (the optimum) to check the optimum on motions its duty cycle did not hold."""

from __future__ import annotations

import argparse
import json

import jax
import jax.numpy as jnp

import atlasjax as aj

AXES = {
    "yaw z": (0, 0, 1), "roll x": (1, 0, 0), "pitch y": (0, 1, 0), "x+y": (1, 1, 0),
    "x+z": (1, 0, 1), "y+z": (0, 1, 1), "x+y+z": (1, 1, 1), "x-y": (1, -1, 0),
}  # fmt: skip


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("configs", nargs="+")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    peak = jax.jit(
        lambda p, w: aj.worst_phase_vibration(p, w, samples_per_pitch=256, refine=4).peak_m
    )
    rows = {}
    for path in args.configs:
        p = aj.config.load_config(path).params
        rows[path] = {}
        for name, v in AXES.items():
            Om = jnp.asarray(v, float) / jnp.linalg.norm(jnp.asarray(v, float))
            w = aj.wheel_speeds_from_angular_velocity(p.layout, Om)
            rows[path][name] = float(peak(p, w))
    print("worst-phase steady peak |dR| [mm] at |Omega| = 1 rad/s")
    print(f"{'motion':8s} " + " ".join(f"{i:>9d}" for i in range(len(args.configs))))
    for name in AXES:
        print(f"{name:8s} " + " ".join(f"{rows[c][name] * 1e3:9.4f}" for c in args.configs))
    for i, c in enumerate(args.configs):
        print(f"{i}: {c}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
