"""The rolling added mass of the coupled vibration model (docs/model.md F20): a sphere centre
that moves while the wheels roll without slip must turn, so its rotational inertia adds
Lᵀ [I_s] L to its translational mass. Checked against closed forms and independent NumPy /
SciPy computations, for equal and for unequal wheels."""

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg

import atlasjax as aj
from atlasjax._layout import Layout


def _four(elev_deg, tilt_deg=0.0):
    return Layout.from_angles(
        np.radians([0.0, 90.0, 180.0, 270.0]),
        np.full(4, -math.radians(elev_deg)),
        np.full(4, math.radians(tilt_deg)),
        sphere_radius=1.22,
        wheel_radii=0.0758,
    )


def _numpy_added_mass(p):
    """Independent: no-slip rows R aᵢ·ΔΩ = −dᵢ·Ṙ_c written out from R̂ᵢ, v̂ᵢ, αᵢ."""
    lay = p.layout
    Rh = np.asarray(lay.contact_dirs)
    vh = np.asarray(lay.actuation_dirs)
    cot = 1.0 / np.tan(np.asarray(lay.roller_angles))
    axle = np.cross(Rh, vh)
    A = float(lay.sphere_radius) * (axle + cot[:, None] * vh)  # R aᵢ (eq. 2.118)
    D = vh - cot[:, None] * axle  # rolling directions dᵢ
    L = np.linalg.lstsq(A, -D, rcond=None)[0]
    return L.T @ np.asarray(p.sphere_inertia) @ L, A, D, L


@pytest.mark.parametrize("elev", [20.0, 40.0, 60.0])
def test_four_wheel_closed_form(elev):
    """Four wheels at 90° steps, tilt 0: a centre moving along x turns the sphere about y at
    ẋ / (R sin e), so M_add = I_s / (R² sin² e) along x and y, and 0 vertically (the drive
    directions are horizontal)."""
    p = aj.make_params(_four(elev), vibration_model="coupled", rolling_inertia=True)
    I_s = (2.0 / 3.0) * 5.0 * 1.22**2
    m = I_s / (1.22 * math.sin(math.radians(elev))) ** 2
    np.testing.assert_allclose(
        np.asarray(aj.rolling_added_mass(p)), np.diag([m, m, 0.0]), rtol=1e-10, atol=1e-10
    )


def test_against_numpy_on_unequal_wheels():
    """Three wheels that differ in radius, roller angle (90°, 60°, 45°), with an anisotropic
    sphere inertia: rolling_added_mass equals the independent NumPy solution, the no-slip
    rows hold exactly (R [A] L = −[D]), and M_add is symmetric positive definite."""
    lay = Layout.from_angles(
        np.radians([10.0, 135.0, 250.0]),
        np.radians([-35.0, -42.0, -28.0]),
        np.radians([5.0, -12.0, 20.0]),
        sphere_radius=1.1,
        wheel_radii=np.array([0.07, 0.08, 0.075]),
        roller_angles=np.radians([90.0, 60.0, 45.0]),
    )
    inertia = np.diag([4.0, 5.0, 6.0]) + 0.3 * (np.ones((3, 3)) - np.eye(3))
    p = aj.make_params(lay, vibration_model="coupled", rolling_inertia=True, sphere_inertia=inertia)
    M = np.asarray(aj.rolling_added_mass(p))
    M_ref, A, D, L = _numpy_added_mass(p)
    np.testing.assert_allclose(A @ L, -D, atol=1e-12)
    np.testing.assert_allclose(M, M_ref, rtol=1e-10)
    np.testing.assert_allclose(M, M.T, atol=1e-12)
    assert np.min(np.linalg.eigvalsh(M)) > 0.0


def test_rotating_the_layout_rotates_the_added_mass():
    lay = aj.thesis_atlas_params().layout
    Q = np.asarray(scipy.linalg.expm(np.cross(np.eye(3), np.array([0.3, -0.2, 0.5]))))
    rot = Layout.from_vectors(
        np.asarray(lay.contact_dirs) @ Q.T,
        np.asarray(lay.actuation_dirs) @ Q.T,
        sphere_radius=lay.sphere_radius,
        wheel_radii=lay.wheel_radii,
    )
    kw = dict(vibration_model="coupled", rolling_inertia=True)
    M0 = np.asarray(aj.rolling_added_mass(aj.make_params(lay, **kw)))
    M1 = np.asarray(aj.rolling_added_mass(aj.make_params(rot, **kw)))
    np.testing.assert_allclose(M1, Q @ M0 @ Q.T, atol=1e-10)


def test_modal_frequencies_against_scipy():
    """Atlas 40°, rigid mounts, elastic contacts: the sphere's modes solve
    K Σ nᵢnᵢᵀ φ = ω² (M_s 𝟙 + M_add) φ (SciPy's generalized eigensolver); the rolling
    inertia lowers the two lateral modes (20.7 → 12.8 Hz) and leaves the vertical one."""
    kw = dict(elevation_deg=40.0, vibration_model="coupled", rigid_mount=True)
    p0 = aj.thesis_atlas_params(**kw)
    p1 = aj.thesis_atlas_params(rolling_inertia=True, **kw)
    n = -np.asarray(p1.layout.contact_dirs)
    K = (n.T * np.asarray(p1.contact_stiffness)) @ n
    for p, Madd in ((p0, np.zeros((3, 3))), (p1, _numpy_added_mass(p1)[0])):
        lam = scipy.linalg.eigh(K, float(p.sphere_mass) * np.eye(3) + Madd, eigvals_only=True)
        f_ref = np.sqrt(lam) / (2 * np.pi)
        f = np.sort(np.asarray(aj.modal_analysis(p).frequencies_hz))
        np.testing.assert_allclose(f, np.sort(f_ref), rtol=1e-9)
    f0 = np.sort(np.asarray(aj.modal_analysis(p0).frequencies_hz))
    f1 = np.sort(np.asarray(aj.modal_analysis(p1).frequencies_hz))
    assert f1[0] < 0.7 * f0[0] and f1[1] < 0.7 * f0[1]
    assert f1[2] == pytest.approx(f0[2], rel=1e-9)  # vertical mode: no drive component


def test_gradient_against_the_closed_form():
    """d M_add,xx / d e of the four-wheel layout = −2 I_s cos e / (R² sin³ e)."""
    I_s = (2.0 / 3.0) * 5.0 * 1.22**2

    def mxx(e):
        lay = Layout.from_angles(
            jnp.radians(jnp.array([0.0, 90.0, 180.0, 270.0])),
            -jnp.full(4, e),
            jnp.zeros(4),
            sphere_radius=1.22,
            wheel_radii=0.0758,
        )
        p = aj.make_params(lay, vibration_model="coupled", rolling_inertia=True)
        return aj.rolling_added_mass(p)[0, 0]

    e = math.radians(40.0)
    g = float(jax.grad(mxx)(e))
    assert g == pytest.approx(-2.0 * I_s * math.cos(e) / (1.22**2 * math.sin(e) ** 3), rel=1e-8)


def test_refused_without_the_coupled_model():
    with pytest.raises(ValueError, match="rolling_inertia"):
        aj.make_params(_four(40.0), rolling_inertia=True, vibration_model="thesis")
    p = aj.make_params(_four(40.0), vibration_model="coupled")
    assert dataclasses.replace(p, rolling_inertia=True).rolling_inertia
