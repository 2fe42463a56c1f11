"""Keep a run of `atlasjax validate --design` on the flagship optimum and quote it in
docs/validation.md.

    python optimize/flagship_atlas.py --out out/flagship
    atlasjax validate --design out/flagship/design.toml --start atlas --out out/check
    PYTHONPATH=. python docs/scripts/validate_flagship.py out/check/summary.json

The last step copies the run's summary.json into docs/validate_flagship.json (with the
date and the machine) and writes its rendering (`render`) between the markers of
docs/validation.md; tests/test_validate_flagship_quote.py checks that the two agree and that
the kept run is of the kept flagship optimum.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
KEPT = ROOT / "docs" / "validate_flagship.json"
DOC = ROOT / "docs" / "validation.md"
BEGIN = "<!-- BEGIN VALIDATE FLAGSHIP: docs/scripts/validate_flagship.py -->"
END = "<!-- END VALIDATE FLAGSHIP -->"
COMMAND = "atlasjax validate --design out/flagship/design.toml --start atlas"
NAMES = {"about_z": "yaw (Ω ∥ z)", "about_x": "roll (Ω ∥ x)", "about_y": "pitch (Ω ∥ y)"}


def _um(x: float) -> str:
    return f"{1e6 * x:.1f}"


def render(kept: dict) -> str:
    """The Markdown block docs/validation.md quotes, read from the kept run."""
    m, s = kept["meta"], kept["summary"]
    lines = [
        f"Kept run (`{m['command']}`, {m['cpus']} CPUs, {m['date']}, {s['wall_s']:.0f} s): "
        f"preload {s['preload_n']:.4g} N ({s['preload_source']}: atlasjax needs "
        f"{s['preload_required_n']['both']:.4g} N to keep every contact of both platforms "
        f"pressed, × {s['preload_safety']:g}), settle {s['settle_s']:.3g} s "
        f"({s['settle_source']}), metrics over [{s['settle_s']:.3g}, {s['t_end_s']:.3g}] s, "
        f"MuJoCo step {1e6 * s['mujoco_timestep_s']:.4g} µs.",
        "",
        "| motion | peak \\|ΔR\\| start → design, MuJoCo [µm] | atlasjax [µm] | "
        "improvement MuJoCo | atlasjax | MuJoCo/atlasjax − 1 | verdict | "
        "atlasjax as given |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, runs in s["motions"].items():
        a, b = runs["start"], runs["design"]
        v = runs["verdict"]
        given = runs["improvement"].get("atlasjax_as_given", {}).get("peak")
        lines.append(
            f"| {NAMES.get(name, name)} | {_um(a['mujoco']['displacement']['peak_m'])} → "
            f"{_um(b['mujoco']['displacement']['peak_m'])} | "
            f"{_um(a['atlasjax']['displacement']['peak_m'])} → "
            f"{_um(b['atlasjax']['displacement']['peak_m'])} | {v['ratio_mujoco']:.3f}× | "
            f"{v['ratio_atlasjax']:.3f}× | {100 * v['relative_difference']:+.1f} % | "
            f"{'confirmed' if v['confirmed'] else 'NOT confirmed'} | "
            + (f"{given:.3f}× |" if given is not None else "n/a |")
        )
    worst = min(
        min(runs[k]["mujoco"]["contact_fraction"])
        for runs in s["motions"].values()
        for k in ("start", "design")
    )
    aj_min = min(
        min(runs[k]["atlasjax"]["min_normal_force_n"])
        for runs in s["motions"].values()
        for k in ("start", "design")
    )
    margin = max(
        max(runs[k]["contact_margin_m"])
        for runs in s["motions"].values()
        for k in runs
        if k in ("start", "design")
    )
    depth = min(
        min(runs[k]["gap_depth_m"])
        for runs in s["motions"].values()
        for k in runs
        if k in ("start", "design")
    )
    own = s["own_load_min_normal_force_n"]
    lines += [
        "",
        f"On their own load (gravity) atlasjax's smallest normal forces are "
        f"{min(own['start']):.3g} N (start) and {min(own['design']):.3g} N (design); the "
        f"preload's static deflection N⁰/K, up to {1e3 * margin:.3g} mm, is "
        f"{margin / depth:.2g}× the gap depth Δr = {1e3 * depth:.3g} mm.",
        "",
        f"Every improvement confirmed within {100 * s['tolerance']:g} %: "
        f"{'yes' if s['all_confirmed'] else 'no'}. Smallest atlasjax normal force "
        f"{aj_min:.3g} N; MuJoCo's wheels touch the sphere in at least {100 * worst:.2f} % "
        "of the samples.",
    ]
    return "\n".join(lines)


def quoted(text: str, kept: dict) -> str:
    """`text` with the block between the markers replaced by `render(kept)`."""
    a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
    return text[:a] + "\n" + render(kept) + "\n" + text[b:]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("summary", help="the summary.json of `atlasjax validate --design`")
    args = ap.parse_args(argv)
    summary = json.loads(Path(args.summary).read_text())
    kept = {
        "meta": {
            "command": COMMAND,
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        },
        "summary": summary,
    }
    KEPT.write_text(json.dumps(kept, indent=1) + "\n")
    DOC.write_text(quoted(DOC.read_text(), kept))
    print(f"kept {KEPT.relative_to(ROOT)}; quoted in {DOC.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
