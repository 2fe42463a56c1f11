"""Keep a run of `atlasjax validate --quick` (or of the full `atlasjax validate`) and quote
its agreement table in docs/validation.md.

    atlasjax validate --quick --out out/validate
    PYTHONPATH=. python docs/scripts/validate_quick.py out/validate/summary.json
    atlasjax validate --out out/validate_full          # the full set, kept beside it
    PYTHONPATH=. python docs/scripts/validate_quick.py out/validate_full/summary.json

The second step copies the run's summary.json into docs/validate_quick.json (with the date,
the machine and the command) and writes its rendering (`render`) between the markers of
docs/validation.md; tests/test_validate_quick_quote.py checks that the two agree and that the
sentence on the targets follows from the kept verdicts.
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
KEPT = ROOT / "docs" / "validate_quick.json"
DOC = ROOT / "docs" / "validation.md"
BEGIN = "<!-- BEGIN VALIDATE QUICK: docs/scripts/validate_quick.py -->"
END = "<!-- END VALIDATE QUICK -->"
COMMAND = "atlasjax validate --quick"
#: the full run (`atlasjax validate`): kept beside the quick one, quoted in its own block
KEPT_FULL = ROOT / "docs" / "validate_full.json"
BEGIN_FULL = "<!-- BEGIN VALIDATE FULL: docs/scripts/validate_quick.py -->"
END_FULL = "<!-- END VALIDATE FULL -->"
COMMAND_FULL = "atlasjax validate"
#: how the table names each profile entry of a case
LABELS = {
    "geometric_no_rolling_inertia": "geometric, no rolling inertia",
    "mecanum": "eq. 4.6",
    "compliant": "coupled, K and C",
}


def _label(case: dict, prof: str) -> str:
    if prof == "geometric" and "rolling inertia" in case["title"]:
        return "geometric, rolling inertia"
    return LABELS.get(prof, prof)


def _row(values, fmt) -> str:
    return ", ".join(fmt.format(v) for v in values)


def render(kept: dict) -> str:
    """The Markdown block docs/validation.md quotes, read from the kept run."""
    m, s = kept["meta"], kept["summary"]
    n = len(s["verdicts"])
    met = sum(v["passed"] for v in s["verdicts"])
    exit_text = "It exits 0" if s["all_targets_met"] else "It exits 1"
    lines = [
        f"Kept run (`{m['command']}`, {m['cpus']} CPUs, {m['date']}): {s['t_end_s']:g} s "
        f"simulated per case, MuJoCo step {s['mujoco_timestep_s']:g} s, wall "
        f"{s['wall_s']:.0f} s (the atlasjax compiles dominate)"
        + (
            "; the compliant cases over 1 s after their settle time"
            if any("preload_n" in c for c in s["cases"].values())
            else ""
        )
        + f". {exit_text}: {met} of {n} targets met.",
        "",
        "| case | profile | peak abs(ΔR) atlasjax / MuJoCo [µm] | peak err | p2p x, y, z err [%] "
        "| rms diff [µm] | MuJoCo mean rate vs J ω |",
        "|---|---|---|---|---|---|---|",
    ]
    unjudged = False
    for name, c in s["cases"].items():
        first = True
        for prof, e in c["profiles"].items():
            k = e["comparison"]
            a, mj = e["atlasjax_displacement"], e["mujoco_displacement"]
            rate = f"{c['mujoco_rate']['mean_rate_error_pct']:.2f} %" if first else ""
            judged = k.get("p2p_axes_judged", [True] * 3)
            unjudged = unjudged or not all(judged)
            p2p = ", ".join(
                f"{x:+.2f}" if j else f"({x:+.2f})" for x, j in zip(k["p2p_axis_error_pct"], judged)
            )
            lines.append(
                f"| {name} | {_label(c, prof)} | {1e6 * a['peak_m']:.0f} / "
                f"{1e6 * mj['peak_m']:.0f} | {k['peak_error_pct']:+.2f} % | "
                f"{p2p} | "
                f"{_row([1e6 * x for x in k['rms_difference_m']], '{:.1f}')} | {rate} |"
            )
            first = False
    if unjudged:
        lines += [
            "",
            "In parentheses: axes that hardly move (MuJoCo's peak-to-peak below a tenth of its "
            "largest axis'), reported but not judged.",
        ]
    missed = [v["sentence"] for v in s["verdicts"] if not v["passed"]]
    lines += ["", "Targets missed: " + ("none." if not missed else " ".join(missed))]
    failed = {v["case"] for v in s["verdicts"] if not v["passed"]}
    known = [
        (name, c["known_miss"])
        for name, c in s["cases"].items()
        if c.get("known_miss") and name in failed
    ]
    for name, why in known:
        lines += ["", f"{name} runs at the thesis' values, untuned; where it misses: {why}."]
    return "\n".join(lines)


README = ROOT / "README.md"
BEGIN_SHORT = "<!-- BEGIN VALIDATE QUICK SHORT: docs/scripts/validate_quick.py -->"
END_SHORT = "<!-- END VALIDATE QUICK SHORT -->"


def render_short(kept: dict) -> str:
    """The sentences README.md quotes, computed from the kept run."""
    m, s = kept["meta"], kept["summary"]
    n = len(s["verdicts"])
    met = sum(v["passed"] for v in s["verdicts"])
    three, four, mecanum, compliant, rates, printed = [], [], [], [], [], []
    for c in s["cases"].values():
        rates.append(abs(c["mujoco_rate"]["mean_rate_error_pct"]))
        for prof, e in c["profiles"].items():
            k = e["comparison"]
            worst = max([abs(k["peak_error_pct"])] + [abs(x) for x in k["p2p_axis_error_pct"]])
            if prof == "geometric":
                if "Mecanum" in c["title"]:
                    mecanum.append(worst)
                else:
                    (four if "four" in c["title"] else three).append(worst)
            elif prof == "compliant":  # the worst-axis error is over the axes that move
                compliant.append(max(abs(k["peak_error_pct"]), abs(k["p2p_worst_error_pct"])))
            elif prof == "geometric_no_rolling_inertia":
                no_rolling = max(abs(x) for x in k["p2p_axis_error_pct"])
            elif prof == "thesis":
                printed += [x for x in k["peak_to_peak_ratio"]]
    text = (
        f"Its kept run (`{m['command']}`, {m['date']}, {s['wall_s']:.0f} s on {m['cpus']} "
        f"CPUs) meets {met} of its {n} targets: on the three-wheel Atlas cases the default "
        f"geometric profile agrees with MuJoCo within {max(three):.1f} % (peak and per-axis "
        f"peak-to-peak displacement)"
    )
    if four:
        text += (
            f", on four wheels with compliant mounts within {max(four):.1f} % once the "
            f"sphere's rolling added mass is in the model (without it "
            f"{no_rolling:.1f} % on the worst axis, docs/model.md F20)"
        )
    if mecanum:
        text += (
            f", on Mecanum wheels with ideal rollers (docs/model.md F21) the geometric "
            f"Mecanum envelope within {max(mecanum):.1f} %"
        )
    if compliant:
        text += (
            f", with the thesis' contact stiffness and damping (compliant contacts, untuned) "
            f"within {max(compliant):.1f} % (peak and the axes that move)"
        )
    text += f", and MuJoCo's mean sphere rate is within {max(rates):.2f} % of J ω."
    if printed:
        text += (
            f" The printed eq. 3.11 profile's peak-to-peak is {min(printed):.1f}-"
            f"{max(printed):.1f}× MuJoCo's."
        )
    return text


def quoted(text: str, kept: dict) -> str:
    """`text` with the block between the markers of the kept run's mode (quick or full)
    replaced by `render(kept)`."""
    begin, end = (BEGIN, END) if kept["summary"]["quick"] else (BEGIN_FULL, END_FULL)
    a, b = text.index(begin) + len(begin), text.index(end)
    return text[:a] + "\n" + render(kept) + "\n" + text[b:]


def quoted_short(text: str, kept: dict) -> str:
    """README.md's text with its short block replaced by `render_short(kept)`."""
    a, b = text.index(BEGIN_SHORT) + len(BEGIN_SHORT), text.index(END_SHORT)
    return text[:a] + "\n" + render_short(kept) + "\n" + text[b:]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "summary", help="the summary.json of `atlasjax validate --quick` or `atlasjax validate`"
    )
    args = ap.parse_args(argv)
    summary = json.loads(Path(args.summary).read_text())
    quick = bool(summary.get("quick"))
    kept = {
        "meta": {
            "command": COMMAND if quick else COMMAND_FULL,
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        },
        "summary": summary,
    }
    path = KEPT if quick else KEPT_FULL
    path.write_text(json.dumps(kept, indent=1) + "\n")
    DOC.write_text(quoted(DOC.read_text(), kept))
    where = DOC.relative_to(ROOT)
    if quick:
        README.write_text(quoted_short(README.read_text(), kept))
        where = f"{where} and README.md"
    print(f"kept {path.relative_to(ROOT)}; quoted in {where}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
