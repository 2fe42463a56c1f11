"""The optimiser's vibration term on the worst-phase steady state (`metric="worst_phase"`,
docs/model.md F22): what it computes, its gradient, and its options."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import atlasjax as aj
from atlasjax._optimize.objectives import DutyCycle, Objective, vibration_term


def _atlas():
    return aj.thesis_atlas_params(vibration_model="coupled", contact_damping=8500.0)


def _duty():
    omegas = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    return DutyCycle.default(3, vibration_omegas=omegas, directions=6)


# heavy (~30 s); the flagship's held-out and quote tests run the term end to end
@pytest.mark.slow
def test_the_term_is_the_p_mean_of_the_motions_worst_phase_peaks():
    p, duty = _atlas(), _duty()
    val, diag = vibration_term(p, duty, metric="worst_phase")
    peaks, smooth = [], []
    for Om in np.asarray(duty.vibration_omegas):
        w = aj.wheel_speeds_from_angular_velocity(p.layout, jnp.asarray(Om))
        r = aj.worst_phase_vibration(p, w)
        peaks.append(float(r.peak_m))
        smooth.append(float(r.smooth_peak_m))
    s = np.asarray(smooth)
    P = duty.smooth_p
    np.testing.assert_allclose(
        float(val), s.max() * np.mean((s / s.max()) ** P) ** (1 / P), rtol=1e-12
    )
    np.testing.assert_allclose(float(diag["vibration_true_peak"]), max(peaks), rtol=1e-12)
    assert float(diag["vibration_status"]) == 0
    # the p-mean lies between the mean and the largest smooth peak
    assert s.mean() <= float(val) <= s.max() * (1 + 1e-12)
    # pitch about y leaves one wheel (nearly) at rest: still a positive, finite peak
    assert min(peaks) > 0 and np.all(np.isfinite(peaks))


# many short and long runs (about 30 s on 2 cores): slow set; the default run keeps the
# term's value and gradient checks, and tests/test_steady_state.py proves the worst phase
# is the torus maximum
@pytest.mark.slow
def test_the_term_is_independent_of_the_duty_phases_and_horizon():
    """The runs metric depends on the phases and the horizon; the worst phase does not."""
    p = _atlas()
    a = _duty()
    b = eqx.tree_at(lambda d: d.vibration_phases, a, a.vibration_phases[:2] + 0.37)
    b = DutyCycle(**{**{f: getattr(b, f) for f in b.__dataclass_fields__}, "t1": 0.1})
    va, _ = vibration_term(p, a, metric="worst_phase")
    vb, _ = vibration_term(p, b, metric="worst_phase")
    assert float(va) == float(vb)
    ra, _ = vibration_term(p, a, metric="runs")
    rb, _ = vibration_term(p, b, metric="runs")
    assert abs(float(ra) / float(rb) - 1) > 1e-3  # the short runs do move


def test_gradient_matches_finite_differences():
    p0, duty = _atlas(), _duty()

    def f(logK):
        p = eqx.tree_at(lambda q: q.contact_stiffness, p0, p0.contact_stiffness * jnp.exp(logK))
        return vibration_term(p, duty, metric="worst_phase")[0]

    # jitted: eagerly, the value and its gradient dispatch op by op (docs/testing.md)
    f = jax.jit(f)
    x = jnp.array([0.1, -0.05, 0.02])
    g = jax.jit(jax.grad(f))(x)
    # one directional derivative (every wheel's stiffness at once) against the gradient
    u = jnp.array([1.0, -0.5, 0.25])
    h = 1e-5
    fd = np.array([(f(x + h * u) - f(x - h * u)) / (2 * h)])
    assert np.all(np.abs(np.asarray(g)) > 0)
    g = np.array([float(jnp.dot(g, u))])
    # the smooth form is smooth in K; the phases are held (envelope theorem), so the FD of
    # the value and the gradient agree to the FD's truncation
    np.testing.assert_allclose(np.asarray(g), fd, rtol=2e-4, atol=1e-3 * np.abs(fd).max())


def test_options_are_checked():
    with pytest.raises(ValueError, match="metric"):
        vibration_term(_atlas(), _duty(), metric="steady")
    Objective({"vibration": 1.0}, _duty(), options={"vibration": {"metric": "worst_phase"}})
    with pytest.raises(ValueError, match="unknown option"):
        Objective({"vibration": 1.0}, _duty(), options={"vibration": {"phases": 3}})


def test_docs_quote_the_kept_worst_phase_jump(load_script):
    """docs/model.md F22's jump measurement is the rendering of the kept
    docs/worst_phase_jump.json, and what it kept is a jump: one motion's peak moves over
    the step by more than a thousand times what its gradient predicts."""
    import json

    m = load_script("docs/scripts/worst_phase_jump.py")
    kept = json.loads(m.KEPT.read_text())
    text = m.DOC.read_text()
    assert m.quoted(text, kept) == text, "run PYTHONPATH=. python docs/scripts/worst_phase_jump.py"
    assert any(
        abs(r["peak_at_m"] - r["peak_below_m"]) > 1e3 * abs(r["predicted_change_m"])
        for r in kept["motions"]
    )
