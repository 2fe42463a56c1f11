"""The `atlasjax` command line: a thin I/O layer over the pure physics core.

Each subcommand lives in its own module `atlasjax/cli/_cmd_<name>.py` exposing
`register(subparsers)`, which adds a parser whose `func` default runs the command and returns
an exit code. Modules are discovered by name, listed in the order of `ORDER`.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from pathlib import Path

from .._errors import ConfigError

#: Preferred order of subcommands in `atlasjax --help`; others follow alphabetically.
ORDER = [
    "optimize",
    "kinematics",
    "simulate",
    "montecarlo",
    "design",
    "config",
    "reproduce",
    "export_mjcf",
    "validate",
]
#: Compilations shorter than this are not written to the persistent cache: 0, so a warm
#: run compiles nothing (the flagship study writes 84 files, 1.1 MB; the many small eager
#: programs cost seconds to compile and milliseconds to load).
CACHE_MIN_COMPILE_S = 0.0


def compile_cache_dir() -> Path:
    """Where the CLI keeps compiled programs: `ATLASJAX_CACHE_DIR`, else
    `$XDG_CACHE_HOME/atlasjax/jax` (default `~/.cache/atlasjax/jax`)."""
    if os.environ.get("ATLASJAX_CACHE_DIR"):
        return Path(os.environ["ATLASJAX_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "atlasjax" / "jax"


def enable_compile_cache(off: bool = False) -> Path | None:
    """Turn on JAX's persistent compilation cache (a second run of a command loads its
    compiled programs instead of compiling them), unless `off` (`--no-compile-cache`) or
    the environment variable `ATLASJAX_NO_COMPILE_CACHE` is set to anything but 0."""
    if off or os.environ.get("ATLASJAX_NO_COMPILE_CACHE", "0") not in ("", "0"):
        return None
    import jax

    d = compile_cache_dir()
    jax.config.update("jax_compilation_cache_dir", str(d))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", CACHE_MIN_COMPILE_S)
    return d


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
    for p in sub.choices.values():
        p.add_argument(
            "--no-compile-cache",
            action="store_true",
            help="do not use the persistent compilation cache (also: environment variable "
            "ATLASJAX_NO_COMPILE_CACHE=1; its folder: ATLASJAX_CACHE_DIR, default "
            "~/.cache/atlasjax/jax)",
        )
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    if args.command not in ("config",) and not getattr(args, "cache", None):
        enable_compile_cache(args.no_compile_cache)
    try:
        return int(args.func(args) or 0)
    except ConfigError as e:
        print(f"atlasjax {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"atlasjax {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of stdout went away (`atlasjax ... | head`): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141  # 128 + SIGPIPE, what a shell reports for a pipe-killed command


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
