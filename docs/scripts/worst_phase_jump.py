"""Keep the measurement of a jump in the worst-phase peak and quote it in docs/model.md
(F22).

At a design where one start of a flagship run stopped with "stopped: no descent", the
script evaluates every duty motion's wheel speeds and each motion's smooth worst-phase peak
(`worst_phase_vibration`) at the design and one tilt step `STEP` below it, with the
gradient's predicted change over that step, and which wheels `periodic_response` treats as
moving at each point. The design is the kept one (its `design_vector`, with the run it came
from): where start 0 stopped in the flagship run of 2026-12-24 11:36 UTC. Later runs stop
that start elsewhere (the current one, whose line search has a shortest step, at a design
where a tilt step shows no jump: the jump it stopped at lies along its search direction),
so `--from-flagship`, which takes the stopped start of the current kept flagship run
instead, measures another point.

    PYTHONPATH=. python docs/scripts/worst_phase_jump.py            # run at the kept design
    PYTHONPATH=. python docs/scripts/worst_phase_jump.py --from-flagship  # at the current run's
    PYTHONPATH=. python docs/scripts/worst_phase_jump.py --requote  # quote the kept run

tests/test_worst_phase_objective.py checks that the block is the rendering of the kept run.
"""

from __future__ import annotations

import argparse
import copy
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
KEPT = ROOT / "docs" / "worst_phase_jump.json"
DOC = ROOT / "docs" / "model.md"
BEGIN = "<!-- BEGIN WORST PHASE JUMP: docs/scripts/worst_phase_jump.py -->"
END = "<!-- END WORST PHASE JUMP -->"
#: the tilt step [rad, the design variable] below the stuck design
STEP = 1e-7
#: nodes per pitch of the tables (`worst_phase_vibration`'s default, which the loss uses)
M = 128


def run(from_flagship: bool = False) -> dict:
    import jax
    import jax.numpy as jnp
    import numpy as np

    import atlasjax as aj
    from atlasjax._steady_state import QUASI_STATIC_NORM, periodic_response

    if from_flagship:
        kept = json.loads((ROOT / "optimize" / "flagship_result.json").read_text())
        flagship = kept["result"]
        stuck = [
            i for i, r in enumerate(flagship["starts"]["reasons"]) if r == "stopped: no descent"
        ]
        if not stuck:
            raise SystemExit("the kept flagship run has no start that stopped with no descent")
        start, run_date = stuck[0], kept["meta"]["date"]
        x0 = next(np.array(o["design_vector"]) for o in flagship["optima"] if start in o["starts"])
    else:
        kept = json.loads(KEPT.read_text())
        start, run_date, x0 = kept["start"], kept["run"], np.array(kept["design_vector"])
    problem, _, _ = aj.optimize.build_study(copy.deepcopy(dict(aj.optimize.FLAGSHIP)))
    space = problem.space
    k = space.names.index(next(n for n in space.names if n.startswith("tilt")))
    omegas = problem.objective.duty.vibration_omegas

    def peaks(x):
        p = space.to_params(x)

        def one(om):
            w = aj.inverse_kinematics(p.layout, om)
            return aj.worst_phase_vibration(p, w).smooth_peak_m

        return jax.vmap(one)(omegas)

    x = jnp.asarray(x0)
    below = x.at[k].add(-STEP)
    J = jax.jacfwd(peaks)(x)[:, k]
    p0 = space.to_params(x)
    rows = []
    for m, om in enumerate(np.asarray(omegas)):
        w = aj.inverse_kinematics(p0.layout, jnp.asarray(om))
        mov = [
            np.asarray(
                periodic_response(space.to_params(xx), w, samples_per_pitch=M).moving
            ).tolist()
            for xx in (below, x)
        ]
        rows.append(
            {
                "omega_rad_s": om.tolist(),
                "wheel_speeds_rad_s": np.asarray(w).tolist(),
                "moving_below": mov[0],
                "moving_at": mov[1],
                "peak_below_m": float(peaks(below)[m]),
                "peak_at_m": float(peaks(x)[m]),
                "predicted_change_m": float(J[m] * STEP),
            }
        )
    return {
        "start": start,
        "run": run_date,
        "design_vector": np.asarray(x0).tolist(),
        "variable": space.names[k],
        "step": STEP,
        "quasi_static_norm": QUASI_STATIC_NORM,
        "motions": rows,
    }


def render(kept: dict) -> str:
    """The sentences of docs/model.md F22, from the kept numbers alone."""
    d, r = max(
        ((abs(r["peak_at_m"] - r["peak_below_m"]), r) for r in kept["motions"]),
        key=lambda t: t[0],
    )
    om = ", ".join(f"{v:g}" for v in r["omega_rad_s"])
    w = r["wheel_speeds_rad_s"]
    slow = min(range(len(w)), key=lambda i: abs(w[i]))
    switched = [i for i, (a, b) in enumerate(zip(r["moving_below"], r["moving_at"])) if a != b]
    rest = [i for i, m in enumerate(r["moving_at"]) if not m]
    text = (
        f"Measured (`PYTHONPATH=. python docs/scripts/worst_phase_jump.py`, kept in "
        f"docs/worst_phase_jump.json): at the design where start {kept['start']} of the "
        f"flagship run of {kept['run']} stopped, a step of {kept['step']:g} in "
        f"`{kept['variable']}` moves the "
        f"smooth worst-phase peak of the motion Ω = ({om}) rad/s from "
        f"{1e3 * r['peak_below_m']:.5f} to {1e3 * r['peak_at_m']:.5f} mm, where its gradient "
        f"predicts {1e3 * r['predicted_change_m']:.2g} mm. That motion drives wheel {slow} at "
        f"{abs(w[slow]):.3g} rad/s"
    )
    text += " (treated as at rest on both sides)" if slow in rest and slow not in switched else ""
    if switched:
        text += f"; wheel(s) {switched} switch between moving and at rest over the step."
    else:
        text += (
            ". No wheel switches between moving and at rest over the step, so the jump is "
            "not the quasi-static switch; its source is not isolated."
        )
    return text + "\n"


def quoted(text: str, kept: dict) -> str:
    a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
    return text[:a] + "\n" + render(kept) + text[b:]


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--requote", action="store_true", help="quote the kept run, do not run")
    ap.add_argument(
        "--from-flagship",
        action="store_true",
        help="measure at the stopped start of the current kept flagship run",
    )
    a = ap.parse_args()
    if not a.requote:
        KEPT.write_text(json.dumps(run(a.from_flagship), indent=2) + "\n")
    kept = json.loads(KEPT.read_text())
    DOC.write_text(quoted(DOC.read_text(), kept))
    print(render(kept))
