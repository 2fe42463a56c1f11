"""The reproduction items: one function per thesis result (chapters 2-4) and the
vector-sum/coupled comparison.

Every item function takes a `Context` and returns a dict (see `ItemSpec` and
docs/reproduction.md):

- `numbers`: our numbers (JSON scalars or short lists, SI units named in the key);
- `checks`: the comparisons, each with its `source` (thesis, reference, independent or
  identity), our value, the expected value, the tolerance and its basis, the thesis' quoted
  words or the reference's origin, and whether they agree;
- `thesis_statement`: the thesis' words, quoted with figure or equation number;
- `agreement`: `True`, `False` or `"n/a"`, and `reason` when they disagree (or when the
  agreement rests on an interpretation);
- `assumptions`: values the thesis does not give, and where ours come from;
- `arrays`: data for the figures only (not written to summary.json).

Only the public API is used (`import atlasjax as aj`). Simulations go through `SimRunner`,
which compiles one `jax.jit` per static configuration and, in the full report, `jax.vmap`s
parameter sweeps in fixed-size chunks.
"""

from __future__ import annotations

from . import _chapter2, _chapter3, _chapter4, _coupled, _roller_geometry  # noqa: F401
from ._common import ITEMS, Context, ItemSpec, Settings, SimRunner, settings

__all__ = ["ITEMS", "ITEM_ORDER", "Context", "ItemSpec", "Settings", "SimRunner", "settings"]

#: Items in report order.
ITEM_ORDER = (
    "fig_2_7_dual_race",
    "singularity_maps",
    "six_wheel_slip",
    "triple_race_collinear",
    "fig_3_3_3_5_perfect_world",
    "fig_3_6_3_9_rigid_displacement",
    "fig_3_10_peak_vs_eta",
    "roller_geometry_vs_printed_profile",
    "fig_3_11_3_13_non_rigid",
    "coupled_vs_vector_sum",
    "fig_4_4_4_6_excitation",
    "fig_4_7_transmission",
    "fig_4_8_4_9_natural_frequency",
    "fig_4_10_4_11_peak_vs_stiffness",
    "eq_4_12_kappa_sweep",
    "fig_4_12_4_15_mount_closure",
    "fig_4_16_4_18_excitation_potential",
)
assert set(ITEM_ORDER) == set(ITEMS), "every registered item must be in ITEM_ORDER"
