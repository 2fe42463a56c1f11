"""The wheel profiles, one record each: the only place that lists them.

A profile is how a wheel's contact radius r_w(θ) varies (`_wheel_shape.radius_profile`,
docs/model.md "Wheel shape"). Each `Profile` names it and says, per wheel kind it applies
to (`Variant`), which evaluator family runs it (`WheelShape.form`, the static argument of
`_wheel_shape.profile_derivatives` and its fast layouts), one line that describes it, and
what the other layers read: whether it takes a fillet radius (the schema's
`fillet_radius_m`), which rollers the MJCF export writes for it and whether MuJoCo's
contact on them is this profile (`_export.mjcf`, the validation's targets), and whether
`atlasjax validate` runs it against MuJoCo (`_validate._cases`). `WheelShape`, the config
schema, the validation cases, the exporter and the docs read the names from here; a test
(tests/test_profiles.py) checks that no other module spells out a list of them and that
every evaluator layout equals the reference for every profile and form listed here.

"races" is the config's spelling of a dual- or triple-race wheel (`WheelShape.multi_race`:
profile "geometric", form "races"), not a `WheelShape.profile` value (`shape_profile`).

Plain Python, no JAX: the physics core (floor 0) and every layer above may import it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

#: The wheel kinds (`WheelShape.kind`).
KINDS = ("standard", "mecanum")
#: The `profile` argument of `WheelShape.standard` and `WheelShape.mecanum`, for readers and
#: editors (a type alias; tests/test_profiles.py checks it against the records below).
StandardProfile = Literal["geometric", "thesis", "half_sine"]
MecanumProfile = Literal["geometric", "thesis"]


@dataclass(frozen=True)
class Variant:
    """How a profile applies to one wheel kind.

    - `kind`: `"standard"` or `"mecanum"`.
    - `form`: the evaluator family (`WheelShape.form`).
    - `description`: one line, as the config reference (docs/config.md) and docs/model.md
      show it.
    - `fillet`: whether the evaluator reads `WheelShape.fillet_radius` (rounded roller ends).
    - `mjcf_rollers`: the rollers `to_mjcf` writes for a wheel of this profile: `"barrel"`
      (convex meshes of barrel rollers on the rim circle), `"cylinder"` (45° cylinder
      primitives) or `"ideal"` (convex meshes of the ideal Mecanum rollers of
      `_mecanum.MecanumRollers.ideal`, the surfaces of revolution that touch the wheel's
      envelope).
    - `mjcf_exact`: whether the sphere's contact envelope on those rollers is this profile
      (so MuJoCo reproduces its excitation and the validation's targets apply).
    - `sine_half_periods`: form `"sine"` only, the half periods of the sine inside the gap,
      r_w = r_b − Δr sin(h π φ/θ_s): 2 for the printed full period (eq. 3.11), 1 for the
      single dip. The evaluators read the wave number from it, and the kink at the gap's
      start exists at η = 1 only for an odd h (an even h joins the next gap smoothly).
    - `mujoco_case`: whether `atlasjax validate` runs this profile against MuJoCo:
      `"quick"` (every run), `"full"` (not in quick mode) or `None` (no MuJoCo case). The
      cases read it per wheel kind; the Mecanum case with cylinder rollers
      (`mecanum40_s1`) runs eq. 4.6 under the label "mecanum", the one with ideal rollers
      (`mecanum40_ideal_s1`) the geometric envelope.
    """

    kind: str
    form: str
    description: str
    fillet: bool = False
    mjcf_rollers: str = "barrel"
    mjcf_exact: bool = False
    mujoco_case: Literal["quick", "full"] | None = None
    sine_half_periods: int | None = None


@dataclass(frozen=True)
class Profile:
    """One profile: its `name` (`WheelShape.profile`, the config's `profile` key), its
    `variants` (one per wheel kind it applies to) and whether `WheelShape` takes the name
    as its `profile` (`shape_profile`; False for the config's "races")."""

    name: str
    variants: tuple[Variant, ...]
    shape_profile: bool = True

    @property
    def kinds(self) -> tuple[str, ...]:
        """The wheel kinds the profile applies to."""
        return tuple(v.kind for v in self.variants)

    def on(self, kind: str) -> Variant:
        """The variant for wheels of `kind`; `ValueError` naming the profiles for `kind`
        wheels when this one does not apply to them."""
        for v in self.variants:
            if v.kind == kind:
                return v
        raise ValueError(
            f"profile {self.name!r} does not apply to {kind} wheels; profiles for {kind} "
            f"wheels: {', '.join(repr(n) for n in profile_names(kind))}"
        )


PROFILES: tuple[Profile, ...] = (
    Profile(
        "geometric",
        (
            Variant(
                "standard",
                "geometric",
                "contact envelope of barrel rollers on the rim circle: the sphere rests on the "
                "roller edges in a gap; docs/model.md F19",
                fillet=True,
                mjcf_exact=True,
                mujoco_case="quick",
            ),
            Variant(
                "mecanum",
                "mecanum_geometric",
                "3-D contact envelope of ideal 45° rollers touching the wheel's cylindrical "
                "envelope, a cusp at each hand-over; docs/model.md F21",
                fillet=True,
                mjcf_rollers="ideal",
                mjcf_exact=True,
                mujoco_case="quick",
            ),
        ),
    ),
    Profile(
        "thesis",
        (
            Variant(
                "standard",
                "sine",
                "printed eq. 3.11, dip then bump above r_b",
                mujoco_case="quick",
                sine_half_periods=2,
            ),
            Variant(
                "mecanum",
                "mecanum",
                "eq. 4.6, r_b − Δr sin(Nθ) (the default for Mecanum wheels)",
                mjcf_rollers="cylinder",
                mujoco_case="quick",
            ),
        ),
    ),
    Profile(
        "half_sine",
        (
            Variant(
                "standard", "sine", "single sine dip", mujoco_case="full", sine_half_periods=1
            ),
        ),
    ),
    Profile(
        "races",
        (
            Variant(
                "standard",
                "races",
                "dual/triple-race layouts: the upper envelope of the races, their count, "
                "rollers, radii and offset taken from the layout, which override `num_rollers` "
                "and `base_radius_m`; docs/model.md F23",
                fillet=True,
            ),
        ),
        shape_profile=False,
    ),
)

_BY_NAME = {p.name: p for p in PROFILES}

#: The evaluator families, each once, in registry order (`WheelShape.form`).
FORMS: tuple[str, ...] = tuple(dict.fromkeys(v.form for p in PROFILES for v in p.variants))


def profile_names(kind: str | None = None, *, shape_only: bool = True) -> tuple[str, ...]:
    """The profile names, in registry order: those that apply to `kind` (any kind when
    None), `WheelShape.profile` values only unless `shape_only` is False (which adds the
    config's "races")."""
    return tuple(
        p.name
        for p in PROFILES
        if (kind is None or kind in p.kinds) and (p.shape_profile or not shape_only)
    )


def config_profile_names() -> tuple[str, ...]:
    """The values of the config's `[wheel_shape] profile` key (standard wheels, "races"
    included)."""
    return profile_names("standard", shape_only=False)


def _quoted(names) -> str:
    return ", ".join(repr(n) for n in names)


def get_profile(name: str, kind: str | None = None, *, shape_only: bool = True) -> Profile:
    """The record of `name`; `ValueError` listing the registry's names (those for `kind`
    when given) for an unknown one or one that does not apply to `kind`."""
    p = _BY_NAME.get(name)
    hidden = p is not None and shape_only and not p.shape_profile
    if p is None or hidden or (kind is not None and kind not in p.kinds):
        names = profile_names(kind, shape_only=shape_only)
        wheels = f" for {kind} wheels" if kind is not None else ""
        raise ValueError(f"profile must be one of {_quoted(names)}{wheels}, got {name!r}")
    return p


def variant(name: str, kind: str, *, shape_only: bool = True) -> Variant:
    """The variant of profile `name` for `kind` wheels (`ValueError` as `get_profile`)."""
    return get_profile(name, kind, shape_only=shape_only).on(kind)


def fillet_profile_names(kind: str = "standard") -> tuple[str, ...]:
    """The profiles whose evaluator reads the fillet radius, for `kind` wheels (config
    spellings included)."""
    names = profile_names(kind, shape_only=False)
    return tuple(n for n in names if variant(n, kind, shape_only=False).fillet)


def _or(items: list[str]) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " or " + items[-1]


def or_quoted(names) -> str:
    """'"a"', '"a" or "b"', '"a", "b" or "c"' (names as a sentence lists them)."""
    return _or([f'"{n}"' for n in names])


def describe(kind: str = "standard", *, shape_only: bool = False) -> str:
    """'"a" (its description), "b" (...) or "c" (...)': the profiles for `kind` wheels with
    their one-line descriptions, as the config reference shows them (config spellings
    included unless `shape_only`)."""
    return _or(
        [
            f'"{n}" ({variant(n, kind, shape_only=False).description})'
            for n in profile_names(kind, shape_only=shape_only)
        ]
    )


BEGIN = "<!-- BEGIN GENERATED PROFILE TABLE: python docs/scripts/profile_docs.py -->"
END = "<!-- END GENERATED PROFILE TABLE -->"


def markdown_table() -> str:
    """The registry as a Markdown table, one row per profile and wheel kind."""
    rows = [
        "| profile | wheels | form | description | fillet | MJCF rollers | MuJoCo case |",
        "|---|---|---|---|---|---|---|",
    ]
    for p in PROFILES:
        for v in p.variants:
            exact = "exact" if v.mjcf_exact else "not this profile"
            case = {"quick": "yes", "full": "yes (not quick)", None: "no"}[v.mujoco_case]
            desc = v.description.replace("|", "\\|")
            name = f"`{p.name}`" + ("" if p.shape_profile else " (config only)")
            rows.append(
                f"| {name} | {v.kind} | `{v.form}` | {desc} | "
                f"{'yes' if v.fillet else 'no'} | {v.mjcf_rollers} ({exact}) | {case} |"
            )
    return "\n".join(rows)


def update_markdown(text: str) -> str:
    """`text` (docs/model.md) with the table between its generated markers replaced."""
    a, b = text.index(BEGIN), text.index(END) + len(END)
    return text[:a] + BEGIN + "\n" + markdown_table() + "\n" + END + text[b:]
