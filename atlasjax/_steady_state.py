"""Periodic steady state of the vibration under constant wheel speeds, by superposition.

Given the wheel angles, the vibration model (`_vibration.py`, eqs. 3.41-3.42 and the coupled
model of docs/model.md F13) is linear and time-invariant,

    Ẋ = A X + Σᵢ (b_e,ᵢ eᵢ + b_v,ᵢ ėᵢ) + B_a a,       y = C X + Σᵢ (d_e,ᵢ eᵢ + d_v,ᵢ ėᵢ),

with one input column per wheel. Under a constant-speed drive θᵢ(t) = θᵢ₀ + ωᵢ t, and each
wheel's gap excitation eᵢ(θᵢ) (eqs. 3.8-3.11, 4.6 and the geometric envelope) is periodic
in its own angle with the roller pitch 2π/Nᵢ, so in time with Pᵢ = 2π/(Nᵢ |ωᵢ|). Hence:

- **one pitch per wheel**: wheel i alone has one periodic response Xᵢ(θᵢ), a function of
  its angle. It is computed on M nodes of one pitch with the exact first-order-hold step
  h = Pᵢ/M of `_vibration.discretise` (the simulator's discretisation): from zero,
  Z_M = Σⱼ Φ^{M−1−j}(w₀ eⱼ + w₁ eⱼ₊₁), then the periodic boundary condition
  (I − Φᴹ) X₀ = Z_M with Φᴹ = e^{A Pᵢ}, and a second pass from X₀. A wheel at rest
  contributes its static response −A⁻¹ b_e,ᵢ eᵢ(θᵢ) at its (fixed) angle, a curve in θᵢ
  that the worst-phase search scans like the others; a constant platform acceleration
  contributes −A⁻¹ B_a a;
- **any horizon by superposition**: the response of a run from X(0) is
  X(t) = Σᵢ Xᵢ(θᵢ₀ + ωᵢ t) + X_a + e^{At}(X(0) − X_ss(0)). Between two nodes a wheel's
  state part is interpolated linearly (second order, like the first-order hold itself),
  its direct part is the profile at the point; the transient is e^{At} evaluated on the
  output grid as powers of Φ(dt) in blocks, all points of a block at once: no sequential
  pass over the horizon. With the tables started at the run's initial angles and every
  Pᵢ a whole number of output steps, the nodes are the output points and the result
  equals the simulator's recurrence to rounding (tests/test_steady_state.py);
- **the worst roller phase**: the steady-state outputs are y_ss = c + Σᵢ yᵢ(φᵢ), one
  closed curve per wheel, and over all initial roller phases (the phase torus)
  max |ΔR| = max_{|d|=1} Σᵢ hᵢ(d) + d·c, with hᵢ(d) = max_φ d·ΔRᵢ(φ) the support function
  of wheel i's curve (the support function of a Minkowski sum is the sum of the support
  functions, and max |v| = max_d d·v). It is found on a grid of directions, refined by the
  monotone fixed point d ← v/|v| (v the sum of the maximising points), and the phases are
  the maximisers. A scalar output (a normal-force fluctuation ΔNₖ) is separable: its worst
  value is the sum of the per-wheel maxima. For incommensurate speeds a long run visits
  the whole torus, so this is the supremum of its peak; for commensurate speeds a run
  visits a closed curve of it, and the maximum over initial phase offsets is again this
  quantity.

The excitation form of the printed eq. 3.3 (forcing by r̈_w) is not supported: its r̈ input
is not a function of the phase alone at the macro-step level; use the kinematic form.
Everything is pure, jit/vmap-able and differentiable (the phases of the worst case are
treated as fixed, so its gradient is the envelope theorem's).
"""

from __future__ import annotations

import dataclasses
import math

import equinox as eqx
import jax
import jax.numpy as jnp

from ._custom_types import Array
from ._dynamics import minimum_normal_forces, static_normal_forces
from ._params import PlatformParams
from ._phi import phi_step, phi_substeps
from ._vibration import (
    build_linear_model,
    equilibrium_state,
    excitation_scale,
    output_maps,
    state_space,
)
from ._wheel_shape import ProfileConstants, kink_angles, profile_constants, profile_value_rate

#: ‖A h‖₁ above which a wheel's node step h is not taken: the wheel is quasi-static (its
#: pitch lasts more than this many times the fastest mode's time scale; `phi_step` itself
#: holds to about 8·10⁶)
QUASI_STATIC_NORM = 1e5


class PeriodicResponse(eqx.Module):
    """Per-wheel periodic steady state of the outputs, tabulated on one roller pitch.

    Outputs are y = [ΔR (3); ΔR elastic (3); ΔN (wheels)] (as `SimulationResult`'s
    displacement, elastic displacement and normal-force fluctuation), [m] and [N].

    **Fields** (n wheels, M nodes, ny = 6 + n outputs, 2m reduced states):

    - `wheel_speeds` (n,) [rad/s]; `phase0` (n,): the wheel angle of node 0 [rad] (by
      default the profile's first kink, so the cusp of the geometric envelope is a node);
      `pitch` (n,) = 2π/Nᵢ [rad]; `step` (n,): the node spacing in time [s] (0 at rest);
    - `excitation` (n, M + 1): eᵢ at the nodes (node M closes the pitch: eᵢ,M = eᵢ,₀);
    - `states` (n, M + 1, 2m): Xᵢ at the nodes; `state_outputs` (n, M + 1, ny): C Xᵢ;
    - `node_outputs` (n, M, ny): yᵢ at the nodes (state part plus the direct e, ė terms);
    - `rest_gain` (n, ny), `rest_state` (n, 2m): yᵢ = gᵢ eᵢ(θᵢ) and Xᵢ = sᵢ eᵢ(θᵢ) of a
      wheel at rest (its static response, exact at any angle);
    - `constant` (ny,), `state_constant` (2m,): the response to the platform acceleration;
    - `periodicity_residual` (n,): |Xᵢ(P) − Xᵢ(0)| / max |Xᵢ| of the second pass (rounding);
    - `moving` (n,) bool: whether a wheel's table is its dynamic periodic response; a wheel
      at rest, or so slow that one node step would exceed ‖A h‖₁ = `QUASI_STATIC_NORM`
      (the pitch lasts far longer than every mode's decay), has the quasi-static response
      gᵢ eᵢ(θᵢ) instead (its ė terms are of the order of its speed and are dropped);
    - `A`, `b_e`, `b_v`, `C`, `direct_e`, `direct_v`: the state-space model the tables solve
      (Ẋ = A X + b_e e + b_v ė per wheel, y = C X + d_e e + d_v ė);
    - `sub_maps`, `sub_profile`: with `periodic_response(..., refine=r)`, the hold's maps
      from a node to its r sub-points ((n, r, 2m, 2m), (n, r, 2m), (n, r, 2m)) and the
      profile's e, ė at the sub-points ((M·r, 2n)), which `refined(r)` then reuses; None
      otherwise.
    """

    wheel_speeds: Array
    phase0: Array
    pitch: Array
    step: Array
    excitation: Array
    states: Array
    state_outputs: Array
    node_outputs: Array
    rest_gain: Array
    rest_state: Array
    constant: Array
    state_constant: Array
    periodicity_residual: Array
    moving: Array
    A: Array
    b_e: Array
    b_v: Array
    C: Array
    direct_e: Array
    direct_v: Array
    consts: ProfileConstants
    form: str = eqx.field(static=True)
    sub_maps: tuple | None = None
    sub_profile: Array | None = None

    @property
    def num_nodes(self) -> int:
        return int(self.node_outputs.shape[1])

    def _locate(self, theta):
        """Node interval j and fraction s ∈ [0, 1) of wheel angles theta (..., n)."""
        M = self.num_nodes
        direction = jnp.where(self.wheel_speeds < 0, -1.0, 1.0)
        pos = (theta - self.phase0) * direction / self.pitch * M
        pos = pos - M * jnp.floor(pos / M)
        j = jnp.clip(jnp.floor(pos), 0, M - 1).astype(jnp.int32)
        return j, pos - j.astype(pos.dtype)

    def _moving(self):
        return self.moving[:, None]

    def state_at(self, wheel_angles) -> Array:
        """Steady-state reduced vibration state at wheel angles (n,) [rad] (exact at the
        nodes, linear between them): the `X0` that starts `simulate` without a transient."""
        theta = jnp.asarray(wheel_angles, dtype=self.pitch.dtype)
        j, s = self._locate(theta)
        wi = jnp.arange(theta.shape[-1])
        Xm = (1 - s)[:, None] * self.states[wi, j] + s[:, None] * self.states[wi, j + 1]
        e = profile_value_rate(self.form, self.consts, theta, jnp.zeros_like(theta))
        Xr = e[: theta.shape[-1], None] * self.rest_state
        return jnp.sum(jnp.where(self._moving(), Xm, Xr), 0) + self.state_constant

    def outputs_at(self, wheel_angles) -> Array:
        """y_ss at wheel angles (..., n) [rad]: Σᵢ yᵢ(θᵢ) + constant, shape (..., ny)."""
        theta = jnp.asarray(wheel_angles, dtype=self.pitch.dtype)
        return jnp.sum(self.wheel_outputs_at(theta), -2) + self.constant

    def wheel_outputs_at(self, wheel_angles) -> Array:
        """Each wheel's own yᵢ(θᵢ) at wheel angles (..., n): shape (..., n, ny), without the
        constant. The state part is exact at the nodes and linear between them (second
        order, as the first-order hold itself; a cubic through the node rates would
        overshoot the stiff wheel-mass modes, whose time constant m/C is far below a node
        interval); the direct part is the profile itself at θᵢ."""
        theta = jnp.asarray(wheel_angles, dtype=self.pitch.dtype)
        j, s = self._locate(theta)
        wi = jnp.arange(theta.shape[-1])
        s = s[..., None]
        ys = (1 - s) * self.state_outputs[wi, j] + s * self.state_outputs[wi, j + 1]
        ys = jnp.where(self._moving(), ys, 0.0)  # a wheel at rest: all in `_direct`
        speeds = jnp.broadcast_to(self.wheel_speeds, theta.shape)
        return ys + self._direct(theta, speeds)

    def _direct(self, theta, speeds, ev=None):
        """The direct output terms d_e e + d_v ė of moving wheels and the whole static
        response g e of wheels at rest, at angles (..., n): (..., n, ny). `ev`: the
        profile's e, ė there (..., 2n), when already evaluated."""
        n = theta.shape[-1]
        if ev is None:
            ev = profile_value_rate(self.form, self.consts, theta, speeds)
        e, ed = ev[..., :n, None], ev[..., n:, None]
        moving = e * self.direct_e.T + ed * self.direct_v.T
        return jnp.where(self._moving(), moving, e * self.rest_gain)

    def refined(self, refine: int) -> PeriodicResponse:
        """The same response tabulated on `refine` points per node interval, each by the
        exact sub-step of the first-order hold from the interval's start (no
        interpolation): X(τ) = Φ(τ) Xⱼ + W₀(τ) eⱼ + W₁(τ) eⱼ₊₁, τ = k h / refine, with
        Φ(τ), W₀(τ), W₁(τ) for the `refine` values of τ once per wheel. A pitch of M·refine
        nodes for the sequential cost of M: every sub-point is computed at once."""
        r = int(refine)
        if r == 1:
            return self
        M = self.num_nodes
        n = self.wheel_speeds.shape[0]
        dt = self.pitch.dtype
        frac = jnp.arange(r, dtype=dt) / r
        e0, e1 = self.excitation[:, :M], self.excitation[:, 1:]
        # the hold's input between the nodes is linear: the sub-nodes' excitation
        e_sub = e0[:, :, None] + (e1 - e0)[:, :, None] * frac
        e_sub = jnp.concatenate([e_sub.reshape(n, M * r), self.excitation[:, M:]], 1)
        N = self.A.shape[0]
        own = self.sub_maps is not None and self.sub_maps[0].shape[1] == r
        if N and own:  # from the node step's own scaling and squaring (`periodic_response`)
            P, w0, w1 = self.sub_maps
        elif N:
            h = jnp.where(self.step > 0, self.step, 1.0)

            def sub_maps(hi, bi, bvi):
                def one(f):
                    P, G1, G2 = phi_step(self.A, f * hi)
                    return (P, *_hold_maps(G1, G2, bi, bvi, hi))

                return jax.vmap(one)(frac)

            P, w0, w1 = jax.vmap(sub_maps)(h, self.b_e, self.b_v)  # (n, r, N, N), (n, r, N)
        if N:
            X = self.states[:, :M]
            Xs = (
                jnp.einsum("nkab,nmb->nmka", P, X)
                + e0[:, :, None, None] * w0[:, None]
                + e1[:, :, None, None] * w1[:, None]
            )
            rest = e_sub[:, :-1].reshape(n, M, r)[..., None] * self.rest_state[:, None, None]
            Xs = jnp.where(self._moving()[:, :, None, None], Xs, rest)
            Xs = jnp.concatenate([Xs.reshape(n, M * r, N), self.states[:, M:]], 1)
        else:
            Xs = jnp.zeros((n, M * r + 1, 0))
        CX = Xs @ self.C.T
        direction = jnp.where(self.wheel_speeds < 0, -1.0, 1.0)
        pos = jnp.arange(M * r, dtype=dt) / (M * r)
        theta = self.phase0[None] + direction * self.pitch * pos[:, None]  # (M·r, n)
        speeds = jnp.broadcast_to(self.wheel_speeds, theta.shape)
        moving = self._moving()[:, :, None]
        sp = self.sub_profile
        ev = sp if sp is not None and sp.shape[0] == M * r else None
        direct = jnp.moveaxis(self._direct(theta, speeds, ev), 0, 1)  # (n, M·r, ny)
        node = jnp.where(moving, CX[:, :-1], 0.0) + direct
        out = eqx.tree_at(
            lambda q: (q.step, q.excitation, q.states, q.state_outputs, q.node_outputs),
            self,
            (self.step / r, e_sub, Xs, CX, node),
        )
        # the sub-step tables describe this response's nodes, not the refined one's
        return dataclasses.replace(out, sub_maps=None, sub_profile=None)

    def node_angles(self) -> Array:
        """The wheel angles of the nodes, (n, M) [rad]."""
        M = self.num_nodes
        direction = jnp.where(self.wheel_speeds < 0, -1.0, 1.0)
        pos = jnp.arange(M, dtype=self.pitch.dtype) / M
        return self.phase0[:, None] + (direction * self.pitch)[:, None] * pos[None]


def _check(params: PlatformParams, wheel_speeds, samples_per_pitch):
    if params.excitation_form == "eq_3_3":
        raise ValueError(
            "`excitation_form` = 'eq_3_3' (forcing by r̈_w) has no periodic steady state in "
            "this form; use the kinematic excitation form (the default)."
        )
    M = int(samples_per_pitch)
    if M < 8 or M % 2:
        raise ValueError(f"`samples_per_pitch` must be an even integer >= 8, got {M}.")
    n = params.num_wheels
    if jnp.shape(wheel_speeds) != (n,):
        raise ValueError(
            f"`wheel_speeds` must have shape ({n},) for {n} wheels, got {jnp.shape(wheel_speeds)}."
        )
    return M


def _block_length(M: int) -> int:
    """The divisor of M closest to √M from below (at least 1): the blocks of
    `_affine_pass`."""
    L = max(1, int(math.isqrt(M)))
    while M % L:
        L -= 1
    return L


def _periodic_pass(Phi, u):
    """The periodic solution of X_{k+1} = Φ X_k + u_k, k = 0..M−1, X_M = X_0: returns
    X_0..X_M (M + 1, N).

    The M steps are cut into B blocks of L (L·B = M, L ≈ √M). Every block runs its L steps
    from zero at once (L sequential steps of a batch of B, which also give Φ^{l+1}); the
    block starts from zero follow by B steps of Φᴸ and give Z_M, the state after one period
    from zero; the periodic start solves (I − Φᴹ) X_0 = Z_M; the true block starts follow
    from X_0 by B more steps of Φᴸ, and each point adds Φ^{l+1} times its block's start.
    A sequential depth of L + 2B instead of 2M, with the step-by-step recurrence's
    arithmetic up to rounding (tests/test_steady_state.py compares it with the
    simulator's)."""
    M, N = u.shape
    L = _block_length(M)
    B = M // L
    ub = jnp.swapaxes(u.reshape(B, L, N), 0, 1)  # (L, B, N)

    def local(carry, u_l):
        x, P = carry
        x = x @ Phi.T + u_l
        P = Phi @ P
        return (x, P), (x, P)

    eye = jnp.eye(N, dtype=u.dtype)
    (_, PL), (loc, Ps) = jax.lax.scan(local, (jnp.zeros((B, N), u.dtype), eye), ub)
    # loc (L, B, N): block-local states from zero; Ps (L, N, N) = Φ^{l+1}; PL = Φᴸ

    def chain(S, z):
        return PL @ S + z, S

    ZM, _ = jax.lax.scan(chain, jnp.zeros(N, u.dtype), loc[-1])
    PhiM = jnp.linalg.matrix_power(PL, B) if B > 1 else PL
    X0 = jnp.linalg.solve(eye - PhiM, ZM)
    XM, starts = jax.lax.scan(chain, X0, loc[-1])  # (B, N) true block starts
    X = loc + jnp.einsum("lnm,bm->lbn", Ps, starts)
    return jnp.concatenate([X0[None], jnp.swapaxes(X, 0, 1).reshape(M, N)], 0)


def first_kinks(params: PlatformParams) -> Array:
    """Each wheel's first kink angle (the geometric envelope's cusp at the gap centre, the
    sine profiles' gap start; 0 for Mecanum wheels): the default node 0 of the tables."""
    return jnp.broadcast_to(kink_angles(params.shape).angles[:, 0], (params.num_wheels,))


def periodic_response(
    params: PlatformParams,
    wheel_speeds,
    *,
    wheel_angles0=None,
    samples_per_pitch: int = 256,
    platform_acceleration=None,
    refine: int = 1,
) -> PeriodicResponse:
    """Each wheel's exact periodic response over one roller pitch (module docstring).

    **Arguments:**

    - `params`: `PlatformParams` (either vibration model, rigid or compliant contacts and
      mounts); `wheel_speeds` (wheels,) [rad/s], constant; zero for a wheel at rest.
    - `wheel_angles0` (wheels,) [rad]: the angle of each table's node 0. Default: the
      profile's first kink (`first_kinks`), so the excitation's cusp is a node and the
      first-order hold never cuts it; a run's own initial angles instead put its output
      points on the nodes (what the simulator's recurrence samples).
    - `samples_per_pitch`: M, nodes per roller pitch (even, >= 8; a Python int: it fixes
      the shapes). The first-order hold is second order in P/M (docs/model.md).
    - `platform_acceleration` (3,) [m/s²]: a constant platform acceleration (default 0).
    - `refine` (a Python int): the sub-points per node interval that `refined` will ask
      for. With r > 1 the node step comes from one scaling and squaring at h/r
      (`phi_substeps`) that also gives the sub-steps' maps, and the profile is evaluated
      once on the M·r sub-points; both are kept for `refined(r)`. The tables are the same
      to rounding.

    **Returns:** `PeriodicResponse`.

    **Raises:** `ValueError` for the printed r̈-forcing form, a bad M or a wrong shape.
    """
    w = jnp.asarray(wheel_speeds, dtype=float)
    M = _check(params, w, samples_per_pitch)
    n = params.num_wheels
    R = params.layout.sphere_radius
    if wheel_angles0 is None:
        th0 = first_kinks(params)
    else:
        th0 = jnp.asarray(wheel_angles0, dtype=float)
    if jnp.shape(th0) != (n,):
        raise ValueError(f"`wheel_angles0` must have shape ({n},), got {jnp.shape(th0)}.")
    model = build_linear_model(params)
    omap = output_maps(model)
    consts = profile_constants(params.shape, R)
    form = params.shape.form
    pitch = (
        2.0 * jnp.pi / jnp.broadcast_to(jnp.asarray(params.shape.num_rollers, dtype=float), (n,))
    )
    nz = model.num_dof
    if nz:
        normA = jnp.max(jnp.sum(jnp.abs(state_space(model).A), axis=0))
        # quasi-static below the speed where a node step h = P/M has ‖A h‖₁ > the limit
        moving = jnp.abs(w) * (M * QUASI_STATIC_NORM) > pitch * normA
    else:
        moving = w != 0
    w_safe = jnp.where(moving, w, 1.0)
    direction = jnp.where(w < 0, -1.0, 1.0)
    h = pitch / (M * jnp.abs(w_safe))
    r = int(refine)
    if r < 1:
        raise ValueError(f"`refine` must be an integer >= 1, got {refine!r}.")
    if r == 1:
        j = jnp.arange(M + 1, dtype=float)
        theta = th0[:, None] + direction[:, None] * (pitch / M)[:, None] * j[None, :]
        ev = profile_value_rate(form, consts, theta.T, jnp.broadcast_to(w, (M + 1, n)))
        sub_profile = None
    else:  # the profile once on the sub-points (`refined`'s angles); the nodes every r-th
        pos = jnp.arange(M * r + 1, dtype=float) / (M * r)
        theta = th0[:, None] + (direction * pitch)[:, None] * pos[None, :]  # (n, M·r+1)
        ev_f = profile_value_rate(form, consts, theta.T, jnp.broadcast_to(w, (M * r + 1, n)))
        ev, sub_profile = ev_f[::r], ev_f[: M * r]
    e = ev[:, :n].T
    ed = ev[:, n:].T
    e = e.at[:, M].set(e[:, 0])  # one pitch later: the same point of the profile
    ed = ed.at[:, M].set(ed[:, 0])
    ny = omap.C.shape[0]
    acc = jnp.zeros(3) if platform_acceleration is None else jnp.asarray(platform_acceleration)
    if nz:
        ss = state_space(model)
        A = ss.A

        def table(hi, bi, bvi, ei):
            if r == 1:
                Phi, G1, G2 = phi_step(A, hi)
                subs = None
            else:  # Φ, Γ at k h / r, k = 1..r: the node step is the last
                Fk, G1k, G2k = phi_substeps(A, hi, r)
                Phi, G1, G2 = Fk[-1], G1k[-1], G2k[-1]
                # sub-point k of an interval (k = 0..r-1): from its node by the step k h / r
                eye = jnp.eye(A.shape[0], dtype=A.dtype)[None]
                zero = jnp.zeros_like(eye)
                G1s = jnp.concatenate([zero, G1k[:-1]])
                G2s = jnp.concatenate([zero, G2k[:-1]])
                w0s, w1s = jax.vmap(lambda a, b: _hold_maps(a, b, bi, bvi, hi))(G1s, G2s)
                subs = (jnp.concatenate([eye, Fk[:-1]]), w0s, w1s)
            w0, w1 = _hold_maps(G1, G2, bi, bvi, hi)
            u = ei[:-1, None] * w0 + ei[1:, None] * w1  # (M, N): X_{j+1} = Φ X_j + u_j
            X = _periodic_pass(Phi, u)  # nodes 0..M
            scale_X = jnp.max(jnp.abs(X)) + jnp.finfo(A.dtype).tiny
            return X, jnp.max(jnp.abs(X[-1] - X[0])) / scale_X, subs

        X, resid, sub_maps = jax.vmap(table)(h, ss.B_e.T, ss.B_v.T, e)
        rest_state = -jnp.linalg.solve(A, ss.B_e).T  # (n, N): per unit e of a wheel at rest
        X = jnp.where(moving[:, None, None], X, e[:, :, None] * rest_state[:, None, :])
        X_const = -jnp.linalg.solve(A, ss.B_a @ acc)
        CX = X @ omap.C.T
        b_e, b_v = ss.B_e.T, ss.B_v.T
    else:  # fully rigid: the outputs are the direct terms only
        A = jnp.zeros((0, 0))
        X = jnp.zeros((n, M + 1, 0))
        CX = jnp.zeros((n, M + 1, ny))
        resid = jnp.zeros(n)
        X_const = jnp.zeros(0)
        rest_state = jnp.zeros((n, 0))
        b_e = b_v = jnp.zeros((n, 0))
        sub_maps = None
    De, Dv = omap.D_e, omap.D_v
    rest_gain = De.T + (rest_state @ omap.C.T if nz else 0.0)  # (n, ny)
    direct = e[:, :M, None] * De.T[:, None, :] + ed[:, :M, None] * Dv.T[:, None, :]
    node = jnp.where(moving[:, None, None], CX[:, :M] + direct, e[:, :M, None] * rest_gain[:, None])
    return PeriodicResponse(
        wheel_speeds=w,
        phase0=th0,
        pitch=pitch,
        step=jnp.where(moving, h, 0.0),
        excitation=e,
        states=X,
        state_outputs=CX,
        node_outputs=node,
        rest_gain=rest_gain,
        rest_state=rest_state,
        constant=omap.C @ X_const if nz else jnp.zeros(ny),
        state_constant=X_const,
        periodicity_residual=jnp.where(moving, resid, 0.0),
        moving=moving,
        A=A,
        b_e=b_e,
        b_v=b_v,
        C=omap.C,
        direct_e=De,
        direct_v=Dv,
        consts=consts,
        form=form,
        sub_maps=sub_maps,
        sub_profile=sub_profile,
    )


def _hold_maps(G1, G2, b, bv, h):
    """The first-order hold's input maps (w₀, w₁) of one step h from Γ₁, Γ₂ of a (sub-)step
    and the input columns b (of e) and bv (of ė): X⁺ = Φ X + w₀ eⱼ + w₁ eⱼ₊₁, with e
    linear over the node interval h."""
    w0 = G1 @ b - G2 @ b / h - G1 @ bv / h
    w1 = G2 @ b / h + G1 @ bv / h
    return w0, w1


# --------------------------------------------------------------------- any horizon
class SteadyStateRun(eqx.Module):
    """Running statistics of a constant-speed run evaluated by superposition
    (`superposition_run`); the same meanings and units as `SimulationResult`'s fields.

    - `peak_displacement_m`, `peak_elastic_displacement_m`: max over the output grid of |ΔR|
      and |ΔR − ΔR_rigid|; `smooth_peak_displacement_m`: the p-mean of |ΔR| (as `simulate`'s
      `smooth_p`);
    - `smooth_peak_elastic_m`: the same p-mean of the elastic part;
    - `max_dynamic_normal_force_n` (wheels,): max |ΔN|; `min_normal_force_change_n`
      (wheels,): min ΔN (the largest unloading);
    - with `traction` given: `min_slip_margin_n`, min over the grid and the wheels of
      μ (N₀ + ΔN − N_min(λ)) [N], and `required_normal_forces_n` (wheels,), max of
      N_min(λ) − ΔN (eq. 3.46, as `simulate`); NaN without it;
    - `final_state`: the reduced vibration state at `t1`; `num_points`: output points.
    """

    peak_displacement_m: Array
    peak_elastic_displacement_m: Array
    smooth_peak_displacement_m: Array
    smooth_peak_elastic_m: Array
    max_dynamic_normal_force_n: Array
    min_normal_force_change_n: Array
    min_slip_margin_n: Array
    required_normal_forces_n: Array
    final_state: Array
    num_points: int = eqx.field(static=True)


def _transient_powers(A, dt, block):
    """Φ(dt)^j for j = 0..block−1, (block, N, N), and Φ(dt)^block, by doubling: each round
    appends the powers so far times Φ^{count} (log₂ block rounds of batched products instead
    of a chain of `block` dependent ones)."""
    Phi = phi_step(A, dt)[0]
    P = jnp.eye(A.shape[0], dtype=A.dtype)[None]
    Q = Phi  # Φ^{len(P)}
    while P.shape[0] < block:
        P = jnp.concatenate([P, P @ Q], 0)
        Q = Q @ Q
    return P[:block], jnp.linalg.matrix_power(Phi, block)


def superposition_run(
    params: PlatformParams,
    wheel_speeds,
    t1: float,
    *,
    dt: float = 2.5e-4,
    wheel_angles0=None,
    X0=None,
    samples_per_pitch: int = 256,
    refine: int = 8,
    block: int = 500,
    smooth_p: float = 16.0,
    platform_acceleration=None,
    nodes_at: str = "kinks",
    direct: str = "exact",
    traction=None,
    traction_substeps: int = 1,
) -> SteadyStateRun:
    """A constant-speed run from t = 0 to `t1` on the output grid t_k = k·dt, evaluated as
    the sum of the per-wheel periodic responses and the transient (module docstring).

    **Arguments:** as `periodic_response`, plus `t1`, `dt` [s] (Python numbers: they fix the
    grid), `X0` the initial reduced state (default: rest in static equilibrium with the
    initial excitation, as `simulate`; "steady" starts in the periodic steady state, with
    no transient), `refine` exact sub-steps per node interval between which the state part
    is interpolated linearly (`PeriodicResponse.refined`), `block` output points evaluated
    at once (a scan over blocks carries the running statistics, never the history),
    `smooth_p` as `simulate`,
    `nodes_at`: where the tables' nodes start, "kinks" (default: every wheel's first kink,
    so the hold never cuts a cusp) or "start" (the run's initial angles: with every pitch
    period a whole number of `dt`, the output points are nodes and the run is the
    simulator's recurrence to rounding), `direct`: "exact" (default: the state part
    interpolated between the nodes, the direct e, ė terms of the profile at the point) or
    "tabulated" (every output interpolated from its table, no profile evaluated per point:
    the fast form; exact at the nodes, second order between them and first order over
    the one interval that holds a kink, so the nodes must be fine: the benchmark's 10-s
    case matches its converged reference with 8192 nodes a pitch). The transient is
    added while it exceeds 1e-14 of the steady state and skipped after it.
    `traction` (macro points, wheels): the rigid part's traction λ [N] at t = m·H,
    H = `traction_substeps`·dt (m = 0..K/`traction_substeps`), interpolated linearly in
    between, as `simulate` does; with it the slip margin and the required normal forces
    are evaluated on the grid too.

    **Returns:** `SteadyStateRun`.
    """
    if not (math.isfinite(t1) and math.isfinite(dt)) or t1 <= 0 or dt <= 0 or dt > t1:
        raise ValueError(f"need 0 < dt <= t1, got t1={t1}, dt={dt}.")
    if nodes_at not in ("kinks", "start"):
        raise ValueError(f"`nodes_at` must be 'kinks' or 'start', got {nodes_at!r}.")
    if direct not in ("exact", "tabulated"):
        raise ValueError(f"`direct` must be 'exact' or 'tabulated', got {direct!r}.")
    n = params.num_wheels
    th0 = jnp.zeros(n) if wheel_angles0 is None else jnp.asarray(wheel_angles0, dtype=float)
    pr = periodic_response(
        params,
        wheel_speeds,
        wheel_angles0=th0 if nodes_at == "start" else None,
        samples_per_pitch=samples_per_pitch,
        platform_acceleration=platform_acceleration,
        refine=refine,
    ).refined(refine)
    w = pr.wheel_speeds
    model = build_linear_model(params)
    nz = model.num_dof
    K = int(round(t1 / dt))
    num = K + 1
    block = int(min(block, num))
    nb = -(-num // block)
    scale = excitation_scale(params)
    if nz:
        ss = state_space(model)
        X_ss0 = pr.state_at(th0)
        if X0 is None:
            e0 = profile_value_rate(pr.form, pr.consts, th0, jnp.zeros(n))[:n]
            X0 = equilibrium_state(model, e0)
        elif isinstance(X0, str) and X0 == "steady":
            X0 = X_ss0
        elif isinstance(X0, str):
            raise ValueError(f"`X0` must be a state, None or 'steady', got {X0!r}.")
        d0 = jnp.asarray(X0) - X_ss0
        Ps, Pb = _transient_powers(ss.A, jnp.asarray(dt, dtype=float), block)
        CP = jnp.einsum("yn,jnm->jym", output_maps(model).C, Ps)  # (block, ny, N)
    else:
        d0 = jnp.zeros(0)
        Pb = jnp.zeros((0, 0))
        CP = jnp.zeros((block, pr.constant.shape[0], 0))
    offs = jnp.arange(block, dtype=float)
    ny = pr.constant.shape[0]
    if direct == "tabulated":
        Mt = pr.num_nodes
        # (n, M+1, ny); a wheel at rest or quasi-static has its static curve gᵢ eᵢ(θ) here
        tab = jnp.concatenate([pr.node_outputs, pr.node_outputs[:, :1]], 1)
        packed = jnp.concatenate([tab[:, :-1], tab[:, 1:] - tab[:, :-1]], -1)
        packed = packed.reshape(n * Mt, 2 * ny)  # rows: y_j and y_{j+1} − y_j
        sign = jnp.where(w < 0, -1.0, 1.0)
        pos0 = (th0 - pr.phase0) * sign / pr.pitch * Mt  # (n,) in nodes
        rate = jnp.abs(w) * dt / pr.pitch * Mt  # nodes per output step (0 at rest)
        row0 = jnp.arange(n, dtype=jnp.int32) * Mt

        def steady(k, th):
            pos = pos0 + k[:, None] * rate
            pos = pos - Mt * jnp.floor(pos / Mt)
            j = jnp.clip(jnp.floor(pos), 0, Mt - 1)
            frac = (pos - j)[..., None]
            rows = jnp.take(packed, j.astype(jnp.int32) + row0, axis=0)  # (block, n, 2ny)
            return jnp.sum(rows[..., :ny] + frac * rows[..., ny:], 1) + pr.constant

    else:

        def steady(k, th):
            return pr.outputs_at(th)

    # the transient is added while it matters (1e-14 of the steady state), then skipped
    tiny = 1e-14 * (jnp.max(jnp.abs(pr.states)) + jnp.max(jnp.abs(d0)) + 1e-300)
    half_p = 0.5 * smooth_p
    int_pow = float(half_p).is_integer()

    with_traction = traction is not None
    if with_traction:
        lam = jnp.asarray(traction)
        sub = int(traction_substeps)
        if sub < 1 or K % sub or lam.shape != (K // sub + 1, n):
            raise ValueError(
                f"`traction` must have shape ({K} / traction_substeps + 1, {n}) with "
                f"`traction_substeps` ({traction_substeps}) dividing the {K} steps, got "
                f"shape {lam.shape}."
            )
        N0 = static_normal_forces(params)
        mu = params.friction

        def _friction_stats(st, k, valid, dN):
            # the slip margin and required normal forces of simulate's `_fold_stats`, with λ
            # interpolated as there: fine step k lies in macro step m = ⌊(k − 1)/sub⌋ at
            # s = (k − m·sub)/sub ∈ (0, 1]
            kk = jnp.clip(k, 1, K)
            m = jnp.floor((kk - 1) / sub)
            frac = ((kk - m * sub) / sub)[:, None]
            mi = m.astype(jnp.int32)
            lam_k = (1 - frac) * lam[mi] + frac * lam[mi + 1]
            n_min = minimum_normal_forces(params, lam_k)
            margin = jnp.where(valid[:, None], mu * (N0 + dN - n_min), jnp.inf)
            need = jnp.where(valid[:, None], n_min - dN, -jnp.inf)
            return (jnp.minimum(st[0], jnp.min(margin, 0)), jnp.maximum(st[1], jnp.max(need, 0)))

    def body(carry, b):
        d, st = carry
        k = b.astype(offs.dtype) * block + offs
        t = k * dt
        valid = (k >= 1) & (k <= K)  # as simulate: the fine steps after t = 0
        th = th0 + t[:, None] * w
        y = steady(k, th)
        if nz:
            y = y + jax.lax.cond(
                jnp.max(jnp.abs(d)) > tiny,
                lambda d: CP @ d,
                lambda d: jnp.zeros((block, ny), d.dtype),
                d,
            )
        r2 = jnp.where(valid, jnp.sum(y[:, :3] ** 2, -1), 0.0)
        e2 = jnp.where(valid, jnp.sum(y[:, 3:6] ** 2, -1), 0.0)
        dN = y[:, 6:]
        big = jnp.where(valid[:, None], jnp.abs(dN), 0.0)
        low = jnp.where(valid[:, None], dN, jnp.inf)
        st = (
            jnp.maximum(st[0], jnp.max(r2)),
            jnp.maximum(st[1], jnp.max(e2)),
            st[2] + jnp.sum(jnp.where(valid, _pow(r2 / scale**2, half_p, int_pow), 0.0)),
            jnp.maximum(st[3], jnp.max(big, 0)),
            jnp.minimum(st[4], jnp.min(low, 0)),
            st[5] + jnp.sum(jnp.where(valid, _pow(e2 / scale**2, half_p, int_pow), 0.0)),
        ) + (_friction_stats(st[6:], k, valid, dN) if with_traction else ())
        return (Pb @ d if nz else d, st), None

    z = jnp.asarray(0.0)
    st0 = (z, z, z, jnp.zeros(n), jnp.full(n, jnp.inf), z)
    if with_traction:
        st0 = st0 + (jnp.full(n, jnp.inf), jnp.full(n, -jnp.inf))
    (_, st), _ = jax.lax.scan(body, (d0, st0), jnp.arange(nb))
    if nz:
        final = pr.state_at(th0 + K * dt * w) + phi_step(ss.A, K * dt)[0] @ d0
    else:
        final = jnp.zeros(0)
    nan = jnp.asarray(jnp.nan)
    return SteadyStateRun(
        peak_displacement_m=_sqrt(st[0]),
        peak_elastic_displacement_m=_sqrt(st[1]),
        smooth_peak_displacement_m=scale * (st[2] / K) ** (1.0 / smooth_p),
        smooth_peak_elastic_m=scale * (st[5] / K) ** (1.0 / smooth_p),
        max_dynamic_normal_force_n=st[3],
        min_normal_force_change_n=st[4],
        min_slip_margin_n=jnp.min(st[6]) if with_traction else nan,
        required_normal_forces_n=st[7] if with_traction else jnp.full(n, jnp.nan),
        final_state=final,
        num_points=K,
    )


def _pow(x, a, integer):
    """x**a, as repeated multiplication where a is a whole number (no log/exp per point)."""
    return x ** int(a) if integer else x**a


def _sqrt(x):
    pos = x > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, x, 1.0)), 0.0)


# --------------------------------------------------------------------- worst phase
class WorstPhase(eqx.Module):
    """The worst steady-state vibration over all initial roller phases
    (`worst_phase_vibration`).

    - `peak_m`: max over the phase torus of the steady-state |ΔR| [m]; `phases` (wheels,)
      [rad]: wheel angles that reach it (all at one instant); `direction` (3,): ΔR/|ΔR| there;
    - `peak_elastic_m`, `elastic_phases`: the same for the elastic part ΔR − ΔR_rigid;
    - `smooth_peak_m`: a smooth form of `peak_m` (soft support functions on the direction
      grid, temperature `temperature`·s with s the excitation scale): finite gradients
      everywhere, within a few per cent of `peak_m` at the default temperature;
    - `max_normal_force_change_n`, `min_normal_force_change_n` (wheels,): the worst ΔN up and
      down over the torus (exact: sums of per-wheel extrema);
    - `lower_bound_m`: |ΔR| at the returned phases evaluated directly (= `peak_m`; kept so a
      caller can check the certificate), `mean_m`: the torus mean of |ΔR|² square-rooted.
    """

    peak_m: Array
    phases: Array
    direction: Array
    peak_elastic_m: Array
    elastic_phases: Array
    smooth_peak_m: Array
    max_normal_force_change_n: Array
    min_normal_force_change_n: Array
    rms_m: Array


def _fibonacci_sphere(count: int):
    i = jnp.arange(count, dtype=float) + 0.5
    z = 1.0 - 2.0 * i / count
    r = jnp.sqrt(1.0 - z * z)
    phi = math.pi * (3.0 - math.sqrt(5.0)) * i
    return jnp.stack([r * jnp.cos(phi), r * jnp.sin(phi), z], -1)


def _support_max(curves, proj, const, dirs, iters, starts=8):
    """max over the torus of |c + Σᵢ vᵢ(φᵢ)| for curves (n, L, 3) with `proj` (n, L, D) their
    projections on the direction grid `dirs` (D, 3): support functions on the grid, then the
    fixed point d ← v/|v| (monotone: h(d_new) ≥ |v| ≥ h(d)) from the best grid directions."""
    n = curves.shape[0]
    h = jnp.sum(jnp.max(proj, 1), 0) + dirs @ const  # (D,)
    d = dirs[jnp.argsort(-h)[:starts]].T  # (3, S)
    flat = curves.reshape(-1, 3)
    wi = jnp.arange(n)[:, None]

    def point(d):
        idx = jnp.argmax((flat @ d).reshape(n, -1, d.shape[1]), 1)  # (n, S)
        v = const[:, None] + jnp.sum(curves[wi, idx], 0).T  # (3, S)
        return v, idx

    def body(d, _):
        v, _ = point(d)
        nv = jnp.sqrt(jnp.sum(v * v, 0))
        return jnp.where(nv > 0, v / jnp.where(nv > 0, nv, 1.0), d), None

    d, _ = jax.lax.scan(body, d, None, length=iters)
    v, idx = point(d)
    best = jnp.argmax(jnp.sum(v * v, 0))
    return idx[:, best], d[:, best]


def worst_phase_vibration(
    params: PlatformParams,
    wheel_speeds,
    *,
    samples_per_pitch: int = 128,
    refine: int = 4,
    num_directions: int = 128,
    iterations: int = 12,
    temperature: float = 0.002,
    platform_acceleration=None,
) -> WorstPhase:
    """The worst steady-state vibration of a layout at constant wheel speeds over all initial
    roller phases (module docstring): independent of the horizon and of where the rollers
    happen to start.

    **Arguments:**

    - `params`, `wheel_speeds` (wheels,) [rad/s], `platform_acceleration`: as
      `periodic_response`; a wheel at rest is searched over its angle too (its static
      response at the worst angle it can stand at).
    - `samples_per_pitch`: nodes of each wheel's periodic response; `refine`: points per
      node interval searched for the maxima, each by the exact sub-step of the hold
      (Python ints). The tables start at each wheel's first kink (the gap centre's cusp of
      the geometric envelope), so the cusp is a node.
    - `num_directions`: the direction grid of the support-function search; `iterations`:
      fixed-point refinements from its 8 best directions.
    - `temperature`: of the smooth form, as a fraction of the excitation scale.

    **Returns:** `WorstPhase`. Under `grad` the maximising phases are held fixed (envelope
    theorem); `smooth_peak_m` is smooth in every argument.
    """
    n = params.num_wheels
    w = jnp.asarray(wheel_speeds, dtype=float)
    _check(params, w, samples_per_pitch)
    pr = periodic_response(
        params,
        w,
        samples_per_pitch=samples_per_pitch,
        platform_acceleration=platform_acceleration,
        refine=int(refine),
    )
    fine = pr.refined(int(refine))
    curves, theta = fine.node_outputs, fine.node_angles()
    dirs = _fibonacci_sphere(int(num_directions))
    c = pr.constant
    wi = jnp.arange(n)

    def worst(sl):
        cv = curves[..., sl]
        proj = (cv.reshape(-1, 3) @ dirs.T).reshape(n, -1, dirs.shape[0])
        idx, _ = _support_max(
            jax.lax.stop_gradient(cv),
            jax.lax.stop_gradient(proj),
            jax.lax.stop_gradient(c[sl]),
            dirs,
            iterations,
        )
        v = c[sl] + jnp.sum(cv[wi, idx], 0)
        return _sqrt(jnp.sum(v * v)), theta[wi, idx], v, proj

    peak, phases, v, proj = worst(slice(0, 3))
    peak_el, phases_el, _, _ = worst(slice(3, 6))
    direction = v / jnp.where(peak > 0, peak, 1.0)
    # smooth form: soft support functions (log-sum-exp over each curve, an upper bound of
    # the maximum by at most τ log L) summed, then a soft maximum over the direction grid
    tau = temperature * excitation_scale(params)
    soft_h = jnp.sum(tau * jax.nn.logsumexp(proj / tau, 1), 0)
    smooth = tau * jax.nn.logsumexp((soft_h + dirs @ c[:3]) / tau)
    dN = curves[..., 6:]
    mx = c[6:] + jnp.sum(jnp.max(dN, 1), 0)
    mn = c[6:] + jnp.sum(jnp.min(dN, 1), 0)
    # torus mean of |ΔR|²: the wheels' phases are independent, so E|c + Σvᵢ|² expands into
    # per-wheel means and second moments
    mean_i = jnp.mean(curves[..., :3], 1)  # (n, 3)
    sq_i = jnp.mean(jnp.sum(curves[..., :3] ** 2, -1), 1)  # (n,)
    m_tot = c[:3] + jnp.sum(mean_i, 0)
    ms = jnp.sum(m_tot**2) + jnp.sum(sq_i - jnp.sum(mean_i**2, -1))
    return WorstPhase(
        peak_m=peak,
        phases=phases,
        direction=direction,
        peak_elastic_m=peak_el,
        elastic_phases=phases_el,
        smooth_peak_m=smooth,
        max_normal_force_change_n=mx,
        min_normal_force_change_n=mn,
        rms_m=_sqrt(ms),
    )


__all__ = [
    "PeriodicResponse",
    "SteadyStateRun",
    "WorstPhase",
    "periodic_response",
    "superposition_run",
    "worst_phase_vibration",
]
