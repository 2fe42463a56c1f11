"""Cold against warm wall time of each `atlasjax` command (the persistent compilation cache).

Each command runs as a fresh subprocess, twice: first with an empty cache folder (cold:
every program is compiled and written to the cache), then with the same folder (warm: the
programs are loaded). The wall time includes the interpreter start, imports, the run and
the outputs, as a user sees it. A third column runs the command with the cache off
(`--no-compile-cache`), the cold time without the cost of writing the cache.

    python -m benchmarks.cold_warm                       # every command, quick sizes
    python -m benchmarks.cold_warm --only optimize --json benchmarks/cold_warm.json
    python -m benchmarks.cold_warm --full                # the commands' default sizes
    python -m benchmarks.cold_warm --write --note "..."  # quote it in benchmarks/README.md

Prints a table and, with --json, writes every time. `atlasjax optimize` has a target on
warm / cold (`optimize_warm_over_cold` in benchmarks/targets.py). With --write the run is kept
as benchmarks/cold_warm.json and benchmarks/README.md quotes it between the markers
`<!-- coldwarm:begin -->` and `<!-- coldwarm:end -->` (`render`), so that no figure or verdict
there is typed by hand. The machine's load average is recorded at the start and the end: the
times are wall times.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from benchmarks.quote import nondefault_flags  # noqa: E402
from benchmarks.targets import TARGETS  # noqa: E402

#: (name, arguments, arguments of the quick mode); every command writes into OUT.
COMMANDS = [
    ("kinematics", ["kinematics", "--json"], None),
    ("simulate", ["simulate", "--out", "{out}", "--json"], ["--t-end", "1", "--no-plots"]),
    ("optimize", ["optimize", "--out", "{out}", "--json"], None),
    (
        "montecarlo",
        ["montecarlo", "--out", "{out}", "--json", "--no-progress"],
        ["--samples", "64", "--chunk-size", "32"],
    ),
    ("export-mjcf", ["export-mjcf", "--out", "{out}/atlas.xml", "--json"], None),
    ("reproduce", ["reproduce", "--quick", "--out", "{out}"], None),
]
#: Quick mode leaves reproduce out (48-88 s cold on 2 cores): --only reproduce runs it.
QUICK_SKIP = {"reproduce"}
#: the commands with a target on warm / cold, and its key in benchmarks/targets.py
TARGET_KEYS = {"optimize": "optimize_warm_over_cold"}
KEPT = ROOT / "benchmarks" / "cold_warm.json"
QUOTED_IN = ROOT / "benchmarks" / "README.md"
BEGIN, END = "<!-- coldwarm:begin -->", "<!-- coldwarm:end -->"
#: how each command reads in the quoted table when run with no extra arguments
LABELS = {
    "kinematics": "`kinematics`",
    "simulate": "`simulate`",
    "optimize": "`optimize` (the flagship study)",
    "montecarlo": "`montecarlo`",
    "export-mjcf": "`export-mjcf`",
    "reproduce": "`reproduce --quick`",
}


def _run(argv, cache: Path | None, out: Path) -> float:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    env.pop("ATLASJAX_NO_COMPILE_CACHE", None)
    args = [a.format(out=out) for a in argv]
    if cache is None:
        args.append("--no-compile-cache")
    else:
        env["ATLASJAX_CACHE_DIR"] = str(cache)
    t0 = time.perf_counter()
    p = subprocess.run(
        [sys.executable, "-m", "atlasjax", *args], env=env, capture_output=True, text=True
    )
    wall = time.perf_counter() - t0
    if p.returncode != 0:
        raise RuntimeError(f"atlasjax {' '.join(args)} failed:\n{p.stderr[-2000:]}")
    return wall


def measure(name, argv, work: Path) -> dict:
    cache = work / f"cache_{name}"
    shutil.rmtree(cache, ignore_errors=True)
    off = _run(argv, None, work / f"{name}_off")
    cold = _run(argv, cache, work / f"{name}_cold")
    warm = _run(argv, cache, work / f"{name}_warm")
    files = sum(1 for _ in cache.rglob("*") if _.is_file())
    size = sum(f.stat().st_size for f in cache.rglob("*") if f.is_file())
    row = {
        "command": "atlasjax " + " ".join(a.replace("{out}", "OUT") for a in argv),
        "no_cache_s": off,
        "cold_s": cold,
        "warm_s": warm,
        "warm_over_cold": warm / cold,
        "cache_files": files,
        "cache_bytes": size,
    }
    if name in TARGET_KEYS:
        bar = TARGETS[TARGET_KEYS[name]]
        row["target_key"] = bar.key
        row["target_warm_over_cold"] = bar.value
        row["passed"] = bar.met(warm / cold)
    if name == "optimize":  # where the time goes, from each run's own result.json
        for run, wall in (("cold", cold), ("warm", warm)):
            t = json.loads((work / f"{name}_{run}" / "result.json").read_text())["timing_s"]
            row[f"{run}_split_s"] = {
                "outside": wall - t["total"],  # interpreter start, imports, writing outputs
                "setup": t["total"] - t["optimize"] - t.get("plots", 0.0),
                "first_call": t["first_call"],  # tracing + compile (or cache load) + 1 eval
                "steps": t["optimize"] - t["first_call"],
                "plots": t.get("plots", 0.0),
            }
    return row


def table(rows: dict) -> str:
    head = ("command", "no cache [s]", "cold [s]", "warm [s]", "warm/cold", "cache", "target")
    lines = []
    for name, r in rows.items():
        t = r.get("target_warm_over_cold")
        verdict = "" if t is None else f"<= {t:.3g} {'PASS' if r['passed'] else 'FAIL'}"
        lines.append(
            (
                name,
                f"{r['no_cache_s']:.1f}",
                f"{r['cold_s']:.1f}",
                f"{r['warm_s']:.1f}",
                f"{r['warm_over_cold']:.2f}",
                f"{r['cache_files']} files, {r['cache_bytes'] / 1e6:.1f} MB",
                verdict,
            )
        )
    widths = [max(len(str(x[i])) for x in lines + [head]) for i in range(len(head))]
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    out = [fmt.format(*head), "  ".join("-" * w for w in widths)]
    out += [fmt.format(*x) for x in lines]
    return "\n".join(out)


def render(run: dict) -> str:
    """The Markdown that benchmarks/README.md quotes: how the run was made, its table and the
    verdict of every target, each read from `run` (the JSON that --json writes)."""
    m, rows = run["meta"], run["commands"]
    if nondefault_flags(m.get("xla_flags")):
        raise ValueError(f"a run with XLA_FLAGS={m['xla_flags']!r} is not the product's speed")
    load = m.get("loadavg")
    where = f"{m['cpus']} CPUs, Python {m['python']}, {m['date']}"
    if load:
        where += f"; 1-min load average {load[0]:.2f} at the start, {load[1]:.2f} at the end"
    head = f"Measured (`python -m benchmarks.cold_warm --write`, {m['mode']} sizes; {where}"
    head += f"; {m['note']}):" if m.get("note") else "):"
    lines = [head, "", "| command | no cache [s] | cold [s] | warm [s] | warm/cold | cache |"]
    lines.append("|---|---|---|---|---|---|")
    verdicts = []
    for name, r in rows.items():
        ratio = f"{r['warm_over_cold']:.2f}"
        t = r.get("target_warm_over_cold")
        if t is not None:
            ok = "PASS" if r["passed"] else "FAIL"
            ratio = f"**{ratio}** (target ≤ {t:.2f}: {ok})"
            verdicts.append(
                f"`{name}`: warm {r['warm_s']:.1f} s against cold {r['cold_s']:.1f} s, "
                f"{r['warm_over_cold']:.2f} of it: the target of ≤ {t:.2f} is "
                + ("met." if r["passed"] else "not met.")
            )
        args = r["command"].split(" ", 2)[2] if r["command"].count(" ") > 1 else ""
        extra = " ".join(a for a in args.split() if a not in ("--out", "OUT", "--json"))
        extra = " ".join(a for a in extra.split() if not a.startswith("OUT/"))
        label = f"`{name} {extra}`" if extra and "--quick" not in extra else LABELS[name]
        lines.append(
            f"| {label} | {r['no_cache_s']:.1f} | {r['cold_s']:.1f} | {r['warm_s']:.1f} | "
            f"{ratio} | {r['cache_files']} files, {r['cache_bytes'] / 1e6:.1f} MB |"
        )
    split = rows.get("optimize", {}).get("warm_split_s")
    if split:
        r = rows["optimize"]
        rest = r["warm_s"] - split["first_call"]
        verdicts.append(
            "Where the warm `optimize` spends its {:.1f} s (from its own result.json): {:.1f} s "
            "starting the interpreter, importing and writing the outputs, {:.1f} s building "
            "the study, {:.1f} s in the first call (loading the kept traced loss gradient and "
            "its compiled program; the cold run traces, lowers and compiles it: {:.1f} s), "
            "{:.1f} s in the other optimiser steps and {:.1f} s in the before/after traces "
            "and the plots.".format(
                r["warm_s"],
                split["outside"],
                split["setup"],
                split["first_call"],
                r["cold_split_s"]["first_call"],
                split["steps"],
                split["plots"],
            )
        )
        t = r.get("target_warm_over_cold")
        if t is not None and not r["passed"]:
            bound = rest / r["cold_s"]
            verdicts.append(
                f"Without its first call the warm run would still take {rest:.1f} s, "
                f"{bound:.2f} of the cold run: "
                + (
                    "even a first call that cost nothing would not meet the target; what "
                    "remains is work the cold run does too (imports, set-up, steps, plots)."
                    if bound > t
                    else "under the target, so only a cache of the traced program as well "
                    "(e.g. jax.export), which this product does not keep, could meet it."
                )
            )
    return "\n".join(lines) + "\n\n" + "\n\n".join(verdicts)


def write(run: dict) -> None:
    """Keep `run` as benchmarks/cold_warm.json and quote it in benchmarks/README.md."""
    if "optimize" not in run["commands"]:
        raise ValueError("a quoted run holds optimize, the command with the target")
    block = render(run)
    KEPT.write_text(json.dumps(run, indent=2) + "\n")
    text = QUOTED_IN.read_text()
    a, b = text.index(BEGIN) + len(BEGIN), text.index(END)
    QUOTED_IN.write_text(text[:a] + "\n" + block + "\n" + text[b:])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default=None, help="comma-separated commands")
    ap.add_argument("--full", action="store_true", help="the commands' default sizes")
    ap.add_argument("--json", default=None, metavar="FILE", help="write the times as JSON")
    ap.add_argument("--write", action="store_true", help="keep and quote the run (see above)")
    ap.add_argument("--note", default=None, help="a note on the run, quoted with it")
    ap.add_argument("--from-json", default=None, metavar="FILE", help="quote a kept run")
    args = ap.parse_args(argv)
    if args.from_json:
        run = json.loads(Path(args.from_json).read_text())
        if args.note:
            run["meta"]["note"] = args.note
        print(table(run["commands"]))
        if args.write:
            write(run)
        return 0
    only = set(args.only.split(",")) if args.only else None
    rows = {}
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="atlasjax_cold_warm_") as tmp:
        for name, base, quick in COMMANDS:
            if only is not None and name not in only:
                continue
            if only is None and not args.full and name in QUICK_SKIP:
                continue
            cmd = list(base) + ([] if args.full or not quick else quick)
            rows[name] = measure(name, cmd, Path(tmp))
            print(f"{name}: cold {rows[name]['cold_s']:.1f} s, warm {rows[name]['warm_s']:.1f} s",
                  file=sys.stderr, flush=True)  # fmt: skip
    print(table(rows))
    meta = {
        "python": sys.version.split()[0],
        "machine": platform.machine(),
        "cpus": os.cpu_count(),
        "date": time.strftime("%Y-%m-%d"),
        "mode": "full" if args.full else "quick",
        "loadavg": [load0, os.getloadavg()[0]],
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
        "note": args.note,
    }
    run = {"meta": meta, "commands": rows}
    if args.json:
        Path(args.json).write_text(json.dumps(run, indent=2) + "\n")
    if args.write:
        write(run)
    return 0


if __name__ == "__main__":
    sys.exit(main())
