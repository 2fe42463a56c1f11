"""Loss reached and wall time of each optimiser method on the flagship study (what chose the
default `[optimize.optimizer]` of `atlasjax optimize`).

Every case is the flagship (`atlasjax optimize` with no arguments) with its
`[optimize.optimizer]` keys replaced by the case's, run as a fresh subprocess with the
compilation cache off (every case compiles what it runs: a fair cold comparison), one after
the other, without plots. Each row reads its figures from the run's own result.json: the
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
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KEPT = ROOT / "benchmarks" / "optimize_methods.json"
QUOTED_IN = ROOT / "optimize" / "README.md"
BEGIN, END = "<!-- methods:begin -->", "<!-- methods:end -->"
#: (label, [optimize.optimizer] keys over the flagship's); the first is the default
CASES = [
    ("default: adam, cap 2500", {}),
    ("adam, 150 steps (the former default)", {"steps": 150}),
    ("lbfgs, cap 300", {"method": "lbfgs", "steps": 300}),
    (
        "adam+lbfgs, 50 Adam steps, cap 300",
        {"method": "adam+lbfgs", "adam_steps": 50, "steps": 300},
    ),
    (
        "adam+lbfgs, 100 Adam steps, cap 300",
        {"method": "adam+lbfgs", "adam_steps": 100, "steps": 300},
    ),
]


def _toml(keys: dict) -> str:
    """The flagship's file (`presets/flagship.toml`) with the case's optimizer keys."""
    from atlasjax._config.platform import preset_text

    lines = [preset_text("flagship").rstrip("\n"), "", "[optimize.optimizer]"]
    lines += [f"{k} = {json.dumps(v)}" for k, v in keys.items()]
    return "\n".join(lines) + "\n"


def measure(label: str, keys: dict, work: Path) -> dict:
    cfg = work / f"case{len(list(work.glob('case*.toml')))}.toml"
    cfg.write_text(_toml(keys))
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
        "method": opt["method"],
        "steps_cap": opt["steps"],
        "loss": r["objective"]["after"],
        "loss_start": r["objective"]["before"],
        "reason": st["reason"],
        "steps": st["step"],
        "pg_norm": st["pg_norm"],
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
    head = (
        f"Measured (`python -m benchmarks.optimize_methods --write`, {m['cpus']} CPUs, "
        f"Python {m['python']}, {m['date']}; each case a fresh process, compilation cache "
        "off, one after the other; the load average is the 1-minute one before → after the "
        "case):"
    )
    lines = [
        head,
        "",
        "| case | loss | stopped | steps | projected gradient | loop [s] | process [s] | load |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['label']} | {r['loss']:.5f} | {r['reason']} | {r['steps']} | "
            f"{r['pg_norm']:.2g} | {r['optimize_s']:.1f} | {r['process_s']:.1f} | "
            f"{r['loadavg'][0]:.1f} → {r['loadavg'][1]:.1f} |"
        )
    best = min(rows, key=lambda r: r["loss"])
    lines += [
        "",
        f"Lowest loss: {best['label']} ({best['loss']:.5f}, from {rows[0]['loss_start']:.5f} "
        "at the start)"
        + (
            ", the default." if best is rows[0] else f"; the default reached {rows[0]['loss']:.5f}."
        ),
    ]
    return "\n".join(lines)


def quote(run: dict) -> None:
    text = QUOTED_IN.read_text()
    a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
    QUOTED_IN.write_text(text[:a] + "\n" + render(run) + "\n" + text[b:])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="keep the run and quote it")
    ap.add_argument("--only", type=int, nargs="*", default=None, help="case indices")
    args = ap.parse_args(argv)
    cases = [c for i, c in enumerate(CASES) if args.only is None or i in args.only]
    with tempfile.TemporaryDirectory() as tmp:
        rows = []
        for label, keys in cases:
            rows.append(measure(label, keys, Path(tmp)))
            print(json.dumps(rows[-1]), flush=True)
    run = {
        "meta": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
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
