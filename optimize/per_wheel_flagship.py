"""Per-wheel flagship study: does untying the flagship's wheels buy a better design?

The flagship (`atlasjax optimize`) ties its three wheels: one elevation, one tilt, one
contact stiffness and one damping. This study runs the same objective, duty cycle,
constraints and optimiser (L-BFGS, four starts, the stopping rule) over per-wheel variables,
the azimuths of wheels 1 and 2 (wheel 0's stays: turning the layout about the vertical
changes nothing under gravity), every wheel's elevation, tilt, contact stiffness and
damping, 14 variables in all:

- **tied**: the flagship itself;
- **per wheel, from the flagship's start** (the ring at 40°, and three Halton starts);
- **per wheel, from the tied optimum**: a refinement of the flagship's answer.

Each run's held-out check (4 random roller phases and each design's own worst phases,
2-s simulations) compares its optimum with its own start. Comparable across the runs: the
true worst-phase peak over the duty motions, the largest held-out peak, isotropy, ξ and
the slip margin (the objective's vibration term is balanced by each run's start, so it is
not), and the losses of the first two (the same start, so the same normalisation).

    python optimize/per_wheel_flagship.py [--out DIR] [--keep] [--tabulate]

With `--keep` the result is kept as optimize/per_wheel_flagship.json and optimize/README.md
quotes it between `<!-- perwheel:begin -->` and `<!-- perwheel:end -->` (`render`;
tests/test_flagship_quote.py checks the quote). About six minutes on 2 cores.
"""

from __future__ import annotations

import argparse
import copy
import json
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KEPT = ROOT / "optimize" / "per_wheel_flagship.json"
DOCS = ROOT / "optimize" / "README.md"
BEGIN, END = "<!-- perwheel:begin -->", "<!-- perwheel:end -->"
PER_WHEEL = {
    "azimuth": [1, 2],
    "elevation": "all",
    "tilt": "all",
    "contact_stiffness": "all",
    "contact_damping": "all",
}


RUNS = (
    ("tied", "tied (the flagship)"),
    ("per_wheel", "per wheel, from the flagship's start"),
    ("refined", "per wheel, from the tied optimum"),
)


def _row(label: str, result: dict) -> dict:
    st = result["stopping"]
    d = result["diagnostics"]
    h = result.get("held_out", {})
    return {
        "run": label,
        "variables": len(result["variables"]),
        "loss_start": result["objective"]["before"],
        "loss": result["objective"]["after"],
        "reason": result["starts"]["reasons"][result["best_start"]],  # the best start's
        "steps": st["step"],
        "starts": result["starts"]["reasons"],
        # the worst-phase peak over the duty motions, unbalanced: comparable across runs
        "true_peak_start_m": d["vibration_true_peak"]["before"],
        "true_peak_m": d["vibration_true_peak"]["after"],
        "held_out_worst_m": h.get("worst_after_m"),
        "held_out_worst_change_pct": _worst_change(h),
        "isotropy": result["terms"]["isotropy"]["after"],
        "xi": result["terms"]["xi"]["after"],
        "slip_margin_n": result["terms"]["slip_margin"]["after"],
        "wall_s": result["timing_s"]["total"],
    }


def _worst_change(h: dict):
    """The largest relative change optimum/start − 1 [%] of the held-out peaks over the
    duty motions (positive: worse than the run's own start somewhere), or None."""
    vals = [m["change_pct"] for m in h.get("motions", []) if m.get("duty")]
    return max(vals) if vals else None


def run(out) -> dict:
    """Run the three studies into `out`/{tied, per_wheel, refined}; returns the result."""
    import atlasjax as aj

    out = Path(out)
    base = copy.deepcopy(dict(aj.optimize.FLAGSHIP))
    aj.optimize.run_study(copy.deepcopy(base), out / "tied", plots=False, progress=False)
    direct = copy.deepcopy(base)
    direct["optimize"]["variables"] = dict(PER_WHEEL)
    aj.optimize.run_study(direct, out / "per_wheel", plots=False, progress=False)
    refine = tomllib.loads((out / "tied" / "design.toml").read_text())
    refine["optimize"] = copy.deepcopy(direct["optimize"])
    refine["optimize"]["study"] = "per-wheel refinement of the flagship's optimum"
    aj.optimize.run_study(refine, out / "refined", plots=False, progress=False)
    return result_from(out)


def result_from(out) -> dict:
    """The study's result from the three runs' result.json files in `out`."""
    rows = [
        _row(label, json.loads((Path(out) / name / "result.json").read_text()))
        for name, label in RUNS
    ]
    return {
        "study": "per-wheel variables against the flagship's tied ones",
        "rows": rows,
        "wall_s": sum(r["wall_s"] for r in rows),
    }


def _mm(x) -> str:
    return "-" if x is None else f"{1e3 * x:.4f}"


def render(result: dict) -> str:
    """The table and its conclusion in words, from `result` alone."""
    L = [
        f"Kept run (`python optimize/per_wheel_flagship.py --keep`, 2 CPUs, "
        f"{result['wall_s']:.0f} s for the three runs). The vibration columns are comparable "
        "across the runs: the true worst-phase peak over the duty motions (the objective's "
        "own term is balanced by each run's start), and the largest peak of the held-out "
        "simulations:",
        "",
        "| run | variables | loss (start → optimum) | stopped | worst-phase peak [mm] "
        "| held-out peak [mm] | held-out, against its own start: worst duty motion "
        "| isotropy | ξ | slip margin [N] |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in result["rows"]:
        w = r["held_out_worst_change_pct"]
        L.append(
            f"| {r['run']} | {r['variables']} | {r['loss_start']:.4f} → {r['loss']:.4f} | "
            f"{r['reason']} after {r['steps']} steps | {_mm(r['true_peak_m'])} | "
            f"{_mm(r['held_out_worst_m'])} | {'-' if w is None else f'{w:+.1f} %'} | "
            f"{r['isotropy']:.4f} | {r['xi']:.4f} | {r['slip_margin_n']:.3g} |"
        )
    tied, direct, refined = result["rows"]
    p0 = tied["true_peak_m"]
    dp_d = direct["true_peak_m"] / p0 - 1
    dp_r = refined["true_peak_m"] / p0 - 1
    held = refined["held_out_worst_change_pct"]
    better = dp_r < -0.01 and (held is None or held <= 0)
    L += [
        "",
        f"From the flagship's start the per-wheel run ends at loss {direct['loss']:.4f} "
        f"against the tied run's {tied['loss']:.4f} (the same start and normalisation), "
        + (
            "worse although the tied optimum lies in its space (its starts stop in other "
            "basins, or where the loss jumps), "
            if direct["loss"] > tied["loss"]
            else "better, "
        )
        + f"with a worst-phase peak {100 * dp_d:+.2f} % against the tied optimum's. Refined "
        f"from the tied optimum, the per-wheel design changes the worst-phase peak by "
        f"{100 * dp_r:+.2f} %"
        + (
            ""
            if held is None
            else f", and its held-out peak on its worst duty motion by {held:+.1f} % "
            "against the tied optimum"
        )
        + ". "
        + (
            "Untying the wheels buys a better design."
            if better
            else "Untying the wheels does not buy a better flagship: the tied optimum "
            "stays the default."
        ),
    ]
    return "\n".join(L) + "\n"


def quoted(text: str, result: dict) -> str:
    a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
    return text[:a] + "\n" + render(result) + text[b:]


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="optimize_out/per_wheel_flagship")
    p.add_argument("--keep", action="store_true", help="keep and quote the run")
    p.add_argument("--tabulate", action="store_true", help="only tabulate the runs in --out")
    a = p.parse_args()
    res = result_from(a.out) if a.tabulate else run(a.out)
    text = json.dumps(res, indent=2) + "\n"
    Path(a.out).mkdir(parents=True, exist_ok=True)
    (Path(a.out) / "result.json").write_text(text)
    if a.keep:
        KEPT.write_text(text)
        DOCS.write_text(quoted(DOCS.read_text(), res))
    print(render(res))
