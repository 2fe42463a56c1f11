"""`atlasjax config init|check`: write a commented starting file; validate a file and print
it merged with every default (docs/config.md)."""

from __future__ import annotations

import sys
from pathlib import Path

from .._check_case import check_file
from .._config.platform import SIM_PRESETS, dumps_toml
from .._config.starter import starter_file
from .._errors import ConfigError
from ._output import dump_json


def register(sub):
    p = sub.add_parser(
        "config",
        help="write a starting config file, or check one and print it with its defaults",
        description="One config file drives every command (docs/config.md). `init` writes a "
        "commented starting file; `check` validates a file for every command that reads it, "
        "without compiling anything, and prints it merged with every default.",
    )
    cs = p.add_subparsers(dest="config_command", metavar="ACTION", required=True)
    i = cs.add_parser("init", help="write a commented starting file")
    i.add_argument("--preset", default="atlas", choices=list(SIM_PRESETS), help="base case (atlas)")
    i.add_argument(
        "--study", default=None, choices=("optimize", "montecarlo"), help="add a study section"
    )
    i.add_argument("--out", default=None, metavar="FILE.toml", help="write here (default stdout)")
    i.add_argument("--force", action="store_true", help="overwrite an existing --out file")
    i.set_defaults(func=run_init)
    c = cs.add_parser("check", help="validate a file and print it with its defaults")
    c.add_argument("file", metavar="FILE.toml")
    c.add_argument("--json", action="store_true", help="print one JSON object")
    c.set_defaults(func=run_check)


def run_init(args) -> int:
    text = starter_file(args.preset, args.study)
    if args.out is None:
        sys.stdout.write(text)
        return 0
    out = Path(args.out)
    if out.exists() and not args.force:
        raise ConfigError(f"`--out` {out} exists (use --force to overwrite it).")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    print(f"wrote {out}; check it with `atlasjax config check {out}`")
    return 0


def run_check(args) -> int:
    report = check_file(args.file)
    if args.json:
        print(dump_json(report))
        return 0
    for line in report["notes"]:
        print(f"# {line}")
    print(f"# {args.file}: valid for {', '.join(report['commands'])}")
    for name, est in report["estimates"].items():
        print(f"# {name}: {est['message']}")
    print()
    print(dumps_toml(report["config"]), end="")
    return 0
