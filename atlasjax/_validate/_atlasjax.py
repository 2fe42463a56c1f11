"""The atlasjax side of the validation: one simulation per case and profile."""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np

from .._params import PlatformParams
from .._simulate import constant_speed_drive, simulate


class AtlasjaxRun(NamedTuple):
    """Time series of one atlasjax simulation (sampled every `dt`): `t` (T,) [s],
    `displacement` (T, 3) ΔR [m], `omega` (T, 3) the sphere's rate [rad/s] (the rolling rate
    `Trajectory.Omega_rolling` when the simulator has it, else J ω), `omega_kinematic`
    (T, 3) J ω [rad/s], `rolling` whether `omega` is the rolling rate, `wall_s`,
    `normal_forces` (T, wheels) the contact normal forces [N] (None where not saved)."""

    t: np.ndarray
    displacement: np.ndarray
    omega: np.ndarray
    omega_kinematic: np.ndarray
    rolling: bool
    wall_s: float
    normal_forces: np.ndarray | None = None


def run_atlasjax(
    params: PlatformParams, wheel_speeds, wheel_angles0, t_end: float, dt: float
) -> AtlasjaxRun:
    """`simulate` at constant speeds from `wheel_angles0`, one macro step per fine step (so
    the samples resolve the gap-centre cusp like MuJoCo's steps)."""
    drive = constant_speed_drive(
        np.asarray(wheel_speeds, dtype=float), wheel_angles0=np.asarray(wheel_angles0)
    )
    t0 = time.perf_counter()
    res = simulate(params, drive, float(t_end), dt=float(dt), substeps=1, recurrence="blocked")
    tr = res.trajectory
    x = np.asarray(tr.displacement)
    wall = time.perf_counter() - t0
    om_k = np.asarray(tr.Omega)
    rolling = hasattr(tr, "Omega_rolling")
    om = np.asarray(tr.Omega_rolling) if rolling else om_k
    nf = np.asarray(tr.normal_forces) if hasattr(tr, "normal_forces") else None
    return AtlasjaxRun(np.asarray(tr.ts), x, om, om_k, rolling, wall, nf)
