"""The objects of a Monte Carlo study: its definition (`MonteCarloConfig`), its outputs
(`MonteCarloResult`) and the fingerprint that ties a checkpoint to its study. `run`,
`summary` and `outputs` read them; none of them imports another."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import jax
import numpy as np

from . import model as mc


@dataclass
class MonteCarloConfig:
    """A complete Monte Carlo study.

    - `model`: `UncertaintyModel` (nominal platform + spreads); `scenario`: `Scenario`.
    - `samples`, `seed`, `chunk_size`: sample count, PRNG seed, samples per chunk.
    - `sensitivities`: compute gradient-based sensitivities at the nominal.
    - `devices`: number of devices to shard each chunk over (None: all devices).
    - `description`: the parsed configuration, echoed in summary.json.
    - `checks`: the pre-run estimate and the roller-pass resolution (`_limits.py`),
      echoed in summary.json.
    """

    model: mc.UncertaintyModel
    scenario: mc.Scenario
    samples: int = 1000
    seed: int = 0
    chunk_size: int = 256
    sensitivities: bool = True
    devices: int | None = None
    description: dict = field(default_factory=dict)
    checks: dict = field(default_factory=dict)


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
    #: per sample, the drawn coordinate furthest out (`model.furthest_parameters`): its index
    #: in `parameter_names` (−1: none has a tolerance) and its z in σ of its law
    furthest: np.ndarray | None = None
    furthest_z: np.ndarray | None = None
    #: listed unstable members: sample index → the spread paths that, set back alone to
    #: their nominal, make the part's vibration model stable (`model.stable_when_reset`)
    stable_when_reset: dict | None = None

    def metric(self, name: str) -> np.ndarray:
        return self.metrics[:, self.metric_names.index(name)]

    def parameter(self, name: str) -> np.ndarray:
        return self.values[:, self.parameter_names.index(name)]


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
