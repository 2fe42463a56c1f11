"""`[robust]`: the robust version of an `[optimize]` study (docs/robust.md)."""

from __future__ import annotations

from .._errors import ConfigError
from .montecarlo import spreads_from_study
from .platform import Config
from .schema import MonteCarloStudy, RobustStudy, validate


def build_robust(config: Config, problem):
    """A `RobustProblem` over `problem` when the file has `[robust]`, else None. The
    tolerances are the file's `[montecarlo.parameters]` (the default set when absent),
    resolved against the optimisation's start platform.

    **Raises:** `ConfigError` naming the table and the key.
    """
    raw = config.tables.get("robust")
    if raw is None:
        return None
    from .._robust.problem import ChanceConstraint, RobustProblem, RobustSpec

    r = validate(RobustStudy, raw, ("robust",))
    mc_raw = config.tables.get("montecarlo")
    mc_study = None if mc_raw is None else validate(MonteCarloStudy, mc_raw, ("montecarlo",))
    spreads = spreads_from_study(mc_study, problem.space.base)
    g = r.given()
    try:
        chance = tuple(
            ChanceConstraint(c.term, c.threshold or 0.0, c.max_probability or 0.01)
            for c in (r.chance or [])
        )
        kw = {k: g[k] for k in g if k not in ("chance", "terms")}
        spec = RobustSpec(**kw, terms=dict(r.terms or {}), chance=chance)
        return RobustProblem(problem, spreads, spec)
    except ValueError as e:
        raise ConfigError(f"[robust] {e}") from e
