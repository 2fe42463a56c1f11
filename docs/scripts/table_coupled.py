"""The thesis-vs-coupled table of docs/model.md (F13), from a kept run.

Peak |ΔR| over 10 s, ω = (0.1, 1.2, 0.9) rad/s, Atlas layout, elevation 10°-80°, printed
eq. 3.11 gap profile (the thesis' own, pinned whatever the library's default), for the rigid
(rigid contact and mount) and the compliant (K = 188 208 N/m, C = 8500 N s/m, k = 2·10⁵ N/m,
c = 50 N s/m) cases, each with the per-contact vector sum ("thesis") and the coupled model.

Run: ``python docs/scripts/table_coupled.py`` prints the table from a new run (about a
minute on 2 cores); ``--write`` keeps that run in docs/table_coupled.json and renders it into
docs/model.md between the ``table_coupled`` markers; ``--render`` re-renders the kept run
without simulating. tests/test_docs_tables.py checks that the table in docs/model.md is the
rendering of the kept run, and (slow set) that a row of the kept run is what the library
computes now.
"""

from __future__ import annotations

import argparse
import datetime
import json
from pathlib import Path

import jax

import atlasjax as aj

ROOT = Path(__file__).resolve().parents[2]
KEPT = ROOT / "docs" / "table_coupled.json"
DOC = ROOT / "docs" / "model.md"
BEGIN, END = "<!-- table_coupled:begin -->", "<!-- table_coupled:end -->"
ELEVATIONS_DEG = (10, 20, 30, 40, 50, 60, 70, 80)
MODELS = ("thesis", "coupled")
CASES = ("rigid", "compliant")
SPEEDS = (0.1, 1.2, 0.9)
T_END_S = 10.0


def params(elevation_deg: float, model: str, case: str) -> aj.PlatformParams:
    """The table's platform: thesis Atlas layout, printed profile, one model and case."""
    kw = dict(rigid_contact=True, rigid_mount=True) if case == "rigid" else {}
    if case == "compliant":
        kw["contact_damping"] = 8500.0
    return aj.thesis_atlas_params(
        float(elevation_deg), profile="thesis", vibration_model=model, **kw
    )


_run = jax.jit(
    lambda q: aj.simulate(
        q, aj.constant_speed_drive(SPEEDS), T_END_S, dt=1e-3, substeps=10, save_history=False
    ).peak_displacement_m
)


def peak_m(elevation_deg: float, model: str, case: str) -> float:
    """Peak |ΔR| [m] of one cell of the table."""
    return float(_run(params(elevation_deg, model, case)))


def compute() -> dict:
    """Every cell: {"rows": [{"elevation_deg", "<case>_<model>_peak_m", ...}], ...}."""
    rows = []
    for el in ELEVATIONS_DEG:
        row = {"elevation_deg": el}
        for case in CASES:
            for model in MODELS:
                row[f"{case}_{model}_peak_m"] = peak_m(el, model, case)
        rows.append(row)
    return {
        "date": datetime.date.today().isoformat(),
        "command": "python docs/scripts/table_coupled.py --write",
        "speeds_rad_s": list(SPEEDS),
        "t_end_s": T_END_S,
        "rows": rows,
    }


def render(kept: dict) -> str:
    """The Markdown table of `kept` (the block between the markers, with its newlines)."""
    lines = [
        "",
        "| elevation | rigid: thesis (vector sum) [mm] | rigid: coupled [mm] | change "
        "| compliant: thesis [mm] | compliant: coupled [mm] | change |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in kept["rows"]:
        a, b = 1e3 * r["rigid_thesis_peak_m"], 1e3 * r["rigid_coupled_peak_m"]
        c, d = 1e3 * r["compliant_thesis_peak_m"], 1e3 * r["compliant_coupled_peak_m"]
        lines.append(
            f"| {r['elevation_deg']}° | {a:.3f} | {b:.3f} | {100 * (b / a - 1):+.1f} % "
            f"| {c:.3f} | {d:.3f} | {100 * (d / c - 1):+.1f} % |"
        )
    lines.append(f"\n(kept run: `docs/table_coupled.json`, {kept['date']})\n")
    return "\n".join(lines)


def write_doc(kept: dict, doc: Path = DOC) -> None:
    text = doc.read_text()
    a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
    doc.write_text(text[:a] + render(kept) + text[b:])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="keep the run and render docs/model.md")
    ap.add_argument("--render", action="store_true", help="re-render the kept run only")
    args = ap.parse_args(argv)
    if args.render:
        write_doc(json.loads(KEPT.read_text()))
        return 0
    kept = compute()
    print(render(kept))
    if args.write:
        KEPT.write_text(json.dumps(kept, indent=1) + "\n")
        write_doc(kept)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
