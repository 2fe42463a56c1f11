"""Keep a run of `atlasjax validate --quick` and quote its agreement table in
docs/validation.md.

    atlasjax validate --quick --out out/validate
    PYTHONPATH=. python docs/scripts/validate_quick.py out/validate/summary.json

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
#: how the table names each profile entry of a case
LABELS = {
    "geometric_no_rolling_inertia": "geometric, no rolling inertia",
    "mecanum": "eq. 4.6",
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
        f"{s['wall_s']:.0f} s (the atlasjax compiles dominate). {exit_text}: {met} of {n} "
        "targets met.",
        "",
        "| case | profile | peak abs(ΔR) atlasjax / MuJoCo [µm] | peak err | p2p x, y, z err [%] "
        "| rms diff [µm] | MuJoCo mean rate vs J ω |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, c in s["cases"].items():
        first = True
        for prof, e in c["profiles"].items():
            k = e["comparison"]
            a, mj = e["atlasjax_displacement"], e["mujoco_displacement"]
            rate = f"{c['mujoco_rate']['mean_rate_error_pct']:.2f} %" if first else ""
            lines.append(
                f"| {name} | {_label(c, prof)} | {1e6 * a['peak_m']:.0f} / "
                f"{1e6 * mj['peak_m']:.0f} | {k['peak_error_pct']:+.2f} % | "
                f"{_row(k['p2p_axis_error_pct'], '{:+.2f}')} | "
                f"{_row([1e6 * x for x in k['rms_difference_m']], '{:.1f}')} | {rate} |"
            )
            first = False
    missed = [v["sentence"] for v in s["verdicts"] if not v["passed"]]
    lines += ["", "Targets missed: " + ("none." if not missed else " ".join(missed))]
    return "\n".join(lines)


README = ROOT / "README.md"
BEGIN_SHORT = "<!-- BEGIN VALIDATE QUICK SHORT: docs/scripts/validate_quick.py -->"
END_SHORT = "<!-- END VALIDATE QUICK SHORT -->"


def render_short(kept: dict) -> str:
    """The sentences README.md quotes, computed from the kept run."""
    m, s = kept["meta"], kept["summary"]
    n = len(s["verdicts"])
    met = sum(v["passed"] for v in s["verdicts"])
    three, four, mecanum, rates, printed = [], [], [], [], []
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
    text += f", and MuJoCo's mean sphere rate is within {max(rates):.2f} % of J ω."
    if printed:
        text += (
            f" The printed eq. 3.11 profile's peak-to-peak is {min(printed):.1f}-"
            f"{max(printed):.1f}× MuJoCo's."
        )
    return text


def quoted(text: str, kept: dict) -> str:
    """`text` with the block between the markers replaced by `render(kept)`."""
    a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
    return text[:a] + "\n" + render(kept) + "\n" + text[b:]


def quoted_short(text: str, kept: dict) -> str:
    """README.md's text with its short block replaced by `render_short(kept)`."""
    a, b = text.index(BEGIN_SHORT) + len(BEGIN_SHORT), text.index(END_SHORT)
    return text[:a] + "\n" + render_short(kept) + "\n" + text[b:]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("summary", help="the summary.json of `atlasjax validate --quick`")
    args = ap.parse_args(argv)
    summary = json.loads(Path(args.summary).read_text())
    if not summary.get("quick"):
        ap.error("the summary is of a full run; keep a `validate --quick` run")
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
    README.write_text(quoted_short(README.read_text(), kept))
    print(f"kept {KEPT.relative_to(ROOT)}; quoted in {DOC.relative_to(ROOT)} and README.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
