"""Objective terms of a layout optimisation, evaluated over a duty cycle of sphere motions.

A `DutyCycle` is a set of sphere angular velocities Ωₖ and accelerations Ω̇ₖ with weights;
the wheel speeds always come from the inverse kinematics ω = J⁻¹Ω (eqs. 2.22, 2.27) of the
layout being evaluated. Every term is a pure function `(params, duty, **options) ->
(value, diagnostics)` returning a scalar in physical units; it is jit-, vmap- and grad-safe
and usable alone. `SENSE` says whether a term is minimised (+1) or maximised (−1).

| term | value | sense | source |
|---|---|---|---|
| `xi` | soft-min (or mean) of the transmission effectiveness ξ | max | eq. 4.8 |
| `isotropy` | Frobenius condition number κ_F of J⁻¹ (1 = isotropic) | min | eqs. 2.22, 2.27 |
| `slip` | RMS speed-normalised slip under wheel-speed errors (n > 3) | min | eqs. 2.33-2.36 |
| `race_error` | RMS relative Ω error of race switching (dual-race wheels) | min | eqs. 2.54, 2.78 |
| `triple_slip` | RMS speed-normalised slip of triple-race contact sets | min | eqs. 2.79, 2.28 |
| `vibration` | p-mean smooth peak sphere-centre displacement [m] | min | §3.1, docs/model.md F13 |
| `preload` | soft-max required preload [N] against kinetic slip | min | eqs. 3.45-3.46 |
| `slip_margin` | soft-min kinetic-slip margin μN − |λ|/sin α [N] | max | eqs. 3.37, 3.46 |

Non-smooth reductions are replaced by smooth ones (docs/model.md F17, "max over time is
non-smooth"): the worst case by a log-sum-exp soft-min/soft-max of temperature τ (between
the weighted mean and the true extreme, within τ log m of the latter), the time peak by the
simulator's time-averaged p-norm, and norms by RMS values with a guarded square root
("norm of zero vector NaN gradient"). The true extremes are reported as diagnostics.
"""

from __future__ import annotations

import functools
import itertools
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._dual_race import race_rows
from .._dynamics import (
    minimum_normal_forces,
    preload_response,
    static_normal_forces,
    traction_forces,
)
from .._kinematics import (
    constraint_rows,
    forward_kinematics,
    inverse_jacobian,
    inverse_kinematics,
    least_squares_solve,
    slip_velocities,
)
from .._metrics import transmission_effectiveness
from .._params import PlatformParams
from .._simulate import constant_speed_drive, simulate
from .._steady_state import worst_phase_vibration
from .._triple_race import contact_set

SENSE = {
    "xi": -1.0,
    "isotropy": 1.0,
    "slip": 1.0,
    "race_error": 1.0,
    "triple_slip": 1.0,
    "vibration": 1.0,
    "preload": 1.0,
    "slip_margin": -1.0,
}
TERMS = tuple(SENSE)
UNITS = {
    "xi": "-",
    "isotropy": "-",
    "slip": "-",
    "race_error": "-",
    "triple_slip": "-",
    "vibration": "m",
    "preload": "N",
    "slip_margin": "N",
}


def _safe_sqrt(x):
    pos = x > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, x, 1.0)), 0.0)


def soft_min(x, weights, temperature):
    """−τ log Σ wₖ exp(−xₖ/τ) with Σ w = 1: between min x and the weighted mean."""
    w = weights / jnp.sum(weights)
    return -temperature * jax.nn.logsumexp(-x / temperature, b=w)


def soft_max(x, weights, temperature):
    """τ log Σ wₖ exp(xₖ/τ) with Σ w = 1: between the weighted mean and max x."""
    return -soft_min(-x, weights, temperature)


def cube_directions(count: int = 26) -> np.ndarray:
    """Unit directions of the cube's faces (6), faces and corners (14) or faces, edges and
    corners (26)."""
    if count not in (6, 14, 26):
        raise ValueError(f"`directions` must be 6, 14 or 26, got {count}.")
    pts = [np.array(p, float) for p in itertools.product((-1, 0, 1), repeat=3) if any(p)]
    nnz = {6: (1,), 14: (1, 3), 26: (1, 2, 3)}[count]
    pts = [p for p in pts if int(np.count_nonzero(p)) in nnz]
    return np.array([p / np.linalg.norm(p) for p in pts])


def _halton(i: int, base: int) -> float:
    f, r = 1.0, 0.0
    while i > 0:
        f /= base
        r += f * (i % base)
        i //= base
    return r


_PRIMES = (2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37)


def phase_samples(num: int, num_wheels: int) -> np.ndarray:
    """`num` deterministic low-discrepancy (Halton) initial wheel phases in [0, 1) roller
    pitches, shape (num, wheels); the first sample is all zeros (the thesis start)."""
    out = np.zeros((num, num_wheels))
    for k in range(1, num):
        out[k] = [_halton(k, _PRIMES[i % len(_PRIMES)]) for i in range(num_wheels)]
    return out


class DutyCycle(eqx.Module):
    """Sphere motions the objective terms are evaluated over (SI units).

    **Fields:**

    - `omegas` (m, 3) [rad/s] and `omega_dots` (m, 3) [rad/s²]: the kinematic and
      load cases; `weights` (m,) their relative weights (normalised).
    - `speed_errors` (q, wheels): relative wheel-speed errors ε, ω = (1 + ε) ∘ J⁻¹Ω, of the
      `slip` term.
    - `vibration_omegas` (k, 3) [rad/s]: constant sphere motions simulated by the
      `vibration` term, each from the initial wheel phases `vibration_phases` (p, wheels)
      (fractions of one roller pitch 2π/nᵢ).
    - static: `t1` [s], `dt` [s], `substeps`, `smooth_p` of the simulations.
    """

    omegas: jax.Array
    omega_dots: jax.Array
    weights: jax.Array
    speed_errors: jax.Array
    vibration_omegas: jax.Array
    vibration_phases: jax.Array
    t1: float = eqx.field(static=True, default=0.25)
    dt: float = eqx.field(static=True, default=1e-3)
    substeps: int = eqx.field(static=True, default=10)
    smooth_p: float = eqx.field(static=True, default=16.0)

    def __check_init__(self):
        m = np.shape(self.omegas)
        if len(m) != 2 or m[1] != 3 or m[0] < 1:
            raise ValueError(f"`omegas` must have shape (m, 3), m >= 1; got {m}.")
        if np.shape(self.omega_dots) != m:
            raise ValueError(f"`omega_dots` must have shape {m}, got {np.shape(self.omega_dots)}.")
        if np.shape(self.weights) != (m[0],):
            raise ValueError(f"`weights` must have shape ({m[0]},), got {np.shape(self.weights)}.")
        w = np.asarray(self.weights)
        if np.any(w < 0) or not np.sum(w) > 0:
            raise ValueError("`weights` must be >= 0 and not all zero.")
        vo = np.shape(self.vibration_omegas)
        if len(vo) != 2 or vo[1] != 3:
            raise ValueError(f"`vibration_omegas` must have shape (k, 3), got {vo}.")
        for name in ("omegas", "omega_dots", "vibration_omegas", "speed_errors"):
            if not np.all(np.isfinite(np.asarray(getattr(self, name)))):
                raise ValueError(f"`{name}` contains NaN or infinite values.")
        if not (self.t1 > 0 and self.dt > 0 and self.substeps >= 1 and self.smooth_p >= 1):
            raise ValueError("`t1`, `dt` must be > 0, `substeps` >= 1 and `smooth_p` >= 1.")

    @property
    def num_wheels(self) -> int:
        return int(np.shape(self.speed_errors)[1])

    @classmethod
    def default(
        cls,
        num_wheels: int = 3,
        *,
        speed=1.0,
        acceleration=2.0,
        directions=26,
        vibration_omegas=None,
        num_phases=8,
        num_speed_errors=8,
        speed_error=0.01,
        seed=0,
        t1=0.25,
        dt=1e-3,
        substeps=10,
        smooth_p=16.0,
    ) -> DutyCycle:
        """The documented default duty cycle (optimize/README.md):

        - kinematics and loads: |Ω| = `speed` [rad/s] along the `directions` cube
          directions, each with |Ω̇| = `acceleration` [rad/s²] along the same direction;
        - slip: `num_speed_errors` Gaussian relative speed-error patterns of standard
          deviation `speed_error` (seeded);
        - vibration: `vibration_omegas` (default: |Ω| = `speed` about the vertical z axis
          and about the horizontal x axis), from `num_phases` Halton initial wheel phases,
          each simulated for `t1` s with `dt`, `substeps` (the coupled model).
        """
        d = cube_directions(directions)
        if vibration_omegas is None:
            vibration_omegas = speed * np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
        rng = np.random.default_rng(seed)
        errs = speed_error * rng.standard_normal((num_speed_errors, num_wheels))
        return cls(
            omegas=jnp.asarray(speed * d),
            omega_dots=jnp.asarray(acceleration * d),
            weights=jnp.ones(d.shape[0]),
            speed_errors=jnp.asarray(errs),
            vibration_omegas=jnp.asarray(np.asarray(vibration_omegas, dtype=float)),
            vibration_phases=jnp.asarray(phase_samples(num_phases, num_wheels)),
            t1=float(t1),
            dt=float(dt),
            substeps=int(substeps),
            smooth_p=float(smooth_p),
        )


# ------------------------------------------------------------------------------ terms
def _wheel_speeds_of(params, omegas):
    return jax.vmap(lambda Om: inverse_kinematics(params.layout, Om))(omegas)


def _wheel_speeds(params, duty):
    return _wheel_speeds_of(params, duty.omegas)


def xi_term(params: PlatformParams, duty: DutyCycle, *, mode="worst", temperature=0.02):
    """Transmission effectiveness ξ = (R/r)|Ω|/|ω| (eq. 4.8) with ω = J⁻¹Ω, reduced over the
    duty cycle by a soft-min (`mode="worst"`, temperature τ) or the weighted mean."""
    lay = params.layout
    w = _wheel_speeds(params, duty)
    xi = jax.vmap(lambda wk, Om: transmission_effectiveness(lay, wk, Om))(w, duty.omegas)
    if mode == "worst":
        val = soft_min(xi, duty.weights, temperature)
    elif mode == "mean":
        val = jnp.sum(duty.weights * xi) / jnp.sum(duty.weights)
    else:
        raise ValueError(f"`xi` option `mode` must be 'worst' or 'mean', got {mode!r}.")
    return val, {"xi_min": jnp.min(xi), "xi_mean": jnp.mean(xi)}


def frobenius_condition(M):
    """κ_F = √(tr(MᵀM) tr((MᵀM)⁻¹)) / 3 ≥ 1 of an (n, 3) matrix: equals 1 exactly when all
    singular values are equal (and 1/`KinematicCondition.isotropy` for M = [A])."""
    G = M.T @ M
    return jnp.sqrt(jnp.trace(G) * jnp.trace(jnp.linalg.inv(G))) / 3.0


def isotropy_term(params: PlatformParams, duty: DutyCycle | None = None):
    """Frobenius condition number of the inverse Jacobian J⁻¹ = R [r]⁻¹ [A] (eqs. 2.22,
    2.27): 1 for an isotropic layout. Equal wheel radii make it 1/isotropy of [A]."""
    Jinv = inverse_jacobian(params.layout)
    k = frobenius_condition(Jinv)
    return k, {"isotropy": 1.0 / k}


def slip_term(params: PlatformParams, duty: DutyCycle):
    """Wheel-speed errors make a redundant layout (n > 3) slip: ω = (1 + ε) ∘ J⁻¹Ω gives the
    least-squares Ω (eq. 2.33) and slip velocities ΔV (eq. 2.34). The term is the RMS over
    duty cycle and error patterns of the speed-normalised slip |ΔV| / |[r]ω|; eq. 2.36's
    indicator divides by each wheel's own speed, which blows up for a stopped wheel, so it
    is only reported (diagnostic `slip_indicator_max`)."""
    lay = params.layout
    if lay.num_wheels <= 3:
        raise ValueError(
            "the `slip` term needs more than 3 wheels: with 3 the no-slip system is square and "
            "the slip is identically 0 (eq. 2.19)."
        )
    w = _wheel_speeds(params, duty)
    A = constraint_rows(lay)

    def one(wk, eps):
        we = wk * (1.0 + eps)
        dv = slip_velocities(lay, we, rows=A)
        V = lay.wheel_radii * we
        s2 = jnp.sum(dv**2) / jnp.sum(V**2)
        Si = dv / jnp.where(jnp.abs(V) > 1e-12, V, 1.0)
        return s2, _safe_sqrt(jnp.sum(jnp.where(jnp.abs(V) > 1e-12, Si, 0.0) ** 2))

    s2, ind = jax.vmap(lambda wk: jax.vmap(lambda e: one(wk, e))(duty.speed_errors))(w)
    wts = duty.weights[:, None] * jnp.ones_like(s2)
    val = _safe_sqrt(jnp.sum(wts * s2) / jnp.sum(wts))
    return val, {"slip_max": _safe_sqrt(jnp.max(s2)), "slip_indicator_max": jnp.max(ind)}


def _race_combos(types, active_type):
    n = len(types)
    which = [i for i, t in enumerate(types) if t == active_type]
    combos = []
    for bits in itertools.product((0, 1), repeat=len(which)):
        c = [0] * n
        for i, b in zip(which, bits):
            c[i] = b
        combos.append(c)
    return jnp.asarray(np.array(combos, dtype=np.int32)), len(which)


def race_error_term(params: PlatformParams, duty: DutyCycle, *, temperature=None):
    """Race-switching error of dual-race wheels (§2.2.2): the wheels run at the ideal
    single-race speeds ω = J⁻¹Ω, the sphere follows the Jacobian of the races actually in
    contact (eqs. 2.54, 2.78). Over every race combination and the duty cycle the term is
    the RMS relative error |Ω_true − Ω| / |Ω| (magnitude and direction together, eq. 2.77),
    or its soft-max of temperature `temperature` when given."""
    lay = params.layout
    combos, nd = _race_combos(lay.race_types, "dual")
    if nd == 0:
        raise ValueError("the `race_error` term needs at least one dual-race wheel.")
    w = _wheel_speeds(params, duty)

    def err(idx):
        rows = race_rows(lay, idx)
        Om = jax.vmap(lambda wk: forward_kinematics(lay, wk, rows))(w)
        d2 = jnp.sum((Om - duty.omegas) ** 2, -1)
        n2 = jnp.sum(duty.omegas**2, -1)
        return jnp.where(n2 > 0, d2 / jnp.where(n2 > 0, n2, 1.0), 0.0)  # Ω = 0: no error

    e2 = jax.vmap(err)(combos)  # (combos, m)
    wts = jnp.ones((combos.shape[0], 1)) * duty.weights[None, :]
    if temperature is None:
        val = _safe_sqrt(jnp.sum(wts * e2) / jnp.sum(wts))
    else:
        val = soft_max(_safe_sqrt(e2).ravel(), wts.ravel(), temperature)
    return val, {"race_error_max": _safe_sqrt(jnp.max(e2))}


def triple_slip_term(params: PlatformParams, duty: DutyCycle):
    """Slip of triple-race wheels (§2.2.3): for every centre/outer phase combination the
    active contacts (eq. 2.79) over-determine Ω; with the wheels at the ideal speeds, the
    term is the RMS over combinations and duty cycle of |ΔV| / |V| over the active contacts
    (eqs. 2.28, 2.34)."""
    lay = params.layout
    combos, nt = _race_combos(lay.race_types, "triple")
    if nt == 0:
        raise ValueError("the `triple_slip` term needs at least one triple-race wheel.")
    w = _wheel_speeds(params, duty)
    R = lay.sphere_radius

    def one(ph, wk):
        rows, wt, owner = contact_set(lay, ph)
        V = (lay.wheel_radii * wk)[owner]
        Om, _ = least_squares_solve(rows, V / R, wt)
        dv = V - R * rows @ Om
        return jnp.sum(wt * dv**2) / jnp.sum(wt * V**2)

    s2 = jax.vmap(lambda ph: jax.vmap(lambda wk: one(ph, wk))(w))(combos)
    wts = jnp.ones((combos.shape[0], 1)) * duty.weights[None, :]
    val = _safe_sqrt(jnp.sum(wts * s2) / jnp.sum(wts))
    return val, {"triple_slip_max": _safe_sqrt(jnp.max(s2))}


def vibration_runs(params: PlatformParams, duty: DutyCycle, save_history=False):
    """Simulate every (vibration motion, initial phase) pair with `aj.simulate` (constant
    wheel speeds ω = J⁻¹Ω from the phases θ₀ = phase · 2π/nᵢ). Returns the stacked
    `SimulationResult`, leading axis k·p (motion-major)."""
    k = duty.vibration_omegas.shape[0]
    p = duty.vibration_phases.shape[0]
    Oms = jnp.repeat(duty.vibration_omegas, p, axis=0)
    phases = jnp.tile(duty.vibration_phases, (k, 1))
    pitch = 2.0 * jnp.pi / params.shape.num_rollers

    def one(Om, ph):
        w = inverse_kinematics(params.layout, Om)
        drive = constant_speed_drive(w, wheel_angles0=ph * pitch)
        return simulate(
            params,
            drive,
            duty.t1,
            dt=duty.dt,
            substeps=duty.substeps,
            save_history=save_history,
            smooth_p=duty.smooth_p,
        )

    return jax.vmap(one)(Oms, phases)


def _p_mean(s, P):
    """(mean sᴾ)^{1/P}, scaled by the (stopped) maximum so large P cannot overflow."""
    m = jax.lax.stop_gradient(jnp.max(s)) + 1e-300
    return m * jnp.mean((s / m) ** P) ** (1.0 / P)


#: ρ of the vibration term's `no_worse` penalty (as `Constraints.penalty_weight`: a ratio
#: 10⁻³ above 1 costs 10⁻³ of the term's start value).
NO_WORSE_PENALTY = 1000.0


def _temperature_kw(temperature) -> dict:
    kw = {} if temperature is None else {"temperature": float(temperature)}
    if kw and not (math.isfinite(kw["temperature"]) and kw["temperature"] > 0):
        raise ValueError(f"vibration option `temperature` must be > 0, got {temperature!r}.")
    return kw


def worst_phase_peaks(params: PlatformParams, duty: DutyCycle, *, temperature=None):
    """`aj.worst_phase_vibration` of every vibration motion of the duty cycle at constant
    wheel speeds (vmapped): a `WorstPhase` with a leading motion axis."""
    kw = _temperature_kw(temperature)

    def one(Om):
        w = inverse_kinematics(params.layout, Om)
        return worst_phase_vibration(params, w, **kw)

    return jax.vmap(one)(duty.vibration_omegas)


def start_motion_scales(objective, params) -> np.ndarray:
    """The smooth worst-phase peak [m] of each of `objective`'s vibration motions at
    `params` (the start design), by `worst_phase_table`: the motion scales of
    `balance = "start"` where no loss evaluation gives them (`Problem.motion_scales`)."""
    temperature = objective.options.get("vibration", {}).get("temperature")
    om = jnp.asarray(objective.duty.vibration_omegas)
    return np.asarray(worst_phase_table(params, om, temperature)["smooth_peak_m"])


@functools.partial(jax.jit, static_argnums=2)
def worst_phase_table(params, omegas, temperature=None):
    """`aj.worst_phase_vibration` at the constant wheel speeds of each motion (rows of
    `omegas` (motions, 3)), vmapped: a dict of its `smooth_peak_m`, `peak_m` and `phases`
    and of the wheel `speeds` (motions, wheels); the other fields are left out, so the
    program does not compute them (the elastic peak's search, the normal forces).

    One compiled program per shape and `temperature` (which moves the smooth peak only,
    not the true peak nor its phases), instead of the op-by-op dispatch of the search,
    whose first call costs about ten times its compile. The held-out check runs it only for
    motions or designs that the optimiser's own evaluations do not cover (the loss's
    diagnostics carry the same fields, `vibration_term`)."""
    kw = _temperature_kw(temperature)

    def one(Om):
        w = inverse_kinematics(params.layout, Om)
        wp = worst_phase_vibration(params, w, **kw)
        return {
            "smooth_peak_m": wp.smooth_peak_m,
            "peak_m": wp.peak_m,
            "phases": wp.phases,
            "speeds": w,
        }

    return jax.vmap(one)(omegas)


def _motion_scale_array(motion_scales_m, duty: DutyCycle):
    """The motion scales as an array (motions,): given numbers are checked here (one positive
    scale per vibration motion); an array computed at run time (`Objective.evaluate`'s
    `motion_scales`) is checked for its shape only, its values where it is set
    (`Problem.set_motion_scales`)."""
    m = duty.vibration_omegas.shape[0]
    if isinstance(motion_scales_m, jax.Array):
        if motion_scales_m.shape != (m,):
            raise ValueError(
                f"vibration motion scales must have shape ({m},), got {motion_scales_m.shape}."
            )
        return motion_scales_m
    sc = np.asarray(motion_scales_m, dtype=float).reshape(-1)
    if sc.shape[0] != m or not np.all(sc > 0):
        raise ValueError(
            f"vibration option `motion_scales_m` must hold one positive scale per "
            f"vibration motion ({m}), got {list(np.asarray(motion_scales_m).reshape(-1))!r}."
        )
    return jnp.asarray(sc)


def vibration_term(
    params: PlatformParams,
    duty: DutyCycle,
    *,
    metric="runs",
    temperature=None,
    motion_scales_m=None,
    no_worse=False,
):
    """Peak sphere-centre vibration, smooth, over the duty's vibration motions.

    - `metric="runs"` (default): the p-mean (p = `smooth_p`) over all simulated (motion,
      phase) runs of the simulator's `smooth_peak_displacement_m` (itself the p-mean over
      time of |ΔR|); so it is the p-norm time average over every run, ≤ the true peak.
      Averaging over initial wheel phases removes the arbitrary dependence of a short run on
      where the roller gaps start, but the runs are short and few: an optimiser can beat
      their phases.
    - `metric="worst_phase"`: the steady-state peak over every initial roller phase
      (`aj.worst_phase_vibration`, docs/model.md F22) of each motion, independent of the
      horizon and of the phases; its smooth form (`smooth_peak_m`), p-meaned over the
      motions. The diagnostics are then the true worst-phase peaks. `temperature` (a
      fraction of the excitation scale; default that of `aj.worst_phase_vibration`) sets
      how smooth that form is: a larger one smooths over the switches of the worst
      direction and phase, which a quasi-Newton line search needs (optimize/README.md).
      `motion_scales_m` (one per motion: numbers, or an array at run time; the config's
      `balance = "start"` makes them the start design's smooth peaks, which `Problem`
      resolves from its first evaluation, `Objective` option `"start"`) divides each
      motion's peak by its scale
      before the p-mean and multiplies the result by the largest scale: the optimiser then
      minimises the worst *relative* change, so a motion with a small peak cannot be
      traded away for a large one (the term is the start's worst peak at the start).
      `no_worse=True` (with the scales) adds the exterior penalty ρ Σₘ max(0, rₘ − 1)²,
      ρ = `NO_WORSE_PENALTY`, on the ratios rₘ: no motion may end worse than at the start,
      whatever the other terms gain (a requirement, as the constraints' penalty).

    Use the coupled model (`vibration_model="coupled"`, docs/model.md F13). Diagnostics: the
    true peak over all runs or motions (`vibration_true_peak`), the peak elastic part and the
    worst simulator status (0 for the steady state, which has no step to fail)."""
    P = duty.smooth_p
    if (temperature is not None or motion_scales_m is not None) and metric != "worst_phase":
        raise ValueError(
            "vibration options `temperature` and `motion_scales_m` apply to metric "
            "'worst_phase' only."
        )
    if metric == "worst_phase":
        wp = worst_phase_peaks(params, duty, temperature=temperature)
        value = _p_mean(wp.smooth_peak_m, P)
        if motion_scales_m is not None:
            sc = _motion_scale_array(motion_scales_m, duty)
            r = wp.smooth_peak_m / sc
            value = _p_mean(r, P)
            if no_worse:
                value = value + NO_WORSE_PENALTY * jnp.sum(jnp.maximum(r - 1.0, 0.0) ** 2)
            value = jnp.max(sc) * value
        elif no_worse:
            raise ValueError("vibration option `no_worse` needs `motion_scales_m`.")
        return value, {
            "vibration_true_peak": jnp.max(wp.peak_m),
            "vibration_elastic_peak": jnp.max(wp.peak_elastic_m),
            "vibration_status": jnp.zeros((), jnp.int32),
            # per motion (not scalars: the optimiser's reports leave them out): what the
            # start's motion scales and the held-out check's worst-phase runs read
            "worst_phase_smooth_peak_m": wp.smooth_peak_m,
            "worst_phase_peak_m": wp.peak_m,
            "worst_phase_phases": wp.phases,
            "worst_phase_speeds": _wheel_speeds_of(params, duty.vibration_omegas),
        }
    if metric != "runs":
        raise ValueError(f"vibration `metric` must be 'runs' or 'worst_phase', got {metric!r}.")
    res = vibration_runs(params, duty)
    return _p_mean(res.smooth_peak_displacement_m, P), {
        "vibration_true_peak": jnp.max(res.peak_displacement_m),
        "vibration_elastic_peak": jnp.max(res.peak_elastic_displacement_m),
        "vibration_status": jnp.max(res.status),
    }


def _tractions(params, duty):
    q = jnp.array([1.0, 0.0, 0.0, 0.0])
    a = jnp.zeros(3)
    return jax.vmap(lambda Om, Od: traction_forces(params, q, Om, Od, a))(
        duty.omegas, duty.omega_dots
    )


def preload_term(params: PlatformParams, duty: DutyCycle, *, temperature=0.5):
    """Required preload [N] (the intent of eqs. 3.45-3.46): the traction λ needed for each
    duty-cycle motion (Ω, Ω̇) (eq. 3.40 solved for the contact forces) needs
    Nᵢ ≥ |λᵢ| / (μᵢ sin αᵢ) (eq. 3.46, its absolute value: docs/model.md F12). With preload P along
    the closure direction û (the configured `preload` direction, else Σ R̂ᵢ) the static forces
    are N_g + P n_c (eq. 3.37), so P ≥ (N_min,ᵢ − N_g,ᵢ) / n_c,ᵢ over wheels with
    n_c,ᵢ > 0. The term is the soft-max (temperature [N]) over wheels and duty cycle, not
    floored at 0: a negative value is gravity's spare margin. Diagnostic: the true max,
    floored at 0 (as `SimulationResult.required_preload_n`)."""
    lam = _tractions(params, duty)
    Nmin = jax.vmap(lambda l: minimum_normal_forces(params, l))(lam)
    Ng, nc = preload_response(params)
    pos = nc > 1e-9
    need = jnp.where(pos, (Nmin - Ng) / jnp.where(pos, nc, 1.0), -1e30)
    wts = duty.weights[:, None] * jnp.where(pos, 1.0, 0.0)[None, :]
    val = soft_max(need.ravel(), wts.ravel(), temperature)
    return val, {"preload_max": jnp.maximum(jnp.max(need), 0.0)}


def slip_margin_term(params: PlatformParams, duty: DutyCycle, *, temperature=0.5, target_n=None):
    """Kinetic-slip margin [N]: μᵢ N⁰ᵢ − |λᵢ| / sin αᵢ with the static normal forces N⁰ of
    gravity and preload (eq. 3.37) and the tractions λ of each duty-cycle motion (eq. 3.40);
    positive when no contact slips. The term is the soft-min (temperature [N]) over wheels
    and duty cycle. Diagnostic: the true minimum.

    `target_n` [N] makes it a requirement rather than a reward: the soft-min also takes
    the target, so a margin above it earns nothing. Without it, maximising the margin
    rewards wedging the sphere between low contacts (N = W / (n sin θ) on a ring at
    elevation θ, eq. 3.37): more margin, bought with normal load that the objective does
    not price (optimize/README.md)."""
    lam = _tractions(params, duty)
    N0 = static_normal_forces(params)
    Nmin = jax.vmap(lambda l: minimum_normal_forces(params, l))(lam)
    margin = params.friction * (N0[None, :] - Nmin)
    wts = duty.weights[:, None] * jnp.ones_like(margin)
    x, w = margin.ravel(), wts.ravel()
    if target_n is not None:
        t = float(target_n)
        if not math.isfinite(t):
            raise ValueError(f"slip_margin option `target_n` must be finite, got {target_n!r}.")
        x = jnp.concatenate([x, jnp.full((1,), t)])
        w = jnp.concatenate([w, jnp.sum(duty.weights)[None]])
    val = soft_min(x, w, temperature)
    return val, {"slip_margin_min": jnp.min(margin)}


TERM_FUNCTIONS = {
    "xi": xi_term,
    "isotropy": isotropy_term,
    "slip": slip_term,
    "race_error": race_error_term,
    "triple_slip": triple_slip_term,
    "vibration": vibration_term,
    "preload": preload_term,
    "slip_margin": slip_margin_term,
}
TERM_OPTIONS = {
    "xi": ("mode", "temperature"),
    "isotropy": (),
    "slip": (),
    "race_error": ("temperature",),
    "triple_slip": (),
    "vibration": ("metric", "temperature", "motion_scales_m", "no_worse"),
    "preload": ("temperature",),
    "slip_margin": ("temperature", "target_n"),
}


class Objective:
    """A weighted set of terms over one duty cycle.

    **Arguments:**

    - `weights`: mapping term name → weight ≥ 0 (names from `TERMS`, or from
      `custom_terms`). Terms with weight 0 are still evaluated and reported.
    - `duty`: the `DutyCycle`.
    - `options`: mapping term name → keyword options of its function (`TERM_OPTIONS`).
    - `custom_terms`: mapping name → `fn(params) -> scalar`, minimised.
    - `normalise`: divide each term by its magnitude at the start design, so the weights
      are relative (default); otherwise the weights multiply the raw values.

    The loss is Σ wₖ · senseₖ · valueₖ / scaleₖ (+ the constraint penalty).

    **Raises:** `ValueError` for unknown term or option names, negative or non-finite
    weights, and all weights zero.
    """

    def __init__(self, weights, duty: DutyCycle, options=None, custom_terms=None, normalise=True):
        custom_terms = dict(custom_terms or {})
        options = dict(options or {})
        for name in custom_terms:
            if name in TERM_FUNCTIONS:
                raise ValueError(f"custom term {name!r} shadows a built-in term.")
        known = TERMS + tuple(custom_terms)
        weights = dict(weights)
        for name, w in weights.items():
            if name not in known:
                raise ValueError(
                    f"unknown objective term {name!r}; known terms: {', '.join(known)}."
                )
            if not (isinstance(w, (int, float)) and math.isfinite(w) and w >= 0):
                raise ValueError(f"weight of objective term {name!r} must be >= 0, got {w!r}.")
        if not any(w > 0 for w in weights.values()):
            raise ValueError("the objective has no term with a positive weight.")
        for name, opts in options.items():
            if name not in TERM_FUNCTIONS:
                raise ValueError(f"options given for unknown objective term {name!r}.")
            bad = sorted(set(opts) - set(TERM_OPTIONS[name]))
            if bad:
                raise ValueError(
                    f"unknown option(s) {bad} for objective term {name!r}; allowed: "
                    f"{list(TERM_OPTIONS[name]) or 'none'}."
                )
        vib = options.get("vibration", {})
        if isinstance(vib.get("motion_scales_m"), str) and vib["motion_scales_m"] != "start":
            raise ValueError(
                f'vibration option `motion_scales_m` must be numbers or "start", got '
                f"{vib['motion_scales_m']!r}."
            )
        self.weights = {k: float(v) for k, v in weights.items()}
        self.names = tuple(weights)
        self.duty = duty
        self.options = options
        self.custom = custom_terms
        self.normalise = bool(normalise)

    def sense(self, name) -> float:
        return SENSE.get(name, 1.0)

    @property
    def num_motion_scales(self) -> int:
        """How many motion scales `evaluate` takes at run time: the vibration motions when
        the vibration option `motion_scales_m` is `"start"` (the start design's peaks,
        `balance = "start"`), else 0."""
        vib = self.options.get("vibration", {})
        if vib.get("motion_scales_m") == "start" and "vibration" in self.names:
            return int(self.duty.vibration_omegas.shape[0])
        return 0

    def with_motion_scales(self, scales) -> Objective:
        """The same objective with the motion scales fixed to the numbers `scales` (what a
        robust problem, which evaluates the objective on every sampled part, compiles)."""
        opts = {k: dict(v) for k, v in self.options.items()}
        opts["vibration"]["motion_scales_m"] = [float(v) for v in np.asarray(scales)]
        return Objective(self.weights, self.duty, opts, self.custom, self.normalise)

    def evaluate(self, params: PlatformParams, motion_scales=None):
        """All terms and diagnostics at `params`: `(values {name: scalar}, diagnostics)`.
        `motion_scales` (motions,): the vibration motion scales, given at run time when the
        objective takes them (`num_motion_scales`); otherwise it must be None.

        Besides scalars, the worst-phase vibration metric's diagnostics hold its per-motion
        peaks, phases and wheel speeds (`worst_phase_*`)."""
        if params.num_wheels != self.duty.num_wheels:
            raise ValueError(
                f"the duty cycle was built for {self.duty.num_wheels} wheels, the platform has "
                f"{params.num_wheels}."
            )
        if motion_scales is not None and not self.num_motion_scales:
            raise ValueError("`motion_scales` given to an objective that does not take them.")
        vals, diag = {}, {}
        for name in self.names:
            if name in self.custom:
                vals[name] = jnp.asarray(self.custom[name](params), dtype=float).reshape(())
                continue
            opts = self.options.get(name, {})
            if name == "vibration" and self.num_motion_scales:
                if motion_scales is None:
                    raise ValueError(
                        'the vibration motion scales are the start design\'s ("start"): pass '
                        "`motion_scales` (a `Problem` resolves them from its first evaluation)."
                    )
                opts = {**opts, "motion_scales_m": jnp.asarray(motion_scales, dtype=float)}
            v, d = TERM_FUNCTIONS[name](params, self.duty, **opts)
            vals[name] = v
            diag.update(d)
        return vals, diag


__all__ = [
    "DutyCycle",
    "Objective",
    "SENSE",
    "TERMS",
    "TERM_FUNCTIONS",
    "cube_directions",
    "frobenius_condition",
    "isotropy_term",
    "preload_term",
    "race_error_term",
    "slip_margin_term",
    "slip_term",
    "soft_max",
    "soft_min",
    "triple_slip_term",
    "vibration_runs",
    "vibration_term",
    "xi_term",
]
