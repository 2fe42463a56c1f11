"""The resolution of the normal-force ripple that `atlasjax design` sizes the preload with
(`normal_force_ripple`, `ripple_samples_per_pitch`; docs/design.md, docs/model.md F22).

With damped contacts ΔN carries C ė, and the stiff contact mode (time constant 1/|λ|max,
about m/C) follows it faster than the per-pitch tables of `worst_phase_vibration`'s
default 128 nodes resolve at the envelope's speeds: the worst-phase drop then moves with
the resolution. The rule chooses the nodes per pitch from that time constant."""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

import atlasjax as aj
from atlasjax._design import study as S

#: The agreement asked of the rule's resolution, as a share of the largest drop. The rule
#: keeps every moving wheel's node spacing in time at most 1/8 of the fastest time
#: constant; the first-order hold's error in ΔN is second order in that ratio (it falls
#: by about four each time the spacing halves), and over a scan of the design's four
#: candidates with C from 2000 to 20000 N s/m at 0.05-5 rad/s it stayed below 0.3 % of
#: the largest drop at that spacing. 0.5 % leaves room above that scan, and is a twentieth
#: of what the default resolution misses by on the case below.
TOLERANCE = 5e-3
#: the reference: eight times the rule's nodes (spacing 1/64 of the time constant, an
#: error some sixty times smaller than the rule's own)
FINER = 8


def _case(contact_damping, speed=6.0):
    p = aj.thesis_atlas_params(contact_damping=contact_damping)
    env = aj.design.motion_envelope(speed, 0.0, [[1.0, 0.0, 0.0]])
    w = aj.inverse_kinematics(p.layout, jnp.asarray([speed, 0.0, 0.0]))
    return p, env, w


def test_damped_ripple_is_resolved_where_the_default_grid_is_not():
    """C = 8500 N s/m at 6 rad/s: the ripple at the rule's resolution (what the design
    sizes with) equals eight times finer tables within `TOLERANCE` of the largest drop;
    the default 128 nodes per pitch miss it by more (here they overstate it: the hold's
    error has either sign, per wheel and speed)."""
    p, env, w = _case(8500.0)
    M = S.ripple_samples_per_pitch(p, w)
    assert S.RIPPLE_MIN_NODES < M < S.RIPPLE_MAX_NODES  # neither bound decides here
    ripple = S.normal_force_ripple(p, env)  # the design's call: the rule's resolution
    fine = S.normal_force_ripple(p, env, samples_per_pitch=FINER * M)
    default = S.normal_force_ripple(p, env, samples_per_pitch=128)
    scale = float(np.max(fine))
    assert scale > 0
    np.testing.assert_allclose(ripple, fine, rtol=0, atol=TOLERANCE * scale)
    assert np.max(np.abs(default - fine)) > TOLERANCE * scale


def test_undamped_ripple_is_already_converged_and_keeps_its_value():
    """C = 0: the contact mode is slow, the rule asks for few nodes, and the default
    128-node ripple already equals the finest tables within `TOLERANCE`: the change
    leaves undamped designs where they were."""
    p, env, w = _case(0.0)
    assert S.ripple_samples_per_pitch(p, w) <= 4 * S.RIPPLE_MIN_NODES
    ripple = S.normal_force_ripple(p, env)
    default = S.normal_force_ripple(p, env, samples_per_pitch=128)
    # the damped test's reference resolution (the same compiled program)
    damped, _, _ = _case(8500.0)
    fine = S.normal_force_ripple(
        p, env, samples_per_pitch=FINER * S.ripple_samples_per_pitch(damped, w)
    )
    scale = float(np.max(fine))
    np.testing.assert_allclose(ripple, fine, rtol=0, atol=TOLERANCE * scale)
    np.testing.assert_allclose(default, fine, rtol=0, atol=TOLERANCE * scale)


def test_the_rule_is_a_static_power_of_two_that_grows_as_speed_falls_and_damping_rises():
    """A Python int (a static shape for jit), a power of two within its bounds, the
    smallest whose node spacing meets the criterion (unless a bound decides); more nodes
    as the speed falls and as the contact damping rises; the minimum for wheels at rest."""
    direction = np.array([1.0, 0.0, 0.0])
    by_speed = []
    for speed in (16.0, 8.0, 4.0, 2.0, 1.0, 0.25):
        p, _, w = _case(8500.0, speed)
        M = S.ripple_samples_per_pitch(p, w)
        assert type(M) is int and M & (M - 1) == 0
        assert S.RIPPLE_MIN_NODES <= M <= S.RIPPLE_MAX_NODES
        lam = S.fastest_rate(p)
        pitch = 2 * math.pi / np.asarray(p.shape.num_rollers, dtype=float)
        longest = float(np.max(pitch / np.abs(np.asarray(w))))
        if M < S.RIPPLE_MAX_NODES:
            assert longest / M <= S.RIPPLE_NODE_SPACING / lam
        if M > S.RIPPLE_MIN_NODES:
            assert longest / (M // 2) > S.RIPPLE_NODE_SPACING / lam
        by_speed.append(M)
    assert by_speed == sorted(by_speed) and by_speed[-1] > by_speed[0]
    assert by_speed[-1] == S.RIPPLE_MAX_NODES  # the cap binds at low speed
    by_damping = []
    for c in (0.0, 2000.0, 8500.0, 20000.0):
        p = aj.thesis_atlas_params(contact_damping=c)
        w = aj.inverse_kinematics(p.layout, jnp.asarray(4.0 * direction))
        by_damping.append(S.ripple_samples_per_pitch(p, w))
    assert by_damping == sorted(by_damping) and by_damping[-1] > by_damping[0]
    p = aj.thesis_atlas_params(contact_damping=8500.0)
    assert S.ripple_samples_per_pitch(p, np.zeros(3)) == S.RIPPLE_MIN_NODES
    # several speeds at once: the finest any of them needs
    ws = [aj.inverse_kinematics(p.layout, jnp.asarray(s * direction)) for s in (8.0, 2.0)]
    assert S.ripple_samples_per_pitch(p, np.stack(ws)) == S.ripple_samples_per_pitch(p, ws[1])


def test_the_design_page_states_the_rule_and_the_tolerance_as_they_are():
    """docs/design.md quotes the rule's constants and this file's tolerance: each is
    asserted here, so the page cannot drift from the code."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "design.md").read_text()
    text = " ".join(text.split())
    assert S.RIPPLE_NODE_SPACING == 1 / 8 and "`RIPPLE_NODE_SPACING` = 1/8" in text
    assert S.RIPPLE_MIN_NODES == 128 and "at least 128 (the default)" in text
    assert S.RIPPLE_MAX_NODES == 16384 and "at most 16 384" in text
    assert TOLERANCE == 5e-3 and "within 0.5 % of the largest drop" in text
    assert FINER == 8 and "eight times finer tables" in text
