"""The MuJoCo side of the validation: build the roller-level model, settle it, drive it.

MuJoCo is imported lazily (it is an optional dependency, extra `mujoco`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .._export.mjcf import to_mjcf_with_info
from .._kinematics import jacobian
from .._params import PlatformParams
from .._profiles import variant


def import_mujoco():
    """`import mujoco` with a clear message when the optional dependency is missing."""
    try:
        import mujoco
    except ImportError as e:  # pragma: no cover - exercised only without the extra
        raise ImportError(
            "the MuJoCo comparison needs the `mujoco` package: pip install 'atlasjax[mujoco]'"
        ) from e
    return mujoco


class MujocoRun(NamedTuple):
    """Time series of one MuJoCo run (SI units; samples every `stride` steps).

    - `t` (T,) [s]; `position` (T, 3) sphere-centre position minus the static equilibrium
      position `equilibrium` [m]; `omega` (T, 3) sphere angular velocity, world frame [rad/s];
      `wheel_angles`, `wheel_speeds` (T, wheels) [rad], [rad/s].
    - `equilibrium` (3,): the sphere centre settled with every wheel on a roller middle [m]
      (the static penetration of the soft contact, subtracted from `position`).
    - `penetration` (wheels,): contact penetration at that equilibrium [m].
    - `steps`, `wall_s`: MuJoCo steps and wall time of the driven run.
    - `contact_fraction` (wheels,): share of the samples in which wheel i touches the sphere
      (at least one sphere-roller contact with a positive normal force); below 1 the sphere
      lifted off that wheel.
    - `settle_speed`: the sphere centre's speed at the end of the settle [m/s].
    - `normal_forces` (T, wheels): the sum of each wheel's sphere-roller normal forces [N]
      (0 where it does not touch).
    """

    t: np.ndarray
    position: np.ndarray
    omega: np.ndarray
    wheel_angles: np.ndarray
    wheel_speeds: np.ndarray
    equilibrium: np.ndarray
    penetration: np.ndarray
    steps: int
    wall_s: float
    contact_fraction: np.ndarray | None = None
    settle_speed: float | None = None
    normal_forces: np.ndarray | None = None


def _hinge_adr(mujoco, model, name):
    j = model.joint(name).id
    return int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j])


class _Envelope:
    """Per wheel, only the roller under the contact line may touch the sphere: the roller
    whose middle ψₖ is nearest to the wheel angle θ (on a roller that roller, in a gap the
    one with the nearer corner: the support of the rigid envelope r_w(θ)). The wheel's other
    pairs get a negative margin (`pair_margin`), which no distance reaches, so that each
    wheel is one spring on the envelope, the contact of eq. 3.41.

    The support changes hands at the gap centre, where the envelope has its cusp; a step
    that contains that instant is split there (`step`), so that the switch is exact in time:
    switched a fraction of a step late, the dashpot would act on the receding corner's
    distance for that fraction and the contact would miss an impulse of up to 2 C ė dt
    (ė the cusp's rate), different at every pass."""

    def __init__(self, mujoco, model, info, hubs):
        pair_of = {int(model.pair_geom2[j]): j for j in range(model.npair)}
        self.mujoco, self.model, self.hubs = mujoco, model, hubs
        self.pairs = [
            np.asarray([pair_of[model.geom(f"{nm}_geom").id] for nm in names])
            for names in info.roller_names
        ]
        self.psi = [np.asarray(p, dtype=float) for p in info.roller_psi]
        self.half = [0.5 * float(np.diff(p[:2])[0]) if len(p) > 1 else math.pi for p in self.psi]
        self.margin = np.asarray(model.pair_margin).copy()
        self.active = [-1] * len(self.pairs)
        self.switches = 0

    def update(self, data):
        for i, (qa, _) in enumerate(self.hubs):
            d = np.angle(np.exp(1j * (float(data.qpos[qa]) - self.psi[i])))
            k = int(np.argmin(np.abs(d)))
            if k != self.active[i]:
                p = self.pairs[i]
                self.model.pair_margin[p] = -1.0
                self.model.pair_margin[p[k]] = self.margin[p[k]]
                self.switches += self.active[i] >= 0
                self.active[i] = k

    def _time_to_switch(self, data) -> float:
        out = math.inf
        for i, (qa, va) in enumerate(self.hubs):
            w = float(data.qvel[va])
            if w == 0.0:
                continue
            sgn = 1.0 if w > 0 else -1.0
            edge = float(self.psi[i][self.active[i]]) + sgn * self.half[i]
            ahead = sgn * math.remainder(edge - float(data.qpos[qa]), 2.0 * math.pi)
            out = min(out, max(ahead, 0.0) / abs(w))
        return out

    def step(self, data, dt: float):
        """One step of `dt`, split at every gap centre that falls inside it."""
        left = dt
        while True:
            tau = self._time_to_switch(data)
            if tau >= left - 1e-6 * dt:
                break
            if tau > 1e-6 * dt:
                self.model.opt.timestep = tau * (1.0 + 1e-9)
                self.mujoco.mj_step(self.model, data)
                left -= self.model.opt.timestep
            before = list(self.active)
            self.update(data)
            if self.active == before:  # pragma: no cover - the estimate fell just short
                break
        self.model.opt.timestep = left
        self.mujoco.mj_step(self.model, data)
        self.model.opt.timestep = dt
        self.update(data)


def run_mujoco(
    params: PlatformParams,
    wheel_speeds,
    t_end: float,
    *,
    settle_s: float = 0.2,
    stride: int = 1,
    settle_damping: float = 0.0,
    envelope_contacts: bool = False,
    **mjcf_options,
) -> MujocoRun:
    """Settle the exported model with every wheel on a roller middle, then drive it at
    constant wheel speeds ω [rad/s] from those wheel angles for `t_end` seconds.

    `settle_damping` [N s/m] damps the sphere centre's translation during the settle only.
    `envelope_contacts` (single-race wheels with barrel or ideal Mecanum rollers) lets only
    the roller under each contact line touch the sphere (`_Envelope`).

    The driven run starts in the rigid-kinematics state: hubs at ω, the sphere at Ω = J ω
    (eq. 2.15), every roller at the spin that rolls it without slip on the sphere at its
    contact. **Returns:** a `MujocoRun`.
    """
    import time

    mujoco = import_mujoco()
    xml, info = to_mjcf_with_info(params, **mjcf_options)
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    lay = params.layout
    n = lay.num_wheels
    w = np.asarray(wheel_speeds, dtype=float)
    hubs = [_hinge_adr(mujoco, model, f"wheel{i}_hinge") for i in range(n)]
    for i, (qa, _) in enumerate(hubs):
        data.qpos[qa] = info.reference_angles[i]
    env = None
    if envelope_contacts:
        rollers = variant(params.shape.profile, params.shape.kind).mjcf_rollers
        if rollers == "cylinder" or any(t != "single" for t in lay.race_types):
            raise ValueError(
                "`envelope_contacts` needs single-race wheels with barrel rollers (standard) "
                "or ideal rollers (Mecanum, profile 'geometric'): their support changes hands "
                "midway between roller middles."
            )
        env = _Envelope(mujoco, model, info, hubs)
        env.update(data)
    dt = model.opt.timestep
    damping0 = model.dof_damping[:3].copy()
    model.dof_damping[:3] = settle_damping
    for _ in range(int(round(settle_s / dt))):
        mujoco.mj_step(model, data)
    model.dof_damping[:3] = damping0
    settle_speed = float(np.linalg.norm(data.qvel[:3]))
    eq = data.qpos[:3].copy()
    mounts = [
        int(model.jnt_qposadr[model.joint(f"wheel{i}_mount").id])
        for i in range(n)
        if mjcf_options.get("compliant_mounts", False)
    ]
    eq_mounts = data.qpos[mounts].copy()
    pen = np.zeros(n)
    for c in range(data.ncon):
        name = model.geom(data.contact[c].geom2).name
        i = int(name[len("wheel") :].split("_")[0])
        pen[i] = max(pen[i], -float(data.contact[c].dist))
    # driven run: rigid-kinematics initial velocities
    mujoco.mj_resetData(model, data)
    data.qpos[:3] = eq
    data.qpos[mounts] = eq_mounts  # compliant mounts: their settled static deflection
    for i, (qa, _) in enumerate(hubs):
        data.qpos[qa] = info.reference_angles[i]
    Om = np.asarray(jacobian(lay), dtype=float) @ w
    data.qvel[3:6] = Om  # body frame = world at the identity attitude
    R = float(lay.sphere_radius)
    Rh = np.asarray(lay.contact_dirs, dtype=float)
    vh = np.asarray(lay.actuation_dirs, dtype=float)
    r_b = np.asarray(params.shape.base_radius, dtype=float)
    for i, (qa, va) in enumerate(hubs):
        data.qvel[va] = w[i]
        data.ctrl[i] = w[i]
        v_rel = np.cross(Om, R * Rh[i]) - w[i] * r_b[i] * vh[i]
        rho = info.roller_rho[i]
        for name, a in zip(info.roller_names[i], info.roller_axes[i]):
            _, rva = _hinge_adr(mujoco, model, f"{name}_hinge")
            ra = np.cross(Rh[i], a)
            data.qvel[rva] = float(v_rel @ ra) / (rho * float(ra @ ra))
    steps = int(round(t_end / dt))
    m = steps // stride + 1
    t = np.zeros(m)
    pos = np.zeros((m, 3))
    om = np.zeros((m, 3))
    th = np.zeros((m, n))
    thd = np.zeros((m, n))
    qa_idx = [qa for qa, _ in hubs]
    va_idx = [va for _, va in hubs]
    geom_wheel = np.full(model.ngeom, -1)
    for i, names in enumerate(info.roller_names):
        for name in names:
            geom_wheel[model.geom(f"{name}_geom").id] = i
    touching = np.zeros(n)
    nf = np.zeros((m, n))

    def record(k):
        t[k] = data.time
        pos[k] = data.qpos[:3] - eq
        om[k] = data.xmat[model.body("sphere").id].reshape(3, 3) @ data.qvel[3:6]
        th[k] = data.qpos[qa_idx]
        thd[k] = data.qvel[va_idx]
        if data.ncon:
            con = data.contact
            adr = con.efc_address[: data.ncon]
            ok = (con.exclude[: data.ncon] == 0) & (adr >= 0)
            f = np.where(ok, data.efc_force[np.maximum(adr, 0)], 0.0)
            wheel = geom_wheel[con.geom2[: data.ncon]]
            np.add.at(nf[k], wheel, f)
            touching[np.unique(wheel[f > 0.0])] += 1

    if env is not None:
        env.update(data)
    mujoco.mj_forward(model, data)  # the initial state's contacts and body frames
    record(0)
    t0 = time.perf_counter()
    for s in range(1, steps + 1):
        if env is not None:
            env.step(data, dt)
        else:
            mujoco.mj_step(model, data)
        if s % stride == 0:
            record(s // stride)
    wall = time.perf_counter() - t0
    if not np.all(np.isfinite(pos)):
        raise FloatingPointError("the MuJoCo run diverged (non-finite sphere position)")
    return MujocoRun(t, pos, om, th, thd, eq, pen, steps, wall, touching / m, settle_speed, nf)


def geometric_radius(shape_n, eta, r_b, R, theta):
    """Reference geometric contact radius r_w(θ) of a sharp-cornered barrel wheel (numpy):
    r_b on a roller; in a gap the sphere rests on the nearer corner at angle β from the
    contact line, r_w = r_b cos β + √(R² − r_b² sin² β) − R, whose value at the gap centre
    is r_b − Δr of eq. 3.6."""
    pitch = 2.0 * math.pi / shape_n
    gap = eta * pitch
    phi = np.mod(theta, pitch)
    beta = np.minimum(phi, gap - phi)
    rw = r_b * np.cos(beta) + np.sqrt(R * R - (r_b * np.sin(beta)) ** 2) - R
    return np.where(phi < gap, rw, r_b)
