"""Flagship study: optimise the three-wheel Atlas layout of thesis ch. 4, R = 1.22 m
(optimize/README.md).

Runs exactly `atlasjax optimize` (no arguments: examples/optimize_flagship.toml), then, with
`--validate`, re-evaluates the start and the optimised design on runs the optimiser never
saw: 8 sphere motions (yaw, roll and 6 random directions), 32 initial roller phases, 2 s
each at dt = 0.5 ms, reporting the true peak |ΔR| (max over time and phases) per motion.

    python optimize/flagship_atlas.py [--out DIR] [--config F.toml] [--steps N] [--validate]
    python optimize/flagship_atlas.py --keep     # the flagship as it is: keep and quote it

With `--keep` (the flagship only) the run's result is kept as optimize/flagship_result.json
and README.md and optimize/README.md quote it between `<!-- flagship:begin -->` and
`<!-- flagship:end -->` (`render`), so that no figure of the flagship is typed by hand
(tests/test_flagship_quote.py checks the quotes and that the kept run is of the current
flagship).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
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


ROOT = Path(__file__).resolve().parents[1]
KEPT = ROOT / "optimize" / "flagship_result.json"
QUOTED_IN = (ROOT / "README.md", ROOT / "optimize" / "README.md")
BEGIN, END = "<!-- flagship:begin -->", "<!-- flagship:end -->"
KEEP_KEYS = (
    "study", "objective", "terms", "diagnostics", "variables", "stopping", "num_steps",
    "reason", "best_start", "starts", "optima", "multistart", "held_out", "timing_s",
    "config",
)


def render(kept: dict) -> str:
    """The Markdown that README.md and optimize/README.md quote, read from the kept run."""
    m, r = kept["meta"], kept["result"]
    st, opt = r["stopping"], r["config"]["optimize"]["optimizer"]
    lines = [
        f"Kept run (`python optimize/flagship_atlas.py --keep`, {m['cpus']} CPUs, "
        f"{m['date']}): `atlasjax optimize` {st['reason']} after {st['step']} steps "
        f"({st['method']}, {opt['num_starts']} starts, cap {st['max_steps']}; projected "
        f"gradient {st['pg_norm']:.2g}), {r['timing_s']['total']:.0f} s in all with the "
        f"plots. Objective {r['objective']['before']:.4f} → {r['objective']['after']:.4f}. "
        + r["multistart"],
        "",
        "| term | start | optimum | change |",
        "|---|---|---|---|",
    ]
    for k, v in r["terms"].items():
        ch = "n/a" if v["change_pct"] is None else f"{v['change_pct']:+.1f} %"
        lines.append(f"| {k} [{v['unit']}] | {v['before']:.5g} | {v['after']:.5g} | {ch} |")
    d = r["diagnostics"]
    for k in ("vibration_true_peak", "slip_margin_min", "xi_min"):
        if k in d:
            lines.append(f"| {k} (true extreme) | {d[k]['before']:.5g} | {d[k]['after']:.5g} | |")
    lines += ["", "| design variable | start | optimum |", "|---|---|---|"]
    for k, v in r["variables"].items():
        lines.append(f"| {k} [{v['unit']}] | {v['before']:.5g} | {v['after']:.5g} |")
    ho = r.get("held_out")
    if ho:
        lines += ["", ho["sentence"], "", "| Ω [rad/s] | start [mm] | optimum [mm] | change |",
                  "|---|---|---|---|"]
        for mo in ho["motions"]:
            om = "(" + ", ".join(f"{v:g}" for v in mo["omega_rad_s"]) + ")"
            lines.append(
                f"| {om} | {1e3 * mo['before_m']:.4f} | {1e3 * mo['after_m']:.4f} | "
                f"{mo['change_pct']:+.1f} % |"
            )
    return "\n".join(lines)


def quote(kept: dict) -> None:
    for path in QUOTED_IN:
        text = path.read_text()
        a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
        path.write_text(text[:a] + "\n" + render(kept) + "\n" + text[b:])


def keep(out: Path) -> dict:
    r = json.loads((out / "result.json").read_text())
    kept = {
        "meta": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        },
        "result": {k: r[k] for k in KEEP_KEYS if k in r},
    }
    KEPT.write_text(json.dumps(kept, indent=1) + "\n")
    quote(kept)
    return kept


def main(argv=None) -> int:
    import atlasjax as aj

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="optimize_out/flagship")
    ap.add_argument("--config", default=None, help="a study file (default: the flagship)")
    ap.add_argument("--steps", type=int, default=None, help="optimiser steps")
    ap.add_argument("--validate", action="store_true")
    ap.add_argument("--keep", action="store_true", help="keep the run and quote it")
    args = ap.parse_args(argv)
    if args.keep and (args.config or args.steps):
        ap.error("--keep keeps the flagship as it is: no --config or --steps")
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
    if args.keep:
        keep(Path(args.out))
        print(f"kept {KEPT.relative_to(ROOT)}; quoted in README.md and optimize/README.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
