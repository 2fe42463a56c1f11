"""Traced programs kept across processes (`jax.export`), beside the persistent compilation
cache.

JAX's persistent compilation cache skips XLA's compilation on a second run, not JAX's
tracing and lowering, which it needs to compute the cache key. For the optimiser's vmapped
loss gradient of the flagship study those are about 4 s of a warm 13-s run.
`cached_jit(fn, name=..., closure=...)` behaves as `jax.jit(fn)`; when the persistent
compilation cache is on (the CLI's default), it also keeps the *traced* program, exported
with `jax.export` to `<cache dir>/atlasjax-traced/`, and a later process deserialises it
instead of tracing `fn` (the compiled program then comes from the compilation cache).

**The key** of a kept program is a SHA-256 of

- the source of every module of the installed atlasjax and the versions of Python, jax,
  jaxlib, numpy, equinox, optax and diffrax (any code change is a miss);
- the JAX settings that change a trace (x64, dtype and rank promotion, default matmul
  precision, the backend);
- `name`, the arguments' tree structure, shapes and dtypes;
- the *content* of `closure`: everything `fn` reads besides its arguments and atlasjax's
  code (numbers, strings, arrays, containers and atlasjax objects, field by field).

Anything it cannot hash by content (a user function, an object of another library, a tree
structure whose text names a memory address or elides values) makes the call a plain
`jax.jit`: a miss costs time, never a wrong program. So does a program `jax.export` cannot
serialise (host callbacks) and a call under an outer transformation (tracer arguments).
The caller must list the whole closure; the callers in atlasjax are the optimiser's loss
gradient (`Problem`), the constraint violations of its feasibility check and the
before/after vibration traces of an optimisation report.

`check_once` is the same idea for a structural check (`jax.eval_shape`): a pass is recorded
under the same kind of key and not traced again; a failure is never recorded. `kept_array`
keeps a small host array the same way (the optimiser's scrambled Halton points, whose
`scipy.stats` import costs more than a warm run's loss).
"""

from __future__ import annotations

import enum
import hashlib
import importlib.metadata
import io
import os
import sys
import threading
from pathlib import Path

import jax
import numpy as np

SUBDIR = "atlasjax-traced"
_PACKAGES = ("jax", "jaxlib", "numpy", "equinox", "optax", "diffrax")
_CONFIG = (
    "jax_enable_x64",
    "jax_numpy_dtype_promotion",
    "jax_numpy_rank_promotion",
    "jax_default_matmul_precision",
)
_code = {}


class _Uncacheable(Exception):
    pass


def cache_dir() -> Path | None:
    """Where traced programs are kept: inside the persistent compilation cache, when on."""
    d = jax.config.jax_compilation_cache_dir
    return None if not d else Path(d) / SUBDIR


def code_version() -> str:
    """Hash of atlasjax's source files and the versions of the libraries it traces with."""
    if "v" not in _code:
        h = hashlib.sha256(sys.version.encode())
        for p in _PACKAGES:
            h.update(f"{p}={importlib.metadata.version(p)};".encode())
        root = Path(__file__).resolve().parent
        for f in sorted(root.rglob("*.py")):
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
        _code["v"] = h.hexdigest()
    return _code["v"]


def _feed(h, obj, stack=()) -> None:
    """Hash `obj` by content into `h`; raise `_Uncacheable` for what has no content hash."""
    if any(obj is s for s in stack):
        raise _Uncacheable("a cycle")
    stack = stack + (obj,)
    t = type(obj)
    if obj is None or t in (bool, int, float, complex, str, bytes):
        h.update(f"{t.__name__}:{obj!r};".encode())
    elif isinstance(obj, enum.Enum):
        h.update(f"enum:{t.__module__}.{t.__qualname__}.{obj.name};".encode())
    elif isinstance(obj, (np.ndarray, np.generic, jax.Array)):
        if isinstance(obj, jax.core.Tracer):
            raise _Uncacheable("a tracer")
        a = np.asarray(obj)
        h.update(f"array:{a.dtype.str}:{a.shape};".encode())
        h.update(np.ascontiguousarray(a).tobytes())
    elif t in (tuple, list):
        h.update(f"{t.__name__}:{len(obj)}(".encode())
        for x in obj:
            _feed(h, x, stack)
        h.update(b")")
    elif t is dict:
        h.update(f"dict:{len(obj)}(".encode())
        for k in sorted(obj, key=repr):
            if type(k) not in (str, int):
                raise _Uncacheable(f"a dict key of type {type(k).__name__}")
            _feed(h, k, stack)
            _feed(h, obj[k], stack)
        h.update(b")")
    elif isinstance(obj, type) and obj.__module__.split(".")[0] == "atlasjax":
        h.update(f"type:{obj.__module__}.{obj.__qualname__};".encode())
    elif t.__module__.split(".")[0] == "atlasjax" and hasattr(obj, "__dict__"):
        if getattr(t, "__slots__", ()):
            raise _Uncacheable(f"{t.__qualname__} has slots")
        h.update(f"object:{t.__module__}.{t.__qualname__}(".encode())
        fields = vars(obj)
        for k in sorted(fields):
            _feed(h, k, stack)
            _feed(h, fields[k], stack)
        h.update(b")")
    else:
        raise _Uncacheable(f"no content hash for {t.__module__}.{t.__qualname__}")


def program_key(name: str, closure, treedef, avals) -> str | None:
    """The key of a traced program (module docstring), or None when it has none."""
    tree = str(treedef)
    if "0x" in tree or "..." in tree:  # a repr of an object, or elided array values
        return None
    h = hashlib.sha256(code_version().encode())
    h.update(repr([(k, getattr(jax.config, k)) for k in _CONFIG]).encode())
    h.update(f"{jax.default_backend()};{name};{tree};{avals};".encode())
    try:
        _feed(h, closure)
    except _Uncacheable:
        return None
    return h.hexdigest()[:32]


def check_once(fn, *args, name: str, closure) -> None:
    """`jax.eval_shape(fn, *args)` as a structural check (its errors raise at trace time),
    skipped when the same check (same key: code, settings, `closure` content, argument
    shapes) passed before with the cache on; only a pass is recorded, as an empty file."""
    d = cache_dir()
    leaves, treedef = jax.tree_util.tree_flatten(args)
    key = None
    if d is not None and not any(isinstance(x, jax.core.Tracer) for x in leaves):
        avals = tuple((tuple(jax.numpy.shape(x)), jax.numpy.result_type(x).str) for x in leaves)
        key = program_key(name, closure, treedef, avals)
    marker = None if key is None else d / f"{name}-{key}.passed"
    if marker is not None and marker.is_file():
        return
    jax.eval_shape(fn, *args)
    if marker is not None:
        d.mkdir(parents=True, exist_ok=True)
        marker.touch()


def kept_array(name: str, parts, compute) -> np.ndarray:
    """`compute()` (a NumPy array), kept beside the traced programs when the persistent cache
    is on: a later process with the same `name` and `parts` (numbers and strings: everything
    the result depends on, library versions included) loads it instead of computing it.
    Without a cache directory it is computed every time. For host values whose computation
    costs more than reading a file (e.g. an import of a large module)."""
    d = cache_dir()
    if d is None:
        return np.asarray(compute())
    h = hashlib.sha256(code_version().encode())
    try:
        _feed(h, (name, parts))
    except _Uncacheable:
        return np.asarray(compute())
    path = d / f"{name}-{h.hexdigest()[:32]}.npy"
    if path.is_file():
        try:
            return np.load(path, allow_pickle=False)
        except Exception:  # a truncated or foreign file: compute again and replace it
            pass
    value = np.asarray(compute())
    buf = io.BytesIO()
    np.save(buf, value, allow_pickle=False)
    _write_atomic(path, buf.getvalue())
    return value


def _write_atomic(path: Path, data: bytes) -> None:
    """Write `data` to `path` through a temporary file: a reader in another process never
    sees a partial file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _strong(x):
    """`x` without JAX's weak type (a Python scalar's), as the kept program expects."""
    return jax.lax.convert_element_type(x, x.dtype) if x.weak_type else x


class cached_jit:  # noqa: N801 (used like jax.jit)
    """`jax.jit(fn)` whose traced program is kept across processes (module docstring).

    **Arguments:** `fn` (positional arguments: pytrees of arrays; outputs: tuples, lists,
    dicts and arrays), `name` (a label, part of the key and of the file name), `closure`
    (everything `fn` reads besides its arguments and atlasjax's code), `compiler_options`
    (XLA options of its compile, as `jax.jit`'s; e.g. `QUICK_COMPILE`).

    `last` says what the latest new argument signature did: `"plain"` (`jax.jit`),
    `"exported"` (traced, then written) or `"loaded"` (read, not traced).
    """

    def __init__(self, fn, *, name: str, closure, compiler_options=None):
        self._fn = fn
        self._options = compiler_options
        self._jit = jax.jit(fn, compiler_options=compiler_options)
        self._name = name
        self._closure = closure
        self._calls = {}
        self._lock = threading.Lock()
        self.last = None

    def __call__(self, *args):
        d = cache_dir()
        leaves, treedef = jax.tree_util.tree_flatten(args)
        if d is None or any(isinstance(x, jax.core.Tracer) for x in leaves):
            return self._jit(*args)
        leaves = [_strong(jax.numpy.asarray(x)) for x in leaves]
        avals = tuple((tuple(x.shape), x.dtype.str) for x in leaves)
        call = self._calls.get((treedef, avals))
        if call is None:
            with self._lock:  # callers on several threads trace (or load) it once
                call = self._calls.get((treedef, avals))
                if call is None:
                    call = self._program(d, treedef, leaves, avals)
                    self._calls[(treedef, avals)] = call
        return call(*leaves)

    def lower(self, *args):
        """What a first call with these arguments would compile, traced and lowered now:
        an object whose `.compile()` (no arguments) compiles it, so that a later call runs
        without compiling. The tracing (or, for a kept program, the loading or export) and
        the lowering happen here, on the caller's thread; `.compile()` is XLA's work, outside
        the GIL, which another thread can do. None when that call is already made ready."""
        d = cache_dir()
        if d is None:
            return self._jit.lower(*args)
        leaves, treedef = jax.tree_util.tree_flatten(args)
        leaves = [_strong(jax.numpy.asarray(x)) for x in leaves]
        avals = tuple((tuple(x.shape), x.dtype.str) for x in leaves)
        with self._lock:
            if (treedef, avals) in self._calls:
                return None
            how = self._prepare(d, treedef, leaves, avals)
            if how is None:
                self._calls[(treedef, avals)] = self._plain(treedef)
                return self._jit.lower(*args)
        call, specs = how
        lowered = jax.jit(call, compiler_options=self._options).lower(*specs)
        return _Pending(self, (treedef, avals), lowered)

    def _plain(self, treedef):
        def plain(*flat):
            return self._jit(*jax.tree_util.tree_unflatten(treedef, flat))

        return plain

    def _program(self, d: Path, treedef, leaves, avals):
        how = self._prepare(d, treedef, leaves, avals)
        if how is None:
            return self._plain(treedef)
        # compiled ahead of time: one executable whether the arguments are committed to a
        # device or not (a jitted `exp.call` lowers each case apart, with different HLO)
        call, specs = how
        return jax.jit(call, compiler_options=self._options).lower(*specs).compile()

    def _prepare(self, d: Path, treedef, leaves, avals):
        """`(call, argument specs)` of the kept program of this call (loaded, or traced and
        exported); None where it cannot be kept (a plain `jax.jit` call)."""
        key = program_key(self._name, self._closure, treedef, avals)
        specs = [jax.ShapeDtypeStruct(x.shape, x.dtype) for x in leaves]
        if key is None:
            self.last = "plain"
            return None
        path = d / f"{self._name}-{key}.jaxexport"
        exp = None
        if path.is_file():
            try:
                exp = jax.export.deserialize(bytearray(path.read_bytes()))
                self.last = "loaded"
            except Exception:  # a truncated or foreign file: trace again and replace it
                exp = None
        if exp is None:

            def flat_fn(*flat):
                return self._fn(*jax.tree_util.tree_unflatten(treedef, flat))

            try:
                exp = jax.export.export(jax.jit(flat_fn))(*specs)
                blob = exp.serialize()
            except Exception:  # e.g. a host callback or an output tree export cannot write
                self.last = "plain"
                return None
            _write_atomic(path, bytes(blob))
            self.last = "exported"
        return exp.call, specs


def run_quietly(tasks) -> None:
    """Run tasks (no arguments: e.g. `cached_jit.lower(...).compile`) one after the other; a
    failing task is skipped, for its caller to meet again where it belongs (the call
    that would have used it compiles, and raises, itself)."""
    for task in tasks:
        try:
            task()
        except Exception:
            pass


def start_quietly(tasks, *, name: str) -> threading.Thread:
    """`run_quietly(tasks)` on a new daemon thread `name`, started: XLA's compile runs
    outside the GIL, so the caller's thread can trace meanwhile. Join it before its results
    are needed, and before an error leaves the caller."""
    th = threading.Thread(target=run_quietly, args=(list(tasks),), name=name, daemon=True)
    th.start()
    return th


class _Pending:
    """A kept program lowered by `cached_jit.lower`: `.compile()` makes it the program of
    its call signature."""

    def __init__(self, owner: cached_jit, sig, lowered):
        self._owner, self._sig, self._lowered = owner, sig, lowered

    def compile(self):
        compiled = self._lowered.compile()
        with self._owner._lock:
            self._owner._calls.setdefault(self._sig, compiled)
        return compiled
