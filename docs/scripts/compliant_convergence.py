"""Keep the measurements behind the compliant validation's choices and quote them in
docs/validation.md ("Compliant dynamics, untuned"):

1. MuJoCo's step: the roll case at the thesis damping (C = 8500 N s/m) with MuJoCo at
   several steps, atlasjax sampled at one step, the worst-axis peak-to-peak of both engines
   (what `_design.DAMPING_ACCURACY` is chosen from);
2. the undamped resonance: the roll case at C = 0 over a longer window, per axis the
   peak-to-peak and the dominant frequency of both engines' traces (a Hann window and a
   parabolic interpolation of the spectral peak).

    PYTHONPATH=. python docs/scripts/compliant_convergence.py            # run, keep, quote
    PYTHONPATH=. python docs/scripts/compliant_convergence.py --requote  # quote the kept run

tests/test_compliant_convergence_quote.py checks that the block is the rendering of the kept
run and that its sentences follow from the kept numbers.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
KEPT = ROOT / "docs" / "compliant_convergence.json"
DOC = ROOT / "docs" / "validation.md"
BEGIN = "<!-- BEGIN COMPLIANT CONVERGENCE: docs/scripts/compliant_convergence.py -->"
END = "<!-- END COMPLIANT CONVERGENCE -->"
#: MuJoCo steps of the convergence runs [s] (round fractions of 0.2 ms) and atlasjax's
#: sample step [s] (a multiple of each)
STEPS = (2.0e-4, 5.0e-5, 2.5e-5, 1.0e-5, 5.0e-6)
SAMPLE = 2.0e-4
#: the window of the step runs [s] after the settle time, and of the resonance run [s]
WINDOW = 1.0
RESONANCE_T = 4.0


def _dominant(t, x):
    """Per axis the frequency [Hz] of the largest spectral peak (Hann window, parabolic
    interpolation of the log amplitude)."""
    y = x - x.mean(0)
    A = np.abs(np.fft.rfft(y * np.hanning(len(t))[:, None], axis=0))
    f = np.fft.rfftfreq(len(t), float(t[1] - t[0]))
    out = []
    for k in range(3):
        i = int(np.argmax(A[1:, k])) + 1
        a0, a1, a2 = np.log(A[i - 1 : i + 2, k] + 1e-300)
        den = a0 - 2.0 * a1 + a2
        out.append(float(f[i] + (0.5 * (a0 - a2) / den if den != 0 else 0.0) * (f[1] - f[0])))
    return out


def run() -> dict:
    import atlasjax._precision  # noqa: F401  (float64)
    from atlasjax._validate import _design as D
    from atlasjax._validate._compliant import _settle, build_compliant_cases, own_load_preload

    cases = {c.name: c for c in build_compliant_cases(False)}
    case = cases["atlas40_compliant_c8500_roll"]
    p = case.params
    settle = _settle(p)
    t_end = settle + WINDOW
    P, _ = own_load_preload(p, case.omega, t_end, settle, D.mujoco_options(p, STEPS[0]))
    loaded = D.with_preload(p, P)
    m = float(p.sphere_mass)
    C = float(np.asarray(p.contact_damping)[0])
    rows = []
    for dt in STEPS:
        opts = D.mujoco_options(loaded, dt)
        _, _, mj, mj_x, aj, _ = D.both_engines(loaded, case.omega, t_end, settle, opts, SAMPLE)
        rows.append(
            {
                "mujoco_timestep_s": dt,
                "damping_accuracy": C * dt / m,
                "mujoco_p2p_axis_m": np.ptp(mj_x[D._window(mj.t, settle)], 0).tolist(),
                "atlasjax_p2p_axis_m": np.ptp(aj.displacement[D._window(aj.t, settle)], 0).tolist(),
                "mujoco_wall_s": mj.wall_s,
            }
        )
        print(f"dt = {dt:g} s: MuJoCo p2p x {1e6 * rows[-1]['mujoco_p2p_axis_m'][0]:.2f} um")
    res = cases["atlas40_compliant_c0_roll"]
    q = res.params
    dt0 = 5.0e-5
    P0, _ = own_load_preload(q, res.omega, RESONANCE_T, 0.0, D.mujoco_options(q, dt0))
    q0 = D.with_preload(q, P0)
    _, _, mj, mj_x, aj, _ = D.both_engines(
        q0, res.omega, RESONANCE_T, 0.0, D.mujoco_options(q0, dt0), dt0
    )
    resonance = {
        "t_end_s": RESONANCE_T,
        "mujoco_timestep_s": dt0,
        "preload_n": float(P0),
        "mujoco_p2p_axis_m": np.ptp(mj_x, 0).tolist(),
        "atlasjax_p2p_axis_m": np.ptp(aj.displacement, 0).tolist(),
        "mujoco_dominant_hz": _dominant(mj.t, mj_x),
        "atlasjax_dominant_hz": _dominant(aj.t, aj.displacement),
        "mujoco_min_contact_fraction": float(np.min(mj.contact_fraction)),
    }
    return {
        "case": case.name,
        "preload_n": float(P),
        "settle_s": float(settle),
        "window_s": WINDOW,
        "sample_step_s": SAMPLE,
        "contact_damping_n_s_per_m": C,
        "sphere_mass_kg": m,
        "steps": rows,
        "resonance_case": res.name,
        "resonance": resonance,
    }


def _um(x) -> str:
    return f"{1e6 * x:.1f}"


def render(kept: dict) -> str:
    """The Markdown block docs/validation.md quotes, read from the kept run."""
    m, r = kept["meta"], kept["run"]
    rows = r["steps"]
    aj = rows[0]["atlasjax_p2p_axis_m"][0]
    lines = [
        f"Kept run (`{m['command']}`, {m['cpus']} CPUs, {m['date']}, wall {m['wall_s']:.0f} s): "
        f"case {r['case']} (preload {r['preload_n']:g} N, metrics over "
        f"[{r['settle_s']:.3g}, {r['settle_s'] + r['window_s']:.3g}] s, atlasjax sampled every "
        f"{1e6 * r['sample_step_s']:g} µs), x peak-to-peak (the motion's largest axis):",
        "",
        "| MuJoCo step [µs] | C dt/m | MuJoCo x p2p [µm] | atlasjax x p2p [µm] "
        "| atlasjax/MuJoCo − 1 |",
        "|---|---|---|---|---|",
    ]
    for row in rows:
        mj = row["mujoco_p2p_axis_m"][0]
        a = row["atlasjax_p2p_axis_m"][0]
        lines.append(
            f"| {1e6 * row['mujoco_timestep_s']:g} | {row['damping_accuracy']:.3g} | {_um(mj)} | "
            f"{_um(a)} | {100 * (a / mj - 1):+.2f} % |"
        )
    mj_x = [row["mujoco_p2p_axis_m"][0] for row in rows]
    spread_aj = max(row["atlasjax_p2p_axis_m"][0] for row in rows) - min(
        row["atlasjax_p2p_axis_m"][0] for row in rows
    )
    last, prev = mj_x[-1], mj_x[-2]
    monotone = all(b >= a for a, b in zip(mj_x, mj_x[1:])) or all(
        b <= a for a, b in zip(mj_x, mj_x[1:])
    )
    lines += [
        "",
        f"MuJoCo's peak-to-peak {'moves monotonically' if monotone else 'moves'} from "
        f"{_um(mj_x[0])} to {_um(last)} µm as its step shrinks, by "
        f"{100 * abs(last / prev - 1):.2f} % between the last two steps; atlasjax's (the same "
        f"sample step, its own discretisation) does not depend on MuJoCo's step (spread "
        f"{1e6 * spread_aj:.2g} µm). At the finest step atlasjax is "
        f"{100 * (aj / last - 1):+.2f} % from MuJoCo.",
    ]
    z = r["resonance"]
    fm, fa = z["mujoco_dominant_hz"], z["atlasjax_dominant_hz"]
    judged = [k for k in range(3) if z["mujoco_p2p_axis_m"][k] >= 0.1 * max(z["mujoco_p2p_axis_m"])]
    df = max(abs(fa[k] / fm[k] - 1) for k in (0, 2))
    lines += [
        "",
        f"Case {r['resonance_case']} over {z['t_end_s']:g} s (MuJoCo step "
        f"{1e6 * z['mujoco_timestep_s']:g} µs, preload {z['preload_n']:g} N): peak-to-peak x, "
        f"y, z MuJoCo {', '.join(_um(v) for v in z['mujoco_p2p_axis_m'])} µm, atlasjax "
        f"{', '.join(_um(v) for v in z['atlasjax_p2p_axis_m'])} µm; dominant frequencies x, z "
        f"MuJoCo {fm[0]:.2f}, {fm[2]:.2f} Hz, atlasjax {fa[0]:.2f}, {fa[2]:.2f} Hz "
        f"({100 * df:.2f} % apart at most). MuJoCo moves on {len(judged)} axes "
        f"(y {'included' if 1 in judged else 'not'}), the symmetric linear model on 2.",
    ]
    return "\n".join(lines)


def quoted(text: str, kept: dict) -> str:
    a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
    return text[:a] + "\n" + render(kept) + "\n" + text[b:]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--requote", action="store_true", help="quote the kept run only")
    args = ap.parse_args(argv)
    if args.requote:
        kept = json.loads(KEPT.read_text())
    else:
        t0 = time.perf_counter()
        result = run()
        kept = {
            "meta": {
                "command": "PYTHONPATH=. python docs/scripts/compliant_convergence.py",
                "cpus": os.cpu_count(),
                "python": platform.python_version(),
                "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                "wall_s": time.perf_counter() - t0,
            },
            "run": result,
        }
        KEPT.write_text(json.dumps(kept, indent=1) + "\n")
    DOC.write_text(quoted(DOC.read_text(), kept))
    print(f"kept {KEPT.relative_to(ROOT)}; quoted in {DOC.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
