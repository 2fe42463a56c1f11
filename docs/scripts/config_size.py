"""Size of the configuration code at a commit: total lines, and *logic* lines (a line with a
name or number token outside strings and comments: documentation text, blank lines and
comments are not counted).

    python docs/scripts/config_size.py [COMMIT]      # default HEAD

Logic lines are split into those inside function bodies (procedure: checks, builders,
merging, writers) and the rest (declarations: the schema's tables, key lists, presets
written as Python data). The presets that are TOML files in the package are counted apart,
as data lines.

The baseline is the last commit before the one-schema configuration (d30c41a): the config
code then was cli/_config.py, cli/_layout_io.py, the study parsing of cli/_cmd_optimize.py
(lines 45-357) and the config functions of _montecarlo_run.py (lines 136-275). Now it is
atlasjax/_config/ (the run limits moved to the core, atlasjax/_limits.py, and are counted
apart).
"""

from __future__ import annotations

import ast
import io
import subprocess
import sys
import tokenize

BASELINE = "d30c41a"
BASELINE_SPEC = [
    ("atlasjax/cli/_config.py", 1, None),
    ("atlasjax/cli/_layout_io.py", 1, None),
    ("atlasjax/cli/_cmd_optimize.py", 45, 357),
    ("atlasjax/_montecarlo_run.py", 136, 275),
]


def _show(commit: str, path: str) -> str:
    return subprocess.run(
        ["git", "show", f"{commit}:{path}"], capture_output=True, text=True, check=True
    ).stdout


def _logic_lines(src: str, lo: int, hi: int) -> set[int]:
    return {
        t.start[0]
        for t in tokenize.generate_tokens(io.StringIO(src).readline)
        if t.type in (tokenize.NAME, tokenize.NUMBER) and lo <= t.start[0] <= hi
    }


def _function_lines(src: str) -> set[int]:
    """Lines inside function bodies (procedure), as opposed to module- and class-level
    declarations (schema tables, key lists, presets)."""
    return {
        i
        for node in ast.walk(ast.parse(src))
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
        for i in range(node.lineno, node.end_lineno + 1)
    }


def count(src: str, lo: int = 1, hi: int | None = None) -> tuple[int, int, int]:
    """(lines, logic lines, logic lines inside functions) of `src`'s lines lo..hi."""
    hi = hi or len(src.splitlines())
    logic = _logic_lines(src, lo, hi)
    return hi - lo + 1, len(logic), len(logic & _function_lines(src))


def report(commit: str, spec) -> tuple[int, int]:
    total = logic = proc = 0
    for path, lo, hi in spec:
        t, n, f = count(_show(commit, path), lo, hi)
        print(f"  {path}:{lo}-{hi or 'end'}: {t} lines, {n} logic ({f} in functions)")
        total, logic, proc = total + t, logic + n, proc + f
    print(
        f"{commit}: {total} lines, {logic} logic: {proc} in functions, "
        f"{logic - proc} declarations"
    )
    return total, logic


def _files(commit: str, folder: str) -> list[str]:
    out = subprocess.run(
        ["git", "ls-tree", "-r", "--name-only", commit, folder],
        capture_output=True,
        text=True,
        check=True,
    )
    return out.stdout.split()


def current_spec(commit: str):
    return [(f, 1, None) for f in _files(commit, "atlasjax/_config") if f.endswith(".py")]


def data_lines(commit: str) -> int:
    """Non-blank, non-comment lines of the built-in presets written as TOML files."""
    return sum(
        1
        for f in _files(commit, "atlasjax/_config/presets")
        for line in _show(commit, f).splitlines()
        if line.strip() and not line.lstrip().startswith("#")
    )


if __name__ == "__main__":
    commit = sys.argv[1] if len(sys.argv) > 1 else "HEAD"
    report(BASELINE, BASELINE_SPEC)
    report(commit, current_spec(commit))
    print(f"{commit}: presets and built-in studies as TOML data: {data_lines(commit)} lines")
