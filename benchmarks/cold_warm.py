"""Cold against warm wall time of each `atlasjax` command (the persistent compilation cache).

Each command runs as a fresh subprocess, twice: first with an empty cache folder (cold:
every program is compiled and written to the cache), then with the same folder (warm: the
programs are loaded). The wall time includes the interpreter start, imports, the run and
the outputs, as a user sees it. A third column runs the command with the cache off
(`--no-compile-cache`), the cold time without the cost of writing the cache.

    python -m benchmarks.cold_warm                       # every command, quick sizes
    python -m benchmarks.cold_warm --only optimize --json benchmarks/cold_warm.json
    python -m benchmarks.cold_warm --full                # the commands' default sizes

Prints a table and, with --json, writes every time. The target of `atlasjax optimize` is
warm ≤ cold / 3.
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
TARGETS = {"optimize": 1 / 3}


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
    if name in TARGETS:
        row["target_warm_over_cold"] = TARGETS[name]
        row["passed"] = warm / cold <= TARGETS[name]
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default=None, help="comma-separated commands")
    ap.add_argument("--full", action="store_true", help="the commands' default sizes")
    ap.add_argument("--json", default=None, metavar="FILE", help="write the times as JSON")
    args = ap.parse_args(argv)
    only = set(args.only.split(",")) if args.only else None
    rows = {}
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
    if args.json:
        meta = {
            "python": sys.version.split()[0],
            "machine": platform.machine(),
            "cpus": os.cpu_count(),
            "mode": "full" if args.full else "quick",
            "note": "subprocess wall times incl. interpreter start and imports; shared machine",
        }
        Path(args.json).write_text(json.dumps({"meta": meta, "commands": rows}, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
