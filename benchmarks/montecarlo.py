"""Monte Carlo cases: throughput of the default study, and 1 → 2 device scaling.

The study is the built-in default (`atlasjax montecarlo`): the Atlas demonstrator, coupled
model, 1 s simulated per sample, eleven toleranced parameters. Sensitivities are off (they
are a one-off cost per run, not per sample).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from ._common import Case
from .targets import TARGETS

#: chunk of the scaling case: 4 samples per device on 2 devices (see `_cpu_safe_chunk`)
CHUNK_2DEV = 8


def _run(samples: int, devices=None, chunk_size=None, worst_phase=False) -> dict:
    from atlasjax.montecarlo import config_from_dict, default_config_dict, run_montecarlo

    d = default_config_dict()
    if worst_phase:  # the steady-state metric instead of the 1-s simulation
        d["montecarlo"]["simulate"] = False
        d["montecarlo"]["worst_phase"] = True
    cfg = config_from_dict(d, samples=samples, chunk_size=chunk_size)
    cfg.sensitivities = False
    cfg.devices = devices
    res = run_montecarlo(cfg, None, progress=False)
    t = res.summary["timing"]
    return dict(
        samples=samples,
        fine_steps_per_sample=int(round(cfg.scenario.t1 / cfg.scenario.dt)),
        devices=t["devices"],
        compile_s=t["compile_s"],
        run_s=t["run_s"],
        samples_per_s=t["samples_per_s"],
        failures=res.summary["failures"]["count"],
    )


#: the Monte Carlo target: `size` samples of the default study within `value` minutes
STUDY = TARGETS["montecarlo_default_study"]


def run(quick: bool) -> list[Case]:
    n = 1000 if quick else 100_000
    r = _run(n)
    minutes = STUDY.size / r["samples_per_s"] / 60.0
    return [
        Case(
            "montecarlo",
            f"default study, {STUDY.size:.0e} samples (extrapolated from {n})",
            f"{n} samples measured, chunk 256, {r['devices']} device(s); the run time for "
            f"{STUDY.size:.0e} samples extrapolated linearly from their rate",
            f"{minutes:.2f} min extrapolated",
            f"measured {r['run_s']:.1f} s for {n}",
            minutes,
            **STUDY.fields(),
            note=f"extrapolated (x{STUDY.size // n}) from the measured rate "
            f"{r['samples_per_s']:.1f} samples/s; compile {r['compile_s']:.1f} s not included",
            extra=dict(r, extrapolated_min=minutes),
        ),
        Case(
            "montecarlo",
            "default study throughput",
            f"{n} samples, chunk 256, {r['devices']} device(s)",
            f"{r['samples_per_s']:.1f} samples/s (run {r['run_s']:.1f} s)",
            f"compile {r['compile_s']:.1f} s",
            r["samples_per_s"],
            unit="samples/s",
            note=f"{r['failures']} failed members",
            extra=r,
        ),
        _worst_phase_case(n // 4, r),
    ]


def _worst_phase_case(n: int, sim: dict) -> Case:
    """The default study with `[montecarlo] worst_phase = true, simulate = false`: each part's
    worst steady-state vibration over every roller phase (independent of horizon and initial
    phases) instead of a 1-s run from one phase; information beside the target row."""
    r = _run(n, worst_phase=True)
    minutes = STUDY.size / r["samples_per_s"] / 60.0
    return Case(
        "montecarlo",
        f"default study with the worst-phase metric, {STUDY.size:.0e} samples (information)",
        f"{n} samples measured, chunk 256; worst_phase = true, simulate = false; extrapolated "
        "linearly as above",
        f"{minutes:.2f} min extrapolated ({r['samples_per_s']:.1f} samples/s)",
        f"the simulated study {STUDY.size / sim['samples_per_s'] / 60.0:.2f} min",
        minutes,
        unit="min",
        note=f"compile {r['compile_s']:.1f} s not included; {r['failures']} failed members; "
        "another metric than the target row's (the worst over the phase torus, not one run)",
        extra=dict(r, extrapolated_min=minutes),
    )


def scaling(quick: bool) -> list[Case]:
    n = 512 if quick else 4096
    env = dict(os.environ)
    env["XLA_FLAGS"] = (
        env.get("XLA_FLAGS", "")
        + " --xla_force_host_platform_device_count=2 --xla_cpu_multi_thread_eigen=false"
    ).strip()
    env["OPENBLAS_NUM_THREADS"] = "1"
    env["JAX_PLATFORMS"] = "cpu"
    root = Path(__file__).resolve().parents[1]
    proc = subprocess.run(
        [sys.executable, "-m", "benchmarks.montecarlo", str(n)],
        env=env,
        cwd=root,
        capture_output=True,
        text=True,
        timeout=300 if quick else 900,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"scaling subprocess failed: {proc.stderr[-2000:]}")
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    one, two = out["1"], out["2"]
    cores = os.cpu_count()
    return [
        Case(
            "montecarlo",
            "scaling 1 -> 2 host devices",
            f"{n} samples, chunk {CHUNK_2DEV} on both sides, subprocess with 2 forced "
            f"host devices, {cores} cores",
            f"2 dev {two['samples_per_s']:.1f} samples/s",
            f"1 dev {one['samples_per_s']:.1f} samples/s",
            two["samples_per_s"] / one["samples_per_s"],
            note="speed-up at equal chunks; small chunk because of an XLA:CPU multi-device "
            "deadlock at larger ones (docs/montecarlo.md)",
            extra=out,
        )
    ]


if __name__ == "__main__":  # the scaling child: python -m benchmarks.montecarlo N
    import jax

    samples = int(sys.argv[1])
    assert jax.local_device_count() >= 2, "needs --xla_force_host_platform_device_count=2"
    res = {str(d): _run(samples, devices=d, chunk_size=CHUNK_2DEV) for d in (1, 2)}
    print(json.dumps(res))
