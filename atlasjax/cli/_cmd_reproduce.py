"""`atlasjax reproduce`: regenerate the thesis' results (chapters 2-4) and compare."""

from __future__ import annotations

import json

from ._layout_io import ConfigError


def register(sub):
    p = sub.add_parser(
        "reproduce",
        help="reproduce the thesis' figures and numbers (report.md, PNGs, summary.json)",
        description="Regenerate every result of thesis chapters 2-4 that the text defines with "
        "the library's public API, compare each with the thesis and write DIR/report.md, the "
        "figures beside it and DIR/summary.json (schema: docs/reproduction.md). The full report "
        "takes several minutes; --quick reduces grids and durations (about a minute).",
    )
    p.add_argument(
        "--out",
        default="reproduction",
        metavar="DIR",
        help="output folder (default ./reproduction)",
    )
    p.add_argument("--quick", action="store_true", help="reduced grids and durations")
    p.add_argument("--json", action="store_true", help="print summary.json to stdout")
    p.add_argument(
        "--items",
        default=None,
        metavar="ID,ID,...",
        help="run only these items (ids as in summary.json)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args) -> int:
    from .._reproduce.items import ITEM_ORDER
    from .._reproduce.report import run_report

    items = None
    if args.items:
        items = [s.strip() for s in args.items.split(",") if s.strip()]
        bad = [i for i in items if i not in ITEM_ORDER]
        if bad:
            raise ConfigError(
                f"unknown item(s) {', '.join(bad)}; choose from {', '.join(ITEM_ORDER)}."
            )
    summary = run_report(args.out, quick=args.quick, items=items, progress=not args.no_progress)
    if args.json:
        print(json.dumps(summary, indent=2, ensure_ascii=False))
    else:
        c = summary["agreement_counts"]
        print(
            f"wrote {args.out}/report.md and summary.json: {len(summary['items'])} items, "
            f"{c['agree']} agree, {c['disagree']} disagree, {c['n/a']} n/a "
            f"({summary['wall_time_s']:.0f} s)"
        )
    return 0
