"""`python -m benchmarks [--quick] [--json FILE]`: run every case, print one table."""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import traceback

os.environ.setdefault("JAX_PLATFORMS", "cpu")
# jaxlib's CPU LAPACK kernels call scipy's OpenBLAS; its worker threads thrash on the small
# batched factorisations of the simulator (4-40x slower on 2 cores). Set before numpy/scipy.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def _table(cases) -> str:
    head = ("group", "case", "size / notes", "atlasjax", "baseline", "ratio", "target", "")
    rows = []
    for c in cases:
        if c.ratio is None:
            ratio = c.ours if c.unit == "s" else "-"
        elif c.unit == "x":
            ratio = f"{c.ratio:.3g}x"
        else:
            ratio = f"{c.ratio:.4g} {c.unit}"
        unit = "x" if c.unit == "x" else f" {c.unit}"
        target = "-" if c.target is None else f"{c.sense} {c.target:g}{unit}"
        verdict = {True: "PASS", False: "FAIL", None: ""}[c.passed]
        ours = "" if c.unit == "s" and c.ratio is None else c.ours
        rows.append((c.group, c.name, c.size, ours, c.baseline, ratio, target, verdict))
    widths = [max(len(str(r[i])) for r in rows + [head]) for i in range(len(head))]
    widths[2] = min(widths[2], 60)
    lines = []
    fmt = "  ".join(f"{{:<{w}}}" for w in widths)
    lines.append(fmt.format(*head))
    lines.append("  ".join("-" * w for w in widths))
    for r, c in zip(rows, cases):
        lines.append(fmt.format(*[str(x) for x in r]))
        pad = " " * (widths[0] + 2)
        if c.note:
            lines.append(pad + f"  note: {c.note}")
        if c.passed is False:
            lines.append(pad + f"  bound: {c.bound}")
            lines.append(pad + f"  tried: {c.tried}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__)
    ap.add_argument("--quick", action="store_true", help="smaller sizes (CI smoke test)")
    ap.add_argument("--json", default=None, metavar="FILE", help="write all results as JSON")
    ap.add_argument(
        "--only",
        default=None,
        help="comma-separated groups: kinematics,simulation,limit,compile,steady,montecarlo,"
        "scaling,"
        "robust",
    )
    args = ap.parse_args(argv)
    import jax

    import atlasjax

    from . import kinematics, montecarlo, robust, simulation, steady_state
    from ._bounds import annotate
    from ._common import Case
    from .quote import nondefault_flags

    only = None if args.only is None else set(args.only.split(","))
    t0 = time.perf_counter()
    cases, errors, results = [], [], {}
    groups = [
        ("kinematics", lambda: kinematics.run(args.quick)),
        ("simulation", lambda: simulation.run(args.quick, results)),
        ("limit", lambda: simulation.flop_cases(args.quick, results)),
        ("compile", lambda: simulation.compile_cases(results)),
        ("steady", lambda: steady_state.run(args.quick, results)),
        ("montecarlo", lambda: montecarlo.run(args.quick)),
        ("scaling", lambda: montecarlo.scaling(args.quick)),
        # robust steps compile the flagship objective's per-part gradient (minutes on 2
        # cores): full runs only, or `--only robust`
        ("robust", lambda: robust.run(args.quick)),
    ]
    needs = {"limit": "simulation", "compile": "simulation", "steady": "simulation"}
    for name, fn in groups:
        if only is not None and name not in only:
            continue
        if name == "robust" and args.quick and only is None:
            continue
        if name in needs and needs[name] in [e[0] for e in errors]:
            continue
        t = time.perf_counter()
        try:
            got = fn()
        except Exception as e:  # a broken case is reported, the others still run
            errors.append((name, repr(e)))
            traceback.print_exc()
            got = [Case(name, "ERROR", repr(e)[:60], "", "", None)]
        cases += got
        print(f"[{name}: {time.perf_counter() - t:.1f} s]", file=sys.stderr, flush=True)
    total = time.perf_counter() - t0
    annotate(cases)
    mode = "quick" if args.quick else "full"
    xla_flags = os.environ.get("XLA_FLAGS", "")
    print(
        f"atlasjax {atlasjax.__version__} benchmarks ({mode}), jax {jax.__version__}, "
        f"{jax.devices()[0].platform} x{jax.device_count()}, {os.cpu_count()} cores, "
        f"total {total:.0f} s"
        + (
            f"\nXLA_FLAGS={xla_flags}: not the default compilation"
            if nondefault_flags(xla_flags)
            else ""
        )
    )
    print(_table(cases))
    npass = sum(c.passed is True for c in cases)
    nfail = sum(c.passed is False for c in cases)
    print(f"targets: {npass} pass, {nfail} fail (speed never fails the run)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(
                dict(
                    mode=mode,
                    total_s=total,
                    atlasjax=atlasjax.__version__,
                    jax=jax.__version__,
                    platform=platform.platform(),
                    cpu_count=os.cpu_count(),
                    devices=[str(d) for d in jax.devices()],
                    xla_flags=xla_flags,
                    cases=[c.to_dict() for c in cases],
                    errors=errors,
                ),
                f,
                indent=2,
                default=float,
            )
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
