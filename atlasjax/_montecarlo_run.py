"""Monte Carlo execution: chunks, devices, hosts, checkpoints, outputs (the I/O layer over
the pure core `_montecarlo.py`; see docs/montecarlo.md).

- **Chunked vmap.** Samples are evaluated `chunk_size` at a time, so memory is bounded for
  any sample count. Every chunk has the same padded shape (one compilation per run).
- **Devices.** A chunk is split over a 1-D `jax.sharding.Mesh` of devices with `shard_map`:
  each device evaluates an independent slice (no communication), the chunk is padded to a
  multiple of the device count. On several hosts (`jax.distributed.initialize` before the
  run) the mesh spans all processes' devices and the results are gathered on every process;
  process 0 writes the files.
- **Deterministic.** Sample i draws from `fold_in(key, i)`: the results do not depend on the
  chunk size, the device count or on resuming.
- **Fault-tolerant.** Failed members (status ≠ 0) are counted and reported with their
  parameters; they never abort the run. After each chunk a checkpoint part
  (`checkpoint/part_*.npz`: sample indices and all their outputs) is written atomically;
  `resume=True` loads the parts and evaluates only the missing indices, so an interrupted
  run loses and duplicates no samples.
- **Outputs** (`out_dir`): `samples.npz`, `samples.csv`, `summary.json` (quantiles, failures,
  parameter importance by Spearman rank correlation and by gradient sensitivities),
  `histograms.png`, `scatter.png`.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import time
import tomllib
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import NamedSharding
from jax.sharding import PartitionSpec as P

from . import _montecarlo as mc

#: The built-in default study (also examples/montecarlo_atlas.toml; see docs/montecarlo.md).
DEFAULT_CONFIG_TOML = """\
# Monte Carlo over the tolerances of the Atlas demonstrator (atlasjax montecarlo).
# Schema: docs/montecarlo.md. Tolerances: 1 sigma for normal laws (relative_pct in percent
# of the nominal, absolute in the parameter's unit), half-width for uniform laws.

[montecarlo]
samples = 1000
seed = 0
chunk_size = 256
sensitivities = true       # gradient-based sensitivities at the nominal (forward mode)

# The platform in the schema of `atlasjax simulate` (docs/config.md): [layout] (or
# [[wheel]] tables), [wheel_shape], [platform]. This is
# aj.thesis_atlas_params(vibration_model="coupled", contact_damping=8500).
[layout]
preset = "atlas"           # R = 1.22 m, r = 7.58 cm
elevation_deg = 40.0

[wheel_shape]
kind = "standard"          # 14 rollers, r_b = 7.58 cm
roundness = 0.4485

[platform]
vibration_model = "coupled"
contact_damping_n_s_per_m = 8500.0
# gravity_m_per_s2 = [0.0, 0.0, -9.81]   # loads the contacts statically (off in the thesis)

[drive]
wheel_speeds = [0.1, 1.2, 0.9]   # rad/s, commanded (nominal) wheel speeds

[simulation]
enabled = true
t1 = 1.0          # s
dt = 1e-3         # s (5e-5 relative accuracy on the peak, thesis case, docs/model.md F14)
substeps = 10

# Wheel placement: machining / assembly errors of the wheel mounts, 0.5 deg 1 sigma.
[parameters.placement_azimuth_deg]
distribution = "normal"
absolute = 0.5

[parameters.placement_latitude_deg]
distribution = "normal"
absolute = 0.5

[parameters.placement_tilt_deg]
distribution = "normal"
absolute = 0.5

# Stiffness spread of the roller contacts and the wheel mounts: 10 % 1 sigma.
[parameters.contact_stiffness]
distribution = "normal"
relative_pct = 10.0

[parameters.mount_stiffness]
distribution = "normal"
relative_pct = 10.0

# Wheel roundness eta (gap fraction, eq. 3.10): 0.02 1 sigma, truncated at 3 sigma.
[parameters.roundness]
distribution = "truncated_normal"
absolute = 0.02
truncate = 3.0

# Friction coefficient mu: 10 % 1 sigma, truncated at 3 sigma (stays positive).
[parameters.friction]
distribution = "truncated_normal"
relative_pct = 10.0
truncate = 3.0

# Sphere mass and inertia: 5 % 1 sigma each.
[parameters.sphere_mass]
distribution = "normal"
relative_pct = 5.0

[parameters.sphere_inertia_scale]
distribution = "normal"
relative_pct = 5.0

# Centre-of-mass offset of the sphere: 1 mm 1 sigma per axis.
[parameters.com_offset]
distribution = "normal"
absolute = 1e-3
"""

_MC_KEYS = {"samples", "seed", "chunk_size", "sensitivities", "devices"}
_SIM_KEYS = {"enabled", "t1", "dt", "substeps"}
_DRIVE_KEYS = {"wheel_speeds"}
_SPREAD_KEYS = {"distribution", "absolute", "relative_pct", "truncate", "shared"}


def _config_error(msg):
    from .cli._layout_io import ConfigError

    return ConfigError(msg)


@dataclass
class MonteCarloConfig:
    """A complete Monte Carlo study.

    - `model`: `UncertaintyModel` (nominal platform + spreads); `scenario`: `Scenario`.
    - `samples`, `seed`, `chunk_size`: sample count, PRNG seed, samples per chunk.
    - `sensitivities`: compute gradient-based sensitivities at the nominal.
    - `devices`: number of devices to shard each chunk over (None: all devices).
    - `description`: the parsed configuration, echoed in summary.json.
    """

    model: mc.UncertaintyModel
    scenario: mc.Scenario
    samples: int = 1000
    seed: int = 0
    chunk_size: int = 256
    sensitivities: bool = True
    devices: int | None = None
    description: dict = field(default_factory=dict)


def default_config_dict() -> dict:
    """The built-in default study as a parsed TOML dict (`DEFAULT_CONFIG_TOML`)."""
    return tomllib.loads(DEFAULT_CONFIG_TOML)


def _check_keys(table, allowed, where):
    from .cli._layout_io import check_keys

    if not isinstance(table, dict):
        raise _config_error(f"[{where}] must be a table.")
    check_keys(table, allowed, where)


def platform_from_dict(cfg: dict):
    """`PlatformParams` from `[layout]`/`[[wheel]]`, `[wheel_shape]` and `[platform]`, in the
    schema of `atlasjax simulate` (`atlasjax/cli/_config.py`, docs/config.md)."""
    from .cli._config import platform_from_dict as shared

    if "layout" not in cfg and "wheel" not in cfg:
        raise _config_error("the study needs a [layout] table (or [[wheel]] tables).")
    return shared(cfg)


def config_from_dict(cfg: dict, *, samples=None, chunk_size=None, seed=None) -> MonteCarloConfig:
    """Build a `MonteCarloConfig` from a parsed TOML dict (schema: docs/montecarlo.md).

    Tables: `[montecarlo]`; `[layout]` (or `[[wheel]]`), `[wheel_shape]` and `[platform]` in
    the schema of `atlasjax simulate`; `[drive]`, `[simulation]`, `[parameters.<path>]`.
    Keyword arguments override `[montecarlo]` (the command-line options).

    **Raises:** `ConfigError` naming the table and key for unknown keys or invalid values.
    """
    allowed_top = {"montecarlo", "platform", "drive", "simulation", "parameters", "layout"}
    allowed_top |= {"wheel", "wheel_shape"}
    _check_keys(cfg, allowed_top, "top level")
    m = dict(cfg.get("montecarlo", {}))
    _check_keys(m, _MC_KEYS, "montecarlo")
    params = platform_from_dict(cfg)
    n = params.num_wheels
    drive = dict(cfg.get("drive", {}))
    _check_keys(drive, _DRIVE_KEYS, "drive")
    w = np.asarray(drive.get("wheel_speeds", [0.1, 1.2, 0.9][:n] + [1.0] * max(0, n - 3)), float)
    if w.shape != (n,) or not np.all(np.isfinite(w)):
        raise _config_error(f"[drive] `wheel_speeds` needs {n} finite values, got {w.tolist()}.")
    sim = dict(cfg.get("simulation", {}))
    _check_keys(sim, _SIM_KEYS, "simulation")
    try:
        t1, dt = float(sim.get("t1", 1.0)), float(sim.get("dt", 1e-3))
        substeps = int(sim.get("substeps", 10))
    except (TypeError, ValueError) as e:
        raise _config_error(f"[simulation]: {e}") from e
    if not (t1 > 0 and dt > 0 and substeps >= 1 and math.isfinite(t1 + dt)):
        raise _config_error(
            f"[simulation] needs t1 > 0, dt > 0 and substeps >= 1; got t1={t1}, dt={dt}, "
            f"substeps={substeps}."
        )
    scenario = mc.Scenario(
        jnp.asarray(w), simulate=bool(sim.get("enabled", True)), t1=t1, dt=dt, substeps=substeps
    )
    table = cfg.get("parameters", {})
    if not isinstance(table, dict):
        raise _config_error("[parameters] must be a table of [parameters.<path>] tables.")
    spreads = []
    for path, spec in table.items():
        _check_keys(spec, _SPREAD_KEYS, f"parameters.{path}")
        try:
            spreads.append(
                mc.make_spread(
                    params,
                    path,
                    distribution=spec.get("distribution", "normal"),
                    absolute=spec.get("absolute"),
                    relative_pct=spec.get("relative_pct"),
                    truncate=float(spec.get("truncate", 3.0)),
                    shared=bool(spec.get("shared", False)),
                )
            )
        except ValueError as e:
            raise _config_error(f"[parameters.{path}]: {e}") from e
    try:
        model = mc.UncertaintyModel(params, tuple(spreads))
    except ValueError as e:
        raise _config_error(f"[parameters]: {e}") from e
    samples = int(m.get("samples", 1000) if samples is None else samples)
    chunk = int(m.get("chunk_size", 256) if chunk_size is None else chunk_size)
    seed = int(m.get("seed", 0) if seed is None else seed)
    devices = m.get("devices")
    if samples < 1 or chunk < 1:
        raise _config_error(f"`samples` and `chunk_size` must be >= 1, got {samples}, {chunk}.")
    if devices is not None and int(devices) < 1:
        raise _config_error(f"[montecarlo] `devices` must be >= 1, got {devices}.")
    return MonteCarloConfig(
        model=model,
        scenario=scenario,
        samples=samples,
        seed=seed,
        chunk_size=chunk,
        sensitivities=bool(m.get("sensitivities", True)),
        devices=None if devices is None else int(devices),
        description=cfg,
    )


def default_config(**overrides) -> MonteCarloConfig:
    """The built-in default study: the Atlas demonstrator with realistic tolerances."""
    return config_from_dict(default_config_dict(), **overrides)


# ----------------------------------------------------------------------------- execution
_AXIS = "samples"
_COMPILED: dict = {}


def _mesh(ndev: int):
    devs = jax.devices()
    if jax.process_count() == 1:
        devs = jax.local_devices()
    if ndev > len(devs):
        raise ValueError(f"`devices` = {ndev} but only {len(devs)} device(s) are available.")
    return jax.sharding.Mesh(np.array(devs[:ndev]), (_AXIS,))


#: Largest per-device batch on several XLA:CPU devices in one process (see `_cpu_safe_chunk`).
CPU_DEVICE_BATCH = int(os.environ.get("ATLASJAX_CPU_DEVICE_BATCH", "4"))


def _cpu_safe_chunk(chunk: int, ndev: int, mesh) -> int:
    """Cap the chunk on several CPU devices of one process.

    With jax/jaxlib 0.10.2, XLA:CPU deadlocks when several host devices of one process
    (`--xla_force_host_platform_device_count`) run the simulator concurrently with more
    than a few samples each (observed: 16 per device hangs in the matrix exponential of
    `discretise`, 4 per device runs). Real multi-device hosts (GPUs, one CPU device per
    process) are not capped. Override with the environment variable
    ATLASJAX_CPU_DEVICE_BATCH.
    """
    devs = list(mesh.devices.flat)
    local = [d for d in devs if d.process_index == jax.process_index()]
    if len(local) <= 1 or devs[0].platform != "cpu":
        return chunk
    cap = CPU_DEVICE_BATCH * ndev
    if chunk > cap:
        import warnings

        warnings.warn(
            f"chunk_size {chunk} capped at {cap} ({CPU_DEVICE_BATCH} per device): XLA:CPU can "
            "deadlock running several host devices of one process concurrently with larger "
            "batches (docs/montecarlo.md); results do not depend on the chunk size.",
            RuntimeWarning,
            stacklevel=3,
        )
        return cap
    return chunk


def _chunk_body(model, scenario, key_data, indices):
    key = jax.random.wrap_key_data(key_data)
    return mc.evaluate_batch(model, scenario, key, indices)


def _sens_body(model, scenario):
    return mc.nominal_sensitivities(model, scenario)


def _signature(*trees):
    leaves, treedef = jax.tree_util.tree_flatten(trees)
    return treedef, tuple((np.shape(x), np.asarray(x).dtype.str) for x in leaves)


def _global_indices(idx: np.ndarray, mesh):
    sharding = NamedSharding(mesh, P(_AXIS))
    return jax.make_array_from_callback(idx.shape, sharding, lambda s: idx[s])


def _prepare(model, scenario, key_data, mesh, chunk_pad, sensitivities):
    """Compiled chunk (and sensitivity) functions, compiled in parallel and cached."""
    dev_ids = tuple(d.id for d in mesh.devices.flat)
    sig = _signature(model, scenario)
    k_chunk = ("chunk", dev_ids, chunk_pad, sig)
    k_sens = ("sens", sig)
    todo = []
    if k_chunk not in _COMPILED:
        fn = jax.shard_map(
            _chunk_body,
            mesh=mesh,
            in_specs=(P(), P(), P(), P(_AXIS)),
            out_specs=P(_AXIS),
            # the simulator's scan carries start replicated and become per-sample: the
            # varying-manual-axes check would demand pcasts inside the core
            check_vma=False,
        )
        idx = _global_indices(np.zeros(chunk_pad, dtype=np.int64), mesh)
        todo.append((k_chunk, jax.jit(fn).lower(model, scenario, key_data, idx)))
    if sensitivities and k_sens not in _COMPILED:
        todo.append((k_sens, jax.jit(_sens_body).lower(model, scenario)))
    t0 = time.perf_counter()
    if len(todo) > 1:  # XLA compiles outside the GIL: overlap the two compilations
        with ThreadPoolExecutor(len(todo)) as ex:
            futs = [(k, ex.submit(low.compile)) for k, low in todo]
            for k, f in futs:
                _COMPILED[k] = f.result()
    else:
        for k, low in todo:
            _COMPILED[k] = low.compile()
    compile_s = time.perf_counter() - t0
    return _COMPILED[k_chunk], (_COMPILED[k_sens] if sensitivities else None), compile_s


def _to_host(x):
    if jax.process_count() > 1:
        from jax.experimental import multihost_utils

        return np.asarray(multihost_utils.process_allgather(x, tiled=True))
    return np.asarray(jax.device_get(x))


def fingerprint(config: MonteCarloConfig) -> str:
    """Hash of everything that defines the samples (not their count or the chunking)."""
    h = hashlib.sha256()
    leaves, treedef = jax.tree_util.tree_flatten((config.model, config.scenario))
    h.update(str(treedef).encode())
    for x in leaves:
        a = np.ascontiguousarray(np.asarray(x))
        h.update(a.dtype.str.encode() + str(a.shape).encode() + a.tobytes())
    h.update(str(int(config.seed)).encode())
    return h.hexdigest()[:16]


_FIELDS = ("index", "variates", "values", "metrics", "status", "sim_status", "kinematic_status")


def _write_npz_atomic(path: Path, **arrays):
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        np.savez(f, **arrays)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load_checkpoint(out_dir, config: MonteCarloConfig | None = None) -> dict:
    """Read the checkpoint parts of `out_dir` (deduplicated by sample index).

    **Returns:** dict of the `_FIELDS` arrays (sorted by index); empty arrays when none.
    **Raises:** `ConfigError` when the checkpoint belongs to a different study.
    """
    ck = Path(out_dir) / "checkpoint"
    meta = ck / "meta.json"
    parts = sorted(ck.glob("part_*.npz")) if ck.is_dir() else []
    if config is not None and meta.is_file():
        fp = json.loads(meta.read_text()).get("fingerprint")
        if fp != fingerprint(config):
            raise _config_error(
                f"{ck} holds a checkpoint of a different study (fingerprint {fp}, this "
                f"study {fingerprint(config)}): use another --out or drop --resume."
            )
    data = {k: [] for k in _FIELDS}
    for p in parts:
        with np.load(p) as z:
            for k in _FIELDS:
                data[k].append(z[k])
    if not parts:
        return {}
    out = {k: np.concatenate(v, 0) for k, v in data.items()}
    _, first = np.unique(out["index"], return_index=True)  # sorted unique indices
    return {k: v[first] for k, v in out.items()}


@dataclass
class MonteCarloResult:
    """Per-sample outputs (sorted by sample index) and the summary of a run."""

    index: np.ndarray
    variates: np.ndarray
    values: np.ndarray
    metrics: np.ndarray
    status: np.ndarray
    sim_status: np.ndarray
    kinematic_status: np.ndarray
    draw_names: list
    parameter_names: list
    metric_names: list
    summary: dict
    complete: bool

    def metric(self, name: str) -> np.ndarray:
        return self.metrics[:, self.metric_names.index(name)]

    def parameter(self, name: str) -> np.ndarray:
        return self.values[:, self.parameter_names.index(name)]


class StopRun(Exception):
    """Raise from an `on_chunk` callback to stop a run after a checkpoint (as a kill would)."""


def run_montecarlo(
    config: MonteCarloConfig,
    out_dir=None,
    *,
    resume: bool = False,
    progress: bool = True,
    on_chunk=None,
    write_files: bool = True,
) -> MonteCarloResult:
    """Run a Monte Carlo study (see the module docstring).

    **Arguments:**

    - `config`: `MonteCarloConfig`.
    - `out_dir`: output folder (checkpoints and outputs); None keeps everything in memory.
    - `resume`: continue from the checkpoint in `out_dir` (same study, any chunk size).
    - `progress`: show a tqdm progress bar (stderr).
    - `on_chunk(done, total)`: called after each checkpointed chunk; raising `StopRun`
      there stops the run (the result then has `complete = False`).
    - `write_files`: write samples.npz/.csv, summary.json and the PNGs when complete.

    **Returns:** `MonteCarloResult`.
    """
    from tqdm import tqdm

    t_start = time.perf_counter()
    model, scenario = config.model, config.scenario
    names = list(mc.metric_names(scenario))
    ndev = config.devices or (
        len(jax.devices()) if jax.process_count() > 1 else jax.local_device_count()
    )
    mesh = _mesh(ndev)
    chunk = _cpu_safe_chunk(int(config.chunk_size), ndev, mesh)
    chunk_pad = -(-chunk // ndev) * ndev
    host = jax.process_index() == 0
    # replicated inputs as host arrays: valid on one or many processes
    model_h = jax.tree_util.tree_map(np.asarray, model)
    scen_h = jax.tree_util.tree_map(np.asarray, scenario)
    key_data = np.asarray(jax.random.key_data(jax.random.key(int(config.seed))))

    ck = None
    done = {}
    if out_dir is not None:
        ck = Path(out_dir) / "checkpoint"
        if host:
            ck.mkdir(parents=True, exist_ok=True)
            if resume:
                done = load_checkpoint(out_dir, config)
            else:
                for p in list(ck.glob("part_*.npz")) + list(ck.glob("*.tmp")):
                    p.unlink()
            (ck / "meta.json").write_text(
                json.dumps({"fingerprint": fingerprint(config), "seed": config.seed}) + "\n"
            )
    mask = np.zeros(config.samples, dtype=bool)
    if done:
        keep = done["index"] < config.samples
        done = {k: v[keep] for k, v in done.items()}
        mask[done["index"]] = True
    if jax.process_count() > 1:
        from jax.experimental import multihost_utils

        mask = np.asarray(multihost_utils.broadcast_one_to_all(mask))
    todo = np.nonzero(~mask)[0].astype(np.int64)
    n_parts = 0  # next part number: one past the largest existing one
    if ck is not None and host:
        nums = [int(p.stem.split("_")[1]) for p in ck.glob("part_*.npz")]
        n_parts = max(nums) + 1 if nums else 0

    chunk_fn, sens_fn, compile_s = _prepare(
        model_h, scen_h, key_data, mesh, chunk_pad, config.sensitivities
    )
    collected = {k: [done[k]] for k in _FIELDS} if done else {k: [] for k in _FIELDS}
    bar = tqdm(
        total=config.samples,
        initial=int(mask.sum()),
        unit="sample",
        disable=not (progress and host),
        desc="montecarlo",
        dynamic_ncols=True,
    )
    t_run = time.perf_counter()
    evaluated = 0
    complete = True
    try:
        for start in range(0, len(todo), chunk):
            idx = todo[start : start + chunk]
            m = len(idx)
            padded = np.concatenate([idx, np.full(chunk_pad - m, idx[-1], np.int64)])
            out = chunk_fn(model_h, scen_h, key_data, _global_indices(padded, mesh))
            res = {k: _to_host(getattr(out, k))[:m] for k in _FIELDS}
            for k in _FIELDS:
                collected[k].append(res[k])
            if ck is not None and host:
                _write_npz_atomic(ck / f"part_{n_parts:06d}.npz", **res)
                n_parts += 1
            evaluated += m
            bar.update(m)
            if on_chunk is not None:
                on_chunk(int(mask.sum()) + evaluated, config.samples)
    except StopRun:
        complete = False
    finally:
        bar.close()
    run_s = time.perf_counter() - t_run

    if collected["index"]:
        allr = {k: np.concatenate(v, 0) for k, v in collected.items()}
        order = np.argsort(allr["index"], kind="stable")
        allr = {k: v[order] for k, v in allr.items()}
    else:
        D, Pn = model.num_draws, len(model.parameter_names())
        allr = dict(
            index=np.zeros(0, np.int64),
            variates=np.zeros((0, D)),
            values=np.zeros((0, Pn)),
            metrics=np.zeros((0, len(names))),
            status=np.zeros(0, np.int32),
            sim_status=np.zeros(0, np.int32),
            kinematic_status=np.zeros(0, np.int32),
        )
    sens = None
    if complete and sens_fn is not None:
        m0, st0, contrib = sens_fn(model_h, scen_h)
        sens = (np.asarray(m0), int(st0), np.asarray(contrib))
    timing = dict(
        compile_s=compile_s,
        run_s=run_s,
        evaluated=evaluated,
        samples_per_s=evaluated / run_s if run_s > 0 and evaluated else None,
        wall_s=time.perf_counter() - t_start,
        devices=ndev,
        processes=jax.process_count(),
        chunk_size=chunk,
        padded_chunk=chunk_pad,
    )
    result = MonteCarloResult(
        **allr,
        draw_names=model.draw_names(),
        parameter_names=model.parameter_names(),
        metric_names=names,
        summary={},
        complete=complete,
    )
    result.summary = summarize(result, config, sens, timing)
    if complete and out_dir is not None and write_files and host:
        write_outputs(result, out_dir)
    return result


# ----------------------------------------------------------------------------- summary
QUANTILES = (1, 5, 25, 50, 75, 95, 99)
MAX_LISTED_FAILURES = 100


def _f(x):
    x = float(x)
    return x if math.isfinite(x) else None


def summarize(result: MonteCarloResult, config: MonteCarloConfig, sens, timing) -> dict:
    """The summary.json content: quantiles, failures, importance, timing."""
    ok = result.status == 0
    n = len(result.index)
    metrics = {}
    for j, name in enumerate(result.metric_names):
        v = result.metrics[ok, j]
        v = v[np.isfinite(v)]
        if len(v) == 0:
            metrics[name] = {"count": 0}
            continue
        q = np.percentile(v, QUANTILES)
        metrics[name] = {
            "count": int(len(v)),
            "mean": _f(np.mean(v)),
            "std": _f(np.std(v, ddof=1)) if len(v) > 1 else None,
            "min": _f(np.min(v)),
            "max": _f(np.max(v)),
            "quantiles": {f"{p}%": _f(x) for p, x in zip(QUANTILES, q)},
        }
    # failures
    bad = np.nonzero(~ok)[0]
    by_status = {}
    for code in np.unique(result.status[bad]):
        by_status[str(int(code))] = {
            "count": int(np.sum(result.status == code)),
            "message": mc.status_message(code),
        }
    members = [
        {
            "index": int(result.index[i]),
            "status": int(result.status[i]),
            "message": mc.status_message(result.status[i]),
            "sim_status": int(result.sim_status[i]),
            "kinematic_status": int(result.kinematic_status[i]),
            "parameters": {
                p: _f(result.values[i, k]) for k, p in enumerate(result.parameter_names)
            },
        }
        for i in bad[:MAX_LISTED_FAILURES]
    ]
    failures = {
        "count": int(len(bad)),
        "fraction": _f(len(bad) / n) if n else None,
        "by_status": by_status,
        "members": members,
        "listed": len(members),
    }
    # importance: Spearman on the standard variates (monotone in the parameter values),
    # gradient contributions G·std(u) from the nominal
    rho = mc.spearman(result.variates[ok], result.metrics[ok]) if result.variates.size else None
    importance, by_param, predicted = {}, {}, {}
    nominal = None
    if sens is not None:
        m0, st0, contrib = sens
        nominal = {
            "status": st0,
            "message": mc.status_message(st0),
            "metrics": {k: _f(v) for k, v in zip(result.metric_names, m0)},
        }
    spreads = config.model.spreads
    owner = []
    for s in spreads:
        owner += [s.path] * s.num_draws
    for j, name in enumerate(result.metric_names):
        rows = []
        for d, dname in enumerate(result.draw_names):
            row = {"parameter": dname}
            row["spearman"] = _f(rho[d, j]) if rho is not None and ok.sum() >= 3 else None
            if sens is not None:
                row["gradient_std"] = _f(sens[2][j, d])
            rows.append(row)

        def key(r):
            g = r.get("gradient_std")
            s = r.get("spearman")
            return -(abs(g) if g is not None else abs(s) if s is not None else 0.0)

        importance[name] = sorted(rows, key=key)
        agg = {}
        for s in spreads:
            ids = [d for d, o in enumerate(owner) if o == s.path]
            entry = {}
            if rho is not None and ids:
                r = [abs(rho[d, j]) for d in ids if np.isfinite(rho[d, j])]
                entry["max_abs_spearman"] = _f(max(r)) if r else None
            if sens is not None and ids:
                entry["gradient_std"] = _f(np.sqrt(np.sum(sens[2][j, ids] ** 2)))
            agg[s.path] = entry
        by_param[name] = agg
        if sens is not None:
            predicted[name] = _f(np.sqrt(np.sum(sens[2][j] ** 2)))
    return {
        "samples_requested": int(config.samples),
        "samples_completed": int(n),
        "complete": bool(result.complete),
        "seed": int(config.seed),
        "fingerprint": fingerprint(config),
        "metric_names": list(result.metric_names),
        "parameter_names": list(result.parameter_names),
        "parameters": {
            s.path: {
                "distribution": s.distribution,
                "scale": [float(x) for x in np.asarray(s.scale)],
                "shared": s.shared,
                "truncate": float(s.truncate) if s.distribution == "truncated_normal" else None,
                "unit": mc.PARAMETER_PATHS[s.path],
                "nominal": [
                    float(x) for x in np.asarray(mc.nominal_value(config.model.nominal, s.path))
                ],
            }
            for s in spreads
        },
        "nominal": nominal,
        "metrics": metrics,
        "failures": failures,
        "importance": importance,
        "importance_by_parameter": by_param,
        "gradient_predicted_std": predicted if sens is not None else None,
        "timing": timing,
        "config": config.description,
    }


# ----------------------------------------------------------------------------- files
def write_outputs(result: MonteCarloResult, out_dir) -> dict:
    """Write samples.npz, samples.csv, summary.json, histograms.png and scatter.png."""
    from .cli._output import dump_json

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    np.savez(
        out / "samples.npz",
        index=result.index,
        status=result.status,
        sim_status=result.sim_status,
        kinematic_status=result.kinematic_status,
        variates=result.variates,
        values=result.values,
        metrics=result.metrics,
        draw_names=np.array(result.draw_names),
        parameter_names=np.array(result.parameter_names),
        metric_names=np.array(result.metric_names),
    )
    with open(out / "samples.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(
            ["index", "status", "sim_status", "kinematic_status"]
            + list(result.parameter_names)
            + list(result.metric_names)
        )
        for i in range(len(result.index)):
            w.writerow(
                [int(result.index[i]), int(result.status[i]), int(result.sim_status[i])]
                + [int(result.kinematic_status[i])]
                + [f"{v:.17g}" for v in result.values[i]]
                + [f"{v:.17g}" for v in result.metrics[i]]
            )
    dump_json(result.summary, out / "summary.json")
    files = {
        "samples_npz": str(out / "samples.npz"),
        "samples_csv": str(out / "samples.csv"),
        "summary_json": str(out / "summary.json"),
    }
    files.update(plot_outputs(result, out))
    return files


def plot_outputs(result: MonteCarloResult, out: Path) -> dict:
    """Histograms of every metric and scatter plots of each metric against its most
    important parameters (matplotlib, Agg backend)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = result.status == 0
    names = [
        (j, m)
        for j, m in enumerate(result.metric_names)
        if ok.sum() > 1 and np.ptp(result.metrics[ok, j]) > 0
    ]
    files = {}
    if not names:
        return files
    nominal = (result.summary.get("nominal") or {}).get("metrics", {})
    cols = 3
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 3 * rows), squeeze=False)
    for ax, (j, m) in zip(axes.flat, names):
        v = result.metrics[ok, j]
        ax.hist(v, bins=min(50, max(10, int(np.sqrt(len(v))))), color="C0", alpha=0.8)
        q = result.summary["metrics"][m]["quantiles"]
        for p, ls in (("5%", ":"), ("50%", "-"), ("95%", ":")):
            if q.get(p) is not None:
                ax.axvline(q[p], color="k", ls=ls, lw=1)
        if nominal.get(m) is not None:
            ax.axvline(nominal[m], color="C3", lw=1.5, label="nominal")
            ax.legend(fontsize=7)
        ax.set_title(m, fontsize=9)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(names) :]:
        ax.axis("off")
    fig.suptitle(f"Monte Carlo, {int(ok.sum())} successful samples (5/50/95 % lines)")
    fig.tight_layout()
    fig.savefig(out / "histograms.png", dpi=90)
    plt.close(fig)
    files["histograms_png"] = str(out / "histograms.png")

    top = 3
    fig, axes = plt.subplots(len(names), top, figsize=(4 * top, 2.8 * len(names)), squeeze=False)
    draw_to_param = _draw_columns(result)
    for r, (j, m) in enumerate(names):
        ranked = [row["parameter"] for row in result.summary["importance"][m]][:top]
        for c in range(top):
            ax = axes[r, c]
            if c >= len(ranked):
                ax.axis("off")
                continue
            col = draw_to_param[ranked[c]]
            ax.scatter(result.values[ok, col], result.metrics[ok, j], s=4, alpha=0.5)
            ax.set_xlabel(result.parameter_names[col], fontsize=8)
            ax.set_ylabel(m, fontsize=8)
            ax.tick_params(labelsize=7)
    fig.tight_layout()
    fig.savefig(out / "scatter.png", dpi=80)
    plt.close(fig)
    files["scatter_png"] = str(out / "scatter.png")
    return files


def _draw_columns(result):
    """Map each draw name to a parameter-value column (the first one for shared draws)."""
    out = {}
    for d in result.draw_names:
        if d in result.parameter_names:
            out[d] = result.parameter_names.index(d)
        else:  # shared draw of a vector parameter: its first coordinate
            out[d] = result.parameter_names.index(f"{d}[0]")
    return out


__all__ = [
    "MonteCarloConfig",
    "MonteCarloResult",
    "StopRun",
    "config_from_dict",
    "default_config",
    "default_config_dict",
    "load_checkpoint",
    "run_montecarlo",
]
