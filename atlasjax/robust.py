"""Robust design (docs/robust.md): objective terms as risk measures over the Monte Carlo
tolerance model, chance constraints, and the comparison of a robust design with a
nominal one."""

from ._optimize_case import build_robust as build_robust
from ._robust.problem import ChanceConstraint as ChanceConstraint
from ._robust.problem import RobustProblem as RobustProblem
from ._robust.problem import RobustSpec as RobustSpec
from ._robust.problem import evaluate_design as evaluate_design
from ._robust.study import compare_designs as compare_designs
from ._robust.study import objective_scores as objective_scores
from ._robust.study import paired_quantile_difference as paired_quantile_difference
from ._robust.study import paired_score_difference as paired_score_difference
from ._robust.study import report_markdown as report_markdown
from ._robust.study import write_outputs as write_outputs
