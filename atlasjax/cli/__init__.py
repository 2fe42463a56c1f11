"""The `atlasjax` command line: a thin I/O layer over the pure physics core.

Each subcommand lives in its own module `atlasjax/cli/_cmd_<name>.py` exposing
`register(subparsers)`, which adds a parser whose `func` default runs the command and returns
an exit code. Modules are discovered by name, listed in the order of `ORDER`.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from .._errors import ConfigError

#: Preferred order of subcommands in `atlasjax --help`; others follow alphabetically.
ORDER = ["optimize", "kinematics", "simulate", "montecarlo", "reproduce", "export_mjcf", "validate"]


def _subcommand_modules():
    import pkgutil
    from pathlib import Path

    names = [
        m.name[len("_cmd_") :]
        for m in pkgutil.iter_modules([str(Path(__file__).parent)])
        if m.name.startswith("_cmd_")
    ]
    names.sort(key=lambda n: (ORDER.index(n) if n in ORDER else len(ORDER), n))
    return [f"atlasjax.cli._cmd_{n}" for n in names]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="atlasjax",
        description="Differentiable simulator for spherical motion platforms driven by "
        "omnidirectional wheels (Atlas class). Every subcommand runs with no arguments.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for mod in _subcommand_modules():
        importlib.import_module(mod).register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        return int(args.func(args) or 0)
    except ConfigError as e:
        print(f"atlasjax {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"atlasjax {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
