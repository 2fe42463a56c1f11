"""The roller-level MuJoCo export: it loads, has the right bodies, axes and contacts, its
rollers spin freely and the sphere rests where the geometry says (eq. 3.6)."""

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

import atlasjax as aj
from atlasjax import _mecanum as mec
from atlasjax._export.mjcf import to_mjcf_with_info

mujoco = pytest.importorskip("mujoco")


def _four_wheel():
    lay = aj.Layout.from_angles(
        np.radians([0.0, 90.0, 180.0, 270.0]),
        np.full(4, -math.radians(40.0)),
        np.radians([0.0, 20.0, 0.0, 20.0]),
        sphere_radius=1.22,
        wheel_radii=0.0758,
    )
    return aj.make_params(lay)


def _ideal_mecanum(elevation_deg=40.0):
    """The thesis Mecanum platform with ideal rollers (`profile="geometric"`, F21)."""
    p = aj.thesis_atlas_params(elevation_deg=elevation_deg, wheel="mecanum")
    shape = aj.WheelShape.mecanum(16.0, 9e-3, 0.0758, profile="geometric", num_wheels=3)
    return eqx.tree_at(lambda q: q.shape, p, shape)


CASES = {
    "standard": lambda: aj.thesis_atlas_params(),
    "mecanum": lambda: aj.thesis_atlas_params(wheel="mecanum"),
    "mecanum_ideal": _ideal_mecanum,
    "dual_race": lambda: aj.make_params(aj.presets.atlas_demonstrator()),
    "four_wheel": _four_wheel,
}


def _rollers_per_wheel(p):
    lay = p.layout
    out = []
    for i, rt in enumerate(lay.race_types):
        if rt == "single":
            out.append(int(round(float(p.shape.num_rollers[i]))))
        else:
            out.append(2 * int(round(float(lay.rollers_per_race[i]))))
    return out


def _load(p, **kw):
    xml, info = to_mjcf_with_info(p, **kw)
    return mujoco.MjModel.from_xml_string(xml), info


@pytest.mark.parametrize("case", sorted(CASES))
def test_loads_with_expected_counts(case):
    p = CASES[case]()
    model, info = _load(p)
    n = p.num_wheels
    rollers = sum(_rollers_per_wheel(p))
    assert model.nbody == 1 + 1 + n + rollers  # world, sphere, hubs, rollers
    assert model.njnt == 1 + n + rollers
    assert model.nu == n
    assert model.npair == rollers
    assert [len(r) for r in info.roller_names] == _rollers_per_wheel(p)
    # only explicit sphere-roller pairs collide: no roller-roller or roller-hub contact
    assert np.all(model.geom_contype == 0) and np.all(model.geom_conaffinity == 0)
    sphere = model.geom("sphere_geom").id
    assert np.all(model.pair_geom1 == sphere)
    assert model.body("sphere").mass[0] == pytest.approx(float(p.sphere_mass))


def test_public_export_is_text():
    xml = aj.to_mjcf(aj.thesis_atlas_params())
    assert xml.startswith("<mujoco") and "<pair" in xml


@pytest.mark.parametrize("alpha_deg", [90.0, 60.0, 45.0])
def test_roller_axes_follow_the_layout(alpha_deg):
    al = math.radians(alpha_deg)
    lay = aj.presets.atlas(math.radians(30.0), roller_angle=al)
    shape = (
        aj.WheelShape.mecanum(16.0, 9e-3, 0.0758, num_wheels=3)
        if alpha_deg == 45.0
        else aj.WheelShape.standard(14.0, 0.4485, 0.0758, num_wheels=3)
    )
    p = aj.make_params(lay, shape)
    model, info = _load(p)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    Rh = np.asarray(lay.contact_dirs)
    vh = np.asarray(lay.actuation_dirs)
    Om = np.cross(Rh, vh)
    rows = np.asarray(aj.constraint_rows(lay))
    for i in range(3):
        h = -Om[i]
        hub = model.joint(f"wheel{i}_hinge").id
        np.testing.assert_allclose(data.xaxis[hub], h, atol=1e-12)
        for name, psi in zip(info.roller_names[i], info.roller_psi[i]):
            b = -math.cos(psi) * Rh[i] - math.sin(psi) * vh[i]
            want = math.cos(al) * h + math.sin(al) * np.cross(h, b)
            got = data.xaxis[model.joint(f"{name}_hinge").id]
            np.testing.assert_allclose(got, want, atol=1e-9)
            # the roller axis is perpendicular to its radius and carried by the wheel plane
            centre = data.xpos[model.body(name).id] - data.xpos[model.body(f"wheel{i}").id]
            assert abs(np.dot(centre, got)) < 1e-12
        # a roller at the contact (ψ → 0) transmits along eq. 2.118's row Ω̂ + cot α v̂
        a0 = math.cos(al) * h + math.sin(al) * vh[i]
        np.testing.assert_allclose(np.cross(Rh[i], a0), math.sin(al) * rows[i], atol=1e-12)


def test_rollers_spin_freely():
    p = aj.thesis_atlas_params()
    model, info = _load(p)
    data = mujoco.MjData(model)
    # the roller farthest from the contact (about half a turn away) never touches the sphere
    name = info.roller_names[0][len(info.roller_names[0]) // 2]
    j = model.joint(f"{name}_hinge")
    data.qvel[model.jnt_dofadr[j.id]] = 25.0
    for _ in range(1000):  # 0.2 s, hubs held at zero speed by their servos
        mujoco.mj_step(model, data)
    assert data.qvel[model.jnt_dofadr[j.id]] == pytest.approx(25.0, rel=1e-9)


@pytest.mark.parametrize("where", ["roller", "gap_centre"])
def test_static_height(where):
    """On roller middles the sphere centre stays at the origin up to the soft contact's
    penetration (< 1 µm); with every contact at a gap centre it sinks by Δr along each
    contact normal (eq. 3.6): ΔR = [R̂]⁻ᵀ (Δr, Δr, Δr)."""
    p = aj.thesis_atlas_params(elevation_deg=40.0)
    model, info = _load(p)
    data = mujoco.MjData(model)
    pitch = 2 * math.pi / 14
    theta = info.reference_angles if where == "roller" else np.full(3, 0.5 * 0.4485 * pitch)
    for i in range(3):
        data.qpos[model.jnt_qposadr[model.joint(f"wheel{i}_hinge").id]] = theta[i]
    for _ in range(1500):
        mujoco.mj_step(model, data)
    x = data.qpos[:3]
    Rh = np.asarray(p.layout.contact_dirs)
    dr = float(aj.gap_depth(14.0, 0.4485, 0.0758, 1.22))
    assert dr == pytest.approx(info.depth[0], rel=1e-12)
    if where == "roller":
        assert np.linalg.norm(x) < 1.0e-6
    else:
        want = np.linalg.solve(Rh, np.full(3, dr))
        # within 1 % of Δr: mesh chordal error (≤ 0.5 % Δr) and the contact's penetration
        np.testing.assert_allclose(x, want, atol=0.01 * dr)
        assert x[2] < -0.9 * dr / math.sin(math.radians(40.0))


def test_ideal_mecanum_rollers_are_the_envelopes_rollers():
    """The exported ideal Mecanum roller (F21) in its body frame: every mesh vertex lies on
    the surface of revolution of `_mecanum.roller_profile` (z along the roller axis from the
    axis point r_b − ρ₀ from the hub, radius ρ(z)), the vertex rings span the meridian from
    end to end, and the mesh meets its chordal tolerance."""
    p = _ideal_mecanum()
    model, info = _load(p)
    rollers = mec.MecanumRollers.ideal(16.0, 0.0758, 9e-3)
    g = model.geom(f"{info.roller_names[0][0]}_geom")
    mesh = model.mesh(int(g.dataid[0]))
    verts = model.mesh_vert[mesh.vertadr[0] : mesh.vertadr[0] + mesh.vertnum[0]]
    # MuJoCo stores mesh vertices in the geom's inertial frame: back to the body frame
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, model.geom_quat[g.id])
    x = verts @ rot.reshape(3, 3).T + model.geom_pos[g.id]
    body = model.body(info.roller_names[0][0])
    np.testing.assert_allclose(body.pos, info.roller_centres[0][0] - info.hub_positions[0])
    np.testing.assert_allclose(np.linalg.norm(body.pos), 0.0758 - 9e-3, rtol=1e-14)
    u = np.linspace(-1.0, 1.0, 4001) * float(rollers.end_parameter)
    s, rho = (np.asarray(v) for v in mec.roller_profile(rollers, jnp.asarray(u)))
    r_v = np.hypot(x[:, 0], x[:, 1])
    # each vertex on the meridian, to 5e-9 m: MuJoCo stores mesh vertices in float32
    # (1.2e-9 m at 2 cm) and the dense grid's interpolation errs by ≤ 2e-10 m
    np.testing.assert_allclose(r_v, np.interp(x[:, 2], s, rho), rtol=0, atol=5e-9)
    assert x[:, 2].min() == pytest.approx(-s[-1], abs=5e-9)
    assert x[:, 2].max() == pytest.approx(s[-1], abs=5e-9)
    assert r_v.max() == pytest.approx(9e-3, abs=5e-9)  # the middle ring is exact
    depth = float(mec.envelope_depth(rollers, 0.5 * math.pi / 16, 1.22))
    np.testing.assert_allclose(info.depth, depth, rtol=1e-12)
    assert np.all(info.facet_error <= 0.005 * depth + 1e-18)


@pytest.fixture(scope="module")
def ideal_settle():
    """The exported ideal Mecanum platform, a settle function (all three wheels at one wheel
    angle, the sphere settled under its load in MuJoCo) and the settled position on roller
    middles (the soft contact's static penetration, 0.6 µm along each normal)."""
    p = _ideal_mecanum()
    model, _ = _load(p)

    def settle(theta):
        data = mujoco.MjData(model)
        for i in range(3):
            data.qpos[model.jnt_qposadr[model.joint(f"wheel{i}_hinge").id]] = theta
        for _ in range(1500):
            mujoco.mj_step(model, data)
        return data.qpos[:3].copy()

    return p, settle, settle(1.5 * math.pi / 16)


@pytest.mark.parametrize("frac", [0.3, 0.6, 0.9, 1.0])
def test_ideal_mecanum_static_height_follows_the_envelope(ideal_settle, frac):
    """Three ideal Mecanum wheels at the same wheel angle, the sphere settled under gravity in
    MuJoCo (its own collision engine, the exported meshes): the sphere sinks by the F21
    envelope's depth along every contact normal, ΔR = [R̂]⁻ᵀ (−e, −e, −e), from the roller
    middle (frac = 0, where it rests at r_b) to the hand-over cusp (frac = 1, 68 µm)."""
    p, settle, x0 = ideal_settle
    rollers = mec.MecanumRollers.ideal(16.0, 0.0758, 9e-3)
    Rh = np.asarray(p.layout.contact_dirs)
    mid = 1.5 * math.pi / 16
    theta = mid + frac * math.pi / 16
    x = settle(theta) - x0
    e = float(mec.envelope_excitation(rollers, theta, 1.22))
    want = np.linalg.solve(Rh, np.full(3, -e))
    # along each normal within 1.5e-6 m = 2.2 % of the 68 µm depth: the mesh's chordal
    # error (≤ 0.34 µm around and along the axis, so ≤ 0.68 µm together) plus the change of
    # the soft contact's penetration with the contact's load and curvature (measured: at most
    # 0.76 µm along the normal)
    np.testing.assert_allclose(Rh @ x, Rh @ want, rtol=0, atol=1.5e-6)
    assert abs(e) > 5e-6  # the sphere really sinks here: the check can fail


def test_default_load_presses_the_sphere_onto_the_wheels():
    p = aj.thesis_atlas_params()  # gravity and preload are zero
    _, info = _load(p)
    s = np.sum(np.asarray(p.layout.contact_dirs), 0)
    np.testing.assert_allclose(info.load, 5.0 * 9.81 * s / np.linalg.norm(s), rtol=1e-12)
    np.testing.assert_allclose(info.gravity, info.load / 5.0, rtol=1e-12)


def test_bad_options_name_the_option():
    p = aj.thesis_atlas_params()
    with pytest.raises(ValueError, match="contact_timeconst"):
        aj.to_mjcf(p, timestep=1e-3, contact_timeconst=1e-3)
    with pytest.raises(ValueError, match="impedance"):
        aj.to_mjcf(p, impedance=1.0)
    with pytest.raises(ValueError, match="roller radius"):
        aj.to_mjcf(p, roller_radius=1e-4)


def test_cli_export_mjcf(tmp_path, capsys):
    from atlasjax.cli import main

    out = tmp_path / "m.xml"
    assert main(["export-mjcf", "--out", str(out)]) == 0
    model = mujoco.MjModel.from_xml_path(str(out))
    assert model.nu == 3 and model.npair == 42
    assert main(["export-mjcf", "--timestep", "1e-3", "--out", str(out)]) == 2
    assert "--contact-timeconst" in capsys.readouterr().err


def test_compliant_mounts_are_pre_tensioned_springs():
    """rigid_mount=False: each hub slides along its contact normal on the mount spring kᵢ,
    damper cᵢ, pre-tensioned so that under the model's load the hubs stay at their nominal
    positions; a push on the sphere then deflects the mounts by ΔN/k."""
    p = aj.thesis_atlas_params(mount_stiffness=[2e5, 3e5, 4e5], mount_damping=50.0)
    assert not p.rigid_mount
    model, info = _load(p, compliant_mounts=True)
    data = mujoco.MjData(model)
    for i in range(3):
        j = model.joint(f"wheel{i}_mount")
        assert j.type[0] == mujoco.mjtJoint.mjJNT_SLIDE
        np.testing.assert_allclose(j.axis, np.asarray(p.layout.contact_dirs)[i], atol=1e-12)
        assert model.jnt_stiffness[j.id] == [2e5, 3e5, 4e5][i]
        assert model.dof_damping[model.jnt_dofadr[j.id]] == 50.0
        data.qpos[model.jnt_qposadr[model.joint(f"wheel{i}_hinge").id]] = info.reference_angles[i]
    mounts = [model.jnt_qposadr[model.joint(f"wheel{i}_mount").id] for i in range(3)]
    for _ in range(2500):  # 0.5 s: the mounts' damped transient dies out
        mujoco.mj_step(model, data)
    # the static deflection is pre-tensioned away (up to the contact penetration, < 1 µm)
    assert np.max(np.abs(data.qpos[mounts])) < 1e-6
    assert np.linalg.norm(data.qpos[:3]) < 2e-6
    # by default (and for the validation's rigid-mount Atlas cases) the hubs are fixed
    rigid, _ = _load(p)
    assert all(rigid.joint(j).type[0] != mujoco.mjtJoint.mjJNT_SLIDE for j in range(rigid.njnt))
    with pytest.raises(ValueError, match="compliant_mounts"):
        aj.to_mjcf(aj.thesis_atlas_params(rigid_mount=True), compliant_mounts=True)
