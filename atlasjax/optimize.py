"""Differentiable layout optimisation (optimize/README.md): the design space, the
objective and its duty cycle, the constraints, the optimiser loop, and the configured
study of `atlasjax optimize` (`FLAGSHIP`, `build_study`, `run_study`)."""

from ._config.optimize import FLAGSHIP as FLAGSHIP
from ._config.optimize import merge_study as merge_study
from ._optimize.constraints import Constraints as Constraints
from ._optimize.constraints import check_feasible as check_feasible
from ._optimize.constraints import min_separation_angle as min_separation_angle
from ._optimize.design import DesignSpace as DesignSpace
from ._optimize.objectives import DutyCycle as DutyCycle
from ._optimize.objectives import Objective as Objective
from ._optimize.objectives import phase_samples as phase_samples
from ._optimize.objectives import vibration_term as vibration_term
from ._optimize.objectives import xi_term as xi_term
from ._optimize.run import NonFiniteObjectiveError as NonFiniteObjectiveError
from ._optimize.run import OptimizeConfig as OptimizeConfig
from ._optimize.run import OptimizeResult as OptimizeResult
from ._optimize.run import Problem as Problem
from ._optimize.run import load_checkpoint as load_checkpoint
from ._optimize.run import optimize as optimize
from ._optimize.run import write_history_csv as write_history_csv
from ._optimize_case import build_study as build_study
from ._optimize_case import design_toml as design_toml
from ._optimize_case import run_study as run_study
