"""Robust preload study: the preload the drawing needs against the preload the built parts
need, where tolerances decide.

For every candidate of the built-in specification (`atlasjax design`, docs/design.md:
three and four standard and Mecanum wheels, on the isotropic ring, the envelope 2 rad/s and
8 rad/s² about every direction, the workshop tolerances of presets/design.toml):

- the **nominal preload**: the smallest preload that holds the drawing's part (no
  tolerances) everywhere in the envelope;
- the **robust preload**: the smallest preload with P(slip) ≤ 1 % over the parts, the
  order-statistic 95 % upper bound on the 0.99-quantile of the parts' critical preloads
  (2·10⁴ sizing parts, seed 0).

Both are judged on the same independent 10⁴ parts of another seed: the share of the parts
that slip at each preload, with its 95 % Clopper–Pearson interval, and the extra preload
the requirement costs. Writes `result.json` and `report.md` (every figure from the run);
`--keep` also writes the kept copy docs/robust_preload.json and its rendering into
docs/design.md (`render`, `quoted`; tests/test_design_spec.py checks that the quote is the
rendering of the kept copy).

    python optimize/robust_preload.py [--out DIR] [--samples N] [--check-samples N]
                                      [--check-seed S] [--keep]

About two minutes on a 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KEPT = ROOT / "docs" / "robust_preload.json"


def run(samples: int = 20000, check_samples: int = 10000, check_seed: int = 7, out=None):
    """Run the study; returns the result dict (what result.json holds)."""
    import atlasjax as aj

    t0 = time.perf_counter()
    raw = aj.design.default_design_dict()
    raw["title"] = "robust preload study"
    # the study compares preloads on the closed-form rings (the optimiser's layouts are
    # optimize/design_layouts.py's subject)
    raw["spec"]["choices"]["layout"] = "isotropic"
    raw["spec"]["sizing"].update(
        samples=samples, verify_samples=check_samples, verify_seed=check_seed
    )
    out = Path(out or "optimize_out/robust_preload")
    summary = aj.design.run_design_case(aj.config.resolve(raw), out / "design")
    rows = []
    for c in summary["candidates"]:
        v = c["verification"]
        rows.append(
            {
                "candidate": c["label"],
                "nominal_preload_n": c["nominal"]["preload_n"],
                "robust_preload_n": c["preload_n"],
                "extra_preload_n": c["preload_n"] - c["nominal"]["preload_n"],
                "nominal_slip": v["nominal_slip"],
                "robust_slip": v["slip"],
                "nominal_motor_torque_n_m": c["nominal"]["motor_torque_n_m"],
                "robust_motor_torque_n_m": c["motor_torque_n_m"],
            }
        )
    result = {
        "study": "robust preload: P(slip) <= 1 % against the nominal preload",
        "slip_probability_max": summary["spec"]["slip_probability_max"],
        "sizing_samples": samples,
        "sizing_seed": 0,
        "check_samples": check_samples,
        "check_seed": check_seed,
        "tolerances": sorted(summary["spec"]["tolerances"]),
        "rows": rows,
        "wall_s": time.perf_counter() - t0,
    }
    return result


def _pct(x: float) -> str:
    return f"{100 * x:.3g} %"


def _ci(s: dict) -> str:
    return f"{_pct(s['share'])} [{_pct(s['low'])}, {_pct(s['high'])}]"


def render(result: dict) -> str:
    """The study's table and its conclusion in words, from `result` alone."""
    t = result["slip_probability_max"]
    lines = [
        f"Judged on {result['check_samples']} independent parts (seed "
        f"{result['check_seed']}; the robust preloads were sized on "
        f"{result['sizing_samples']} parts of seed {result['sizing_seed']}), share of the "
        "parts that slip somewhere in the envelope, with its 95 % Clopper–Pearson interval:",
        "",
        "| candidate | nominal preload [N] | its P(slip) | robust preload [N] | its P(slip) "
        "| extra preload [N] |",
        "|---|---|---|---|---|---|",
    ]
    for r in result["rows"]:
        lines.append(
            f"| {r['candidate']} | {r['nominal_preload_n']:.4g} | {_ci(r['nominal_slip'])} | "
            f"{r['robust_preload_n']:.4g} | {_ci(r['robust_slip'])} | "
            f"{r['extra_preload_n']:.4g} |"
        )
    held = [r for r in result["rows"] if r["robust_slip"]["low"] <= t]
    over = [r for r in result["rows"] if r["nominal_slip"]["low"] > t]
    lines += [
        "",
        f"The robust preload holds P(slip) ≤ {_pct(t)} within its interval for "
        f"{len(held)} of {len(result['rows'])} candidates; at the nominal preload "
        f"{len(over)} of {len(result['rows'])} slip more often than {_pct(t)} with 95 % "
        "confidence (the interval lies above it), the largest share being "
        f"{_pct(max(r['nominal_slip']['share'] for r in result['rows']))}.",
    ]
    return "\n".join(lines) + "\n"


BEGIN = "<!-- BEGIN ROBUST PRELOAD: python optimize/robust_preload.py --keep -->"
END = "<!-- END ROBUST PRELOAD -->"
DOCS = ROOT / "docs" / "design.md"


def quoted(text: str, result: dict) -> str:
    """`text` (docs/design.md) with the block between the markers set to `render(result)`."""
    a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
    return text[:a] + "\n" + render(result) + text[b:]


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="optimize_out/robust_preload")
    p.add_argument("--samples", type=int, default=20000)
    p.add_argument("--check-samples", type=int, default=10000)
    p.add_argument("--check-seed", type=int, default=7)
    p.add_argument("--keep", action="store_true", help="write docs/robust_preload.json")
    a = p.parse_args()
    res = run(a.samples, a.check_samples, a.check_seed, a.out)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    text = json.dumps(res, indent=2) + "\n"
    (out / "result.json").write_text(text)
    (out / "report.md").write_text("# Robust preload study\n\n" + render(res))
    if a.keep:
        KEPT.write_text(text)
        DOCS.write_text(quoted(DOCS.read_text(), res))
    print(render(res))
