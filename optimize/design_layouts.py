"""Optimised layouts study: each candidate of the built-in specification with the isotropic
ring and with the layout the converged optimiser finds, both sized under the tolerances.

It runs `atlasjax design --config examples/design_optimized.toml` (the built-in
specification, `[spec.choices] layout = "optimized"`, ranked by motor torque; docs/design.md)
and tabulates, per candidate (wheel type × count): the ring's and the optimised layout's
design preload and motor torque, each sized as the distribution-free 95 % bound over 2·10⁴
parts, the optimiser's stop reason and steps, the layout kept, and its P(slip) on the
independent 10⁴ parts. Writes `result.json` and `report.md` (every figure from the run);
`--keep` also writes the kept copy optimize/design_layouts.json and its rendering into
docs/design.md (`render`, `quoted`; tests/test_design_layout.py checks that the quote is
the rendering of the kept copy).

    python optimize/design_layouts.py [--out DIR] [--keep] [--summary DIR/design/summary.json]

About ten minutes on a 2-core machine (one compiled optimisation per candidate).
"""

from __future__ import annotations

import argparse
import json
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KEPT = ROOT / "optimize" / "design_layouts.json"
CONFIG = ROOT / "examples" / "design_optimized.toml"


def run(out=None) -> dict:
    """Run the study; returns the result dict (what result.json holds)."""
    import atlasjax as aj

    raw = tomllib.loads(CONFIG.read_text())
    out = Path(out or "optimize_out/design_layouts")
    return result_from(aj.design.run_design_case(aj.config.resolve(raw), out / "design"))


def result_from(summary: dict) -> dict:
    """The study's result from the design run's summary.json."""
    rows = []
    for c in summary["candidates"]:
        opt = c["optimizer"]
        kept_opt = c["layout"] == "optimized"
        ring = c["ring"] if kept_opt else c
        other = c if kept_opt else c["optimized"]
        rows.append(
            {
                "candidate": c["label"],
                "ring_preload_n": ring["preload_n"],
                "ring_torque_n_m": ring["motor_torque_n_m"],
                "optimized_preload_n": other["preload_n"],
                "optimized_torque_n_m": other["motor_torque_n_m"],
                "optimizer_reason": opt["reason"],
                "optimizer_steps": opt["steps"],
                "loss_ring_n_m": opt["loss_ring_n_m"],
                "loss_optimum_n_m": opt["loss_optimum_n_m"],
                "kept": c["layout"],
                "feasible": c["feasible"],
                "slip": c.get("verification", {}).get("slip"),
                "wheels": c["wheels"],
                "optimizer_wall_s": opt["wall_s"],
            }
        )
    return {
        "study": "optimised layouts against the isotropic ring",
        "config": str(CONFIG.relative_to(ROOT)),
        "rank_by": summary["spec"]["rank_by"],
        "chosen": summary.get("chosen"),
        "rows": rows,
        "wall_s": summary["timing_s"],
    }


def _pct(x: float) -> str:
    return f"{100 * x:.3g} %"


def _g(x, d=4) -> str:
    return "-" if x is None else f"{x:.{d}g}"


def render(result: dict) -> str:
    """The study's table and its conclusion in words, from `result` alone."""
    lines = [
        f"Kept run (`python optimize/design_layouts.py --keep`, `{result['config']}`, "
        f"ranked by {result['rank_by']}, {result['wall_s']:.0f} s on 2 CPUs). Preload and "
        "motor torque are each the 95 % bound over the sizing parts; P(slip) is on the "
        "independent parts, with its 95 % interval:",
        "",
        "| candidate | ring: preload [N] | ring: torque [N m] | optimised: preload [N] | "
        "optimised: torque [N m] | optimiser | kept | P(slip) of the kept |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in result["rows"]:
        s = r["slip"]
        slip = "-" if s is None else f"{_pct(s['share'])} [{_pct(s['low'])}, {_pct(s['high'])}]"
        lines.append(
            f"| {r['candidate']} | {_g(r['ring_preload_n'])} | {_g(r['ring_torque_n_m'])} | "
            f"{_g(r['optimized_preload_n'])} | {_g(r['optimized_torque_n_m'])} | "
            f"{r['optimizer_reason']}, {r['optimizer_steps']} steps | {r['kept']} | {slip} |"
        )
    rows = result["rows"]
    both = [r for r in rows if r["ring_torque_n_m"] and r["optimized_torque_n_m"]]
    dt = [1 - r["optimized_torque_n_m"] / r["ring_torque_n_m"] for r in both]
    dp = [r["optimized_preload_n"] - r["ring_preload_n"] for r in both]
    kept = sum(r["kept"] == "optimized" for r in rows)
    conv = sum(r["optimizer_reason"].startswith("converged") for r in rows)
    cheaper = sum(r["optimized_preload_n"] < r["ring_preload_n"] for r in both)
    lines += [""]
    if dt:
        lines.append(
            f"The optimiser converged by its own rule for {conv} of {len(rows)} candidates. "
            f"Its layouts need {_pct(min(dt))} to {_pct(max(dt))} less motor torque than the "
            f"ring, at {min(dp):+.4g} to {max(dp):+.4g} N of preload; ranked by "
            f"{result['rank_by']}, {kept} of {len(rows)} candidates keep the optimised layout. "
            f"{cheaper} of {len(both)} optimised layouts also need less preload than the "
            "ring (the ones a ranking by preload would keep). "
            f"The chosen design is {result['chosen']}."
        )
    return "\n".join(lines) + "\n"


BEGIN = "<!-- BEGIN DESIGN LAYOUTS: python optimize/design_layouts.py --keep -->"
END = "<!-- END DESIGN LAYOUTS -->"
DOCS = ROOT / "docs" / "design.md"


def quoted(text: str, result: dict) -> str:
    """`text` (docs/design.md) with the block between the markers set to `render(result)`."""
    a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
    return text[:a] + "\n" + render(result) + text[b:]


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="optimize_out/design_layouts")
    p.add_argument("--keep", action="store_true", help="write optimize/design_layouts.json")
    p.add_argument(
        "--summary", help="tabulate a finished run's design/summary.json instead of running"
    )
    a = p.parse_args()
    res = result_from(json.loads(Path(a.summary).read_text())) if a.summary else run(a.out)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    text = json.dumps(res, indent=2) + "\n"
    (out / "result.json").write_text(text)
    (out / "report.md").write_text("# Optimised layouts study\n\n" + render(res))
    if a.keep:
        KEPT.write_text(text)
        DOCS.write_text(quoted(DOCS.read_text(), res))
    print(render(res))
