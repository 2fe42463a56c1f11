"""The compliant MuJoCo export (`to_mjcf(contact="compliant")`): each sphere-roller contact is
the design's spring K and dashpot C (eq. 3.41) along its normal. Checked against atlasjax's own
linear model of the sphere centre (`build_linear_model`, `modal_analysis`, coupled model on
rigid mounts): static deflection S⁻¹ F, natural frequencies and modal decay rates."""

import re

import numpy as np
import pytest

import atlasjax as aj
from atlasjax._export.mjcf import to_mjcf_with_info
from atlasjax._vibration import build_linear_model, modal_analysis, state_space

mujoco = pytest.importorskip("mujoco")

#: unequal contact stiffnesses [N/m] around the thesis' 188 208 N/m: the sphere centre then
#: also moves sideways, so the test sees every contact's own K
K3 = (188208.0, 150000.0, 220000.0)


def _params(**kw):
    kw.setdefault("contact_stiffness", K3)
    return aj.thesis_atlas_params(
        gravity=(0.0, 0.0, -9.81), vibration_model="coupled", rigid_mount=True, **kw
    )


def _model(p, *, isolate=False, **opts):
    """The exported model on roller middles. `isolate`: frictionless pairs and rollers welded
    to their hubs, which leaves the normal rows (the compliance) alone: with friction a roller
    mesh's vertex acts as a knife edge and adds a tangential stiffness of about N⁰/ρ (module
    docstring of `atlasjax._export.mjcf`) that no smooth roller has."""
    xml, info = to_mjcf_with_info(p, contact="compliant", **opts)
    if isolate:
        xml = xml.replace('condim="3"', 'condim="1"')
        xml = re.sub(r'<joint name="wheel\d+_race\d+_roller\d+_hinge"[^>]*/>', "", xml)
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    for i in range(p.num_wheels):
        d.qpos[m.jnt_qposadr[m.joint(f"wheel{i}_hinge").id]] = info.reference_angles[i]
    return m, d, info


def _run(m, d, seconds):
    n = int(round(seconds / m.opt.timestep))
    t, x = np.zeros(n), np.zeros((n, 3))
    for k in range(n):
        mujoco.mj_step(m, d)
        t[k], x[k] = d.time, d.qpos[:3]
    return t, x


def _frequency(t, y):
    """Mean frequency [Hz] from the up-crossings of y − mean(y) (linear interpolation)."""
    y = y - np.mean(y)
    i = np.nonzero((y[:-1] < 0) & (y[1:] >= 0))[0]
    tc = t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])
    return (len(tc) - 1) / (tc[-1] - tc[0])


def _decay_rate(t, y):
    """Exponential decay rate [1/s] of the local maxima of y about its final value (the
    settled equilibrium), over the maxima above 1 % of the first (log-linear fit)."""
    y = y - y[-1]
    big = y[1:-1] > 1e-2 * np.max(np.abs(y))
    k = np.nonzero((y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:]) & big)[0] + 1
    return -np.polyfit(t[k], np.log(y[k]), 1)[0]


@pytest.mark.parametrize(
    "case",
    [
        "standard",
        "mecanum",
        "dual_race",
        "compliant_mounts",
    ],
)
def test_contact_law_is_k_and_c(case):
    """MuJoCo's own numbers: the approximate inverse mass Â that the export computes equals
    MuJoCo's (`body_invweight0` of sphere and roller), and the contact rows' stiffness
    k d/R and damping b/R (`efc_KBIP`, `efc_R`) are the design's Kᵢ and Cᵢ."""
    C = (300.0, 450.0, 600.0)
    kw = dict(contact_damping=C)
    opts = {}
    if case == "mecanum":
        p = aj.thesis_atlas_params(wheel="mecanum", contact_stiffness=K3, **kw)
    elif case == "dual_race":
        p = aj.make_params(aj.presets.atlas_demonstrator(), contact_stiffness=K3, **kw)
    else:
        p = _params(**kw)
        if case == "compliant_mounts":
            p = aj.thesis_atlas_params(contact_stiffness=K3, **kw)
            opts = dict(compliant_mounts=True)
    m, d, info = _model(p, **opts)
    w = m.body_invweight0[:, 0]
    sphere = w[m.body("sphere").id]
    for i, names in enumerate(info.roller_names):
        for name in names:
            assert sphere + w[m.body(name).id] == pytest.approx(info.diag_approx[i], rel=1e-12)
    d.qpos[:3] = 1e-4 * info.load / np.linalg.norm(info.load)  # press onto the rollers
    mujoco.mj_forward(m, d)
    assert d.ncon >= p.num_wheels
    for c in range(d.ncon):
        row = d.contact[c].efc_address
        i = int(m.geom(d.contact[c].geom2).name[len("wheel") :].split("_")[0])
        k, b, imp = d.efc_KBIP[row, :3]
        R = d.efc_R[row]
        assert k * imp / R == pytest.approx(K3[i], rel=1e-12)
        assert b / R == pytest.approx(C[i], rel=1e-12)
        assert 1.0 / R == pytest.approx(info.contact_inertance[i], rel=1e-12)


def test_friction_rows_are_those_of_the_stiff_export():
    """The tangential rows keep the stiff export's regulariser R_t and damping b_t, so the
    compliant export changes the normal direction only."""
    p = _params()
    out = []
    for contact in ("stiff", "compliant"):
        xml, info = to_mjcf_with_info(p, contact=contact)
        m = mujoco.MjModel.from_xml_string(xml)
        d = mujoco.MjData(m)
        for i in range(3):
            d.qpos[m.jnt_qposadr[m.joint(f"wheel{i}_hinge").id]] = info.reference_angles[i]
        d.qpos[2] = -1e-4  # press the sphere onto the rollers
        mujoco.mj_forward(m, d)
        rows = [d.contact[c].efc_address for c in range(d.ncon)]
        assert len(rows) == 3
        out.append((d.efc_R[[r + 1 for r in rows]], d.efc_KBIP[[r + 1 for r in rows], 1]))
        out.append(d.efc_R[rows])
    (R_s, b_s), Rn_s, (R_c, b_c), Rn_c = out
    np.testing.assert_allclose(R_c, R_s, rtol=1e-9)
    np.testing.assert_allclose(b_c, b_s, rtol=1e-9)
    # ... while the normal rows are far softer (R grows by (1 − d) d_s/(d (1 − d_s)))
    assert np.all(Rn_c > 1e4 * Rn_s)


def test_static_deflection_as_exported():
    """The model as exported (friction, free rollers, faceted meshes), settled under gravity
    on roller middles: the sphere centre sinks to S⁻¹ F, S = Σ Kᵢ nᵢ nᵢᵀ (coupled linear model),
    within 1 % (the rollers turn towards a mesh face and lose up to the chordal error, which
    the export bounds by 0.5 % of the static deflection N⁰/K)."""
    p = _params(contact_damping=3000.0)  # damped, so that 0.4 s settles it
    m, d, info = _model(p)
    S = np.asarray(build_linear_model(p).S)
    want = np.linalg.solve(S, info.load)
    _run(m, d, 0.4)
    assert np.linalg.norm(d.qvel[:3]) < 1e-6
    err = np.linalg.norm(d.qpos[:3] - want) / np.linalg.norm(want)
    assert err < 0.01
    # the deflection is the compliance's, hundreds of times MuJoCo's stiff penetration
    assert np.linalg.norm(want) > 1e-4


def test_contact_law_statics_and_modes():
    """Normal rows alone (frictionless, rollers welded): static deflection S⁻¹ F and the
    three natural frequencies of `modal_analysis` (M_s on the contact springs), each within
    0.2 %: the tolerance is tighter than the brief's 1 % because the only modelled residual is
    the parallel inerter of about 10⁻⁴ of the sphere mass (and the symplectic step's
    (ω dt)²/24 < 10⁻⁴)."""
    p = _params(contact_damping=3000.0)
    m, d, info = _model(p, isolate=True)
    lm = build_linear_model(p)
    u0 = np.linalg.solve(np.asarray(lm.S), info.load)
    _run(m, d, 0.4)
    assert np.linalg.norm(d.qpos[:3] - u0) / np.linalg.norm(u0) < 2e-3

    p = _params(contact_damping=0.0)
    m, d, info = _model(p, isolate=True)
    modes = modal_analysis(p)
    f = np.asarray(modes.frequencies_hz)
    V = np.asarray(modes.shapes)  # M-orthonormal
    assert np.all(np.diff(f) > 0.05 * f[0])  # three distinct modes to tell apart
    d.qpos[:3] = u0 + 2e-5 * V.sum(1) / np.linalg.norm(V.sum(1))
    t, x = _run(m, d, 0.5)
    q = (x - u0) @ np.asarray(lm.M) @ V
    got = np.array([_frequency(t, q[:, j]) for j in range(3)])
    np.testing.assert_allclose(got, f, rtol=2e-3)


def test_contact_damping_sets_the_decay_rate():
    """Equal contacts (thesis K, C = 400 N s/m: proportional damping, so the modes stay
    uncoupled): the vertical mode decays at −Re λ of the linear model's state matrix, the
    lateral ones likewise, within 1 %; without C (previous test) nothing decays."""
    C = 400.0
    p = _params(contact_stiffness=188208.0, contact_damping=C)
    # MuJoCo's damping force is explicit in ṙ: the discrete decay rate is σ (1 + σ dt + ...),
    # so a finer step than the default keeps that bias (σ dt) at 0.25 %
    m, d, info = _model(p, isolate=True, timestep=5e-5)
    lm = build_linear_model(p)
    u0 = np.linalg.solve(np.asarray(lm.S), info.load)
    lam = np.linalg.eigvals(np.asarray(state_space(lm).A))
    rates = np.sort(np.unique(np.round(-lam.real, 9)))  # lateral (double), vertical
    assert rates.size == 2 and rates[1] > 1.2 * rates[0]
    d.qpos[:3] = u0 + np.array([2e-5, 0.0, 2e-5])
    t, x = _run(m, d, 0.35)  # the last value (the equilibrium) is 10⁻⁵ of the first
    got = [_decay_rate(t, x[:, 0]), _decay_rate(t, x[:, 2])]
    np.testing.assert_allclose(got, rates, rtol=0.01)


def test_compliant_options_are_checked():
    with pytest.raises(ValueError, match="contact"):
        aj.to_mjcf(_params(), contact="soft")
    with pytest.raises(ValueError, match="rigid_contact"):
        aj.to_mjcf(_params(rigid_contact=True), contact="compliant")
    with pytest.raises(ValueError, match="contact_stiffness"):
        aj.to_mjcf(_params(contact_stiffness=0.0), contact="compliant")
    with pytest.raises(ValueError, match="timestep"):
        aj.to_mjcf(_params(), contact="compliant", timestep=5e-3, contact_timeconst=1e-2)
    with pytest.raises(ValueError, match="compliant_impedance"):
        aj.to_mjcf(_params(), contact="compliant", compliant_impedance=0.5)
    # the stiff default is unchanged: solref (τ, 1), impratio as given
    xml = aj.to_mjcf(_params())
    assert 'solref="0.001 1"' in xml and "solreffriction" not in xml
    assert 'impratio="1"' in xml


def test_cli_export_mjcf_compliant(tmp_path):
    from atlasjax.cli import main

    out = tmp_path / "m.xml"
    assert main(["export-mjcf", "--contact", "compliant", "--out", str(out)]) == 0
    m = mujoco.MjModel.from_xml_path(str(out))
    # the built-in thesis platform: K = 188 208 N/m on every contact
    p = aj.thesis_atlas_params()
    _, info = to_mjcf_with_info(p, contact="compliant")
    np.testing.assert_allclose(m.pair_solref[0], info.contact_solref[0], rtol=1e-12)
    assert m.pair_solref[0, 0] < 0
