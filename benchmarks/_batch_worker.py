"""One process of the whole-machine batch benchmark (`benchmarks/simulation.py`).

`python -m benchmarks._batch_worker --coordinator HOST:PORT --num-processes P
--process-id I --t1 T --json FILE` joins a `jax.distributed` cluster of P processes (one
CPU device each, gloo collectives), evaluates the benchmark's batch of differing members
sharded over the global 1-D mesh (`shard_map`: each device runs `lax.map(simulate,
batch_size=BATCH_CHUNK)` over its slice, no communication), and times it: every timed
call starts after a barrier of all processes and ends when all of them have their shard
(a second barrier). Process 0 writes the timings and the gathered peaks to FILE.

This is JAX's own multi-process machinery, the path the Monte Carlo runner uses across
hosts (docs/montecarlo.md); on one host it puts one process on each core, which a single
simulation (sequential in time) cannot use. One process with several forced host devices
is not an option with jaxlib 0.10.2 (XLA:CPU deadlocks, benchmarks/README.md).
"""

from __future__ import annotations

import argparse
import json
import os
import time

os.environ.setdefault("JAX_PLATFORMS", "cpu")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks._batch_worker")
    ap.add_argument("--coordinator", required=True)
    ap.add_argument("--num-processes", type=int, required=True)
    ap.add_argument("--process-id", type=int, required=True)
    ap.add_argument("--t1", type=float, required=True)
    ap.add_argument("--dt", type=float, default=1e-3)
    ap.add_argument("--substeps", type=int, default=10)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--chunk", type=int, default=None)
    ap.add_argument("--json", required=True)
    a = ap.parse_args(argv)

    import jax

    jax.config.update("jax_enable_x64", True)
    jax.config.update("jax_cpu_collectives_implementation", "gloo")
    jax.distributed.initialize(a.coordinator, a.num_processes, a.process_id)

    import numpy as np
    from jax.experimental import multihost_utils
    from jax.sharding import NamedSharding
    from jax.sharding import PartitionSpec as P

    from .simulation import BATCH_CHUNK, _peak, batch_thetas, member_fn, prototype_params

    member = member_fn(prototype_params("thesis"), a.t1, a.dt, a.substeps)
    thetas = batch_thetas()
    mesh = jax.sharding.Mesh(np.array(jax.devices()), ("members",))
    sharding = NamedSharding(mesh, P("members"))
    th = jax.make_array_from_callback(thetas.shape, sharding, lambda idx: thetas[idx])

    def local(ths):
        return jax.lax.map(lambda t: _peak(member(t)), ths, batch_size=a.chunk or BATCH_CHUNK)

    fn = jax.shard_map(
        local,
        mesh=mesh,
        in_specs=P("members"),
        out_specs=P("members"),
        check_vma=False,  # scan carries start replicated and become per-member
    )
    t0 = time.perf_counter()
    compiled = jax.jit(fn).lower(th).compile()
    compile_s = time.perf_counter() - t0
    out = jax.block_until_ready(compiled(th))  # warm-up
    runs = []
    for _ in range(max(1, a.rounds)):
        multihost_utils.sync_global_devices("start")
        t0 = time.perf_counter()
        out = jax.block_until_ready(compiled(th))
        multihost_utils.sync_global_devices("done")
        runs.append(time.perf_counter() - t0)
    peaks = [np.asarray(multihost_utils.process_allgather(x, tiled=True)) for x in out]
    if jax.process_index() == 0:
        rec = dict(
            processes=jax.process_count(),
            devices=jax.device_count(),
            members=int(thetas.shape[0]),
            compile_s=compile_s,
            runs_s=runs,
            run_s=min(runs),
            peak_displacement_m=peaks[0].tolist(),
            peak_elastic_m=peaks[1].tolist(),
            status=peaks[2].tolist(),
        )
        with open(a.json, "w") as f:
            json.dump(rec, f)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
