"""Independent numpy/scipy reference for the wheel-shape vibration model (thesis ch. 3).

This module deliberately imports nothing from the rest of ``atlasjax`` (only NumPy and
SciPy): it is a second, plain implementation used to cross-check the JAX simulator, by the
tests (``tests/reference_scipy.py`` re-exports it) and live by the reproduction report
(``atlasjax reproduce``). Everything is SI.

Wheel shape (thesis §3.1.1, eqs. 3.4-3.11, printed profile, docs/model.md F4)
    pitch ``p = 2π/n_r``, gap ``θ_s = η p``, ``sin(θ_R/2) = (r_b/R) sin(θ_s/2)``,
    ``Δr = R(1 - cos(θ_R/2)) + r_b(1 - cos(θ_s/2))`` (eq. 3.6). With ``φ = θ mod p``
    the excitation is ``e(θ) = r_w(θ) - r_b = -Δr sin(2πφ/θ_s)`` for ``φ < θ_s`` and 0
    otherwise: a full sine period (dip, then bump) inside each roller gap. ``e`` is
    continuous, its slope jumps at both gap edges ("kinks").

Geometry
    ``R̂_i`` points from the sphere centre to contact ``i``; the chain coordinate uses
    ``n_i = -R̂_i`` (wheel centre -> sphere centre). ``normals`` is the ``(n, 3)`` array
    whose rows are the ``n_i``; call it ``N`` below.

Per-contact ("thesis") model (§3.1.2-3.2, eqs. 3.32-3.42), one 1-D chain per contact.
    ``s_i``: sphere-centre displacement along ``n_i`` relative to the platform (zero for a
    perfect wheel of radius ``r_b``); ``Δ_i``: wheel-centre (mount) deflection along
    ``n_i``; contact deflection ``δ_i = s_i - Δ_i - e_i`` (eq. 3.34 with s = Δ + r_w + δ
    - const). With ``σ = +1`` the physical closure-spring sign, ``σ = -1`` the printed sign
    of eq. 3.41 (docs/model.md F5)::

        M_s s̈ = -K δ - C δ̇ - σ K' s - M_s a·n
        m   Δ̈ = +K δ + C δ̇ - k Δ - c Δ̇ - m a·n

    Outputs: total ``ΔR = Σ_i s_i n_i`` (vector sum, as the thesis does) and the elastic
    part ``Σ_i (s_i - e_i) n_i = Σ_i (Δ_i + δ_i) n_i`` (docs/model.md F7).

Coupled 3-D model (docs/model.md F13): state ``u ∈ R³`` (sphere centre relative to the
    platform) and the mount deflections ``Δ_i``; ``δ_i = n_i·u - Δ_i - e_i``::

        M_s ü = Σ_i n_i (-K_i δ_i - C_i δ̇_i) - σ Σ_i K'_i n_i (n_i·u) - M_s a
        m_i Δ̈_i = K_i δ_i + C_i δ̇_i - k_i Δ_i - c_i Δ̇_i - m_i a·n_i

    Outputs: ``ΔR = u``; elastic part ``u - N⁺ e`` (``N⁺`` the pseudo-inverse, ``N⁻¹``
    for three independent normals), i.e. ``N⁻¹(Δ + δ)``. On the orthogonal layout both
    models are the same equations.

Rigid limits (docs/model.md F6) are exact constraints, not huge stiffnesses.
    * rigid mount: ``Δ ≡ 0``.
    * rigid contact, per-contact model: ``δ ≡ 0`` so ``s = Δ + e``. Adding the two chain
      equations, ``(M_s+m) Δ̈ + c Δ̇ + (k + σK') Δ = -M_s ë - σK' e - (M_s+m) a·n``.
      ``ë`` contains impulses at the gap edges, so we integrate the chain's centre of
      mass ``w = (M_s s + m Δ)/(M_s+m) = Δ + μ e`` with ``μ = M_s/(M_s+m)``. Then
      ``(M_s+m) ẇ = M_s ṡ + m Δ̇`` is the chain momentum and (M = M_s + m)::

          M ẅ = -c Δ̇ - k Δ - σ K' s - M a·n,   Δ = w - μ e,  Δ̇ = ẇ - μ ė,  s = Δ + e
              = -c ẇ - (k + σK') w + c μ ė + (k μ - σK'(1 - μ)) e - M a·n

      which contains only ``e`` and ``ė`` (ė jumps at the kinks, w and ẇ are C¹ / C⁰).
    * rigid contact, coupled model (three independent normals): ``N u = Δ + e``, so
      ``u = A(q + e)`` with ``q = Δ``, ``A = N⁻¹``. Lagrange's equations with
      ``G = AᵀA = (N Nᵀ)⁻¹`` and the mass matrix ``𝕄 = M_s G + diag(m)`` give
      ``𝕄 q̈ + M_s G ë = -k q - c q̇ - σ K' N u - m N a - M_s Aᵀ a``. The generalised
      momentum is ``𝕄 q̇ + M_s G ė = 𝕄 ẇ`` with ``w = q + B e``, ``B = 𝕄⁻¹ M_s G``, so::

          𝕄 ẅ = -k q - c q̇ - σ K' (N u) - m (N a) - M_s Aᵀ a,  q = w - B e, q̇ = ẇ - B ė

      (for the orthogonal layout ``B = μ I`` and this is the per-contact equation).
    * both rigid: per-contact ``s_i = e_i``, ``ΔR = Σ e_i n_i``; coupled ``ΔR = N⁻¹ e``.

Initial state "from rest": all displacements and velocities zero, ``θ(0) = θ0`` (default
0, the start of a gap, where ``e = 0`` but ``ė ≠ 0``). For the rigid-contact chains
"rest" means zero chain momentum: ``w(0) = μ e(0)`` (or ``B e(0)``) and ``ẇ(0) = 0``,
i.e. ``Δ̇(0+) = -μ ė(0)``; this is the limit of the elastic model started from rest as
``K → ∞`` (the sphere/wheel impulse at t = 0 conserves the chain momentum).

The vibration subsystem is linear, ``ẏ = A y + b(t)``: the constant Jacobian is built
by applying the physical right-hand side to unit vectors (with the excitation and the
platform acceleration zeroed) and handed to the implicit solvers.
"""

from __future__ import annotations

import time
from bisect import bisect_right
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import expm

__all__ = [
    "PROTOTYPE",
    "atlas_normals",
    "excitation",
    "excitation_dtheta",
    "excitation_rate",
    "gap_angle",
    "gap_depth",
    "kink_times",
    "mechanical_energy",
    "orthogonal_normals",
    "rigid_excitation",
    "rigid_excitation_peak",
    "simulate_exact",
    "simulate_reference",
    "state_layout",
    "wheel_angles",
]

#: The prototype's case (docs/model.md F14) (thesis §3.2.1 values plus the chosen mount).
PROTOTYPE = dict(
    M_s=5.0,
    m=0.25,
    K=188208.0,
    C=8500.0,
    k=2.0e5,
    c=50.0,
    Kp=0.0,
    n_r=14,
    eta=0.4485,
    r_b=0.0758,
    R=1.22,
)


# --------------------------------------------------------------------------- wheel shape


def gap_angle(n_r: int, eta: float) -> float:
    """Angular size of a roller gap about the wheel centre, ``θ_s = η 2π/n_r`` (eq. 3.10)."""
    return float(eta) * 2.0 * np.pi / float(n_r)


def gap_depth(n_r: int, eta: float, r_b: float, R: float) -> float:
    """``Δr`` of eq. 3.6, with ``θ_R`` from eq. 3.4."""
    th_s = gap_angle(n_r, eta)
    sin_half_R = (r_b / R) * np.sin(0.5 * th_s)
    cos_half_R = np.sqrt(1.0 - sin_half_R**2)
    return float(R * (1.0 - cos_half_R) + r_b * (1.0 - np.cos(0.5 * th_s)))


def excitation(theta, n_r: int = 14, eta: float = 0.4485, r_b: float = 0.0758, R: float = 1.22):
    """Wheel-shape excitation ``e = r_w(θ) - r_b`` of the printed profile (eqs. 3.8/3.11)."""
    return _Shape(n_r, eta, r_b, R).e_ed(np.asarray(theta, dtype=float), 0.0)[0]


def excitation_dtheta(
    theta, n_r: int = 14, eta: float = 0.4485, r_b: float = 0.0758, R: float = 1.22
):
    """``de/dθ`` (right-continuous at the gap edges)."""
    return _Shape(n_r, eta, r_b, R).e_ed(np.asarray(theta, dtype=float), 1.0)[1]


def excitation_rate(
    theta, theta_dot, n_r: int = 14, eta: float = 0.4485, r_b: float = 0.0758, R: float = 1.22
):
    """``ė = θ̇ de/dθ`` (eq. 3.2)."""
    theta = np.asarray(theta, dtype=float)
    return _Shape(n_r, eta, r_b, R).e_ed(theta, np.asarray(theta_dot, dtype=float))[1]


class _Shape:
    """Precomputed constants of one wheel profile (fast path for the right-hand side)."""

    def __init__(self, n_r, eta, r_b, R):
        self.p = 2.0 * np.pi / n_r
        self.th_s = gap_angle(n_r, eta)
        self.dr = gap_depth(n_r, eta, r_b, R)
        self.kk = 2.0 * np.pi / self.th_s

    def e_ed(self, theta, theta_dot):
        phi = np.mod(theta, self.p)
        arg = self.kk * phi
        gap = phi < self.th_s
        e = np.where(gap, -self.dr * np.sin(arg), 0.0)
        ed = np.where(gap, -self.dr * self.kk * np.cos(arg) * theta_dot, 0.0)
        return e, ed

    def branch(self, theta, theta_dot, in_gap, start):
        """``e``, ``ė`` on one smooth branch: gap starting at angle ``start``, or flat.

        Used inside a kink-free piece so that the right-hand side is analytic on the
        whole closed piece (no ambiguity from rounding at the piece ends).
        """
        arg = self.kk * (theta - start)
        e = np.where(in_gap, -self.dr * np.sin(arg), 0.0)
        ed = np.where(in_gap, -self.dr * self.kk * np.cos(arg) * theta_dot, 0.0)
        return e, ed


# --------------------------------------------------------------------------- layouts


def orthogonal_normals() -> np.ndarray:
    """Orthogonal layout: ``R̂ = x̂, ŷ, ẑ``, rows ``n_i = -R̂_i``."""
    return -np.eye(3)


def atlas_normals(elevation_rad: float) -> np.ndarray:
    """Atlas layout of eq. 2.44 (rows ``n_i = -R̂_i``) for elevation angle ``θ``."""
    c, s = np.cos(elevation_rad), np.sin(elevation_rad)
    r3 = np.sqrt(3.0) / 2.0
    R_hat = np.array(
        [
            [c, 0.0, -s],
            [-0.5 * c, r3 * c, -s],
            [-0.5 * c, -r3 * c, -s],
        ]
    )
    return -R_hat


# --------------------------------------------------------------------------- wheel speeds


class _Schedule:
    """Wheel angles for constant speeds or a piecewise-linear ``(times, speeds)`` table.

    ``ω(t)`` is ``np.interp`` of the table (held constant outside it); ``θ = θ0 + ∫_0^t ω``
    in closed form (piecewise quadratic).
    """

    def __init__(self, omegas, n: int, t_end: float, theta0=None):
        self.theta0 = np.zeros(n) if theta0 is None else _per_wheel(theta0, n)
        if isinstance(omegas, tuple) and len(omegas) == 2:
            times = np.asarray(omegas[0], dtype=float)
            speeds = np.asarray(omegas[1], dtype=float).reshape(len(times), n)
            inner = times[(times > 0.0) & (times < t_end)]
            knots = np.unique(np.concatenate([[0.0], inner, [t_end]]))
            W = np.stack([np.interp(knots, times, speeds[:, j]) for j in range(n)], axis=1)
        else:
            w = _per_wheel(omegas, n)
            knots = np.array([0.0, t_end])
            W = np.stack([w, w])
        self.knots = knots
        self.knots_list = [float(x) for x in knots]
        self.nseg = len(knots) - 1
        self.W = W  # (K, n) speeds at the knots
        h = np.diff(knots)
        self.h = h
        self.alpha = np.diff(W, axis=0) / h[:, None]  # (K-1, n) accelerations
        inc = 0.5 * (W[:-1] + W[1:]) * h[:, None]
        self.Theta = self.theta0 + np.concatenate([np.zeros((1, n)), np.cumsum(inc, axis=0)])

    def _seg(self, t):
        idx = np.searchsorted(self.knots, t, side="right") - 1
        return np.clip(idx, 0, len(self.knots) - 2)

    def theta(self, t):
        t = np.asarray(t, dtype=float)
        i = self._seg(t)
        tau = (t - self.knots[i])[..., None]
        return self.Theta[i] + self.W[i] * tau + 0.5 * self.alpha[i] * tau**2

    def at(self, t: float):
        """``(θ, ω)`` at one scalar time (fast path for the right-hand side)."""
        i = min(max(bisect_right(self.knots_list, t) - 1, 0), self.nseg - 1)
        tau = t - self.knots_list[i]
        al = self.alpha[i]
        return self.Theta[i] + (self.W[i] + 0.5 * al * tau) * tau, self.W[i] + al * tau

    def omega(self, t):
        t = np.asarray(t, dtype=float)
        i = self._seg(t)
        tau = (t - self.knots[i])[..., None]
        return self.W[i] + self.alpha[i] * tau

    def kinks(self, p: float, th_s: float) -> np.ndarray:
        """Times in (0, t_end) where some wheel crosses a gap edge, plus the table knots."""
        out = [self.knots[1:-1]]
        for kseg in range(len(self.h)):
            h = self.h[kseg]
            for j in range(self.W.shape[1]):
                th_a = self.Theta[kseg, j]
                w_a = self.W[kseg, j]
                al = self.alpha[kseg, j]
                th_b = self.Theta[kseg + 1, j]
                cand = [th_a, th_b]
                if al != 0.0 and 0.0 < -w_a / al < h:
                    tau_v = -w_a / al
                    cand.append(th_a + w_a * tau_v + 0.5 * al * tau_v**2)
                lo, hi = min(cand), max(cand)
                for off in (0.0, th_s):
                    j0 = int(np.floor((lo - off) / p))
                    j1 = int(np.ceil((hi - off) / p))
                    for jj in range(j0, j1 + 1):
                        level = jj * p + off
                        if not lo <= level <= hi:
                            continue
                        for tau in _quad_roots(0.5 * al, w_a, th_a - level):
                            if 0.0 < tau < h:
                                out.append(np.array([self.knots[kseg] + tau]))
        t = np.unique(np.concatenate(out))
        t_end = self.knots[-1]
        eps = 1e-12 * max(1.0, t_end)
        t = t[(t > eps) & (t < t_end - eps)]
        if t.size:
            keep = np.concatenate([[True], np.diff(t) > eps])
            t = t[keep]
        return t


def _quad_roots(a: float, b: float, c: float) -> list[float]:
    """Real roots of ``a τ² + b τ + c`` (numerically stable)."""
    if a == 0.0:
        return [] if b == 0.0 else [-c / b]
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return []
    sq = np.sqrt(disc)
    q = -0.5 * (b + np.copysign(sq, b))
    roots = [q / a]
    if q != 0.0:
        roots.append(c / q)
    return roots


def wheel_angles(t, omegas, t_end: float, theta0=None, n: int = 3):
    """``(θ(t), ω(t))``, each of shape ``(*t.shape, n)``, for constant speeds or a table."""
    sch = _Schedule(omegas, n, t_end, theta0)
    return sch.theta(t), sch.omega(t)


def kink_times(omegas, t_end: float, *, n_r=14, eta=0.4485, theta0=None, n: int = 3):
    """Sorted times in ``(0, t_end)`` where some wheel's excitation has a slope jump."""
    sch = _Schedule(omegas, n, t_end, theta0)
    return sch.kinks(2.0 * np.pi / n_r, gap_angle(n_r, eta))


# --------------------------------------------------------------------------- closed form


def _per_wheel(x, n: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(x, dtype=float), (n,)).astype(float).copy()


def _grid(t_end: float, dt: float) -> np.ndarray:
    nstep = max(1, int(np.ceil(t_end / dt - 1e-9)))
    return np.linspace(0.0, t_end, nstep + 1)


def _rigid_map(N: np.ndarray, model: str) -> np.ndarray:
    """Matrix ``P`` with ``ΔR = P e`` in the fully rigid case (shape ``(3, n)``)."""
    if model == "thesis":
        return N.T.copy()
    if model == "coupled":
        if N.shape != (3, 3):
            raise ValueError("the rigid coupled model needs exactly three contact normals")
        return np.linalg.inv(N)
    raise ValueError(f"unknown model {model!r}")


def rigid_excitation(
    normals,
    omegas,
    t_end: float,
    dt: float = 1e-4,
    model: str = "thesis",
    *,
    n_r=14,
    eta=0.4485,
    r_b=0.0758,
    R=1.22,
    theta0=None,
):
    """Fully rigid response on a uniform grid: ``(t, ΔR (time, 3), e (time, n))``.

    ``"thesis"``: vector sum ``Σ e_i n_i``; ``"coupled"``: ``ΔR = N⁻¹ e`` (``n_i·ΔR = e_i``).
    """
    N = np.asarray(normals, dtype=float)
    n = N.shape[0]
    t = _grid(t_end, dt)
    theta, _ = wheel_angles(t, omegas, t_end, theta0, n)
    e = excitation(theta, n_r, eta, r_b, R)
    return t, e @ _rigid_map(N, model).T, e


def rigid_excitation_peak(normals, omegas, t_end: float, dt: float = 1e-4, model="thesis", **kw):
    """``max_t |ΔR(t)|`` of the fully rigid case on a uniform grid (see ``rigid_excitation``)."""
    _, dR, _ = rigid_excitation(normals, omegas, t_end, dt, model, **kw)
    return float(np.max(np.linalg.norm(dR, axis=1)))


# --------------------------------------------------------------------------- ODE model


def state_layout(model: str, n: int = 3, rigid_contact=False, rigid_mount=False) -> list[str]:
    """Names of the state components, in order (the layout of ``y0`` and ``res['y']``)."""
    idx = range(1, n + 1)
    if rigid_contact and rigid_mount:
        return []
    if model == "thesis":
        if rigid_contact:
            names = [f"w{i}" for i in idx]
        elif rigid_mount:
            names = [f"s{i}" for i in idx]
        else:
            names = [f"s{i}" for i in idx] + [f"Delta{i}" for i in idx]
    elif model == "coupled":
        u = ["ux", "uy", "uz"]
        if rigid_contact:
            names = [f"w{i}" for i in idx]
        elif rigid_mount:
            names = u
        else:
            names = u + [f"Delta{i}" for i in idx]
    else:
        raise ValueError(f"unknown model {model!r}")
    return names + [x + "_dot" for x in names]


class _Model:
    """Physical right-hand side and output reconstruction for one configuration."""

    def __init__(self, N, model, rigid_contact, rigid_mount, M_s, m, K, C, k, c, Kp, sigma):
        if sigma not in (1, -1, 1.0, -1.0):
            raise ValueError("sigma must be +1 (physical) or -1 (printed eq. 3.41)")
        if model not in ("thesis", "coupled"):
            raise ValueError(f"unknown model {model!r}")
        self.N = N
        n = N.shape[0]
        self.n = n
        self.model = model
        self.rc = bool(rigid_contact)
        self.rm = bool(rigid_mount)
        self.M_s = float(M_s)
        self.m, self.K, self.C, self.k, self.c, self.Kp = (
            _per_wheel(x, n) for x in (m, K, C, k, c, Kp)
        )
        self.sigma = float(sigma)
        self.names = state_layout(model, n, self.rc, self.rm)
        self.dim = len(self.names)
        if model == "coupled" and self.rc:
            if N.shape != (3, 3):
                raise ValueError("rigid contacts in the coupled model need three normals")
            self.A = np.linalg.inv(N)
        else:
            self.A = np.linalg.pinv(N) if model == "coupled" else None
        if self.rc and not self.rm:
            if model == "thesis":
                self.mu = self.M_s / (self.M_s + self.m)
                self.Mtot = self.M_s + self.m
            else:
                G = self.A.T @ self.A
                self.Mmat = self.M_s * G + np.diag(self.m)
                self.Minv = np.linalg.inv(self.Mmat)
                self.B = self.Minv @ (self.M_s * G)

    # ---- right-hand side in physical form
    def rhs(self, y, e, ed, a):
        N, M_s, sig = self.N, self.M_s, self.sigma
        m, K, C, k, c, Kp = self.m, self.K, self.C, self.k, self.c, self.Kp
        an = N @ a
        h = self.dim // 2
        x, v = y[:h], y[h:]
        if self.model == "thesis":
            if self.rc:  # chain centre of mass w = Δ + μ e
                w, wd = x, v
                D = w - self.mu * e
                Dd = wd - self.mu * ed
                s = D + e
                acc = (-c * Dd - k * D - sig * Kp * s) / self.Mtot - an
            elif self.rm:  # Δ ≡ 0
                s, sd = x, v
                F = K * (s - e) + C * (sd - ed)
                acc = (-F - sig * Kp * s) / M_s - an
            else:
                n = self.n
                s, D, sd, Dd = x[:n], x[n:], v[:n], v[n:]
                F = K * (s - D - e) + C * (sd - Dd - ed)
                sdd = (-F - sig * Kp * s) / M_s - an
                Ddd = (F - k * D - c * Dd) / m - an
                acc = np.concatenate([sdd, Ddd])
        else:
            if self.rc:  # generalised coordinate q = Δ, w = q + B e
                w, wd = x, v
                q = w - self.B @ e
                qd = wd - self.B @ ed
                u = self.A @ (q + e)
                Q = -k * q - c * qd - sig * Kp * (N @ u) - m * an - M_s * (self.A.T @ a)
                acc = self.Minv @ Q
            elif self.rm:
                u, ud = x, v
                F = K * (N @ u - e) + C * (N @ ud - ed)
                acc = (N.T @ (-F) - sig * (N.T @ (Kp * (N @ u)))) / M_s - a
            else:
                u, D, ud, Dd = x[:3], x[3:], v[:3], v[3:]
                F = K * (N @ u - D - e) + C * (N @ ud - Dd - ed)
                udd = (N.T @ (-F) - sig * (N.T @ (Kp * (N @ u)))) / M_s - a
                Ddd = (F - k * D - c * Dd) / m - an
                acc = np.concatenate([udd, Ddd])
        return np.concatenate([v, acc])

    def jacobian(self) -> np.ndarray:
        z_n, z_3 = np.zeros(self.n), np.zeros(3)
        eye = np.eye(self.dim)
        return np.stack([self.rhs(eye[j], z_n, z_n, z_3) for j in range(self.dim)], axis=1)

    def rest_state(self, e0) -> np.ndarray:
        y0 = np.zeros(self.dim)
        if self.rc and not self.rm:  # zero chain momentum, zero mount deflection
            h = self.dim // 2
            y0[:h] = self.mu * e0 if self.model == "thesis" else self.B @ e0
        return y0

    # ---- outputs on the grid (rows = times)
    def outputs(self, Y, E, Ed):
        N = self.N
        n = self.n
        out = {}
        zeros = np.zeros_like(E)
        if self.model == "thesis":
            if self.rc and self.rm:
                s, sd, D, Dd = E, Ed, zeros, zeros
            elif self.rc:
                w, wd = Y[:, :n], Y[:, n:]
                D = w - self.mu * E
                Dd = wd - self.mu * Ed
                s, sd = D + E, Dd + Ed
            elif self.rm:
                s, sd, D, Dd = Y[:, :n], Y[:, n:], zeros, zeros
            else:
                s, D, sd, Dd = Y[:, :n], Y[:, n : 2 * n], Y[:, 2 * n : 3 * n], Y[:, 3 * n :]
            dR = s @ N
            out.update(s=s, s_dot=sd)
        else:
            if self.rc and self.rm:
                u = E @ self.A.T
                ud = Ed @ self.A.T
                D, Dd = zeros, zeros
            elif self.rc:
                w, wd = Y[:, :3], Y[:, 3:]
                D = w - E @ self.B.T
                Dd = wd - Ed @ self.B.T
                u = (D + E) @ self.A.T
                ud = (Dd + Ed) @ self.A.T
            elif self.rm:
                u, ud, D, Dd = Y[:, :3], Y[:, 3:], zeros, zeros
            else:
                u, D, ud, Dd = Y[:, :3], Y[:, 3 : 3 + n], Y[:, 3 + n : 6 + n], Y[:, 6 + n :]
            dR = u
            s, sd = u @ N.T, ud @ N.T
            out.update(u=u, u_dot=ud, s=s, s_dot=sd)
        delta = s - D - E
        if self.rc:
            delta = zeros.copy()  # exact constraint (remove rounding noise)
        if self.model == "thesis":
            elastic = (D + delta) @ N
        else:
            elastic = dR - E @ self.A.T
        out.update(
            dR=dR, elastic=elastic, Delta=D, Delta_dot=Dd, delta=delta, delta_dot=sd - Dd - Ed
        )
        return out


def simulate_reference(
    normals,
    omegas,
    t_end: float,
    *,
    model: str = "thesis",
    M_s: float = PROTOTYPE["M_s"],
    m=PROTOTYPE["m"],
    K=PROTOTYPE["K"],
    C=PROTOTYPE["C"],
    k=PROTOTYPE["k"],
    c=PROTOTYPE["c"],
    Kp=0.0,
    sigma: float = 1,
    n_r: int = 14,
    eta: float = 0.4485,
    r_b: float = 0.0758,
    R: float = 1.22,
    theta0=None,
    rigid_contact: bool = False,
    rigid_mount: bool = False,
    rtol: float = 1e-9,
    atol: float = 1e-12,
    method: str = "RK45",
    max_step: float | None = None,
    dense: bool | None = None,
    split_at_kinks: bool = False,
    dt_eval: float = 1e-4,
    y0=None,
    a_l: np.ndarray | Callable | None = None,
) -> dict:
    """Integrate the vibration model with ``scipy.integrate.solve_ivp``.

    Parameters (SI). ``normals``: ``(n, 3)`` rows ``n_i = -R̂_i``. ``omegas``: constant
    wheel speeds ``(n,)`` or a ``(times, speeds)`` piecewise-linear table
    (``speeds`` shape ``(len(times), n)``). ``m, K, C, k, c, Kp``: scalars or per-wheel.
    ``sigma``: +1 physical closure sign, -1 printed eq. 3.41. ``method``: any
    ``solve_ivp`` method; the implicit ones ("Radau", "BDF", "LSODA") get the exact
    constant Jacobian. ``split_at_kinks``: restart the solver at every gap-edge time
    (and schedule knot), evaluating each piece on its own smooth branch; default False
    (one plain solve, like the thesis' ode45; note plain Radau at rtol 1e-9 / atol
    1e-12 can stop at a kink with "step size less than spacing between numbers", check
    ``success``; the stiff prototype case runs best with LSODA). ``y0``: initial state in
    ``state_layout(...)`` order (default: from rest, see module docstring). ``a_l``:
    platform acceleration, constant ``(3,)`` or ``a_l(t) -> (3,)``; default 0.
    Outputs are sampled on ``linspace(0, t_end, ceil(t_end/dt_eval)+1)``.

    Returns a dict with ``t``, ``dR`` (time, 3) total sphere-centre displacement,
    ``elastic`` (time, 3), ``peak_abs_m``, ``peak_elastic_m``, ``t_peak_abs_s``,
    ``nfev``, ``njev``, ``nlu``, ``n_pieces``, ``wall_s`` (integration wall time),
    ``success``, ``message``, ``y`` (time, dim), ``layout``, ``e``/``e_dot`` (time, n),
    ``theta`` (time, n), per-contact ``s``, ``s_dot``, ``Delta``, ``Delta_dot``,
    ``delta``, ``delta_dot`` (time, n) (``s = n_i·u`` for the coupled model, which also
    returns ``u``, ``u_dot``), ``params`` and, with ``dense=True``, ``sol(t) -> y``.
    """
    N = np.asarray(normals, dtype=float)
    if N.ndim != 2 or N.shape[1] != 3:
        raise ValueError("normals must have shape (n, 3)")
    n = N.shape[0]
    mdl = _Model(N, model, rigid_contact, rigid_mount, M_s, m, K, C, k, c, Kp, sigma)
    sch = _Schedule(omegas, n, float(t_end), theta0)
    shape = (n_r, eta, r_b, R)
    p = 2.0 * np.pi / n_r
    th_s = gap_angle(n_r, eta)

    if a_l is None:
        a_fun = lambda t: np.zeros(3)
    elif callable(a_l):
        a_fun = lambda t: np.asarray(a_l(t), dtype=float).reshape(3)
    else:
        a_const = np.asarray(a_l, dtype=float).reshape(3)
        a_fun = lambda t: a_const

    t_grid = _grid(float(t_end), dt_eval)
    theta_g = sch.theta(t_grid)
    omega_g = sch.omega(t_grid)
    E = excitation(theta_g, *shape)
    Ed = excitation_rate(theta_g, omega_g, *shape)

    params = _params(mdl, model, N)
    nfev = njev = nlu = 0
    n_pieces = 0
    success, message = True, "no ODE (fully rigid)"
    sols: list = []
    breaks = np.array([0.0, float(t_end)])
    t0_wall = time.perf_counter()
    if mdl.dim == 0:
        Y = np.zeros((t_grid.size, 0))
    else:
        if y0 is None:
            y_start = mdl.rest_state(excitation(sch.theta(0.0), *shape))
        else:
            y_start = np.asarray(y0, dtype=float).reshape(mdl.dim)
        J = mdl.jacobian()
        opts: dict = dict(method=method, rtol=rtol, atol=atol)
        if max_step is not None:
            opts["max_step"] = max_step
        if method in ("Radau", "BDF"):
            opts["jac"] = J
        elif method == "LSODA":
            opts["jac"] = lambda t, y: J
        if dense:
            opts["dense_output"] = True

        shp = _Shape(*shape)

        def make_rhs(branch):
            def f(t, y):
                th, om = sch.at(t)
                if branch is None:
                    e, ed = shp.e_ed(th, om)
                else:
                    e, ed = shp.branch(th, om, branch[0], branch[1])
                return mdl.rhs(y, e, ed, a_fun(t))

            return f

        if split_at_kinks:
            breaks = np.concatenate([[0.0], sch.kinks(p, th_s), [float(t_end)]])
        Y = np.full((t_grid.size, mdl.dim), np.nan)  # NaN where a failed solve stopped
        y_cur = y_start
        for ip in range(len(breaks) - 1):
            ta, tb = breaks[ip], breaks[ip + 1]
            last = ip == len(breaks) - 2
            mask = (t_grid >= ta) & ((t_grid <= tb) if last else (t_grid < tb))
            if split_at_kinks:
                th_mid = sch.theta(0.5 * (ta + tb))
                jj = np.floor(th_mid / p)
                branch = (th_mid - jj * p < th_s, jj * p)
            else:
                branch = None
            t_pts = t_grid[mask]
            n_pts = t_pts.size
            if n_pts == 0 or t_pts[-1] != tb:  # always return the piece's end state
                t_pts = np.concatenate([t_pts, [tb]])
            sol = solve_ivp(make_rhs(branch), (ta, tb), y_cur, t_eval=t_pts, **opts)
            nfev += sol.nfev
            njev += sol.njev
            nlu += sol.nlu
            n_pieces += 1
            if not sol.success:
                success, message = False, sol.message
                got = min(sol.t.size, n_pts)
                Y[np.nonzero(mask)[0][:got]] = sol.y[:, :got].T  # keep what was reached
                break
            success, message = True, sol.message
            Y[mask] = sol.y[:, :n_pts].T
            y_cur = sol.y[:, -1]
            if dense:
                sols.append(sol.sol)
    wall = time.perf_counter() - t0_wall

    res = _assemble(mdl, t_grid, Y, E, Ed, theta_g, params)
    res.update(
        nfev=int(nfev),
        njev=int(njev),
        nlu=int(nlu),
        n_pieces=n_pieces,
        wall_s=wall,
        success=success,
        message=message,
    )
    if dense and sols:
        bk = breaks.copy()

        def sol_fun(t):
            t = np.atleast_1d(np.asarray(t, dtype=float))
            i = np.clip(np.searchsorted(bk, t, side="right") - 1, 0, len(sols) - 1)
            return np.stack([sols[ii](tt) for ii, tt in zip(i, t)], axis=1)

        res["sol"] = sol_fun
    return res


def _assemble(mdl, t_grid, Y, E, Ed, theta_g, params) -> dict:
    out = mdl.outputs(Y, E, Ed)
    nrm = np.linalg.norm(out["dR"], axis=1)
    nrm_el = np.linalg.norm(out["elastic"], axis=1)
    ok = np.isfinite(nrm)  # False only after a failed solve (success is then False)
    ipk = int(np.argmax(np.where(ok, nrm, -1.0))) if ok.any() else 0
    return dict(
        t=t_grid,
        peak_abs_m=float(nrm[ipk]) if ok.any() else float("nan"),
        t_peak_abs_s=float(t_grid[ipk]) if ok.any() else float("nan"),
        peak_elastic_m=float(np.max(nrm_el[ok])) if ok.any() else float("nan"),
        y=Y,
        layout=mdl.names,
        e=E,
        e_dot=Ed,
        theta=theta_g,
        params=params,
        **out,
    )


def _params(mdl, model, N) -> dict:
    return dict(
        model=model,
        normals=N,
        M_s=mdl.M_s,
        m=mdl.m,
        K=mdl.K,
        C=mdl.C,
        k=mdl.k,
        c=mdl.c,
        Kp=mdl.Kp,
        sigma=mdl.sigma,
        rigid_contact=mdl.rc,
        rigid_mount=mdl.rm,
    )


def simulate_exact(
    normals,
    omegas,
    t_end: float,
    *,
    model: str = "thesis",
    M_s: float = PROTOTYPE["M_s"],
    m=PROTOTYPE["m"],
    K=PROTOTYPE["K"],
    C=PROTOTYPE["C"],
    k=PROTOTYPE["k"],
    c=PROTOTYPE["c"],
    Kp=0.0,
    sigma: float = 1,
    n_r: int = 14,
    eta: float = 0.4485,
    r_b: float = 0.0758,
    R: float = 1.22,
    theta0=None,
    rigid_contact: bool = False,
    rigid_mount: bool = False,
    dt_eval: float = 1e-4,
    y0=None,
    a_l=None,
) -> dict:
    """Solver-free solution of the same model for CONSTANT speeds and constant ``a_l``.

    Between kinks each in-gap wheel's excitation is ``-Δr sin(k(θ_i - L_i))`` with
    ``θ_i`` linear in time, i.e. the output of a harmonic oscillator. Augmenting the
    state with ``[sin_i, cos_i, 1]`` makes the system ``Ẏ = M Y`` with constant ``M``
    on each kink-free piece, propagated with ``scipy.linalg.expm``: exact up to
    rounding, independent of any step-size control. Same arguments and result keys as
    ``simulate_reference`` (``nfev`` is 0; ``n_expm`` counts matrix exponentials).
    """
    N = np.asarray(normals, dtype=float)
    n = N.shape[0]
    mdl = _Model(N, model, rigid_contact, rigid_mount, M_s, m, K, C, k, c, Kp, sigma)
    if isinstance(omegas, tuple) and len(omegas) == 2:
        raise ValueError("simulate_exact needs constant wheel speeds")
    t_end = float(t_end)
    sch = _Schedule(omegas, n, t_end, theta0)
    shp = _Shape(n_r, eta, r_b, R)
    w = sch.W[0]
    if callable(a_l):
        raise ValueError("simulate_exact needs a constant platform acceleration")
    a = np.zeros(3) if a_l is None else np.asarray(a_l, dtype=float).reshape(3)
    t_grid = _grid(t_end, dt_eval)
    theta_g = sch.theta(t_grid)
    E, Ed = shp.e_ed(theta_g, sch.omega(t_grid))
    params = _params(mdl, model, N)
    t0_wall = time.perf_counter()
    d = mdl.dim
    Y = np.zeros((t_grid.size, d))
    n_expm = 0
    n_pieces = 0
    if d:
        z_n = np.zeros(n)
        eye_n = np.eye(n)
        Be = np.stack([mdl.rhs(np.zeros(d), eye_n[i], z_n, np.zeros(3)) for i in range(n)], 1)
        Bd = np.stack([mdl.rhs(np.zeros(d), z_n, eye_n[i], np.zeros(3)) for i in range(n)], 1)
        ba = mdl.rhs(np.zeros(d), z_n, z_n, a)
        J = mdl.jacobian()
        kw = shp.kk * w
        D = d + 2 * n + 1

        def aug(flags):
            M = np.zeros((D, D))
            M[:d, :d] = J
            M[:d, -1] = ba
            for i in range(n):
                iS, iC = d + i, d + n + i
                M[iS, iC] = kw[i]
                M[iC, iS] = -kw[i]
                if flags[i]:
                    M[:d, iS] = -shp.dr * Be[:, i]
                    M[:d, iC] = -shp.dr * shp.kk * w[i] * Bd[:, i]
            return M

        y_cur = mdl.rest_state(E[0]) if y0 is None else np.asarray(y0, float).reshape(d)
        breaks = np.concatenate([[0.0], sch.kinks(shp.p, shp.th_s), [t_end]])
        h_grid = t_grid[1] - t_grid[0]
        step_cache: dict = {}
        for ip in range(len(breaks) - 1):
            ta, tb = breaks[ip], breaks[ip + 1]
            last = ip == len(breaks) - 2
            mask = (t_grid >= ta) & ((t_grid <= tb) if last else (t_grid < tb))
            th_mid = sch.theta(0.5 * (ta + tb))
            jj = np.floor(th_mid / shp.p)
            flags = tuple(bool(f) for f in (th_mid - jj * shp.p < shp.th_s))
            start = jj * shp.p
            arg0 = shp.kk * (sch.theta(ta) - start)
            Yc = np.concatenate([y_cur, np.sin(arg0), np.cos(arg0), [1.0]])
            M = aug(flags)
            if flags not in step_cache:
                step_cache[flags] = expm(M * h_grid)
                n_expm += 1
            Phi = step_cache[flags]
            idx = np.nonzero(mask)[0]
            t_prev = ta
            for j, ig in enumerate(idx):
                if j == 0:
                    if t_grid[ig] > ta:
                        Yc = expm(M * (t_grid[ig] - ta)) @ Yc
                        n_expm += 1
                else:
                    Yc = Phi @ Yc
                Y[ig] = Yc[:d]
                t_prev = t_grid[ig]
            if tb > t_prev:
                Yc = expm(M * (tb - t_prev)) @ Yc
                n_expm += 1
            y_cur = Yc[:d]
            n_pieces += 1
    wall = time.perf_counter() - t0_wall
    res = _assemble(mdl, t_grid, Y, E, Ed, theta_g, params)
    res.update(nfev=0, njev=0, nlu=0, n_expm=n_expm, n_pieces=n_pieces, wall_s=wall, success=True)
    res["message"] = "exact piecewise matrix exponential"
    return res


def mechanical_energy(res: dict) -> np.ndarray:
    """Stored + kinetic energy on the grid (conserved when C = c = 0, a = 0, ω = 0).

    Per-contact model: ``Σ_i ½M_s ṡ_i² + ½m_i Δ̇_i² + ½K_i δ_i² + ½k_i Δ_i² + ½σK'_i s_i²``
    (each chain carries its own sphere mass, as in the thesis). Coupled model: the
    sphere term is ``½M_s |u̇|²`` once and the closure term uses ``s_i = n_i·u``.
    """
    P = res["params"]
    kin_s = (
        0.5 * P["M_s"] * np.sum(res["s_dot"] ** 2, axis=1)
        if P["model"] == "thesis"
        else 0.5 * P["M_s"] * np.sum(res["u_dot"] ** 2, axis=1)
    )
    terms = (
        0.5 * P["m"] * res["Delta_dot"] ** 2
        + 0.5 * P["K"] * res["delta"] ** 2
        + 0.5 * P["k"] * res["Delta"] ** 2
        + 0.5 * P["sigma"] * P["Kp"] * res["s"] ** 2
    )
    return kin_s + np.sum(terms, axis=1)
