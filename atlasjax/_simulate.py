"""The structure-exploiting simulator (fast path).

The thesis model separates into a rigid-body part (sphere rotation, wheel angles, platform;
eqs. 2.21, 3.38-3.40, 3.43-3.44) that does not depend on the vibration, and a linear
time-invariant vibration part driven by the wheel-shape excitation (eqs. 3.41-3.42). The
simulator exploits that:

- macro steps of length H = `substeps`·dt advance the rigid part: exactly for prescribed
  wheel speeds (the schedule is integrated in closed form; all macro steps are evaluated
  up front, vectorised, since the rigid part does not depend on the vibration), with a
  diffrax `Tsit5` step per macro step for wheel torques;
- inside each macro step, `substeps` fine steps advance the vibration state with the exact
  first-order-hold discretisation (`_vibration.discretise`) of the LTI system, the wheel
  angles interpolated by cubic Hermite from the macro step;
- running peaks and smooth-peak accumulators are carried, never 10⁵-step histories; the
  history is saved once per macro step only when asked.

A tight-tolerance monolithic diffrax solve of the same equations (`_reference.py`) and an
independent scipy implementation (atlasjax/_reproduce/_scipy_reference.py) cross-check this path.
"""

from __future__ import annotations

import functools
import inspect
import math

import equinox as eqx
import jax
import jax.numpy as jnp

from ._custom_types import Array
from ._dynamics import (
    minimum_normal_forces,
    preload_response,
    static_normal_forces,
    torque_drive_acceleration,
    traction_forces,
    traction_from_torques,
    traction_map,
)
from ._kinematics import constraint_rows, jacobian, rolling_directions
from ._limits import MIN_STEPS_PER_PASS, estimate, out_of_reach
from ._metrics import safe_norm
from ._params import PlatformParams
from ._quaternion import quat_derivative, quat_exp, quat_mul
from ._recurrence import blocked_maps, chunk_plan, chunk_recurrence
from ._schedule import Schedule
from ._status import Status
from ._status import status_message as _status_message
from ._steady_state import superposition_run
from ._vibration import (
    build_linear_model,
    discretise,
    equilibrium_state,
    excitation_scale,
    output_maps,
    outputs,
    state_space,
    velocity_maps,
)
from ._wheel_shape import (
    ProfileConstants,
    profile_constants,
    profile_derivatives,
    profile_value_rate,
    profile_value_rate_fast,
    profile_value_rate_members_last,
    rolling_radius,
)

DRIVE_MODES = ("speed", "torque")
RECURRENCES = ("blocked", "sequential", "superposition")

#: The simulator's codes of the shared `Status` (messages: `aj.status_message`).
STATUS_OK = int(Status.OK)
STATUS_NONFINITE = int(Status.NONFINITE)
STATUS_UNSTABLE = int(Status.UNSTABLE)
STATUS_UNRESOLVED = int(Status.UNRESOLVED)


class Drive(eqx.Module):
    """Inputs of a simulation.

    - `mode` (static): "speed" (prescribed wheel speeds ω(t), the thesis' vibration studies)
      or "torque" (wheel torques T(t), §3.2.1 "perfect world").
    - `wheel`: `Schedule` of wheel speeds [rad/s] or torques [N m], width = wheels.
    - `platform_force`: `Schedule` of the platform force P [N], width 3.
    - `wheel_angles0` [rad], `q0` (unit quaternion), `Omega0` [rad/s] (torque mode only).
    """

    wheel: Schedule
    platform_force: Schedule
    wheel_angles0: Array
    q0: Array
    Omega0: Array
    mode: str = eqx.field(static=True, default="speed")

    def __check_init__(self):
        if self.mode not in DRIVE_MODES:
            raise ValueError(f"`mode` must be one of {DRIVE_MODES}, got {self.mode!r}.")
        if self.platform_force.width != 3:
            raise ValueError(
                f"`platform_force` schedule must have 3 columns, got {self.platform_force.width}."
            )
        if jnp.shape(self.q0) != (4,) or jnp.shape(self.Omega0) != (3,):
            raise ValueError("`q0` must have shape (4,) and `Omega0` shape (3,).")


def constant_speed_drive(wheel_speeds, *, platform_force=(0.0, 0.0, 0.0), wheel_angles0=None):
    """Constant wheel speeds [rad/s] from rest at θ = 0 (the thesis' vibration cases)."""
    w = jnp.asarray(wheel_speeds, dtype=float)
    n = w.shape[0]
    return Drive(
        wheel=Schedule.constant(w),
        platform_force=Schedule.constant(platform_force),
        wheel_angles0=jnp.zeros(n) if wheel_angles0 is None else jnp.asarray(wheel_angles0),
        q0=jnp.array([1.0, 0, 0, 0]),
        Omega0=jnp.zeros(3),
        mode="speed",
    )


def constant_torque_drive(torques, *, platform_force=(0.0, 0.0, 0.0)):
    """Constant wheel torques [N m] and platform force [N] from rest (the §3.2.1 steps)."""
    T = jnp.asarray(torques, dtype=float)
    return Drive(
        wheel=Schedule.constant(T),
        platform_force=Schedule.constant(platform_force),
        wheel_angles0=jnp.zeros(T.shape[0]),
        q0=jnp.array([1.0, 0, 0, 0]),
        Omega0=jnp.zeros(3),
        mode="torque",
    )


class Peaks(eqx.Module):
    """Running statistics carried through the scan (per simulation)."""

    peak_displacement: Array  # max_t |ΔR| [m]
    peak_elastic: Array  # max_t |ΔR − ΔR_rigid| [m]
    sum_p: Array  # Σ (|ΔR|/s)^p
    sum_p_elastic: Array
    min_margin: Array  # (wheels,) min_t (μ N − |λ|/sin α) [N]
    required_normal: Array  # (wheels,) max_t (N_min − ΔN) [N]
    max_abs_dN: Array  # (wheels,) max_t |ΔN| [N]
    count: Array


class Trajectory(eqx.Module):
    """History saved once per macro step (all arrays have a leading time axis).

    `Omega` is the thesis' rigid kinematics J ω (eqs. 2.19/2.31), which drives the attitude;
    `Omega_rolling` the rate a rigid roller-level contact gives for the same wheel speeds:
    the gap's effective rolling radius and the sphere-centre motion included (see
    `rolling_rate_correction`)."""

    ts: Array
    q: Array
    Omega: Array
    Omega_rolling: Array
    wheel_angles: Array
    wheel_speeds: Array
    platform_position: Array
    platform_velocity: Array
    displacement: Array
    elastic_displacement: Array
    normal_forces: Array
    traction: Array
    slip_margin: Array


class SimulationResult(eqx.Module):
    """What `simulate` returns. Units: SI. `status`: a shared `Status` code, 0 = ok,
    1 non-finite, 2 unstable vibration model, 5 roller passes not resolved by `dt`
    (`roller_pass_hz` = max over the run and the wheels of nᵢ |ωᵢ| / 2π [Hz] and
    `steps_per_roller_pass` = 1 / (f dt), below `MIN_STEPS_PER_PASS` = 8).

    Rotation-rate fields, from the macro-step samples of `Omega_rolling` (see `Trajectory`;
    NaN without `save_history`, since the rolling rate is evaluated with the history only):
    `mean_rolling_rate` and `mean_kinematic_rate` (3,) [rad/s], the time means of Ω_rolling
    and of J ω; `mean_rate_error` = |mean Ω_rolling − mean J ω| / |mean J ω| (a fraction; the
    mean rate loss of the gaps); `rate_ripple_peak` = max_t |Ω_rolling − J ω| / |J ω| and
    `rate_ripple_p2p` = max_t − min_t of |Ω_rolling| / |J ω| (fractions)."""

    trajectory: Trajectory | None
    peak_displacement_m: Array
    peak_elastic_displacement_m: Array
    smooth_peak_displacement_m: Array
    smooth_peak_elastic_m: Array
    min_slip_margin_n: Array
    required_normal_forces_n: Array
    static_normal_forces_n: Array
    required_preload_n: Array
    max_dynamic_normal_force_n: Array
    final_q: Array
    final_Omega: Array
    final_wheel_angles: Array
    final_state: Array
    mean_rolling_rate: Array
    mean_kinematic_rate: Array
    mean_rate_error: Array
    rate_ripple_peak: Array
    rate_ripple_p2p: Array
    roller_pass_hz: Array
    steps_per_roller_pass: Array
    num_steps: int = eqx.field(static=True)
    num_macro_steps: int = eqx.field(static=True)
    status: Array = None


def _rigid_fields(params, drive, t, y):
    """Rigid-body vector field f(t, y, args) for torque drive; y = (q, Ω, θ)."""
    q, Om, th = y
    lay = params.layout
    a_l = drive.platform_force(t) / params.total_mass
    Om_dot = torque_drive_acceleration(params, q, Om, drive.wheel(t), a_l)
    w = (lay.sphere_radius / lay.wheel_radii) * (constraint_rows(lay) @ Om)
    return quat_derivative(q, Om), Om_dot, w


def rigid_vector_field(t, y, args):
    """diffrax-shaped f(t, y, args) of the torque-driven rigid part; args = (params, drive)."""
    params, drive = args
    return _rigid_fields(params, drive, t, y)


class _Macro(eqx.Module):
    t: Array
    q: Array
    Om: Array
    th: Array
    w: Array
    lam: Array
    a: Array
    Rl: Array
    Vl: Array


class _RigidMaps(eqx.Module):
    """Layout-constant maps of the rigid part, factored once per simulation (not per step):
    the forward Jacobian (Ω = J ω, eq. 2.19/2.31), the static normal forces and the traction
    map (eq. 3.40)."""

    J: Array
    N0: Array
    tmap: Array


def _rigid_speed_path(params, maps, drive, q0, H, n_macro):
    """The rigid part at t_k = k H, k = 0..n_macro, for prescribed wheel speeds: the same
    formulas as a step-by-step evaluation (closed-form wheel angles, Ω = J ω, exponential
    midpoint attitude steps, λ from eq. 3.40, trapezoidal platform position)."""
    ts = jnp.arange(n_macro + 1, dtype=float) * H
    w = jax.vmap(drive.wheel)(ts)
    th = drive.wheel_angles0 + jax.vmap(drive.wheel.integral)(ts)
    Om = w @ maps.J.T
    Om_dot = jax.vmap(drive.wheel.rate)(ts) @ maps.J.T
    a = jax.vmap(drive.platform_force)(ts) / params.total_mass
    Om_mid = jax.vmap(drive.wheel)(ts[:-1] + 0.5 * H) @ maps.J.T

    # attitude: q_{k+1} = exp(½ H Ω_mid,k) ∘ q_k (exponential midpoint), the running
    # product E_k ∘ … ∘ E_0 ∘ q0
    qs = _attitude_path(q0, Om_mid, H)
    q = jnp.concatenate([q0[None], qs], 0)
    lam = jax.vmap(
        lambda q_, o, od, a_: traction_forces(params, q_, o, od, a_, N0=maps.N0, tmap=maps.tmap)
    )(q, Om, Om_dot, a)
    Vl = jax.vmap(drive.platform_force.integral)(ts) / params.total_mass
    Rl = jnp.concatenate([jnp.zeros((1, 3)), jnp.cumsum(0.5 * (Vl[:-1] + Vl[1:]) * H, 0)], 0)
    return _Macro(ts, q, Om, th, w, lam, a, Rl, Vl)


def _attitude_path(q0, Om_mid, H):
    """q_1..q_n of q_{k+1} = exp(½ H Ω_mid,k) ∘ q_k, normalised: a sequential scan of the
    products. (An associative scan, log-depth, was replaced: on CPU, for 1000 steps, it
    compiled in 0.72 s against 0.12 s and its gradient in 2.65 s against 0.29 s, and ran
    slower: 81 against 74 µs, gradient 207 against 161 µs; results agree to 1.2e-15.)"""

    def step(q, e):
        q = quat_mul(e, q)
        return q, q

    qs = jax.lax.scan(step, q0, quat_exp(0.5 * H * Om_mid))[1]
    return qs / safe_norm(qs)[:, None]


def _simulate(
    params: PlatformParams,
    drive: Drive,
    t1: float,
    *,
    dt: float = 2.5e-4,
    substeps: int = 40,
    save_history: bool = True,
    smooth_p: float = 16.0,
    unroll: int = 1,
    checkpoint: bool | str = "auto",
    X0=None,
    progress=None,
    recurrence: str = "sequential",
) -> SimulationResult:
    """Simulate the platform from t = 0 to `t1` [s] (fast path, see module docstring).

    **Arguments:**

    - `params`: `PlatformParams`; `drive`: `Drive`.
    - `t1`, `dt` [s], `substeps`: Python numbers (they fix the scan lengths: changing them
      recompiles). The vibration step is `dt`; the rigid part steps every `substeps`·dt.
      Each call is compiled as one program, cached on the array shapes and these and the
      other keyword options (`progress` by identity); under an outer `jit` it is inlined.
    - `save_history`: keep a `Trajectory` sampled every macro step (off for batches).
    - `smooth_p`: exponent of the smooth peak (a time-averaged p-norm, ≤ the true peak).
    - `X0`: initial reduced vibration state (default: rest in static equilibrium).
    - `unroll`: unrolling of the fine-step LTI loop (performance only).
    - `checkpoint`: rematerialise each macro step in reverse mode (True: memory for the
      gradient O(macro steps × carry), one extra forward pass of compute) or store its
      residuals (False: about 2-3× cheaper gradients, memory O(steps)). "auto" (default)
      stores them while the estimate (`gradient_memory_estimate`) is below 32 MB per
      simulation. Under `vmap(grad)` the memory multiplies by the batch size: pass True
      for large batched gradients. Forward runs and forward-mode derivatives are unaffected.
    - `progress`: optional host callable `progress(done, total)` (macro steps), called through
      `jax.debug.callback` about 100 times over the run (for progress bars; calls may arrive
      out of order; under `vmap` once per member); the blocked pass reports once per chunk
      (~2000 fine steps), at most about 100 times. None (default) adds nothing to the program.
    - `recurrence`: "sequential" (default): one scan step per macro step and one per fine
      step; "blocked": for prescribed speeds, the vibration runs chunk by chunk, each
      chunk's excitation evaluated at once and its fine-step recurrence in exact blocked
      form (`_recurrence.py`). Both give the same results to rounding (tested to 1e-10).
      "blocked" makes a single run about 2.4x faster but a member of a vmapped batch about
      1.5x slower (docs/performance.md), so batched callers (Monte Carlo, the optimiser's
      vibration term, robust design) keep the default and single runs (`atlasjax
      simulate`, the MuJoCo validation) ask for "blocked". Torque drives always use the
      sequential scan. "superposition": for constant wheel speeds and a constant platform
      force, the vibration is the sum of each wheel's periodic response over one roller
      pitch and the modal transient (`superposition_run`, default nodes), evaluated on the
      fine grid in blocks, with no sequential pass over the horizon; the rigid part,
      the slip margin and the required normal forces as the recurrence's. Its nodes are
      not the fine steps, so its figures equal the recurrence's to the discretisation
      error (second order between the nodes; tests/test_steady_state.py), not to
      rounding. No history, no progress reports, no printed eq. 3.3 forcing (each is a
      `ValueError` naming the option).

    **Returns:** `SimulationResult`. Never raises on value problems: a non-finite state sets
    `status`, so one bad member does not kill a vmapped batch; so does a vibration step
    that does not resolve the fastest roller pass (`Status.UNRESOLVED`: the numbers then
    describe `dt`, not the platform).

    **Raises:** `ValueError` at trace time on structural problems, and for a run out of
    reach: more than `ATLASJAX_MAX_STEPS` (10¹¹) fine steps or an estimated memory above
    half the machine's (`_limits.py`; the message names `t1` and the estimate), before
    anything is compiled.
    """
    if not (math.isfinite(t1) and math.isfinite(dt)) or t1 <= 0 or dt <= 0:
        raise ValueError(f"time span must be non-empty and forward: got t1={t1}, dt={dt}.")
    if dt > t1:
        raise ValueError(f"`dt` = {dt:g} s must not exceed `t1` = {t1:g} s.")
    substeps = int(substeps)
    if substeps < 1:
        raise ValueError(f"`substeps` must be >= 1, got {substeps}.")
    n = params.num_wheels
    if drive.wheel.width != n:
        raise ValueError(
            f"`drive.wheel` schedule has {drive.wheel.width} columns, the layout has {n} wheels."
        )
    if jnp.shape(drive.wheel_angles0) != (n,):
        raise ValueError(f"`wheel_angles0` must have shape ({n},).")
    H = dt * substeps
    n_macro = max(1, int(math.ceil(t1 / H - 1e-9)))
    why = out_of_reach(
        estimate(t1, dt, substeps, n, save_history=save_history),
        f"`t1` = {t1:g} s",
        dt="`dt`",
        more=" or `substeps`",
    )
    if why:
        raise ValueError(f"simulate: {why}")
    if recurrence not in RECURRENCES:
        raise ValueError(f"`recurrence` must be one of {RECURRENCES}, got {recurrence!r}.")
    if checkpoint not in (True, False, "auto"):
        raise ValueError(f"`checkpoint` must be True, False or 'auto', got {checkpoint!r}.")
    if recurrence == "superposition":  # before the recurrence's own set-up, which it skips
        _check_superposition(params, drive, save_history, progress)
        return _superposition_result(params, drive, n_macro, substeps, dt, smooth_p, X0)
    lay = params.layout
    R = lay.sphere_radius
    model = build_linear_model(params)
    nz = model.num_dof
    rdd_input = params.excitation_form == "eq_3_3"
    if nz:
        disc = discretise(state_space(model), dt, with_rddot=rdd_input)
    N0 = static_normal_forces(params)
    maps = _RigidMaps(jacobian(lay), N0, traction_map(params))
    scale = excitation_scale(params)
    A_rows = constraint_rows(lay)
    import diffrax  # here, not at the top: diffrax costs 0.4 s of every command's start

    term = diffrax.ODETerm(rigid_vector_field)
    solver = diffrax.Tsit5()
    args = (params, drive)

    # ---- the vibration step in "Z form": with X_k the FOH state and u_k = [e, a, (r̈)] the
    #      inputs at fine step k, X_{k+1} = Φ X_k + W0 u_k + W1 u_{k+1}. Z_k = X_k − W1 u_k gives
    #      Z_{k+1} = Φ Z_k + Γ u_k (Γ = Φ W1 + W0) and the outputs y_k = C X_k + D_e e_k + D_v ė_k
    #      = C Z_k + D_u u_k + D_v ė_k (D_u = C W1 + [D_e 0]): one input product, one LTI
    #      recurrence and one output product per macro step, exactly the same arithmetic.
    omap = output_maps(model)
    n_u = n + 3 + (n if rdd_input else 0)
    if nz:
        W1 = disc.W1
        Gam = disc.Phi @ W1 + disc.W0
        Du = omap.C @ W1
    else:
        W1 = jnp.zeros((0, n_u))
        Gam = jnp.zeros((0, n_u))
        Du = jnp.zeros((omap.C.shape[0], n_u))
    Du = Du.at[:, :n].add(omap.D_e)
    Gam_e, Gam_a, Gam_r = Gam[:, :n], Gam[:, n : n + 3], Gam[:, n + 3 :]
    Du_e, Du_a, Du_r = Du[:, :n], Du[:, n : n + 3], Du[:, n + 3 :]
    Du_ev = jnp.concatenate([Du_e, omap.D_v], 1)  # acts on [e, ė]
    Gam_ev = jnp.concatenate([Gam_e, jnp.zeros_like(Gam_e)], 1)
    DG_ev = jnp.concatenate([Du_ev, Gam_ev], 0)  # [outputs; state] per unit [e, ė]

    # ---- initial macro state
    q0 = drive.q0 / safe_norm(drive.q0)
    if drive.mode == "speed":
        # prescribed speeds: the rigid part does not depend on the vibration, so it is
        # evaluated for all macro steps at once (vectorised; only the attitude needs a short
        # scan); the main scan, and its reverse pass, then carry the vibration alone
        ms = _rigid_speed_path(params, maps, drive, q0, H, n_macro)
        w0, th0, Om0, lam0, a0 = ms.w[0], ms.th[0], ms.Om[0], ms.lam[0], ms.a[0]
    else:
        Om0 = drive.Omega0
        th0 = drive.wheel_angles0
        w0 = (R / lay.wheel_radii) * (A_rows @ Om0)
        a0 = drive.platform_force(0.0) / params.total_mass
        lam0 = traction_from_torques(params, q0, Om0, drive.wheel(0.0), a0)
    m0 = _Macro(jnp.asarray(0.0), q0, Om0, th0, w0, lam0, a0, jnp.zeros(3), jnp.zeros(3))
    prof = profile_constants(params.shape, R)  # θ-independent: once, outside the scan
    e0, de0, _ = profile_derivatives(params.shape.form, prof, th0)
    X_init = (
        (equilibrium_state(model, e0) if X0 is None else jnp.asarray(X0)) if nz else (jnp.zeros(0))
    )  # X0 = None: `rest_state`'s
    # rolling rate (eqs. 2.8-2.9 with the effective rolling radius and a moving centre):
    # R aᵢ·Ω = r_eff,ᵢ ωᵢ − dᵢ·Ṙ_c with dᵢ = v̂ᵢ − cot αᵢ (R̂ᵢ × v̂ᵢ), so Ω = J ω + ΔΩ
    # (evaluated with the history only: nothing of it is traced into a batch or objective)
    if save_history:
        Cv, Dv = velocity_maps(model)
        d_rows = rolling_directions(lay)
        r_base = params.shape.base_radius

        def rate_correction(th_, w_, v_c):
            r_eff = rolling_radius(params.shape.form, prof, th_, r_base)
            return maps.J @ (((r_eff - r_base) * w_ - d_rows @ v_c) / lay.wheel_radii)

        v_c0 = (Cv @ X_init if nz else 0.0) + Dv @ (de0 * w0)
    # (the r̈ entry is a placeholder: every macro step restarts from its own r̈, see below)
    u_init = jnp.concatenate([e0, a0] + ([jnp.zeros(n)] if rdd_input else []))
    zeros_n = jnp.zeros(n)
    stats0 = Peaks(
        jnp.asarray(0.0),
        jnp.asarray(0.0),
        jnp.asarray(0.0),
        jnp.asarray(0.0),
        jnp.full((n,), jnp.inf),
        jnp.full((n,), -jnp.inf),
        zeros_n,
        jnp.asarray(0.0),
    )

    def update_stats(st, dR, el, dN, Nmin):
        """Fold a block of fine-step outputs (leading axis: fine steps) into the stats;
        `Nmin`: the friction-limit normal forces (eq. 3.46) at the same fine steps."""
        r2 = jnp.sum(dR * dR, -1)
        e2 = jnp.sum(el * el, -1)
        margin = params.friction * (N0 + dN - Nmin)
        return Peaks(
            jnp.maximum(st.peak_displacement, _safe_sqrt(jnp.max(r2))),
            jnp.maximum(st.peak_elastic, _safe_sqrt(jnp.max(e2))),
            st.sum_p + jnp.sum(_half_power(r2 / scale**2, smooth_p)),
            st.sum_p_elastic + jnp.sum(_half_power(e2 / scale**2, smooth_p)),
            jnp.minimum(st.min_margin, jnp.min(margin, 0)),
            jnp.maximum(st.required_normal, jnp.max(Nmin - dN, 0)),
            jnp.maximum(st.max_abs_dN, jnp.max(jnp.abs(dN), 0)),
            st.count + r2.shape[0],
        )

    # fine-step fractions s_j = j/K, j = 0..K, of the macro step and the Hermite basis
    sj = jnp.arange(substeps + 1, dtype=float)[:, None] / substeps
    h00, h10 = 2 * sj**3 - 3 * sj**2 + 1, sj**3 - 2 * sj**2 + sj
    h01, h11 = -2 * sj**3 + 3 * sj**2, sj**3 - sj**2
    dh00, dh10 = (6 * sj**2 - 6 * sj) / H, 3 * sj**2 - 4 * sj + 1
    dh01, dh11 = (-6 * sj**2 + 6 * sj) / H, 3 * sj**2 - 2 * sj
    d2h00, d2h10 = (12 * sj - 6) / H**2, (6 * sj - 4) / H
    d2h01, d2h11 = (-12 * sj + 6) / H**2, (6 * sj - 2) / H

    def macro_step(carry, xs):
        m, Z, u_last, stats, pass_rate = carry
        # -- rigid part
        if drive.mode == "speed":  # precomputed for all macro steps (below)
            k, m, m1, Nmin = xs
            t_next, q1, Om1, th1, w1, lam1, a1 = m1.t, m1.q, m1.Om, m1.th, m1.w, m1.lam, m1.a
            Rl1, Vl1 = m1.Rl, m1.Vl
        else:
            k = xs
            t_next = (k + 1.0) * H
            y0 = (m.q, m.Om, m.th)
            st0 = solver.init(term, m.t, t_next, y0, args)
            y1, _, _, _, _ = solver.step(term, m.t, t_next, y0, args, st0, made_jump=False)
            q1 = y1[0] / safe_norm(y1[0])
            Om1, th1 = y1[1], y1[2]
            w1 = (R / lay.wheel_radii) * (A_rows @ Om1)
            a1 = drive.platform_force(t_next) / params.total_mass
            lam1 = traction_from_torques(params, q1, Om1, drive.wheel(t_next), a1)
            Vl1 = drive.platform_force.integral(t_next) / params.total_mass
            Rl1 = m.Rl + 0.5 * (m.Vl + Vl1) * H
            m1 = _Macro(t_next, q1, Om1, th1, w1, lam1, a1, Rl1, Vl1)
            pass_rate = jnp.maximum(pass_rate, _roller_pass_rate(w1, num_rollers))

        # -- vibration fine steps j = 0..K, vectorised over the macro step except for the LTI
        #    recurrence: cubic Hermite θ(s), linear a(s) and λ(s); one profile evaluation.
        th = h00 * m.th + h10 * H * m.w + h01 * th1 + h11 * H * w1
        thd = dh00 * m.th + dh10 * m.w + dh01 * th1 + dh11 * w1
        ev = _profile(params.shape.form)(*prof, th, thd)  # [e, ė], (K+1, 2n)
        s_in, s_out = sj[:-1], sj[1:]
        if drive.mode != "speed":
            Nmin = minimum_normal_forces(params, (1 - s_out) * m.lam + s_out * lam1)
        if rdd_input:  # smooth part of r̈_w = θ̇² r_w″ + θ̈ r_w′ (eq. 3.3)
            _, de, d2e = profile_derivatives(params.shape.form, prof, th)
            thdd = d2h00 * m.th + d2h10 * m.w + d2h01 * th1 + d2h11 * w1
            rdd = thd**2 * d2e + thdd * de
        # one product for both uses (slicing ev first would make XLA evaluate it twice)
        evp = ev @ DG_ev.T  # (K+1, outputs + state)
        ny = Du_ev.shape[0]
        Y = evp[1:, :ny] + (1 - s_out) * (Du_a @ m.a) + s_out * (Du_a @ a1)
        if rdd_input:
            Y = Y + rdd[1:] @ Du_r.T
        if nz:
            if rdd_input:
                # θ̈ of the Hermite interpolant jumps at macro boundaries, so r̈ does: restart
                # the FOH from this step's own r̈ (X is continuous, Z = X − W1 u is not).
                Z = Z + W1[:, n + 3 :] @ (u_last[n + 3 :] - rdd[0])
            G = evp[:-1, ny:] + (1 - s_in) * (Gam_a @ m.a) + s_in * (Gam_a @ a1)
            if rdd_input:
                G = G + rdd[:-1] @ Gam_r.T

            Z1, CZ = _lti_outputs(disc.Phi, omap.C, Z, G, unroll)
            Y = Y + CZ
        else:
            Z1 = Z
        dR, el, dN = Y[:, :3], Y[:, 3:6], Y[:, 6:]
        u1 = jnp.concatenate([ev[-1, :n], a1] + ([rdd[-1]] if rdd_input else []))
        stats1 = update_stats(stats, dR, el, dN, Nmin)
        if progress is not None:
            done = k + 1.0
            report = (jnp.mod(done, every) == 0) | (done == n_macro)
            _progress_if(report, done, n_macro, progress)
        if save_history:
            # the rolling rate at the macro-step end: X = Z + W1 u there (as Xf below). Only
            # with the history: a running statistic of it in the scan cost +65 % on the 10-s
            # benchmark (small per-step ops at 4000 macro steps)
            X1 = Z1 + W1 @ u1 if nz else Z1
            v_c = (Cv @ X1 if nz else 0.0) + Dv @ ev[-1, n:]
            Om_roll1 = Om1 + rate_correction(th1, w1, v_c)
            Ntot = N0 + dN[-1]
            margin = params.friction * (Ntot - minimum_normal_forces(params, lam1))
            rec = (t_next, q1, Om1, Om_roll1, th1, w1, Rl1, Vl1, dR[-1], el[-1], Ntot, lam1, margin)
        else:
            rec = None
        return (m1, Z1, u1, stats1, pass_rate), rec

    Z_init = X_init - W1 @ u_init
    every = max(1, n_macro // 100)
    if checkpoint == "auto":
        remat = gradient_memory_estimate(n_macro, substeps, nz, n) > _AUTO_CHECKPOINT_BYTES
    else:
        remat = bool(checkpoint)
    ks = jnp.arange(n_macro, dtype=float)
    if drive.mode == "speed" and recurrence == "blocked":
        mf = jax.tree.map(lambda x: x[-1], ms)
        Zf, uf, stats, hist = _blocked_speed_pass(
            ms=ms,
            n_macro=n_macro,
            substeps=substeps,
            H=H,
            Z_init=Z_init,
            u_init=u_init,
            stats0=stats0,
            hermite=(sj, h00, h10, h01, h11, dh00, dh10, dh01, dh11, d2h00, d2h10, d2h01, d2h11),
            maps=dict(
                Phi=disc.Phi if nz else None,
                C=omap.C,
                W1=W1,
                DG_ev=DG_ev,
                Du_a=Du_a,
                Du_r=Du_r,
                Gam_a=Gam_a,
                Gam_r=Gam_r,
            ),
            params=params,
            prof=prof,
            rdd_input=rdd_input,
            nz=nz,
            N0=N0,
            scale=scale,
            smooth_p=smooth_p,
            remat=remat,
            progress=progress,
            history=(Cv, Dv, rate_correction) if save_history else None,
        )
    elif drive.mode == "speed":
        m_prev = jax.tree.map(lambda x: x[:-1], ms)
        m_next = jax.tree.map(lambda x: x[1:], ms)
        # the friction-limit normal forces (eq. 3.46) at every fine step do not depend on the
        # vibration either: evaluated here, vectorised (about as much memory as the rigid path
        # itself), so the scan only compares them with ΔN and its reverse pass hands their
        # cotangents to one vectorised pullback (placement gradient of the required preload
        # on the 10-s benchmark: 18 -> 13 ms)
        s_out = sj[1:]
        lam_fine = (1 - s_out) * m_prev.lam[:, None] + s_out * m_next.lam[:, None]
        xs = (ks, m_prev, m_next, minimum_normal_forces(params, lam_fine))
    else:
        xs = ks
    num_rollers = params.shape.num_rollers
    if drive.mode == "speed":  # the whole wheel-speed path is known
        pass_rate = _roller_pass_rate(ms.w, num_rollers)
    else:
        pass_rate = _roller_pass_rate(w0, num_rollers)
    if drive.mode != "speed" or recurrence != "blocked":
        (mf, Zf, uf, stats, pass_rate), hist = jax.lax.scan(
            jax.checkpoint(macro_step) if remat else macro_step,
            (m0, Z_init, u_init, stats0, pass_rate),
            xs,
        )
    Xf = Zf + W1 @ uf
    traj = None
    if save_history:
        dR0, el0, dN0 = outputs(model, X_init, e0, de0 * w0)
        margin0 = (
            params.friction * (N0 + dN0) - minimum_normal_forces(params, lam0) * params.friction
        )
        first = (
            jnp.asarray(0.0),
            q0,
            Om0,
            Om0 + rate_correction(th0, w0, v_c0),
            th0,
            w0,
            jnp.zeros(3),
            jnp.zeros(3),
            dR0,
            el0,
            N0 + dN0,
            lam0,
            margin0,
        )
        cat = [jnp.concatenate([jnp.asarray(f)[None], h], 0) for f, h in zip(first, hist)]
        traj = Trajectory(*cat)
    count = stats.count
    rates = _rate_statistics(traj) if save_history else _no_rate_statistics()
    smooth = scale * _safe_root(stats.sum_p / count, smooth_p)
    smooth_el = scale * _safe_root(stats.sum_p_elastic / count, smooth_p)
    req = stats.required_normal
    req_preload = required_preload(params, req)
    finite = (
        jnp.all(jnp.isfinite(Xf))
        & jnp.isfinite(stats.peak_displacement)
        & jnp.all(jnp.isfinite(mf.Om))
    )
    pass_hz, per_pass, status = _run_status(model, finite, pass_rate, dt)
    return SimulationResult(
        trajectory=traj,
        peak_displacement_m=stats.peak_displacement,
        peak_elastic_displacement_m=stats.peak_elastic,
        smooth_peak_displacement_m=smooth,
        smooth_peak_elastic_m=smooth_el,
        min_slip_margin_n=jnp.min(stats.min_margin),
        required_normal_forces_n=req,
        static_normal_forces_n=N0,
        required_preload_n=req_preload,
        max_dynamic_normal_force_n=stats.max_abs_dN,
        final_q=mf.q,
        final_Omega=mf.Om,
        final_wheel_angles=mf.th,
        final_state=Xf,
        **rates,
        roller_pass_hz=pass_hz,
        steps_per_roller_pass=per_pass,
        num_steps=n_macro * substeps,
        num_macro_steps=n_macro,
        status=status.astype(jnp.int32),
    )


#: The keyword options of `simulate` that fix the compiled program (hashable, static).
_STATIC_OPTIONS = (
    "t1", "dt", "substeps", "save_history", "smooth_p", "unroll", "checkpoint", "progress",
    "recurrence",
)  # fmt: skip
_simulate_jit = jax.jit(_simulate, static_argnames=_STATIC_OPTIONS)


_DEFAULT_DT = inspect.signature(_simulate).parameters["dt"].default


def _run_status(model, finite, pass_rate, dt):
    """(roller-pass frequency [Hz], fine steps per pass, `Status` code) of a run: non-finite
    over unstable over unresolved (fewer than `MIN_STEPS_PER_PASS` steps a pass) over ok."""
    unstable = _unstable(model) if model.num_dof else jnp.asarray(False)
    pass_hz = pass_rate / (2 * jnp.pi)
    per_pass = 1.0 / jnp.where(pass_hz > 0, pass_hz * dt, 0.0)  # inf when the wheels rest
    unresolved = per_pass < MIN_STEPS_PER_PASS
    status = jnp.where(
        ~finite,
        STATUS_NONFINITE,
        jnp.where(unstable, STATUS_UNSTABLE, jnp.where(unresolved, STATUS_UNRESOLVED, STATUS_OK)),
    )
    return pass_hz, per_pass, status


def _check_superposition(params, drive, save_history, progress) -> None:
    """Trace-time checks of `recurrence="superposition"`, each naming the option."""
    why = None
    if drive.mode != "speed":
        why = f"a speed drive (`drive.mode` is {drive.mode!r})"
    elif drive.wheel.times.shape[0] != 1:
        why = f"constant wheel speeds (`drive.wheel` has {drive.wheel.times.shape[0]} knots)"
    elif drive.platform_force.times.shape[0] != 1:
        why = "a constant platform force (`drive.platform_force` is a schedule)"
    elif save_history:
        why = "`save_history=False` (it keeps no history)"
    elif progress is not None:
        why = "`progress=None` (it has no sequential pass to report)"
    elif params.excitation_form == "eq_3_3":
        why = "the kinematic excitation form (`excitation_form` is 'eq_3_3')"
    if why:
        raise ValueError(f"`recurrence='superposition'` needs {why}.")


def _superposition_result(params, drive, n_macro, substeps, dt, smooth_p, X0):
    """`SimulationResult` of a constant-speed run by superposition (`superposition_run`):
    the rigid part on the macro grid as the recurrence's, the vibration statistics on the
    fine grid t_k = k dt, k = 1..n_macro·substeps."""
    H = dt * substeps
    N0 = static_normal_forces(params)
    maps = _RigidMaps(jacobian(params.layout), N0, traction_map(params))
    q0 = drive.q0 / safe_norm(drive.q0)
    ms = _rigid_speed_path(params, maps, drive, q0, H, n_macro)
    run = superposition_run(
        params,
        ms.w[0],
        n_macro * H,
        dt=dt,
        wheel_angles0=drive.wheel_angles0,
        X0=X0,
        smooth_p=smooth_p,
        platform_acceleration=ms.a[0],
        traction=ms.lam,
        traction_substeps=substeps,
    )
    req = run.required_normal_forces_n
    finite = jnp.all(jnp.isfinite(run.final_state)) & jnp.isfinite(run.peak_displacement_m)
    pass_rate = _roller_pass_rate(ms.w, params.shape.num_rollers)
    pass_hz, per_pass, status = _run_status(build_linear_model(params), finite, pass_rate, dt)
    return SimulationResult(
        trajectory=None,
        peak_displacement_m=run.peak_displacement_m,
        peak_elastic_displacement_m=run.peak_elastic_displacement_m,
        smooth_peak_displacement_m=run.smooth_peak_displacement_m,
        smooth_peak_elastic_m=run.smooth_peak_elastic_m,
        min_slip_margin_n=run.min_slip_margin_n,
        required_normal_forces_n=req,
        static_normal_forces_n=N0,
        required_preload_n=required_preload(params, req),
        max_dynamic_normal_force_n=run.max_dynamic_normal_force_n,
        final_q=ms.q[-1],
        final_Omega=ms.Om[-1],
        final_wheel_angles=ms.th[-1],
        final_state=run.final_state,
        **_no_rate_statistics(),
        roller_pass_hz=pass_hz,
        steps_per_roller_pass=per_pass,
        num_steps=n_macro * substeps,
        num_macro_steps=n_macro,
        status=status.astype(jnp.int32),
    )


def rest_state(params: PlatformParams, wheel_angles0) -> Array:
    """The reduced vibration state that `simulate` starts from without `X0`: rest in static
    equilibrium under the excitation at the wheel angles `wheel_angles0` (wheels,) [rad]
    (empty for a rigid model). Passing it as `X0` starts the same run; a run continued in
    segments passes each segment's `final_state` on."""
    model = build_linear_model(params)
    if not model.num_dof:
        return jnp.zeros(0)
    prof = profile_constants(params.shape, params.layout.sphere_radius)
    e0, _, _ = profile_derivatives(params.shape.form, prof, jnp.asarray(wheel_angles0))
    return equilibrium_state(model, e0)


@functools.wraps(_simulate)
def simulate(params, drive, t1, **options):
    # One compiled program per (shapes, static options), cached: an eager call compiles the
    # whole run once instead of dispatching its glue operation by operation (a first 0.3-s
    # run on 2 cores: 16 s against 4.2 s), and a repeated call compiles nothing. Under an
    # outer jit/vmap/grad the inner jit is inlined: the numbers are the same.
    dt = options.get("dt", _DEFAULT_DT)
    if not (isinstance(t1, (int, float)) and isinstance(dt, (int, float))):
        raise ValueError("`t1` and `dt` must be Python numbers (they fix the number of steps).")
    return _simulate_jit(params, drive, t1, **options)


def _roller_pass_rate(w, num_rollers):
    """max over the wheels (and leading axes) of nᵢ |ωᵢ| [rad/s]: 2π × the fastest roller
    pass. A diagnostic (it sets `Status.UNRESOLVED`): no gradient flows through it."""
    w = jax.lax.stop_gradient(w)
    nr = jax.lax.stop_gradient(jnp.broadcast_to(num_rollers, w.shape[-1:]))
    return jnp.max(jnp.abs(w) * nr)


def _rate_statistics(traj) -> dict:
    """Mean rolling and kinematic rates, mean-rate error and ripple from the macro-step
    samples k = 1..n of the history (see `SimulationResult`)."""
    Om_roll, Om_kin = traj.Omega_rolling[1:], traj.Omega[1:]
    mean_roll, mean_kin = jnp.mean(Om_roll, 0), jnp.mean(Om_kin, 0)
    kin = jax.vmap(safe_norm)(Om_kin)
    moving = kin > 0.0
    den = jnp.where(moving, kin, 1.0)
    dev = jnp.where(moving, jax.vmap(safe_norm)(Om_roll - Om_kin) / den, 0.0)
    ratio = jnp.where(moving, jax.vmap(safe_norm)(Om_roll) / den, 1.0)
    kin_norm = safe_norm(mean_kin)
    # the mean of the difference, not the difference of the means: no cancellation, and
    # exactly 0 when the two rates are equal sample by sample (two separate reductions may
    # be compiled into differently vectorised loops and differ in the last bit)
    err = jnp.where(
        kin_norm > 0.0,
        safe_norm(jnp.mean(Om_roll - Om_kin, 0)) / jnp.where(kin_norm > 0, kin_norm, 1.0),
        0.0,
    )
    return dict(
        mean_rolling_rate=mean_roll,
        mean_kinematic_rate=mean_kin,
        mean_rate_error=err,
        rate_ripple_peak=jnp.max(dev),
        rate_ripple_p2p=jnp.max(ratio) - jnp.min(ratio),
    )


def _no_rate_statistics() -> dict:
    nan = jnp.asarray(jnp.nan)
    return dict(
        mean_rolling_rate=jnp.full(3, jnp.nan),
        mean_kinematic_rate=jnp.full(3, jnp.nan),
        mean_rate_error=nan,
        rate_ripple_peak=nan,
        rate_ripple_p2p=nan,
    )


#: `checkpoint="auto"` stores reverse-mode residuals below this estimate per simulation
_AUTO_CHECKPOINT_BYTES = 32e6


def gradient_memory_estimate(num_macro_steps: int, substeps: int, num_dof: int, wheels: int):
    """Rough upper estimate [bytes] of the reverse-mode residuals of one `simulate` call without
    per-macro-step checkpointing (calibrated on the benchmark scenario, where XLA reports
    5.7 MB for 1000 macro steps of 10 fine steps, 12 states, 3 wheels; this gives 11 MB)."""
    per_fine = 2 * num_dof + 9 + 4 * wheels + 3 + 3  # states, outputs, [e, ė], inputs
    return 8.0 * num_macro_steps * (3 * substeps * per_fine + 200)


def _progress_if(report, done, total, fn):
    """Under jit: call `fn` with the macro steps done (host callback) when `report` holds."""
    jax.lax.cond(
        report,
        lambda d: jax.debug.callback(functools.partial(_report_progress, total=total, fn=fn), d),
        lambda d: None,
        done,
    )


def _report_progress(done, *, total, fn):
    fn(int(done), int(total))


def _lti_states(Phi, Z0, G, unroll):
    """Z_{k+1} = Φ Z_k + G_k for k = 0..K−1: (Z_K, stacked Z_1..Z_K)."""

    def step(Zc, g):
        Zn = Phi @ Zc + g
        return Zn, Zn

    return jax.lax.scan(step, Z0, G, unroll=unroll)


def _lti_outputs(Phi, C, Z0, G, unroll=1):
    """The fine-step LTI recurrence of one macro step: (Z_K, [C Z_1; …; C Z_K]) (the output
    product is one matmul outside the recurrence; `_lti_recurrence` carries the custom JVP)."""
    ZK, Zs = _lti_recurrence(Phi, Z0, G, unroll)
    return ZK, Zs @ C.T


@functools.partial(jax.custom_jvp, nondiff_argnums=(3,))
def _lti_recurrence(Phi, Z0, G, unroll=1):
    """Z_{k+1} = Φ Z_k + G_k for k = 0..K−1: (Z_K, stacked Z_1..Z_K).

    A custom JVP keeps reverse mode cheap: the tangent is the same recurrence driven by
    Φ̇ Z_k + Ġ_k (a product over all k at once), so its transpose costs one Φᵀ product per
    step instead of the outer product for Φ̄ per step that differentiating the loop body
    gives.
    """
    return _lti_states(Phi, Z0, G, unroll)


@_lti_recurrence.defjvp
def _lti_recurrence_jvp(unroll, primals, tangents):
    Phi, Z0, G = primals
    dPhi, dZ0, dG = tangents
    ZK, Zs = _lti_states(Phi, Z0, G, unroll)
    Zprev = jnp.concatenate([Z0[None], Zs[:-1]], 0)
    dZK, dZs = _lti_states(Phi, dZ0, dG + Zprev @ dPhi.T, unroll)
    return (ZK, Zs), (dZK, dZs)


@functools.cache
def _profile(form: str):
    """`profile_value_rate` (the [e, ė] of the fine points) with a batching rule; called as
    `_profile(form)(*ProfileConstants, θ, θ̇)`.

    Under `vmap` (forward runs: batches, Monte Carlo) the rule evaluates the profile with
    the members on the last axis (`profile_value_rate_members_last`, a polynomial sine):
    `vmap` itself would put them first, where the (fine points, 2·wheels) arrays are too
    narrow to vectorise and XLA:CPU's f64 sine runs element by element (measured: the
    batched simulator 20 % faster per member). Derivatives (any mode, also under `vmap`)
    take the JVP rule, which differentiates `profile_value_rate`, so gradients are those of
    the single-member code.
    """
    n_consts = len(ProfileConstants._fields)

    def plain(*args):
        consts = ProfileConstants(*args[:n_consts])
        return profile_value_rate(form, consts, *args[n_consts:])

    @jax.custom_batching.custom_vmap
    def batched(*args):
        return plain(*args)

    @batched.def_vmap
    def _rule(axis_size, in_batched, *args):
        # members last; an input they share keeps a trailing axis of 1 (broadcasting)
        last = [jnp.moveaxis(x, 0, -1) if b else x[..., None] for x, b in zip(args, in_batched)]
        consts = ProfileConstants(*last[:n_consts])
        ev = profile_value_rate_members_last(form, consts, *last[n_consts:])
        ev = jnp.broadcast_to(ev, ev.shape[:-1] + (axis_size,))
        return jnp.moveaxis(ev, -1, 0), True

    @jax.custom_jvp
    def profile(*args):
        return batched(*args)

    @profile.defjvp
    def _jvp(primals, tangents):
        return jax.jvp(plain, primals, tangents)

    return profile


def _half_power(x2, p):
    """(x²)^(p/2) for x² >= 0: repeated multiplication when p/2 is a whole number (the
    default p = 16), else `pow` (exp∘log, several times dearer per element)."""
    half = 0.5 * float(p)
    if half.is_integer() and 1 <= half <= 64:
        return jax.lax.integer_pow(x2, int(half))
    return x2**half


def _safe_root(x, p):
    """x^(1/p) with a finite (zero) gradient at x = 0 (double-where)."""
    pos = x > 0
    return jnp.where(pos, jnp.where(pos, x, 1.0) ** (1.0 / p), 0.0)


def _safe_sqrt(x):
    """sqrt with a zero gradient at 0 that still propagates NaN (a failed member must not
    report a plausible peak of 0)."""
    pos = x > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, x, 1.0)), jnp.where(jnp.isnan(x), x, 0.0))


def _unstable(model):
    # Negative stiffness eigenvalue of the reduced model (printed closure sign, large K').
    L = jnp.linalg.cholesky(model.M)
    Li = jnp.linalg.inv(L)
    lam = jnp.linalg.eigvalsh(jax.lax.stop_gradient(Li @ model.S @ Li.T))
    return jnp.min(lam) < -1e-9 * jnp.max(jnp.abs(lam))


def required_preload(params: PlatformParams, required_normal):
    """Smallest preload magnitude P [N] along the closure axis ĉ (pushing the sphere onto the
    wheels, force −P ĉ... i.e. along the direction that compresses every contact) such that the
    static normal forces N⁰(P) = N_g + P n_c reach `required_normal`: max over wheels with
    n_c,ᵢ > 0 of (requiredᵢ − N_g,ᵢ) / n_c,ᵢ, floored at 0 (eqs. 3.45-3.46 intent)."""
    Ng, nc = preload_response(params)
    pos = nc > 1e-12
    need = jnp.where(pos, (required_normal - Ng) / jnp.where(pos, nc, 1.0), -jnp.inf)
    return jnp.maximum(jnp.max(need), 0.0)


def status_message(code) -> str:
    """The message of a simulation status (the shared `Status` messages)."""
    return _status_message(code)


def _blocked_speed_pass(
    *,
    ms,
    n_macro,
    substeps,
    H,
    Z_init,
    u_init,
    stats0,
    hermite,
    maps,
    params,
    prof,
    rdd_input,
    nz,
    N0,
    scale,
    smooth_p,
    remat,
    progress,
    history,
):
    """The vibration of a prescribed-speed run, chunk by chunk (`recurrence="blocked"`).

    The same arithmetic as the per-macro-step scan of `simulate` (cubic Hermite wheel angles,
    the [e, ė] product with the stacked maps, the Z-form recurrence, the statistics), with the
    macro steps grouped into chunks of ~2000 fine steps (`_recurrence.chunk_plan`): per chunk
    the excitation of every fine point is evaluated at once, fine points on the last axis
    (the vectorised phase and sine of `profile_value_rate_fast`), its products with the
    input and output maps are one matrix product, the recurrence runs in blocked form
    (`_recurrence.blocked_chunk`, exact up to rounding) and the statistics are reductions
    over the chunk. The macro steps are padded at the front to whole chunks: padded steps
    have zero inputs from a zero state, the initial state is injected by the input of the
    last padded fine step (exactly: Z = 0 + Z_init), and the statistics and the history
    skip them.

    **Returns:** (final Z, final u, stats, history records per macro step or None).
    """
    (sj, h00, h10, h01, h11, dh00, dh10, dh01, dh11, d2h00, d2h10, d2h01, d2h11) = hermite
    K = substeps
    n = params.num_wheels
    C, W1, DG_ev = maps["C"], maps["W1"], maps["DG_ev"]
    Du_a, Du_r, Gam_a, Gam_r = maps["Du_a"], maps["Du_r"], maps["Gam_a"], maps["Gam_r"]
    ny = C.shape[0]
    N = 2 * nz
    plan = chunk_plan(n_macro, K, N, ny)
    Mc, n_chunks, pad = plan.macro, plan.chunks, plan.pad
    L = Mc * K
    P = Mc * (K + 1)  # fine points evaluated per chunk (both ends of every macro step)
    if nz:
        Phi = maps["Phi"]
        bmaps = blocked_maps(Phi, C, plan, with_states=history is not None)
    # per-macro inputs, padded at the front with copies of macro step 0, as (chunks, Mc, ...)
    idx = jnp.concatenate([jnp.zeros(pad, dtype=int), jnp.arange(n_macro)])
    gidx = jnp.arange(n_chunks * Mc)
    valid = (gidx >= pad).reshape(n_chunks, Mc)
    inject = (gidx == pad - 1).reshape(n_chunks, Mc)
    m_prev = jax.tree.map(lambda x: x[idx].reshape((n_chunks, Mc) + x.shape[1:]), ms)
    m_next = jax.tree.map(lambda x: x[idx + 1].reshape((n_chunks, Mc) + x.shape[1:]), ms)
    # the per-macro values the chunk needs, as (chunks, ..., Mc): macro steps on the last
    # axis, so that spreading them over the fine points is a broadcast along it
    last = lambda x: jnp.moveaxis(x, 1, -1)  # noqa: E731
    cols = lambda m: (last(m.th), last(m.w), last(m.a), last(m.lam))  # noqa: E731
    # Hermite basis over the K+1 points of a macro step, (K+1,)
    basis = [h[:, 0] for h in (h00, h10, h01, h11, dh00, dh10, dh01, dh11)]
    if rdd_input:
        basis += [h[:, 0] for h in (d2h00, d2h10, d2h01, d2h11)]
    s_in, s_out = sj[:-1, 0], sj[1:, 0]
    pc = type(prof)(*[jnp.reshape(x, jnp.shape(x) + (1, 1)) for x in prof])  # (n, 1, 1)
    form = params.shape.form
    mu = params.friction
    mu_col = mu[:, None]
    chunk_ids = jnp.arange(n_chunks, dtype=float)
    every = max(1, n_chunks // 100)

    def spread(x, h):  # (r, Mc) per macro step times a basis row (k,) -> (r, Mc·k)
        return (x[:, :, None] * h).reshape(x.shape[0], -1)

    def lerp(x0, x1, s):  # linear in the fraction s of the macro step: (r, Mc·len(s))
        return spread(x0, 1 - s) + spread(x1, s)

    def ends(x):  # (r, Mc·(K+1)) -> (inputs at j = 0..K-1, outputs at j = 1..K), (r, L)
        x = x.reshape(x.shape[0], Mc, K + 1)
        return x[:, :, :-1].reshape(-1, L), x[:, :, 1:].reshape(-1, L)

    def chunk(carry, xs):
        Z, u_last, stats = carry
        ci, mp, mn, ok, inj, cp, cn = xs
        (th0, w0, a0, lam0), (th1, w1, a1, lam1) = cp, cn
        b = basis
        # the fine points as (wheels, K+1, Mc) while evaluated (macro steps on the minor
        # axis: a broadcast, no index division, so XLA vectorises it), then in time order
        # (..., Mc·(K+1)) from the product with the maps on
        herm = lambda i, y0, y1, z0, z1: (  # noqa: E731
            y0[:, None, :] * b[i][:, None]
            + z0[:, None, :] * b[i + 1][:, None]
            + y1[:, None, :] * b[i + 2][:, None]
            + z1[:, None, :] * b[i + 3][:, None]
        )
        mask = jnp.broadcast_to(ok[:, None], (Mc, K)).reshape(L)  # the fine steps that count
        th = herm(0, th0, th1, H * w0, H * w1)  # (n, K+1, Mc)
        thd = herm(4, th0, th1, w0, w1)
        e, ed = profile_value_rate_fast(form, pc, th, thd)
        evp = (DG_ev @ jnp.concatenate([e, ed], 0).reshape(2 * n, -1)).reshape(-1, K + 1, Mc)
        evp = jnp.swapaxes(evp, 1, 2).reshape(-1, P)  # (ny + N, P), time order
        _, Y = ends(evp[:ny])
        Y = Y + lerp(Du_a @ a0, Du_a @ a1, s_out)  # (ny, L)
        if rdd_input:  # smooth part of r̈_w = θ̇² r_w″ + θ̈ r_w′ (eq. 3.3)
            _, de, d2e = profile_derivatives(form, pc, th)
            thdd = herm(8, th0, th1, w0, w1)
            rdd = jnp.swapaxes(thd**2 * d2e + thdd * de, 1, 2).reshape(n, P)
            rdd_in, rdd_out = ends(rdd)
            Y = Y + Du_r @ rdd_out
        if nz:
            G, _ = ends(evp[ny:])
            G = G + lerp(Gam_a @ a0, Gam_a @ a1, s_in)
            if rdd_input:
                G = G + Gam_r @ rdd_in
                # θ̈ of the Hermite interpolant jumps at macro boundaries, so r̈ does: every
                # macro step restarts the FOH from its own r̈ (X continuous, Z = X − W1 u not),
                # Z ← Z + W1_r (r̈_prev,end − r̈_0), folded into its first input as Φ·(…)
                first = rdd_in.reshape(n, Mc, K)[:, :, 0]
                end = rdd_out.reshape(n, Mc, K)[:, :, -1]
                ok_prev = jnp.concatenate([jnp.ones(1, bool), ok[:-1]])
                prev_end = jnp.concatenate([u_last[n + 3 :][:, None], end[:, :-1]], 1)
                prev_end = jnp.where(ok_prev[None, :], prev_end, 0.0)
                jump = Phi @ (W1[:, n + 3 :] @ (prev_end - first))  # (N, Mc)
                G = G + spread(jump, jnp.zeros(K).at[0].set(1.0))
            G = jnp.where(mask, G, 0.0)
            if pad:  # the initial state enters as the input of the last padded fine step
                at = jnp.where(inj, 1.0, 0.0)[None, :]
                G = G + spread(Z_init[:, None] * at, jnp.zeros(K).at[-1].set(1.0))
            Yr, Z1, Zs = chunk_recurrence(bmaps, plan, Phi, C, Z, G)
            Y = Y + Yr
        else:
            Z1, Zs = Z, None
        Nmin = minimum_normal_forces(params, lerp(lam0, lam1, s_out).T).T  # (n, L)
        stats1 = _fold_stats(stats, Y, Nmin, mask, mu_col, N0[:, None], scale, smooth_p)
        rdd_end = [rdd_out[:, -1]] if rdd_input else []
        u1 = jnp.concatenate([e[:, -1, -1], a1[:, -1]] + rdd_end)
        if progress is not None:
            done = jnp.clip((ci + 1.0) * Mc - pad, 0, n_macro)
            report = (jnp.mod(ci + 1, every) == 0) | (ci == n_chunks - 1)
            _progress_if(report, done, n_macro, progress)
        rec = None
        if history is not None:
            Cv, Dv, rate_correction = history
            at_end = lambda x: x.reshape(x.shape[0], Mc, K)[:, :, -1].T  # noqa: E731
            Ye = at_end(Y)  # (Mc, ny) at the macro-step ends
            dR1, el1, dN1 = Ye[:, :3], Ye[:, 3:6], Ye[:, 6:]
            e_end, ed_end = e[:, -1, :].T, ed[:, -1, :].T
            u_end = jnp.concatenate([e_end, mn.a] + ([at_end(rdd_out)] if rdd_input else []), 1)
            v_c = ed_end @ Dv.T
            if nz:
                v_c = v_c + (at_end(Zs) + u_end @ W1.T) @ Cv.T
            Om_roll1 = mn.Om + jax.vmap(rate_correction)(mn.th, mn.w, v_c)
            Ntot = N0 + dN1
            margin = mu * (Ntot - minimum_normal_forces(params, mn.lam))
            rec = (mn.t, mn.q, mn.Om, Om_roll1, mn.th, mn.w, mn.Rl, mn.Vl, dR1, el1, Ntot)
            rec = rec + (mn.lam, margin)
        return (Z1, u1, stats1), rec

    Z_start = Z_init if pad == 0 or not nz else jnp.zeros_like(Z_init)
    (Zf, uf, stats), hist = jax.lax.scan(
        jax.checkpoint(chunk) if remat else chunk,
        (Z_start, u_init, stats0),
        (chunk_ids, m_prev, m_next, valid, inject, cols(m_prev), cols(m_next)),
    )
    if hist is not None:
        hist = jax.tree.map(lambda x: x.reshape((n_chunks * Mc,) + x.shape[2:])[pad:], hist)
    return Zf, uf, stats, hist


def _fold_stats(st, Y, Nmin, mask, mu, N0, scale, smooth_p):
    """`Peaks` updated with a chunk of outputs, fine steps on the last axis: Y (ny, L) =
    [ΔR; ΔR elastic; ΔN], `Nmin` (wheels, L) the friction-limit normal forces (eq. 3.46),
    `mask` (L,) the steps that count; `mu`, `N0` (wheels, 1)."""
    dR, el, dN = Y[:3], Y[3:6], Y[6:]
    r2 = jnp.where(mask, jnp.sum(dR * dR, 0), 0.0)
    e2 = jnp.where(mask, jnp.sum(el * el, 0), 0.0)
    pr = jnp.where(mask, _half_power(r2 / scale**2, smooth_p), 0.0)
    pe = jnp.where(mask, _half_power(e2 / scale**2, smooth_p), 0.0)
    margin = jnp.where(mask, mu * (N0 + dN - Nmin), jnp.inf)
    need = jnp.where(mask, Nmin - dN, -jnp.inf)
    adN = jnp.where(mask, jnp.abs(dN), 0.0)
    return Peaks(
        jnp.maximum(st.peak_displacement, _safe_sqrt(jnp.max(r2))),
        jnp.maximum(st.peak_elastic, _safe_sqrt(jnp.max(e2))),
        st.sum_p + jnp.sum(pr),
        st.sum_p_elastic + jnp.sum(pe),
        jnp.minimum(st.min_margin, jnp.min(margin, 1)),
        jnp.maximum(st.required_normal, jnp.max(need, 1)),
        jnp.maximum(st.max_abs_dN, jnp.max(adN, 1)),
        st.count + jnp.sum(mask.astype(Y.dtype)),
    )
