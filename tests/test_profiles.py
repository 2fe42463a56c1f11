"""The profile registry (atlasjax/_profiles.py): the one list of the wheel profiles, what
reads it, and every evaluator layout against the reference, for every profile it lists.

Everything here is parametrised from the registry, so a new profile (or a new wheel kind
of one) is checked without editing this file; a config-only profile needs a shape builder
in `CONFIG_ONLY` (a test fails until it has one).
"""

from __future__ import annotations

import ast
import typing
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import atlasjax as aj
from atlasjax import _profiles
from atlasjax._profiles import (
    FORMS,
    PROFILES,
    config_profile_names,
    fillet_profile_names,
    profile_names,
    variant,
)
from atlasjax._wheel_shape import (
    ProfileConstants,
    profile_constants,
    profile_derivatives,
    profile_value_rate,
    profile_value_rate_fast,
    profile_value_rate_members_last,
)

ROOT = Path(__file__).resolve().parents[1]
#: where a list of profile names could hide: the package, its tests, scripts and benchmarks
SCANNED = ("atlasjax", "tests", "benchmarks", "optimize", "examples", "docs/scripts")
REGISTRY = ROOT / "atlasjax" / "_profiles.py"
ALL_NAMES = frozenset(p.name for p in PROFILES)
R_SPHERE = 1.22
R_B = 0.0758


# ------------------------------------------------------------------------ one home


def _spelled_out_lists(tree: ast.AST, names=ALL_NAMES) -> list[int]:
    """Lines of the tuple, list or set literals, call arguments (`Choice("a", "b")`) and
    subscripts (`Literal["a", "b"]`) that hold two or more distinct profile names."""
    hits = []
    for node in ast.walk(tree):
        if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
            elts = node.elts
        elif isinstance(node, ast.Call):
            elts = node.args
        else:
            continue
        found = {e.value for e in elts if isinstance(e, ast.Constant) and e.value in names}
        if len(found) >= 2:
            hits.append(node.lineno)
    return sorted(set(hits))


def test_no_module_outside_the_registry_spells_out_the_profile_names():
    """The profile names as a literal list (two or more of them together) appear only in
    atlasjax/_profiles.py: everything else reads them from the registry."""
    offenders = {}
    for folder in SCANNED:
        for path in sorted((ROOT / folder).rglob("*.py")):
            if path == REGISTRY:
                continue
            lines = _spelled_out_lists(ast.parse(path.read_text(), str(path)))
            if lines:
                offenders[str(path.relative_to(ROOT))] = lines
    assert offenders == {}


def test_the_scan_sees_what_it_looks_for():
    """The check above finds each spelling it guards against, and the registry's own."""
    for src in (
        'PROFILES = ("geometric", "thesis", "half_sine")',
        'x = ["half_sine", "thesis"]',
        'profile: Choice("geometric", "races") = key("")',
        'def f(p: Literal["thesis", "geometric"]): ...',
        'if p not in {"geometric", "races"}: pass',
    ):
        assert _spelled_out_lists(ast.parse(src)) == [1], src
    assert _spelled_out_lists(ast.parse('for m in ("thesis", "coupled"): pass')) == []
    assert _spelled_out_lists(ast.parse(REGISTRY.read_text()))  # its Literal aliases


def test_the_schema_accepts_exactly_the_registry_names():
    from atlasjax._config.schema import WheelShapeTable

    def choices(field):
        ann = WheelShapeTable.model_fields[field].annotation  # pydantic strips `Annotated`
        assert typing.get_origin(ann) is typing.Literal
        return typing.get_args(ann)

    assert choices("profile") == config_profile_names()
    assert choices("kind") == _profiles.KINDS
    assert set(config_profile_names()) == set(profile_names("standard")) | {
        p.name for p in PROFILES if not p.shape_profile
    }
    doc = WheelShapeTable.model_fields["profile"].description
    for name in config_profile_names():
        assert f'"{name}" ({variant(name, "standard", shape_only=False).description})' in doc
    fillet_doc = WheelShapeTable.model_fields["fillet_radius_m"].description
    assert all(f'"{n}"' in fillet_doc for n in fillet_profile_names("standard"))


def test_a_bad_profile_name_is_refused_with_the_registry_names(tmp_path):
    for kind in _profiles.KINDS:
        with pytest.raises(ValueError, match="profile") as err:
            (aj.WheelShape.standard if kind == "standard" else aj.WheelShape.mecanum)(
                14.0, 0.4 if kind == "standard" else 9e-3, R_B, profile="square"
            )
        assert all(repr(n) in str(err.value) for n in profile_names(kind))
    only_standard = [n for n in profile_names("standard") if n not in profile_names("mecanum")]
    for name in only_standard:  # a profile of another kind: refused, naming this kind's
        with pytest.raises(ValueError, match="mecanum wheels"):
            aj.WheelShape.mecanum(16.0, 9e-3, R_B, profile=name)
    cfg = tmp_path / "bad.toml"
    cfg.write_text('preset = "orthogonal"\n[wheel_shape]\nprofile = "square"\n')
    with pytest.raises(aj.config.ConfigError) as err:
        aj.config.load_config(cfg)
    assert all(repr(n) in str(err.value) for n in config_profile_names())


def test_the_type_aliases_and_forms_are_the_registry():
    assert set(typing.get_args(_profiles.StandardProfile)) == set(profile_names("standard"))
    assert set(typing.get_args(_profiles.MecanumProfile)) == set(profile_names("mecanum"))
    assert set(FORMS) == {v.form for p in PROFILES for v in p.variants}
    assert all(v.kind in _profiles.KINDS for p in PROFILES for v in p.variants)
    assert all(v.mujoco_case in ("quick", "full", None) for p in PROFILES for v in p.variants)
    assert all(
        v.mjcf_rollers in ("barrel", "cylinder", "ideal") for p in PROFILES for v in p.variants
    )
    with pytest.raises(ValueError, match="form"):
        profile_derivatives("square", None, jnp.zeros(3))


def test_the_validation_cases_and_the_exporter_read_the_registry():
    from atlasjax._export.mjcf import mjcf_info
    from atlasjax._validate._cases import STANDARD_PROFILES, TARGET_PROFILES, build_cases

    def case_profiles(quick):
        return {c.name: c.profiles for c in build_cases(quick) if c.name.startswith("atlas")}

    run = [n for n in profile_names("standard") if variant(n, "standard").mujoco_case]
    quick = [n for n in run if variant(n, "standard").mujoco_case == "quick"]
    assert STANDARD_PROFILES == tuple(run)
    assert set(case_profiles(False).values()) == {tuple(run)}
    assert set(case_profiles(True).values()) == {tuple(quick)}
    assert TARGET_PROFILES == tuple(n for n in run if variant(n, "standard").mjcf_exact)
    # the Mecanum cases: one per kind of MJCF rollers among the Mecanum profiles that have a
    # MuJoCo case, each running its profile (eq. 4.6 under the label "mecanum")
    mec_cases = [c for c in build_cases(True) if c.params.shape.kind == "mecanum"]
    mec_run = {
        variant(n, "mecanum").mjcf_rollers
        for n in profile_names("mecanum")
        if variant(n, "mecanum").mujoco_case
    }
    assert {variant(c.params.shape.profile, "mecanum").mjcf_rollers for c in mec_cases} == mec_run
    for c in mec_cases:
        want = "mecanum" if c.params.shape.profile == "thesis" else c.params.shape.profile
        assert c.profiles == (want,)
    for p, v in _shape_variants():
        shape = _members(p, v, fillet=False)[0][0][2]
        params = eqx.tree_at(lambda q: q.shape, aj.thesis_atlas_params(40.0, wheel=v.kind), shape)
        facets = mjcf_info(params).facets
        # barrel and ideal rollers are meshes (facets around the axis), cylinders primitives
        assert np.all(facets == 0) if v.mjcf_rollers == "cylinder" else np.all(facets > 0)


def test_the_model_docs_table_is_current():
    md = (ROOT / "docs" / "model.md").read_text()
    assert _profiles.update_markdown(md) == md, "run python docs/scripts/profile_docs.py"


# --------------------------------------------------------------- the evaluators

#: Shape builders of the profiles that are not a `WheelShape.profile` (config spellings):
#: a list of (members, sphere radius) cases, each member a shape of 3 wheels.
CONFIG_ONLY = {
    # the Atlas demonstrator's wheels (§2.2.2): r_b = 25 mm, r_r = 4.85 mm, d = 12.5 mm,
    # on its R = 15 cm sphere; dual and triple races, members differing in η and d
    "races": lambda: [
        (
            [
                aj.WheelShape.multi_race(races, 8.0, eta, 0.025, 0.00485, d, num_wheels=3)
                for eta, d in ((0.4, 0.0125), (0.7, 0.0125), (0.55, 0.05), (0.3, 0.0), (0.6, 0.02))
            ],
            0.15,
        )
        for races in (2, 3)
    ],
}

ETAS = (0.0, 0.02, 0.4485, 0.9, 1.0)


def _shape_variants():
    return [(p, v) for p in PROFILES if p.shape_profile for v in p.variants]


def _members(profile, v, fillet: bool) -> list[tuple[list, float]]:
    """(members, R) cases for a variant: five members of three wheels that differ in η
    (standard) or r_r (Mecanum), with fillets of 0, 0.4 and 0.8 mm when `fillet`."""
    if not profile.shape_profile:
        return CONFIG_ONLY[profile.name]()
    rho = [4e-4 * (i % 3) if fillet else 0.0 for i in range(len(ETAS))]
    if v.kind == "mecanum":
        return [
            (
                [
                    aj.WheelShape.mecanum(
                        16.0, 5e-3 + 2e-3 * i, R_B, profile=profile.name, fillet_radius=rho[i],
                        num_wheels=3,
                    )
                    for i in range(len(ETAS))
                ],
                R_SPHERE,
            )
        ]  # fmt: skip
    etas = [min(e, 0.95) if fillet else e for e in ETAS]  # η = 1 leaves no roller to round
    return [
        (
            [
                aj.WheelShape.standard(
                    14.0, e, R_B, profile=profile.name, fillet_radius=r, num_wheels=3
                )
                for e, r in zip(etas, rho)
            ],
            R_SPHERE,
        )
    ]


def _cases():
    out = []
    for p in PROFILES:
        for v in p.variants:
            for fillet in (False, True) if v.fillet and p.shape_profile else (False,):
                # the geometric Mecanum envelope compiles for about 20 s on 2 cores (each of
                # sharp and filleted): slow set; the default run checks its hot-loop and
                # members-last evaluators against the brute-force envelope in
                # tests/test_mecanum_geometry.py::test_registry_keeps_eq_4_6_and_selects_the_
                # geometric_envelope (the blocked kernel is the members-last one)
                marks = pytest.mark.slow if v.form == "mecanum_geometric" else ()
                out.append(
                    pytest.param(
                        p, v, fillet, id=f"{p.name}-{v.kind}" + ("-fillet" * fillet), marks=marks
                    )
                )
    return out


def test_every_config_only_profile_has_a_shape_builder():
    assert set(CONFIG_ONLY) == {p.name for p in PROFILES if not p.shape_profile}


_derivs = jax.jit(profile_derivatives, static_argnums=0)
_value_rate = jax.jit(profile_value_rate, static_argnums=0)
_fast = jax.jit(profile_value_rate_fast, static_argnums=0)
_last = jax.jit(profile_value_rate_members_last, static_argnums=0, static_argnames="exact")
_consts = jax.jit(profile_constants)


@pytest.mark.parametrize("profile, v, fillet", _cases())
def test_every_evaluator_layout_matches_the_reference(profile, v, fillet):
    """For every profile and wheel kind of the registry, against the reference
    `profile_derivatives` (e, de/dθ, d²e/dθ²), angles far outside one pitch and negative,
    η = 0 (no gap) to 1:

    - the hot loop's `profile_value_rate` ([e, θ̇ de/dθ]) point by point, up to the
      rounding of its argument x + π/2 (cos x = sin(x + π/2)): δ = 4 ε |θ| moves ė by
      |d²e/dθ²| δ |θ̇| (eq. 4.6, whose x = Nθ is not reduced; the sine forms reduce first);
    - the batched simulator's members-last kernel (exact phase, polynomial sine) to 1e-14 of
      the depth and of the largest θ̇ de/dθ, per member;
    - the blocked pass's kernel (`profile_value_rate_fast`) and the members-last one with
      the vectorised phase (one kernel in two batch layouts: equal to 1e-14) point by
      point, up to the floor reduction's few ulp of θ (|θ| ≤ 300: δ = 2e-13 rad, moving e
      by |de/dθ| δ and ė by |d²e/dθ²| δ |θ̇|) and 1e-14 of the depth (slope) for the
      polynomial sine;
    - everywhere an absolute floor of 1e-16 m (1e-16 |θ̇| on ė), below an ulp of R."""
    rng = np.random.default_rng(11)
    eps = float(np.finfo(float).eps)
    for members, R in _members(profile, v, fillet):
        form = members[0].form
        assert form == v.form
        consts = [_consts(sh, R) for sh in members]
        th = jnp.asarray(rng.uniform(-300, 300, size=(len(members), 40, 3)))
        thd = jnp.asarray(rng.normal(size=(len(members), 40, 3)))
        ref = [_derivs(form, c, t) for c, t in zip(consts, th)]
        e, de, d2e = (jnp.stack(x) for x in zip(*ref))
        ref_ev = jnp.concatenate([e, de * thd], -1)
        depth = np.array([float(jnp.max(jnp.abs(c.depth))) for c in consts])[:, None, None]
        slope = np.asarray(jnp.max(jnp.abs(de), axis=(1, 2)))[:, None, None]

        # e is a difference of lengths at the scale of R (~1 m), so no evaluator can do
        # better than a fraction of an ulp of 1 m (2.2e-16) in absolute terms: an absolute
        # floor of 1e-16 m on e and 1e-16 |θ̇| on ė, which matters only on a member whose
        # depth or slope is ~0 (η = 1). Measured: the races' hot loop and reference differ
        # by 2.8e-17 m on e as users compile (the geometric profile likewise), and by
        # 2.2e-17 |θ̇| on ė under the suite's fast emitters (tests/conftest.py)
        floor_e = floor_v = 1e-16

        def close(e_got, ev_got, delta):
            """Within the rounding that an angle error δ and the polynomial sine allow."""
            bound_e = jnp.abs(de) * delta + 1e-14 * depth + floor_e
            bound_v = (jnp.abs(d2e) * delta + 1e-14 * slope + floor_v) * jnp.abs(thd)
            ok_e = jnp.abs(e_got - e) <= bound_e
            return bool(jnp.all(ok_e) & jnp.all(jnp.abs(ev_got - de * thd) <= bound_v))

        hot = jnp.stack([_value_rate(form, c, t, w) for c, t, w in zip(consts, th, thd)])
        assert bool(jnp.all(jnp.abs(hot[..., :3] - e) <= 1e-15 * depth + floor_e))
        assert close(hot[..., :3], hot[..., 3:], 4.0 * eps * jnp.abs(th))
        # members last: constants (wheels, B), angles (…, wheels, B)
        last = ProfileConstants(*[jnp.stack(x, -1) for x in zip(*consts)])
        args = (last, jnp.moveaxis(th, 0, -1), jnp.moveaxis(thd, 0, -1))
        got = jnp.moveaxis(_last(form, *args), -1, 0)
        assert got.shape == ref_ev.shape and bool(jnp.all(jnp.isfinite(got)))
        diff_e = np.abs(np.asarray(got - ref_ev))[..., :3]
        diff_v = np.abs(np.asarray(got - ref_ev))[..., 3:]
        rate_scale = float(np.max(np.abs(thd)))
        # the polynomial sine: rounding of its alternating terms, ~1e-15 of the depth
        assert np.all(diff_e < 1e-14 * depth + floor_e)
        assert np.all(diff_v < (1e-14 * slope + floor_v) * rate_scale + 1e-300)
        # the blocked pass's kernel and the members-last one with the vectorised phase
        fast = [_fast(form, c, t, w) for c, t, w in zip(consts, th, thd)]
        ef, edf = (jnp.stack(x) for x in zip(*fast))
        assert bool(jnp.all(jnp.isfinite(ef)) & jnp.all(jnp.isfinite(edf)))
        assert close(ef, edf, 2e-13)
        inexact = jnp.moveaxis(_last(form, *args, exact=False), -1, 0)
        # one kernel, two batch layouts: they round apart by 1 ulp (1.6e-16 relative, as
        # users compile; more under the suite's fast emitters): 1e-14 relative, and the
        # absolute floor of the rate
        np.testing.assert_allclose(
            inexact, jnp.concatenate([ef, edf], -1), rtol=1e-14, atol=floor_v * rate_scale
        )
        if form in ("geometric", "sine") and not fillet:  # η = 0: no gap, exactly zero
            assert float(jnp.max(jnp.abs(got[0]))) == 0.0 == float(jnp.max(jnp.abs(hot[0])))
            assert float(jnp.max(jnp.abs(ef[0]))) == 0.0 == float(jnp.max(jnp.abs(edf[0])))


def test_the_config_selects_a_mecanum_profile_and_writes_it_back(tmp_path):
    """`[wheel_shape] profile` applies to Mecanum wheels too: eq. 4.6 ("thesis") by default,
    the ideal rollers' envelope ("geometric", with its fillet) on request; a profile of
    standard wheels only, or a fillet on eq. 4.6, is a `ConfigError` naming the key."""
    from atlasjax._config.platform import params_to_dict

    base = 'preset = "atlas"\n[layout]\nroller_angle_deg = 45.0\n[wheel_shape]\nkind = "mecanum"\n'
    for extra, profile in (("", "thesis"), ('profile = "geometric"\n', "geometric")):
        f = tmp_path / f"m_{profile}.toml"
        f.write_text(base + extra)
        shape = aj.config.load_config(f).params.shape
        assert shape.kind == "mecanum" and shape.profile == profile
        assert shape.form == variant(profile, "mecanum").form
    f = tmp_path / "fillet.toml"
    f.write_text(base + 'profile = "geometric"\nfillet_radius_m = 1.0e-3\n')
    params = aj.config.load_config(f).params
    np.testing.assert_allclose(np.asarray(params.shape.fillet_radius), 1e-3)
    ws = params_to_dict(params)["wheel_shape"]
    assert ws["profile"] == "geometric" and ws["fillet_radius_m"] == [1e-3] * 3
    back = tmp_path / "back.toml"  # the written-out table loads to the same shape
    back.write_text(aj.config.dumps_toml({"preset": "atlas", **params_to_dict(params)}))
    again = aj.config.load_config(back).params.shape
    assert again.profile == "geometric" and again.form == "mecanum_geometric"
    np.testing.assert_allclose(np.asarray(again.fillet_radius), 1e-3)
    for extra, key in (
        ('profile = "half_sine"\n', "`profile`"),
        ("fillet_radius_m = 1.0e-3\n", "`fillet_radius_m`"),
    ):
        f.write_text(base + extra)
        with pytest.raises(aj.config.ConfigError, match=key):
            aj.config.load_config(f).params  # the platform is built on first use


def test_the_sine_profiles_take_their_wave_from_the_registry():
    """Every "sine"-form variant states its half periods, and the evaluator's wave number is
    h π / θ_s for it (no profile name is read inside the evaluators)."""
    from atlasjax._wheel_shape import profile_constants

    sines = [(p.name, v) for p in PROFILES for v in p.variants if v.form == "sine"]
    assert sines and all(v.sine_half_periods in (1, 2) for _, v in sines)
    assert all(
        v.sine_half_periods is None for p in PROFILES for v in p.variants if v.form != "sine"
    )
    for name, v in sines:
        shape = aj.WheelShape.standard(14.0, 0.4, R_B, profile=name)
        c = profile_constants(shape, 1.22)
        gap = 0.4 * 2 * np.pi / 14
        np.testing.assert_allclose(np.asarray(c.k), v.sine_half_periods * np.pi / gap, rtol=1e-14)
