"""The blocked fine-step pass of prescribed-speed runs (`simulate(recurrence="blocked")`, the
single-run option) against the per-macro-step sequential scan it replaces: the blocked recurrence,
the vectorised profile kernel, whole simulations (statistics, history, final state, status),
gradients, and tracing."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import atlasjax as aj
from atlasjax._recurrence import blocked_chunk, blocked_maps, chunk_plan
from atlasjax._vibration import build_linear_model, discretise, output_maps, state_space

W = (0.4, 4.8, 1.2)  # 4x the thesis speeds: more gaps per second of simulated time


def _model_maps(params, dt):
    model = build_linear_model(params)
    disc = discretise(state_space(model), dt)
    return disc.Phi, output_maps(model).C


@pytest.mark.parametrize("num_macro, substeps", [(37, 1), (11, 7), (401, 10), (3, 40)])
def test_blocked_chunk_equals_sequential_recurrence(num_macro, substeps):
    """Outputs C Z_j, the end state and the states of one chunk from a nonzero start, with
    random inputs, against Z_{j+1} = Φ Z_j + g_j step by step: reassociation only."""
    Phi, C = _model_maps(aj.thesis_orthogonal_params(contact_damping=8500.0), 2.5e-4)
    plan = chunk_plan(num_macro, substeps, Phi.shape[0], C.shape[0])
    assert plan.chunks * plan.macro == num_macro + plan.pad and 0 <= plan.pad < plan.macro
    assert plan.block * plan.blocks == plan.macro * substeps
    L = plan.macro * substeps
    rng = np.random.default_rng(3)
    G = jnp.asarray(rng.normal(size=(Phi.shape[0], L)))
    Z0 = jnp.asarray(rng.normal(size=Phi.shape[0]))
    maps = blocked_maps(Phi, C, plan, with_states=True)
    Y, ZL, Zs = jax.jit(lambda z, g: blocked_chunk(maps, plan, z, g))(Z0, G)

    def step(z, g):
        z = Phi @ z + g
        return z, (C @ z, z)

    z_ref, (Y_ref, Z_ref) = jax.lax.scan(step, Z0, G.T)
    for got, want in ((Y, Y_ref.T), (ZL, z_ref), (Zs, Z_ref.T)):
        scale = float(jnp.max(jnp.abs(want)))
        # measured 1e-15..4e-15 of the largest entry (Φ's powers formed by products)
        assert float(jnp.max(jnp.abs(got - want))) < 1e-13 * scale


def _case(name):
    if name == "thesis_profile":
        return aj.thesis_orthogonal_params(contact_damping=8500.0, profile="thesis"), 1e-3, 10
    if name == "coupled_padded":  # 5026 fine steps: 3 chunks, 2 padded macro steps
        return (
            aj.thesis_orthogonal_params(contact_damping=8500.0, vibration_model="coupled"),
            5e-4,
            7,
        )
    if name == "eq_3_3":
        p = aj.thesis_orthogonal_params(contact_damping=8500.0, excitation_form="eq_3_3",
                                        profile="half_sine", vibration_model="thesis")  # fmt: skip
        return p, 5e-4, 10
    if name == "rigid_contact":
        return aj.thesis_orthogonal_params(rigid_contact=True), 1e-3, 10
    if name == "rigid":
        return aj.thesis_orthogonal_params(rigid_contact=True, rigid_mount=True), 1e-3, 10
    raise KeyError(name)


FIELDS = (
    "peak_displacement_m",
    "peak_elastic_displacement_m",
    "smooth_peak_displacement_m",
    "smooth_peak_elastic_m",
    "min_slip_margin_n",
    "required_normal_forces_n",
    "required_preload_n",
    "max_dynamic_normal_force_n",
    "final_state",
    "final_q",
    "final_wheel_angles",
)


def _assert_same(a, b, rtol):
    """Every leaf within `rtol` of the largest magnitude of its reference leaf."""
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
        x, y = np.asarray(x), np.asarray(y)
        assert x.shape == y.shape
        scale = float(np.max(np.abs(y))) if y.size else 0.0
        assert float(np.max(np.abs(x - y), initial=0.0)) <= rtol * scale


# the printed profile and the fully rigid case take the code paths of the others (~9 s each)
@pytest.mark.parametrize("name", [
    pytest.param("thesis_profile", marks=pytest.mark.slow), "coupled_padded", "eq_3_3",
    "rigid_contact", pytest.param("rigid", marks=pytest.mark.slow),
])  # fmt: skip
def test_blocked_pass_equals_sequential_scan(name):
    """Statistics, final state, status and the saved history of the blocked pass equal the
    sequential scan's to 1e-10 (reassociated sums: measured ≤ 2e-12), with a ramped speed
    schedule (θ̈ ≠ 0 inside and between the macro steps) and a platform force."""
    params, dt, sub = _case(name)
    t1 = 2.51 if name == "coupled_padded" else 0.4
    drive = aj.constant_speed_drive(W, platform_force=(3.0, -2.0, 1.0))
    ramp = aj.Schedule(jnp.array([0.0, 0.13, 0.3]), jnp.array([W, [1.0, 3.0, -0.5], W]))
    drive = eqx.tree_at(lambda d: d.wheel, drive, ramp)
    run = {
        rec: aj.simulate(params, drive, t1, dt=dt, substeps=sub, recurrence=rec)
        for rec in ("sequential", "blocked")
    }
    a, b = run["blocked"], run["sequential"]
    assert int(a.status) == int(b.status) == 0
    assert a.num_steps == b.num_steps and a.num_macro_steps == b.num_macro_steps
    _assert_same([getattr(a, f) for f in FIELDS], [getattr(b, f) for f in FIELDS], 1e-10)
    _assert_same(a.trajectory, b.trajectory, 1e-10)
    assert float(a.peak_displacement_m) > 0.0


def _objective(x, rec, checkpoint=False):
    """An objective of the statistics of one run, of x = (log K, log C, η)."""
    p = eqx.tree_at(
        lambda q: (q.contact_stiffness, q.contact_damping, q.shape.roundness),
        aj.thesis_orthogonal_params(contact_damping=8500.0),
        (188208.0 * jnp.exp(x[0]) * jnp.ones(3), 8500.0 * jnp.exp(x[1]) * jnp.ones(3),
         x[2] * jnp.ones(3)),
    )  # fmt: skip
    r = aj.simulate(p, aj.constant_speed_drive(W), 0.3, dt=1e-3, substeps=10,
                    save_history=False, recurrence=rec, checkpoint=checkpoint)  # fmt: skip
    return r.smooth_peak_elastic_m * 1e4 + 1e-3 * r.required_preload_n + r.peak_displacement_m * 1e3


X0_GRAD = (0.1, -0.2, 0.4485)


def test_blocked_gradients_equal_sequential():
    """Reverse-mode gradient of the blocked pass (residuals stored) = the sequential scan's."""
    x0 = jnp.array(X0_GRAD)
    g_seq = jax.jit(jax.grad(lambda x: _objective(x, "sequential")))(x0)
    g_blk = jax.jit(jax.grad(lambda x: _objective(x, "blocked")))(x0)
    assert bool(jnp.all(jnp.isfinite(g_seq))) and float(jnp.min(jnp.abs(g_seq))) > 1e-8
    np.testing.assert_allclose(g_blk, g_seq, rtol=1e-9)


# -m slow (2 more gradient compiles, ~15 s): per-chunk remat and forward mode reuse the
# blocked chunk function that the default run differentiates above
@pytest.mark.slow
def test_blocked_remat_and_forward_mode_equal_the_stored_gradient():
    """Per-chunk rematerialisation gives the stored-residual gradient to 1e-12, and forward
    mode the same directional derivative (accumulated in another order) to 1e-9."""
    x0 = jnp.array(X0_GRAD)
    g_blk = jax.jit(jax.grad(lambda x: _objective(x, "blocked")))(x0)
    g_rem = jax.jit(jax.grad(lambda x: _objective(x, "blocked", True)))(x0)
    np.testing.assert_allclose(g_rem, g_blk, rtol=1e-12)
    v = jnp.array([0.3, -1.0, 0.5])
    d_blk = jax.jit(lambda y: jax.jvp(lambda x: _objective(x, "blocked"), (y,), (v,))[1])(x0)
    assert float(d_blk) == pytest.approx(float(g_blk @ v), rel=1e-9)


def test_blocked_pass_does_not_retrace_and_rejects_unknown_recurrence():
    drive = aj.constant_speed_drive(W)

    @jax.jit
    @eqx.debug.assert_max_traces(max_traces=1)
    def run(p):
        return aj.simulate(
            p, drive, 0.1, dt=1e-3, substeps=10, save_history=False, recurrence="blocked"
        ).peak_displacement_m

    run(aj.thesis_orthogonal_params(contact_damping=10.0))
    run(aj.thesis_orthogonal_params(contact_damping=20.0, contact_stiffness=1e5))
    with pytest.raises(ValueError, match="`recurrence`"):
        aj.simulate(aj.thesis_orthogonal_params(), drive, 0.1, recurrence="modal")
