"""Loss reached and wall time of each optimiser method on the flagship study (what chose the
default `[optimize.optimizer]` of `atlasjax optimize`).

Every case is the flagship (`atlasjax optimize` with no arguments) with its
`[optimize.optimizer]` keys replaced by the case's, run as a fresh subprocess with the
compilation cache off (every case compiles what it runs: a fair cold comparison), one after
the other, without plots. The two cases of the time target (the default and the former
default) run `--repeat` times each (default 5), alternating, and their rows hold the median
process and loop times with every run's beside (the same repetitions and statistic on both
sides). Each row reads its figures from the run's own result.json: the
loss (the smooth, normalised objective the optimiser minimises), why and after how many
steps it stopped, the projected-gradient norm and the wall time of the optimiser loop
(compiling included) and of the whole process. The machine's 1-minute load average is
recorded before and after each case: the times are wall times on a shared machine.

    python -m benchmarks.optimize_methods                  # print the table
    python -m benchmarks.optimize_methods --write          # keep the run, quote it

With --write the run is kept as benchmarks/optimize_methods.json and optimize/README.md
quotes it between `<!-- methods:begin -->` and `<!-- methods:end -->` (`render`), so that no
figure there is typed by hand (tests/test_benchmark_report.py checks the quote).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from .targets import TARGETS

ROOT = Path(__file__).resolve().parents[1]
KEPT = ROOT / "benchmarks" / "optimize_methods.json"
QUOTED_IN = ROOT / "optimize" / "README.md"
BEGIN, END = "<!-- methods:begin -->", "<!-- methods:end -->"
#: The flagship's settings before the worst-phase objective (optimize/README.md): the
#: short-run vibration metric on yaw and roll, a rewarded slip margin, 150 Adam steps. Its
#: loss is of another objective; the time-to-converged row compares its wall time.
FORMER_DEFAULT = {
    "duty_cycle": {"vibration_omegas_rad_s": [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]], "check_phases": 0},
    "objective": {
        "isotropy": 1.0, "xi": 1.0, "vibration": 1.0, "slip_margin": 0.25, "preload": 0.0,
        "normalise": True, "options": {"xi": {"mode": "worst", "temperature": 0.02}},
    },
    "optimizer": {"method": "adam", "steps": 150, "num_starts": 1},
}
#: (label, [optimize.optimizer] keys over the flagship's, other [optimize] tables); the
#: first is the default, the second the former default
CASES = [
    ("default: lbfgs, 4 starts, cap 300", {}, {}),
    ("former default: adam 150 steps, short-run metric", {}, FORMER_DEFAULT),
    ("adam, 1 start, 1500 steps", {"method": "adam", "num_starts": 1, "steps": 1500}, {}),
    ("lbfgs, 1 start", {"num_starts": 1}, {}),
    ("lbfgs, 8 starts", {"num_starts": 8}, {}),
    ("adam+lbfgs, 50 Adam steps, 4 starts", {"method": "adam+lbfgs", "adam_steps": 50}, {}),
]
#: cold time of the default against the former default's, and the default's loss above the
#: best comparable case's (benchmarks/targets.py)
TIME_RATIO = TARGETS["optimizer_time_ratio"]
LOSS_GAP = TARGETS["optimizer_loss_gap"]
#: runs of each of the time target's two cases (the default and the former default),
#: alternating, compared by their medians: one cold run of either varies by ±15 % on a
#: shared 2-core machine, more than the margins in question
REPEAT = 5


def _toml(keys: dict, tables: dict | None = None) -> str:
    """The flagship's file (`presets/flagship.toml`) with the case's optimizer keys and
    other `[optimize]` tables (objective tables replace, others merge key by key)."""
    import tomllib

    import atlasjax as aj

    cfg = tomllib.loads(aj.config.preset_text("flagship"))
    opt = cfg["optimize"]
    for name, table in (tables or {}).items():
        opt[name] = dict(table) if name == "objective" else {**opt.get(name, {}), **table}
    opt["optimizer"] = {**opt.get("optimizer", {}), **keys}
    return aj.config.dumps_toml(cfg)


def measure(label: str, keys: dict, tables: dict | None, work: Path) -> dict:
    cfg = work / f"case{len(list(work.glob('case*.toml')))}.toml"
    cfg.write_text(_toml(keys, tables))
    out = cfg.with_suffix("")
    args = ["optimize", "--config", str(cfg), "--out", str(out), "--json", "--no-plots"]
    args.append("--no-compile-cache")
    env = dict(os.environ)
    env.pop("ATLASJAX_CACHE_DIR", None)
    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    p = subprocess.run(
        [sys.executable, "-m", "atlasjax", *args], env=env, capture_output=True, text=True
    )
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(f"atlasjax {' '.join(args)} failed:\n{p.stderr[-2000:]}")
    r = json.loads((out / "result.json").read_text())
    opt = r["config"]["optimize"]["optimizer"]
    st = r["stopping"]
    return {
        "label": label,
        "keys": keys,
        "tables": tables or {},
        "comparable": not tables,
        "num_starts": opt.get("num_starts", 1),
        "method": opt["method"],
        "steps_cap": opt["steps"],
        "loss": r["objective"]["after"],
        "loss_start": r["objective"]["before"],
        "reason": st["reason"],
        "steps": st["step"],
        "pg_norm": st["pg_norm"],
        "gtol": st["gtol"],
        "rel_change": st["rel_change"],
        "optimize_s": r["timing_s"]["optimize"],
        "first_call_s": r["timing_s"]["first_call"],
        "process_s": wall,
        "loadavg": [load0, os.getloadavg()[0]],
    }


def render(run: dict) -> str:
    """The Markdown optimize/README.md quotes: how the run was made, one row per case and
    the case with the lowest loss, each read from `run`."""
    m, rows = run["meta"], run["cases"]
    k = int(m.get("repeat", 1))
    rep = (
        f"; the default and the former default {k} times each, alternating, their loop and "
        "process times the medians"
        if k > 1
        else ""
    )
    head = (
        f"Measured (`python -m benchmarks.optimize_methods --write`, {m['cpus']} CPUs, "
        f"Python {m['python']}, {m['date']}; each case a fresh process, compilation cache "
        f"off, one after the other{rep}; the load average is the 1-minute one before → after "
        "the case):"
    )
    lines = [
        head,
        "",
        "| case | loss | stopped | steps | projected gradient | loop [s] | process [s] | load |",
        "|---|---|---|---|---|---|---|---|",
    ]
    marked = []
    for r in rows:
        # the rule stopped on the projected gradient, but the design returned (the lowest
        # loss evaluated) is another point: its projected gradient is above the tolerance
        mark = r["reason"].endswith("projected gradient") and r["pg_norm"] > r.get("gtol", 1e-6)
        marked += [r["label"]] if mark else []
        lines.append(
            f"| {r['label']} | {r['loss']:.5f} | {r['reason']} | {r['steps']} | "
            f"{r['pg_norm']:.2g}{' †' if mark else ''} | {r['optimize_s']:.1f} | "
            f"{r['process_s']:.1f} | {r['loadavg'][0]:.1f} → {r['loadavg'][1]:.1f} |"
        )
    if marked:
        lines += [
            "",
            "† the projected gradient of the design returned, the lowest loss evaluated: the "
            "rule stopped at a stationary point with a higher loss, after the line search had "
            "accepted steps uphill.",
        ]
    comp = [r for r in rows if r.get("comparable", True)]
    best = min(comp, key=lambda r: r["loss"])
    d = rows[0]
    gap = (d["loss"] - best["loss"]) / max(abs(best["loss"]), 1.0)
    others = [r for r in comp if r is not d] or [d]
    other = min(others, key=lambda r: r["loss"])
    gap_other = (d["loss"] - other["loss"]) / max(abs(other["loss"]), 1.0)
    lines.append("")
    if len(comp) < len(rows):
        lines.append(
            "(" + "; ".join(r["label"] for r in rows if not r.get("comparable", True))
            + ": another objective, its loss is not comparable; its time is the bar.)"
        )
    lines += [
        f"Lowest loss of the flagship's objective: {best['label']} ({best['loss']:.5f}, from "
        f"{d['loss_start']:.5f} at the start)"
        + (
            # the default is the lowest: its gap is measured to the best of the others, so
            # the sentence still states the target and how far the runner-up is
            f", the default: {100 * gap:.2f} % of max(|f|, 1) above the lowest (target "
            f"{LOSS_GAP.text()}); the best other method, {other['label']}, reached "
            f"{other['loss']:.5f}, {100 * abs(gap_other):.2f} % of max(|f|, 1) above the default."
            if best is d
            else f"; the default reached {d['loss']:.5f}, "
            f"{100 * gap:.2f} % of max(|f|, 1) above it (target {LOSS_GAP.text()})."
        ),
    ]
    former = next((r for r in rows if not r.get("comparable", True)), None)
    if former is not None:
        ratio = d["process_s"] / former["process_s"]
        verdict = "meets" if TIME_RATIO.met(ratio) else "misses"
        runs = ""
        if len(d.get("process_runs_s", [])) > 1:
            each = lambda r: ", ".join(f"{v:.1f}" for v in r["process_runs_s"])  # noqa: E731
            runs = f" (medians; the runs: {each(d)} s and {each(former)} s)"
        lines.append(
            f"Time to a converged design, cold (the whole process): {d['process_s']:.1f} s, "
            f"{ratio:.2f}× the former default's {former['process_s']:.1f} s{runs}; it "
            f"{verdict} the target of {TIME_RATIO.text()}."
        )
    return "\n".join(lines)


def quote(run: dict) -> None:
    text = QUOTED_IN.read_text()
    a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
    QUOTED_IN.write_text(text[:a] + "\n" + render(run) + "\n" + text[b:])


def _median_of(runs: list[dict]) -> dict:
    """One row from repeated runs of a case: the first run's figures (the runs are
    deterministic: the same loss and steps, checked), with the median process and loop
    times and every run's process time beside."""
    first = dict(runs[0])
    for r in runs[1:]:
        if (r["loss"], r["steps"], r["reason"]) != (first["loss"], first["steps"], first["reason"]):
            raise RuntimeError(f"{first['label']}: repeated runs differ: {r} vs {first}")
    first["process_runs_s"] = [r["process_s"] for r in runs]
    first["process_s"] = float(statistics.median(first["process_runs_s"]))
    first["optimize_s"] = float(statistics.median(r["optimize_s"] for r in runs))
    first["first_call_s"] = float(statistics.median(r["first_call_s"] for r in runs))
    first["loadavg"] = [runs[0]["loadavg"][0], runs[-1]["loadavg"][1]]
    return first


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="keep the run and quote it")
    ap.add_argument("--only", type=int, nargs="*", default=None, help="case indices")
    ap.add_argument(
        "--repeat",
        type=int,
        default=REPEAT,
        help="runs of each of the time target's two cases, alternating (median)",
    )
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error("--repeat must be >= 1")
    idx = [i for i in range(len(CASES)) if args.only is None or i in args.only]
    with tempfile.TemporaryDirectory() as tmp:
        runs: dict[int, list] = {i: [] for i in idx}
        pair = [i for i in idx if i in (0, 1)]  # the time target's cases: alternating
        for _ in range(args.repeat if pair else 0):
            for i in pair:
                runs[i].append(measure(*CASES[i], Path(tmp)))
                print(json.dumps(runs[i][-1]), flush=True)
        for i in idx:
            if i not in pair:
                runs[i].append(measure(*CASES[i], Path(tmp)))
                print(json.dumps(runs[i][-1]), flush=True)
        rows = [_median_of(runs[i]) for i in idx]
    run = {
        "meta": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
            "repeat": args.repeat,
        },
        "cases": rows,
    }
    print(render(run))
    if args.write:
        KEPT.write_text(json.dumps(run, indent=1) + "\n")
        quote(run)
    return 0


if __name__ == "__main__":
    sys.exit(main())
