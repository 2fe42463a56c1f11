"""`atlasjax reproduce`: regenerate the thesis' results (chapters 2-4) and compare."""

from __future__ import annotations

import json

from .._errors import ConfigError


def register(sub):
    p = sub.add_parser(
        "reproduce",
        help="reproduce the thesis' figures and numbers (report.md, PNGs, summary.json)",
        description="Regenerate every result of thesis chapters 2-4 that the text defines with "
        "the library's public API, compare each with the thesis (each check names its source: "
        "thesis, reference, independent or identity) and write DIR/report.md, the "
        "figures beside it and DIR/summary.json (schema: docs/reproduction.md). The full report "
        "takes several minutes; --quick reduces grids and durations (about a minute).",
    )
    p.add_argument(
        "--out",
        default="reproduction",
        metavar="DIR",
        help="output folder (default ./reproduction)",
    )
    p.add_argument(
        "--quick", action="store_true", help="reduced grids and a coarser chapter 3 time step"
    )
    p.add_argument("--json", action="store_true", help="print summary.json to stdout")
    p.add_argument(
        "--items",
        default=None,
        metavar="ID,ID,...",
        help="run only these items (ids as in summary.json)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--jobs",
        type=int,
        default=None,
        metavar="N",
        help="processes (default 1): 2 computes chapter 4 in a helper process, "
        "faster on 2 free cores (XLA compilation holds the GIL, so threads cannot overlap it)",
    )
    p.add_argument(
        "--cache",
        default=None,
        metavar="DIR",
        help="keep compiled simulations in DIR (JAX persistent compilation cache) so later "
        "runs skip most of the compilation",
    )
    p.add_argument(
        "--schema", action="store_true", help="print the summary.json schema (Markdown) and exit"
    )
    p.set_defaults(func=run)


def run(args) -> int:
    # here, not at the top: the report's modules take 1.4 s to import, and every command
    # imports every command's module to build the parser
    from .._reproduce.items import ITEM_ORDER
    from .._reproduce.report import run_report, schema_markdown

    if args.schema:
        print(schema_markdown())
        return 0
    items = None
    if args.items:
        items = [s.strip() for s in args.items.split(",") if s.strip()]
        bad = [i for i in items if i not in ITEM_ORDER]
        if bad:
            raise ConfigError(
                f"unknown item(s) {', '.join(bad)}; choose from {', '.join(ITEM_ORDER)}."
            )
    if args.jobs is not None and args.jobs < 1:
        raise ConfigError(f"`--jobs` must be at least 1, got {args.jobs}.")
    jobs = args.jobs if args.jobs is not None else 1
    summary = run_report(
        args.out,
        quick=args.quick,
        items=items,
        progress=not args.no_progress,
        jobs=jobs,
        cache_dir=args.cache,
    )
    if args.json:
        print(json.dumps(summary, indent=2, ensure_ascii=False))
    else:
        c = summary["agreement_counts"]
        cc = summary["check_counts"]
        by_source = ", ".join(
            f"{src} {n['agree']}/{n['agree'] + n['disagree']}"
            for src, n in cc.items()
            if src != "identity" and n["agree"] + n["disagree"]
        )
        print(
            f"wrote {args.out}/report.md and summary.json: {len(summary['items'])} items, "
            f"{c['agree']} agree, {c['disagree']} disagree, {c['n/a']} n/a; checks agreeing "
            f"by source: {by_source}; {sum(cc['identity'].values())} identity checks not "
            f"counted ({summary['wall_time_s']:.0f} s)"
        )
    return 0
