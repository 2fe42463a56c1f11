"""The `atlasjax` command line: a thin I/O layer over the pure physics core.

Each subcommand lives in its own module exposing `register(subparsers)`, which adds a parser
whose `func` default runs the command and returns an exit code.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from ._layout_io import ConfigError

#: (module, command) pairs, in the order `atlasjax --help` lists them.
SUBCOMMANDS = [
    ("atlasjax.cli._cmd_kinematics", "kinematics"),
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="atlasjax",
        description="Differentiable simulator for spherical motion platforms driven by "
        "omnidirectional wheels (Atlas class). Every subcommand runs with no arguments.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for mod, _ in SUBCOMMANDS:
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
