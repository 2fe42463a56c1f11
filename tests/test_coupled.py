"""Coupled 3-D contact vibration model (docs/model.md F13)."""

import math
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import atlasjax as aj
from atlasjax._vibration import build_linear_model

sys.path.insert(0, str(Path(__file__).parent))
import reference_scipy as ref  # noqa: E402

W = (0.1, 1.2, 0.9)


def _run(p, t1=1.0, w=W, **kw):
    kw.setdefault("dt", 1e-3)
    kw.setdefault("substeps", 10)
    return aj.simulate(p, aj.constant_speed_drive(w), t1, **kw)


@pytest.mark.parametrize(
    "kw",
    [
        {},
        {"rigid_contact": True},
        # the other two rigid variants reuse the same code paths; heavy, run with -m slow
        pytest.param({"rigid_mount": True}, marks=pytest.mark.slow),
        pytest.param({"rigid_contact": True, "rigid_mount": True}, marks=pytest.mark.slow),
    ],
)
def test_orthogonal_coupled_equals_thesis(kw):
    w = (0.4, 4.8, 1.2)
    if True:
        a = _run(aj.thesis_orthogonal_params(contact_damping=8500.0, **kw), 0.5, w)
        b = _run(
            aj.thesis_orthogonal_params(contact_damping=8500.0, vibration_model="coupled", **kw),
            0.5,
            w,
        )
        np.testing.assert_allclose(
            a.trajectory.displacement, b.trajectory.displacement, rtol=1e-9, atol=1e-15
        )
        assert float(a.peak_displacement_m) == pytest.approx(
            float(b.peak_displacement_m), rel=1e-10
        )


@pytest.mark.parametrize("elevation_deg", [20.0, 40.0, 60.0])
def test_rigid_atlas_equals_constraint_solution(elevation_deg):
    p = aj.thesis_atlas_params(
        elevation_deg, vibration_model="coupled", rigid_contact=True, rigid_mount=True
    )
    r = _run(p, 1.0, substeps=1)
    tr = r.trajectory
    nrm = -np.asarray(p.layout.contact_dirs)
    e = np.asarray(jax.vmap(lambda th: aj.excitation(p.shape, th, 1.22))(tr.wheel_angles))
    exact = np.linalg.solve(nrm, e.T).T  # ΔR·R̂ᵢ = r_b − r_wᵢ at every contact
    np.testing.assert_allclose(tr.displacement, exact, atol=1e-15)
    R_hat = np.asarray(p.layout.contact_dirs)
    np.testing.assert_allclose(np.asarray(tr.displacement) @ R_hat.T, -e, atol=1e-15)


def test_notes_item_13_table_values():
    """docs/model.md F13 (10 s, ω = (0.1, 1.2, 0.9)): exact 0.73 / 0.99 / 1.08 mm at 40/20/60°
    vs vector sum 0.66 / 0.77 / 0.88 mm."""
    run = {}
    for model in ("thesis", "coupled"):
        for el in (20.0, 40.0, 60.0):
            p = aj.thesis_atlas_params(
                el, vibration_model=model, rigid_contact=True, rigid_mount=True, profile="thesis"
            )
            run[model, el] = float(_run(p, 10.0, save_history=False).peak_displacement_m) * 1e3
    for el, vs, ex in ((40.0, 0.66, 0.73), (20.0, 0.77, 0.99), (60.0, 0.88, 1.08)):
        assert run["thesis", el] == pytest.approx(vs, abs=0.01)
        assert run["coupled", el] == pytest.approx(ex, abs=0.01)


def test_coupled_matches_independent_reference():
    el = math.radians(40.0)
    p = aj.thesis_atlas_params(  # the printed profile, as the scipy reference implements
        40.0,
        vibration_model="coupled",
        contact_damping=8500.0,
        closure_stiffness=2e4,
        profile="thesis",
    )
    ours = _run(p, 1.0, dt=2.5e-4, substeps=40, save_history=False)
    r = ref.simulate_exact(
        ref.atlas_normals(el),
        np.array(W),
        1.0,
        model="coupled",
        M_s=5.0,
        m=0.25,
        K=188208.0,
        C=8500.0,
        k=2e5,
        c=50.0,
        Kp=2e4,
    )
    assert float(ours.peak_displacement_m) == pytest.approx(r["peak_abs_m"], rel=1e-3)
    assert float(ours.peak_elastic_displacement_m) == pytest.approx(r["peak_elastic_m"], rel=1e-2)


def test_coupled_eigenfrequencies_match_free_response():
    p = aj.thesis_atlas_params(40.0, vibration_model="coupled", mount_damping=0.0)
    modes = aj.modal_analysis(p)
    f = np.asarray(modes.frequencies_hz)
    assert f.shape == (6,) and np.all(np.diff(f) >= -1e-9)
    lm = build_linear_model(p)
    for k in (0, 5):
        X0 = jnp.concatenate([modes.shapes[:, k] * 1e-5, jnp.zeros(lm.num_dof)])
        T_end = 40.0 / f[k]
        dt = 1.0 / (f[k] * 80)
        r = aj.simulate(
            p, aj.constant_speed_drive(jnp.zeros(3)), float(T_end), dt=float(dt), substeps=1, X0=X0
        )
        # project the sphere displacement on its modal direction
        u = np.asarray(r.trajectory.displacement)
        direc = np.asarray(modes.shapes[:3, k])
        sig = u @ direc if np.linalg.norm(direc) > 1e-12 else u[:, 0]
        spec = np.abs(np.fft.rfft(sig * np.hanning(sig.size)))
        freqs = np.fft.rfftfreq(sig.size, dt)
        assert freqs[np.argmax(spec)] == pytest.approx(f[k], rel=0.03)


def test_redundant_wheels_need_compliance_but_run_with_it():
    lay = aj.presets.orthogonal6(sphere_radius=1.22, wheel_radius=0.0758)
    p = aj.make_params(lay, vibration_model="coupled", contact_damping=8500.0)
    r = _run(p, 0.5, w=(1.0, 1.0, 1.0, 1.0, 1.0, 1.0), save_history=False)
    assert int(r.status) == 0 and float(r.peak_displacement_m) > 0
    p_rc = aj.make_params(lay, vibration_model="coupled", rigid_contact=True)
    r_rc = _run(p_rc, 0.5, w=(1.0, 1.0, 1.0, 1.0, 1.0, 1.0), save_history=False)
    assert int(r_rc.status) == 0
    with pytest.raises(ValueError, match="over-constrain"):
        _run(
            aj.make_params(lay, vibration_model="coupled", rigid_contact=True, rigid_mount=True),
            0.1,
            w=(1.0,) * 6,
        )


def test_coupled_gradients_wrt_stiffness_and_placement():
    def f(x):
        logK, el = x[0], x[1]
        lay = aj.Layout.from_angles(
            jnp.array([0.0, 2 * math.pi / 3, 4 * math.pi / 3]),
            -el * jnp.ones(3),
            jnp.zeros(3),
            sphere_radius=1.22,
            wheel_radii=0.0758,
        )
        p = aj.make_params(
            lay, vibration_model="coupled", contact_damping=8500.0, contact_stiffness=jnp.exp(logK)
        )
        r = aj.simulate(
            p,
            aj.constant_speed_drive(jnp.array(W) * 4),
            0.4,
            dt=1e-3,
            substeps=10,
            save_history=False,
        )
        return r.smooth_peak_displacement_m * 1e3 + r.smooth_peak_elastic_m * 1e4

    x0 = jnp.array([math.log(188208.0), 0.7])
    g = np.asarray(jax.jit(jax.grad(f))(x0))
    fj = jax.jit(f)
    assert np.all(np.isfinite(g))
    for i, h in enumerate((1e-4, 1e-5)):
        e = jnp.zeros(2).at[i].set(h)
        fd = (float(fj(x0 + e)) - float(fj(x0 - e))) / (2 * h)
        assert g[i] == pytest.approx(fd, rel=1e-4)


def test_the_coupled_model_is_the_default_and_the_thesis_reproduction_pins_its_own(tmp_path):
    """docs/model.md F13: the coupled model is the default of the library (builders, schema,
    presets, a config with no vibration key); the reproduction of thesis figures pins the
    per-contact model, and `excitation_form="eq_3_3"` asks for it by name."""
    from atlasjax._reproduce import _chapter3, _chapter4

    lay = aj.presets.atlas(math.radians(40.0), sphere_radius=1.22, wheel_radius=0.0758)
    assert aj.make_params(lay).vibration_model == "coupled"
    assert aj.thesis_atlas_params().vibration_model == "coupled"
    assert aj.thesis_orthogonal_params().vibration_model == "coupled"
    bare = tmp_path / "bare.toml"
    bare.write_text('preset = "orthogonal"\n')
    assert aj.config.load_config(bare).build().params.vibration_model == "coupled"
    assert _chapter3._orth(0.4485).vibration_model == "thesis"
    assert _chapter4._atlas("standard", 1.9e5).vibration_model == "thesis"
    with pytest.raises(ValueError, match="vibration_model='thesis'"):
        aj.thesis_orthogonal_params(excitation_form="eq_3_3")
    assert aj.thesis_orthogonal_params(
        excitation_form="eq_3_3", vibration_model="thesis"
    ).excitation_form == "eq_3_3"
