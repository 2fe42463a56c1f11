"""Linear vibration model of the sphere centre (thesis §3.1.2-3.1.3, eqs. 3.32-3.42, 4.9).

Given the wheel angles, the excitation eᵢ(t) = r_wᵢ(θᵢ(t)) − r_b (eqs. 3.8-3.11, 4.6) drives
a linear time-invariant spring-damper system. Coordinates are absolute displacements relative
to the platform, measured along nᵢ = −R̂ᵢ (from wheel centre to sphere centre):

- "thesis" (per-contact, §3.1.2): for every contact the sphere displacement sᵢ along nᵢ (with
  the full sphere mass M_s) and the mount deflection Δᵢ; the sphere-centre displacement is the
  vector sum ΔR = Σ sᵢ nᵢ, as printed.
- "coupled" (docs/model.md F13): the sphere displacement u ∈ R³ shared by all contacts and the
  mount deflections Δᵢ; ΔR = u.

The contact deflection (gap increase) is δᵢ = sᵢ − Δᵢ − eᵢ (thesis) or nᵢ·u − Δᵢ − eᵢ
(coupled). Then, with σ = +1 for the physically consistent closure sign and σ = −1 for the
printed eq. 3.41 (docs/model.md F5),

    M_s s̈ = −K δ − C δ̇ − σ K' s − M_s nᵀa,   m Δ̈ = K δ + C δ̇ − k Δ − c Δ̇ − m nᵀa,

which is eqs. 3.41-3.42 rewritten with s = Δ + δ + e (the thesis' −M_s r̈_w term is absorbed in
s̈, so the impulses of r̈_w at the gap edges never appear). Rigid contact (δ ≡ 0) and rigid
mount (Δ ≡ 0) are exact constraints x = T z + P e (docs/model.md F6); the remaining ë term is
removed by the mass-weighted shift w = z + Q e, Q = (TᵀMT)⁻¹TᵀMP, so the reduced system

    M_r ẅ + D_r ẇ + S_r w = E_e e + E_v ė + E_a a

is forced by e and ė only, and is discretised exactly for piecewise-linear e (first-order hold).
The vibration is the motion about the static equilibrium; gravity and preload only set the
static normal forces.
"""

from __future__ import annotations

import functools
import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._compile_options import QUICK_COMPILE
from ._custom_types import Array, Float
from ._kinematics import constraint_rows, least_squares_solve, rolling_directions
from ._params import PlatformParams
from ._phi import phi_step
from ._wheel_shape import gap_depth, mecanum_depth, peak_excitation


class LinearModel(eqx.Module):
    """Second-order LTI model M ẍ + D ẋ + S x = B_e e + B_v ė + B_a a, with constraints.

    `x = T (w − Q e) + P e` maps the reduced coordinates w back to the full coordinates x;
    `H` maps x to the sphere-centre displacement ΔR (3,), `Gs` maps x to δ + e (contact),
    `Gm` maps x to the mount deflections.
    """

    M: Array
    D: Array
    S: Array
    E_e: Array
    E_v: Array
    E_a: Array
    E_r: Array  # forcing by r̈_w (eq. 3.3), nonzero only for excitation_form="eq_3_3"
    T: Array
    P: Array
    Q: Array
    H: Array
    Gs: Array
    Gm: Array
    rigid_map: Array  # ΔR of the fully rigid system per unit e: (3, wheels)
    contact_K: Array
    contact_C: Array
    rigid_contact: bool = eqx.field(static=True)

    @property
    def num_dof(self) -> int:
        return int(self.M.shape[0])


def closure_sign_value(params: PlatformParams) -> float:
    return 1.0 if params.closure_sign == "physical" else -1.0


def rolling_added_mass(params: PlatformParams) -> Float[Array, "3 3"]:
    """The sphere's rotational inertia seen by its centre's motion, M_add = Lᵀ [I_s] L [kg].

    The wheels roll without slip along dᵢ (`rolling_directions`), so a sphere centre moving
    with Ṙ_c relative to wheels at fixed speeds must turn by ΔΩ = L Ṙ_c: the no-slip rows
    R aᵢ·Ω = rᵢ ωᵢ − dᵢ·Ṙ_c (eq. 2.118 with a moving centre) give R [A] L = −[D], solved in the
    least-squares sense (exact for three wheels; for more, exact when the internal friction
    mode exerts no net force, docs/model.md F20). The rotational kinetic energy
    ½ ΔΩᵀ [I_s] ΔΩ then adds Lᵀ [I_s] L to the translational mass M_s 𝟙 of eq. 3.41. The
    thesis' model (and this library's by default) omits it; [I_s] is taken at the reference
    attitude (the body frame), exact for the isotropic shell.
    """
    lay = params.layout
    A = constraint_rows(lay)
    Dm = rolling_directions(lay)
    L, _ = least_squares_solve(A, -Dm / lay.sphere_radius)
    return L.T @ params.sphere_inertia @ L


def build_linear_model(params: PlatformParams) -> LinearModel:
    """Assemble the (reduced) linear vibration model for `params.vibration_model`."""
    lay = params.layout
    n = lay.num_wheels
    nrm = -lay.contact_dirs  # (n, 3), wheel centre → sphere centre
    sig = closure_sign_value(params)
    K, C = params.contact_stiffness, params.contact_damping
    k, c = params.mount_stiffness, params.mount_damping
    Kp = params.closure_stiffness
    Ms, m = params.sphere_mass, params.wheel_masses
    eye = jnp.eye(n)
    zero = jnp.zeros((n, n))
    if params.vibration_model == "thesis":
        # x = [s (n), Δ (n)]
        Gs = jnp.concatenate([eye, -eye], 1)  # δ + e = s − Δ
        Gm = jnp.concatenate([zero, eye], 1)
        H = jnp.concatenate([nrm.T, jnp.zeros((3, n))], 1)
        Mfull = jnp.diag(jnp.concatenate([jnp.full((n,), Ms), m]))
        Kc = jnp.diag(jnp.concatenate([sig * Kp, jnp.zeros(n)]))
        Ba = -jnp.concatenate([Ms * nrm, m[:, None] * nrm], 0)
        rigid_map = nrm.T
        N_pos = n
    else:
        # x = [u (3), Δ (n)]
        Gs = jnp.concatenate([nrm, -eye], 1)  # δ + e = n·u − Δ
        Gm = jnp.concatenate([jnp.zeros((n, 3)), eye], 1)
        H = jnp.concatenate([jnp.eye(3), jnp.zeros((3, n))], 1)
        Mfull = jnp.diag(jnp.concatenate([jnp.full((3,), Ms), m]))
        if params.rolling_inertia:
            Mfull = Mfull.at[:3, :3].add(rolling_added_mass(params))
        ax = params.closure_axis / jnp.sqrt(jnp.sum(params.closure_axis**2))
        Ku = sig * (nrm.T @ (Kp[:, None] * nrm) + params.closure_axis_stiffness * jnp.outer(ax, ax))
        Kc = jnp.zeros((3 + n, 3 + n)).at[:3, :3].set(Ku)
        Ba = -jnp.concatenate([Ms * jnp.eye(3), m[:, None] * nrm], 0)
        rigid_map = jnp.linalg.pinv(nrm) if n != 3 else jnp.linalg.inv(nrm)
        N_pos = 3
    S = Gs.T @ (K[:, None] * Gs) + Gm.T @ (k[:, None] * Gm) + Kc
    D = Gs.T @ (C[:, None] * Gs) + Gm.T @ (c[:, None] * Gm)
    Be = Gs.T * K[None, :]
    Bv = Gs.T * C[None, :]
    Nfull = Mfull.shape[0]
    if params.excitation_form == "eq_3_3":
        return _printed_forcing_model(params, Mfull, D, S, Be, Bv, Ba, H, Gs, Gm, rigid_map, n)
    T, P = _constraint_maps(params, nrm, N_pos, Nfull)
    common = dict(
        T=T,
        P=P,
        H=H,
        Gs=Gs,
        Gm=Gm,
        rigid_map=rigid_map,
        contact_K=K,
        contact_C=C,
        rigid_contact=params.rigid_contact,
    )
    if T.shape[1] == 0:
        z = jnp.zeros((0, 0))
        ze = jnp.zeros((0, n))
        return LinearModel(
            M=z, D=z, S=z, E_e=ze, E_v=ze, E_a=jnp.zeros((0, 3)), E_r=ze, Q=ze, **common
        )
    Mr = T.T @ Mfull @ T
    Dr = T.T @ D @ T
    Sr = T.T @ S @ T
    Q = jnp.linalg.solve(Mr, T.T @ Mfull @ P)
    E_e = T.T @ (Be - S @ P) + Sr @ Q
    E_v = T.T @ (Bv - D @ P) + Dr @ Q
    return LinearModel(
        M=Mr, D=Dr, S=Sr, E_e=E_e, E_v=E_v, E_a=T.T @ Ba, E_r=jnp.zeros_like(E_e), Q=Q, **common
    )


def _printed_forcing_model(params, Mfull, D, S, Be, Bv, Ba, H, Gs, Gm, rigid_map, n):
    """Eq. 3.41 as printed: coordinates x' = x − E e (the thesis' Δ + δ instead of s) forced by
    −M_s r̈_w with r̈_w from eq. 3.3 (smooth part only: the impulses at the gap edges are
    dropped, docs/model.md F4). Constraints are homogeneous in x' (δ = s' − Δ)."""
    E = jnp.concatenate([jnp.eye(n), jnp.zeros((n, n))], 0)
    Nfull = Mfull.shape[0]
    rc, rm = params.rigid_contact, params.rigid_mount
    eye_n = jnp.eye(n)
    if rc and rm:
        T = jnp.zeros((Nfull, 0))
    elif rc:
        T = jnp.concatenate([eye_n, eye_n], 0)
    elif rm:
        T = jnp.concatenate([eye_n, jnp.zeros((n, n))], 0)
    else:
        T = jnp.eye(Nfull)
    common = dict(
        T=T,
        P=E,
        H=H,
        Gs=Gs,
        Gm=Gm,
        rigid_map=rigid_map,
        contact_K=params.contact_stiffness,
        contact_C=params.contact_damping,
        rigid_contact=rc,
    )
    if T.shape[1] == 0:
        z = jnp.zeros((0, 0))
        ze = jnp.zeros((0, n))
        return LinearModel(
            M=z, D=z, S=z, E_e=ze, E_v=ze, E_a=jnp.zeros((0, 3)), E_r=ze, Q=ze, **common
        )
    return LinearModel(
        M=T.T @ Mfull @ T,
        D=T.T @ D @ T,
        S=T.T @ S @ T,
        E_e=T.T @ (Be - S @ E),
        E_v=T.T @ (Bv - D @ E),
        E_a=T.T @ Ba,
        E_r=-T.T @ Mfull @ E,
        Q=jnp.zeros((T.shape[1], n)),
        **common,
    )


def _constraint_maps(params, nrm, N_pos, Nfull):
    """T (Nfull × nz) and P (Nfull × n) with x = T z + P e for the rigid limits."""
    n = nrm.shape[0]
    eye_n = jnp.eye(n)
    thesis = params.vibration_model == "thesis"
    rc, rm = params.rigid_contact, params.rigid_mount
    if not rc and not rm:
        return jnp.eye(Nfull), jnp.zeros((Nfull, n))
    if rm and not rc:  # Δ ≡ 0: keep the sphere coordinates
        T = jnp.concatenate([jnp.eye(N_pos), jnp.zeros((n, N_pos))], 0)
        return T, jnp.zeros((Nfull, n))
    if rc and not rm:  # δ ≡ 0
        if thesis:  # z = Δ, s = Δ + e
            T = jnp.concatenate([eye_n, eye_n], 0)
            P = jnp.concatenate([eye_n, jnp.zeros((n, n))], 0)
        else:  # z = u, Δ = n u − e
            T = jnp.concatenate([jnp.eye(3), nrm], 0)
            P = jnp.concatenate([jnp.zeros((3, n)), -eye_n], 0)
        return T, P
    # both rigid: no dynamics left
    if thesis:
        P = jnp.concatenate([eye_n, jnp.zeros((n, n))], 0)
    else:
        if n != 3:
            raise ValueError(
                f"`rigid_contact` and `rigid_mount` with {n} contacts over-constrain the sphere "
                "centre (3 DOF): make the contacts or the mounts compliant."
            )
        P = jnp.concatenate([jnp.linalg.inv(nrm), jnp.zeros((n, n))], 0)
    return jnp.zeros((Nfull, 0)), P


class StateSpace(eqx.Module):
    """First-order form Ẋ = A X + B_e e + B_v ė + B_a a of the reduced model, X = [w, ẇ]."""

    A: Array
    B_e: Array
    B_v: Array
    B_a: Array
    B_r: Array


def state_space(model: LinearModel) -> StateSpace:
    m = model.num_dof
    Minv_S = jnp.linalg.solve(model.M, model.S)
    Minv_D = jnp.linalg.solve(model.M, model.D)
    A = jnp.block([[jnp.zeros((m, m)), jnp.eye(m)], [-Minv_S, -Minv_D]])

    def lift(E):
        return jnp.concatenate([jnp.zeros_like(E), jnp.linalg.solve(model.M, E)], 0)

    return StateSpace(A, lift(model.E_e), lift(model.E_v), lift(model.E_a), lift(model.E_r))


class Discretisation(eqx.Module):
    """Exact step X₁ = Φ X₀ + W₀ u₀ + W₁ u₁ for inputs u = [e, a, r̈] linear over the step."""

    Phi: Float[Array, "state state"]
    W0: Array
    W1: Array
    dt: Float[Array, ""]


def discretise(ss: StateSpace, dt, *, with_rddot: bool = False) -> Discretisation:
    """First-order-hold discretisation: Φ = e^{Ah}, Γ₁ = ∫₀ʰ e^{Aσ}dσ and
    Γ₂ = ∫₀ʰ e^{A(h−τ)} τ dτ (the blocks of Van Loan's exp(h [[A, I, 0], [0, 0, I],
    [0, 0, 0]])), computed in N × N arithmetic by scaling and modified squaring
    (`atlasjax._phi.phi_step`); exact for e linear and ė = const over the step."""
    h = jnp.asarray(dt, dtype=ss.A.dtype)
    Phi, G1, G2 = phi_step(ss.A, h)
    extra = [ss.B_r] if with_rddot else []
    B = jnp.concatenate([ss.B_e, ss.B_a] + extra, 1)
    Bv = jnp.concatenate([ss.B_v, jnp.zeros_like(ss.B_a)] + [jnp.zeros_like(x) for x in extra], 1)
    W0 = G1 @ B - G2 @ B / h - G1 @ Bv / h
    W1 = G2 @ B / h + G1 @ Bv / h
    return Discretisation(Phi, W0, W1, h)


class OutputMaps(eqx.Module):
    """`outputs` as one linear map: y = [ΔR (3); ΔR elastic (3); ΔN (wheels)] = C X + D_e e +
    D_v ė (exact: `outputs` is linear in X, e and ė)."""

    C: Array
    D_e: Array
    D_v: Array


def output_maps(model: LinearModel) -> OutputMaps:
    """The matrices of `outputs`, taken from it by forward-mode differentiation, so that the
    simulator's stacked form can never drift from the definition."""
    n = model.rigid_map.shape[1]
    X = jnp.zeros(2 * model.num_dof, dtype=model.rigid_map.dtype)
    e = jnp.zeros(n, dtype=model.rigid_map.dtype)

    def y(X, e, ed):
        return jnp.concatenate(outputs(model, X, e, ed))

    C, De, Dv = jax.jacfwd(y, argnums=(0, 1, 2))(X, e, e)
    return OutputMaps(C, De, Dv)


def full_coordinates(model: LinearModel, X, e, e_dot):
    """Full displacements x and velocities ẋ from the reduced state X = [w, ẇ]."""
    m = model.num_dof
    w, wd = X[:m], X[m:]
    x = model.T @ (w - model.Q @ e) + model.P @ e
    xd = model.T @ (wd - model.Q @ e_dot) + model.P @ e_dot
    return x, xd


def outputs(model: LinearModel, X, e, e_dot):
    """(ΔR total (3,), ΔR elastic (3,), contact-force fluctuation ΔN (wheels,)).

    Elastic part = ΔR − (ΔR of the fully rigid system for the same e): Σ (sᵢ − eᵢ) nᵢ for the
    thesis model, i.e. Σ (Δᵢ + δᵢ) nᵢ (docs/model.md F7). ΔN = −(K δ + C δ̇) (compression
    positive); zero for rigid contacts, where the contact force is a constraint force.
    """
    x, xd = full_coordinates(model, X, e, e_dot)
    dR = model.H @ x
    elastic = dR - model.rigid_map @ e
    if model.rigid_contact:
        dN = jnp.zeros_like(e)
    else:
        delta = model.Gs @ x - e
        delta_dot = model.Gs @ xd - e_dot
        dN = -(model.contact_K * delta + model.contact_C * delta_dot)
    return dR, elastic, dN


def sphere_velocity(model: LinearModel, X, e_dot):
    """Velocity of the sphere centre relative to the platform, d(ΔR)/dt (3,) [m/s]: ΔR is a
    position-level output, so its rate is H ẋ, linear in the reduced state X and ė (no ë)."""
    _, xd = full_coordinates(model, X, jnp.zeros_like(e_dot), e_dot)
    return model.H @ xd


def velocity_maps(model: LinearModel) -> tuple[Array, Array]:
    """(C_v, D_v) with `sphere_velocity` = C_v X + D_v ė, by forward-mode differentiation of
    the definition (as `output_maps`)."""
    n = model.rigid_map.shape[1]
    X = jnp.zeros(2 * model.num_dof, dtype=model.rigid_map.dtype)
    e = jnp.zeros(n, dtype=model.rigid_map.dtype)
    Cv, Dv = jax.jacfwd(lambda X, ed: sphere_velocity(model, X, ed), argnums=(0, 1))(X, e)
    return Cv, Dv


def equilibrium_state(model: LinearModel, e0):
    """Reduced state at rest in static equilibrium with the excitation e₀ (zero velocity)."""
    m = model.num_dof
    w0 = jnp.linalg.solve(model.S, model.E_e @ e0) if m else jnp.zeros(0)
    return jnp.concatenate([w0, jnp.zeros(m)])


def mechanical_energy(model: LinearModel, X):
    """½ ẇᵀ M_r ẇ + ½ wᵀ S_r w of the reduced model (conserved with damping, drive off)."""
    m = model.num_dof
    w, wd = X[:m], X[m:]
    return 0.5 * wd @ model.M @ wd + 0.5 * w @ model.S @ w


# ------------------------------------------------------------------ modal analysis
class Modes(eqx.Module):
    """Undamped modes of the reduced model: `frequencies_hz` ascending (NaN-free; modes with
    negative stiffness are reported with `unstable` = True and frequency 0) and mass-normalised
    `shapes` (columns, reduced coordinates)."""

    frequencies_hz: Array
    eigenvalues: Array
    shapes: Array
    unstable: Array


def modal_analysis(params: PlatformParams) -> Modes:
    """Natural frequencies from the coupled mass and stiffness matrices: S φ = ω² M φ."""
    model = build_linear_model(params)
    if model.num_dof == 0:
        z = jnp.zeros(0)
        return Modes(z, z, jnp.zeros((0, 0)), jnp.zeros(0, bool))
    L = jnp.linalg.cholesky(model.M)
    Li = jnp.linalg.inv(L)
    lam, V = jnp.linalg.eigh(Li @ model.S @ Li.T)
    shapes = Li.T @ V
    unstable = lam < 0
    f = jnp.sqrt(jnp.where(unstable, 0.0, lam)) / (2 * jnp.pi)
    return Modes(f, lam, shapes, unstable)


def natural_frequencies_eq_4_9(K, k, Kp, M_s, m, closure_sign="printed"):
    """Per-contact natural frequencies [Hz] from the determinant of eq. 4.9.

    As printed (`closure_sign="printed"`): |[−M_s ω² − K', −M_s ω² + K − K'], [−m ω² + k, −K]|
    = 0, i.e. M_s m λ² − (M_s (K + k) + m (K − K')) λ + (K − K') k − K K' = 0 for λ = ω².
    The physical sign (docs/model.md F5) replaces K' by −K'. Returns the two roots (low, high);
    a negative root (unstable printed model) is reported as 0.
    """
    Kp_eff = Kp if closure_sign == "printed" else -Kp
    a = M_s * m
    b = -(M_s * (K + k) + m * (K - Kp_eff))
    c = (K - Kp_eff) * k - K * Kp_eff
    disc = jnp.maximum(b * b - 4 * a * c, 0.0)
    sq = jnp.sqrt(disc)
    lam_hi = (-b + sq) / (2 * a)
    lam_lo = jnp.where(jnp.abs(lam_hi) > 0, c / (a * jnp.where(lam_hi == 0, 1.0, lam_hi)), 0.0)
    to_hz = lambda lam: jnp.sqrt(jnp.maximum(lam, 0.0)) / (2 * jnp.pi)
    return to_hz(lam_lo), to_hz(lam_hi)


@functools.partial(jax.jit, compiler_options=QUICK_COMPILE)
def _model_matrices(params: PlatformParams):
    """(M, D, S) of `build_linear_model`, as one compiled program: op by op, the model's
    few dozen operations each compile on first use (about 3 s cold, against a fraction of
    a second for the one program); compiled quickly (`QUICK_COMPILE`: it runs once per
    design)."""
    m = build_linear_model(params)
    return m.M, m.D, m.S


def state_matrix(params: PlatformParams) -> np.ndarray:
    """The state matrix [[0, I], [−M⁻¹S, −M⁻¹D]] of the linear vibration model, as NumPy
    ((0, 0) without vibration states). `params` must be concrete."""
    M, D, S = (np.asarray(x, dtype=float) for x in _model_matrices(params))
    n = M.shape[0]
    if n == 0:
        return np.zeros((0, 0))
    return np.block(
        [[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, S), -np.linalg.solve(M, D)]]
    )


def slowest_decay_rate(params: PlatformParams) -> float:
    """The decay rate [1/s] of the slowest mode of the linear vibration model: the smallest
    −Re λ over the eigenvalues λ of its state matrix."""
    A = state_matrix(params)
    return float(-np.max(np.linalg.eigvals(A).real)) if A.size else math.inf


#: the settle time: the slowest mode has decayed to this fraction (rounded up to
#: `SETTLE_GRID`)
SETTLE_DECAY = 1.0e-3
#: the settle time is a whole number of these [s]
SETTLE_GRID = 0.05


def settle_time(*platforms: PlatformParams) -> float:
    """The settle time [s]: the slowest mode of any platform (`slowest_decay_rate`) decays to
    `SETTLE_DECAY` of its start, rounded up to `SETTLE_GRID` (0.05 s)."""
    rate = min(slowest_decay_rate(p) for p in platforms)
    if not (rate > 0):
        raise ValueError(
            f"a platform's vibration model does not decay (slowest rate {rate:.3g} 1/s): "
            "give `settle` explicitly."
        )
    return SETTLE_GRID * math.ceil(math.log(1.0 / SETTLE_DECAY) / rate / SETTLE_GRID - 1e-9)


def excitation_scale(params: PlatformParams):
    """Scale s [m] for the smooth peak: √n · max Δrᵢ (an upper bound of the rigid excitation)."""
    sh = params.shape
    R = params.layout.sphere_radius
    if sh.kind == "mecanum":
        dr = mecanum_depth(sh.roller_radius, R)
    elif sh.form == "races":  # the races' envelope (F23): far shallower than one race's gap
        dr = peak_excitation(sh, R).position
    else:
        dr = gap_depth(sh.num_rollers, sh.roundness, sh.base_radius, R)
    return jnp.sqrt(float(params.num_wheels)) * jnp.max(dr) + 1e-12
