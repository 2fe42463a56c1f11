"""Monte Carlo execution: chunks, devices, hosts, checkpoints, outputs (the I/O layer over
the pure core `model.py`; see docs/montecarlo.md).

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

import io
import json
import os
import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import jax
import jaxlib
import numpy as np
from jax.sharding import NamedSharding
from jax.sharding import PartitionSpec as P

from .._errors import ConfigError
from .._io.output import write_atomic
from .._xla_workaround import affected
from . import model as mc
from .outputs import write_outputs
from .study import MonteCarloConfig, MonteCarloResult, fingerprint
from .summary import MAX_LISTED_FAILURES, summarize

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
#: Largest batch of simulating samples on one XLA:CPU device of an affected jaxlib.
CPU_SIM_BATCH = int(os.environ.get("ATLASJAX_CPU_SIM_BATCH", "256"))


def _cpu_safe_chunk(chunk: int, ndev: int, mesh, simulate: bool = True) -> int:
    """Cap the chunk where XLA:CPU is known to deadlock (docs/montecarlo.md, "Devices").

    - Several host devices of one process (`--xla_force_host_platform_device_count`) running
      the simulator concurrently with more than a few samples each (observed with jaxlib
      0.10.2: 16 per device hangs, 4 per device runs): capped at `CPU_DEVICE_BATCH` per device
      (environment variable ATLASJAX_CPU_DEVICE_BATCH).
    - One CPU device of an affected jaxlib (`atlasjax._xla_workaround.affected`) simulating
      more than `CPU_SIM_BATCH` samples per chunk: the per-member model set-up's batched
      solves then exceed the size at which jaxlib splits a LAPACK call across XLA's thread
      pool, and two such calls at once wait for each other for ever (observed with the
      default study, jaxlib 0.10.2: chunks of 1024 hung in 8 of 10 runs, and in 2 of 4 runs
      with the former block-exponential discretisation, the main thread in
      `BlockUntilReady`, two pool threads in `lapack_dtrsm_ffi` → `ParallelBatchMap` →
      `BlockingCounter::Wait`; chunks of 256 ran every time). Capped at `CPU_SIM_BATCH`
      (environment variable ATLASJAX_CPU_SIM_BATCH).

    GPUs and one CPU device per process (several processes) are otherwise not capped; the
    results do not depend on the chunk size (tested).
    """
    devs = list(mesh.devices.flat)
    local = [d for d in devs if d.process_index == jax.process_index()]
    if devs[0].platform != "cpu":
        return chunk
    if len(local) <= 1:
        if not (simulate and affected(jaxlib.__version__)) or chunk <= CPU_SIM_BATCH * ndev:
            return chunk
        cap, why = (
            CPU_SIM_BATCH * ndev,
            (
                f"jaxlib {jaxlib.__version__} can deadlock in batched LAPACK calls of more "
                f"than about {CPU_SIM_BATCH} simulating samples on one CPU device"
            ),
        )
    else:
        cap = CPU_DEVICE_BATCH * ndev
        if chunk <= cap:
            return chunk
        why = (
            "XLA:CPU can deadlock running several host devices of one process concurrently "
            f"with more than {CPU_DEVICE_BATCH} samples per device"
        )
    warnings.warn(
        f"chunk_size {chunk} capped at {cap}: {why} (docs/montecarlo.md); results do not "
        "depend on the chunk size.",
        RuntimeWarning,
        stacklevel=3,
    )
    return cap


#: `stable_when_reset` over a padded batch of parts (one compilation per study structure)
_RESET = jax.jit(jax.vmap(mc.stable_when_reset, in_axes=(None, 0)))


def _stable_when_reset(model, allr) -> dict:
    """For the listed unstable members (the first `MAX_LISTED_FAILURES` failures): sample
    index → the spread paths that, set back alone to their nominal, make the part stable."""
    failed = np.nonzero(allr["status"] != 0)[0][:MAX_LISTED_FAILURES]
    idx = failed[allr["status"][failed] == mc.STATUS_SIM_UNSTABLE]
    if len(idx) == 0 or not model.spreads:
        return {}
    U = np.zeros((MAX_LISTED_FAILURES, model.num_draws))
    U[: len(idx)] = allr["variates"][idx]
    flags = np.asarray(_RESET(model, U))[: len(idx)]
    paths = [s.path for s in model.spreads]
    return {
        int(allr["index"][i]): [p for p, f in zip(paths, row) if f] for i, row in zip(idx, flags)
    }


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


_FIELDS = ("index", "variates", "values", "metrics", "status", "sim_status", "kinematic_status")


def _write_npz_atomic(path: Path, **arrays):
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    write_atomic(path, buf.getvalue())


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
            raise ConfigError(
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
    chunk = _cpu_safe_chunk(int(config.chunk_size), ndev, mesh, bool(scenario.simulate))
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
    furthest, furthest_z = mc.furthest_parameters(model, allr["values"])
    reset = _stable_when_reset(model_h, allr) if scenario.simulate else {}
    result = MonteCarloResult(
        **allr,
        draw_names=model.draw_names(),
        parameter_names=model.parameter_names(),
        metric_names=names,
        summary={},
        complete=complete,
        furthest=furthest,
        furthest_z=furthest_z,
        stable_when_reset=reset,
    )
    result.summary = summarize(result, config, sens, timing)
    if complete and out_dir is not None and write_files and host:
        write_outputs(result, out_dir)
    return result
