"""Monte Carlo over tolerances (docs/montecarlo.md): the tolerance model and its
evaluation, the chunked run, and the configured study of `atlasjax montecarlo`
(`config_from_dict`, `default_config`)."""

from ._config.montecarlo import default_config_dict as default_config_dict
from ._montecarlo.model import PARAMETER_DOMAINS as PARAMETER_DOMAINS
from ._montecarlo.model import PARAMETER_PATHS as PARAMETER_PATHS
from ._montecarlo.model import ParameterSpread as ParameterSpread
from ._montecarlo.model import SampleResult as SampleResult
from ._montecarlo.model import Scenario as Scenario
from ._montecarlo.model import UncertaintyModel as UncertaintyModel
from ._montecarlo.model import evaluate_batch as evaluate_batch
from ._montecarlo.model import make_spread as make_spread
from ._montecarlo.model import nominal_sensitivities as nominal_sensitivities
from ._montecarlo.run import StopRun as StopRun
from ._montecarlo.run import run_montecarlo as run_montecarlo
from ._montecarlo.study import MonteCarloConfig as MonteCarloConfig
from ._montecarlo.study import MonteCarloResult as MonteCarloResult
from ._montecarlo_case import config_from_dict as config_from_dict
from ._montecarlo_case import default_config as default_config
