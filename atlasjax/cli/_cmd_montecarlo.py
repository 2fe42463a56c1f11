"""`atlasjax montecarlo`: Monte Carlo over tolerances (docs/montecarlo.md)."""

from __future__ import annotations

import math
import os
import sys

from .._config.montecarlo import default_config_dict
from .._config.platform import load_config, resolve
from .._errors import ConfigError
from .._montecarlo.run import run_montecarlo
from .._montecarlo_case import config_from_dict
from ._output import dump_json, ensure_dir


def register(sub):
    p = sub.add_parser(
        "montecarlo",
        help="Monte Carlo over manufacturing tolerances and model uncertainty",
        description="Monte Carlo over parameter tolerances: kinematics (slip, xi, sigma_min) "
        "and simulation (peak displacement, elastic part, preload) per sample, with "
        "quantiles, failures and parameter importance. Without --config: the Atlas "
        "demonstrator with the documented default tolerances (docs/montecarlo.md).",
    )
    p.add_argument(
        "--config",
        default=None,
        metavar="FILE.toml",
        help="platform and [montecarlo] study (docs/config.md; without [montecarlo]: the "
        "default tolerances); --samples, --chunk-size and --seed override it",
    )
    p.add_argument("--samples", type=int, default=None, metavar="N", help="number of samples")
    p.add_argument(
        "--chunk-size", type=int, default=None, metavar="N", help="samples per vmapped chunk"
    )
    p.add_argument("--seed", type=int, default=None, metavar="N", help="PRNG seed")
    p.add_argument(
        "--out",
        default="montecarlo_out",
        metavar="DIR",
        help="output folder (default: %(default)s)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="continue an interrupted run from the checkpoint in --out",
    )
    p.add_argument("--json", action="store_true", help="print summary.json to stdout")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    g = p.add_argument_group(
        "several hosts", "jax.distributed.initialize before the run (docs/montecarlo.md)"
    )
    g.add_argument("--coordinator", default=None, metavar="HOST:PORT", help="process 0's address")
    g.add_argument("--num-processes", type=int, default=None, metavar="N")
    g.add_argument("--process-id", type=int, default=None, metavar="I")
    g.add_argument(
        "--distributed",
        action="store_true",
        help="initialise with the cluster's auto-detected settings (SLURM, ...)",
    )
    p.set_defaults(func=run)


def _positive(name, v):
    if v is not None and v < 1:
        raise ConfigError(f"`{name}` must be >= 1, got {v}.")


def _initialize_distributed(args) -> None:
    """Connect the processes of a multi-host run (before any JAX computation)."""
    import jax

    given = [args.coordinator, args.num_processes, args.process_id]
    if not args.distributed and all(v is None for v in given):
        return
    if not args.distributed and any(v is None for v in given):
        raise ConfigError(
            "--coordinator, --num-processes and --process-id go together (or --distributed)."
        )
    if args.num_processes is not None and not 0 <= args.process_id < args.num_processes:
        raise ConfigError(f"--process-id must lie in [0, {args.num_processes}).")
    # CPU devices need a cross-process collectives implementation for the result gathers
    # (GPU runs use their own; this setting only concerns CPU devices)
    jax.config.update("jax_cpu_collectives_implementation", "gloo")
    if args.distributed:
        jax.distributed.initialize()
    else:
        jax.distributed.initialize(
            coordinator_address=args.coordinator,
            num_processes=args.num_processes,
            process_id=args.process_id,
        )


def run(args) -> int:
    _positive("--samples", args.samples)
    _positive("--chunk-size", args.chunk_size)
    if "scipy.linalg" not in sys.modules:
        # jaxlib's CPU LAPACK kernels call scipy's OpenBLAS, whose worker threads thrash
        # on small batched factorisations (5x slower Monte Carlo on 2 cores); it reads this
        # when scipy.linalg is first loaded, i.e. at the first linear solve.
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    _initialize_distributed(args)
    cfg = load_config(args.config) if args.config else resolve(default_config_dict())
    config = config_from_dict(cfg, samples=args.samples, chunk_size=args.chunk_size, seed=args.seed)
    out = ensure_dir(args.out)
    res = run_montecarlo(config, out, resume=args.resume, progress=not args.no_progress)
    s = res.summary
    s_print = dict(s)
    s_print["files"] = {
        k: str(out / f)
        for k, f in (
            ("samples_npz", "samples.npz"),
            ("samples_csv", "samples.csv"),
            ("summary_json", "summary.json"),
            ("histograms_png", "histograms.png"),
            ("scatter_png", "scatter.png"),
        )
        if (out / f).exists()
    }
    if args.json:
        print(dump_json(s_print))
        return 0
    _print_table(s_print)
    return 0


def _fmt(x):
    if x is None:
        return "-"
    x = x + 0.0  # no "-0"
    if x == 0 or (1e-3 <= abs(x) < 1e5):
        return f"{x:.5g}"
    return f"{x:.4e}"


def _print_table(s):
    t = s["timing"]
    print(
        f"Monte Carlo: {s['samples_completed']} samples, seed {s['seed']}, "
        f"{t['devices']} device(s), {t['processes']} process(es); compile {t['compile_s']:.1f} s, "
        f"run {t['run_s']:.1f} s"
        + (f" ({t['samples_per_s']:.1f} samples/s)" if t.get("samples_per_s") else "")
    )
    nom = (s.get("nominal") or {}).get("metrics", {})
    head = f"{'metric':30s} {'nominal':>11s} {'5%':>11s} {'50%':>11s} {'95%':>11s} {'std':>11s}"
    print(head + "  most important (gradient std / Spearman)")
    print("-" * len(head))
    for m in s["metric_names"]:
        st = s["metrics"][m]
        q = st.get("quantiles", {})
        top = []
        for row in s["importance"][m][:2]:
            g, r = row.get("gradient_std"), row.get("spearman")
            if (g is None or g == 0) and (r is None or not math.isfinite(r) or r == 0):
                continue
            top.append(f"{row['parameter']} ({_fmt(g)} / {_fmt(r)})")
        print(
            f"{m:30s} {_fmt(nom.get(m)):>11s} {_fmt(q.get('5%')):>11s} {_fmt(q.get('50%')):>11s} "
            f"{_fmt(q.get('95%')):>11s} {_fmt(st.get('std')):>11s}  {', '.join(top)}"
        )
    print(f"contacts: {s['contacts']['message']}")
    if s.get("resolution", {}).get("status"):
        print(f"time step: {s['resolution']['message']}")
    f = s["failures"]
    print(f"failed members: {f['count']}" + (f" ({f['fraction']:.2%})" if f["count"] else ""))
    for code, e in f["by_status"].items():
        print(f"  status {code}: {e['count']} ({e['message']})")
        far = ", ".join(f"{k} ({n})" for k, n in list(e["furthest_parameters"].items())[:3])
        print(f"    the drawn parameter furthest out (parts): {far}")
        if "stable_when_reset" in e:
            ok = ", ".join(f"{k} ({n})" for k, n in e["stable_when_reset"].items())
            print(f"    stable again with one parameter at its nominal (listed parts): {ok}")
    for k, v in s.get("files", {}).items():
        print(f"{k}: {v}")
