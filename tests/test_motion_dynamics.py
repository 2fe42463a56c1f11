"""Motion commands (eq. 2.21/2.23), schedules, resistances and centre-of-mass effects."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import atlasjax as aj
from atlasjax._quaternion import quat_mul, quat_to_matrix


def _axis_angle(axis, ang):
    axis = axis / jnp.linalg.norm(axis)
    return jnp.concatenate([jnp.cos(ang / 2)[None], jnp.sin(ang / 2) * axis])


def test_attitude_commands_roundtrip():
    """q(t) → Ω(t) → ω(t) = J⁻¹Ω (eq. 2.23) → Ω = Jω → integrate q̇ = ½Ω∘q (eq. 2.21) → q(t)."""
    lay = aj.presets.atlas(math.radians(40.0))

    def q_fn(t):  # a non-trivial attitude trajectory: two rotations composed
        return quat_mul(_axis_angle(jnp.array([0.0, 0.0, 1.0]), 0.8 * t + 0.3 * t**2),
                        _axis_angle(jnp.array([1.0, 0.5, 0.0]), jnp.sin(2 * t)))

    ts = jnp.linspace(0.0, 2.0, 4001)
    w = aj.wheel_speeds_from_attitude(lay, q_fn, ts)
    Om, q = aj.attitude_from_wheel_speeds(lay, q_fn(0.0), w, ts)
    np.testing.assert_allclose(jnp.linalg.norm(q, axis=1), 1.0, atol=1e-13)
    q_ref = jax.vmap(q_fn)(ts)
    # same attitude (q and −q are the same rotation): compare rotation matrices
    np.testing.assert_allclose(quat_to_matrix(q), quat_to_matrix(q_ref), atol=2e-6)


def test_attitude_integration_is_second_order():
    Om_fn = lambda t: jnp.stack([jnp.sin(t), 0.5 * jnp.cos(2 * t), 0.3 + t])

    def final(n):
        ts = jnp.linspace(0.0, 1.0, n + 1)
        return aj.integrate_attitude(jnp.array([1.0, 0, 0, 0]), jax.vmap(Om_fn)(ts), ts)[-1]

    ref = final(20000)
    ns = [25, 50, 100]
    errs = [float(jnp.linalg.norm(final(n) - ref)) for n in ns]
    slope = -np.polyfit(np.log(ns), np.log(errs), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.3)


def test_constant_omega_is_exact():
    Om = jnp.array([0.3, -0.2, 0.5])
    ts = jnp.linspace(0.0, 3.0, 7)
    q = aj.integrate_attitude(jnp.array([1.0, 0, 0, 0]), jnp.tile(Om, (7, 1)), ts)
    ang = float(jnp.linalg.norm(Om)) * 3.0
    np.testing.assert_allclose(q[-1], _axis_angle(Om, jnp.asarray(ang)), atol=1e-14)


@pytest.mark.parametrize("interp", ["step", "linear"])
def test_speed_schedule_angles_are_exact(interp):
    times = jnp.array([0.0, 0.3, 0.8, 1.0])
    vals = jnp.array([[1.0, 0.0, -1.0], [2.0, 1.0, 0.0], [0.5, -1.0, 3.0], [0.0, 0.0, 0.0]])
    sched = aj.Schedule(times, vals, interp)
    d = aj.Drive(wheel=sched, platform_force=aj.Schedule.constant([0.0, 0.0, 0.0]),
                 wheel_angles0=jnp.zeros(3), q0=jnp.array([1.0, 0, 0, 0]), Omega0=jnp.zeros(3))
    p = aj.thesis_orthogonal_params(rigid_contact=True, rigid_mount=True)
    r = aj.simulate(p, d, 1.2, dt=1e-3, substeps=10, save_history=False)
    dt = np.diff(np.asarray(times))
    v = np.asarray(vals)
    seg = v[:-1] * dt[:, None] if interp == "step" else 0.5 * (v[:-1] + v[1:]) * dt[:, None]
    np.testing.assert_allclose(r.final_wheel_angles, seg.sum(0), rtol=1e-12, atol=1e-14)


def test_resistances_dissipate_energy():
    lay = aj.presets.atlas(math.radians(40.0), sphere_radius=0.3, wheel_radius=0.04)
    T = jnp.array([0.05, -0.02, 0.03])
    base = dict(rigid_contact=True, rigid_mount=True, gravity=(0.0, 0.0, -9.81))
    free = aj.make_params(lay, **base)
    lossy = aj.make_params(lay, spin_lever=2e-3, rolling_arm=1e-3, **base)
    out = {}
    for name, p in (("free", free), ("lossy", lossy)):
        r = aj.simulate(p, aj.constant_torque_drive(T), 1.0, dt=1e-3, substeps=10,
                        save_history=False)
        out[name] = (float(jnp.sum(T * r.final_wheel_angles)),
                     float(aj.kinetic_energy(p, r.final_q, r.final_Omega)))
    assert out["free"][0] == pytest.approx(out["free"][1], rel=1e-8)
    work, ke = out["lossy"]
    assert ke < 0.99 * work  # the resistances take energy out
    assert ke < out["free"][1]


def test_offset_centre_of_mass_pendulum_conserves_energy():
    """An offset centre of mass under gravity swings the freely rolling sphere (torque mode,
    zero torques); kinetic + potential energy is conserved."""
    lay = aj.presets.atlas(math.radians(40.0), sphere_radius=0.3, wheel_radius=0.04)
    c = jnp.array([0.02, 0.0, 0.01])
    p = aj.make_params(lay, com_offset=c, gravity=(0.0, 0.0, -9.81), rigid_contact=True,
                       rigid_mount=True)
    r = aj.simulate(p, aj.constant_torque_drive(jnp.zeros(3)), 1.5, dt=1e-3, substeps=5)
    tr = r.trajectory
    ke = jax.vmap(lambda q, Om: aj.kinetic_energy(p, q, Om))(tr.q, tr.Omega)
    pe = jax.vmap(lambda q: -p.sphere_mass * jnp.dot(quat_to_matrix(q) @ c, p.gravity))(tr.q)
    E = np.asarray(ke + pe)
    assert float(jnp.max(ke)) > 1e-3  # it does swing
    np.testing.assert_allclose(E, E[0], atol=1e-9 * float(jnp.max(ke)) + 1e-12)
