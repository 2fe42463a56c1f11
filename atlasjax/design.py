"""From a specification to a platform every built part satisfies (docs/design.md): the
motion envelope and the isotropic candidate layouts, the per-part critical preload and
wheel torque, the order-statistic chance constraints, and the configured study of
`atlasjax design` (`run_design_case`)."""

from ._config.design import default_design_dict as default_design_dict
from ._design.envelope import WHEEL_TYPES as WHEEL_TYPES
from ._design.envelope import Envelope as Envelope
from ._design.envelope import cube_directions as cube_directions
from ._design.envelope import isotropic_latitude as isotropic_latitude
from ._design.envelope import isotropic_layout as isotropic_layout
from ._design.envelope import motion_envelope as motion_envelope
from ._design.envelope import preload_direction as preload_direction
from ._design.layout import optimise_layout as optimise_layout
from ._design.sizing import PartLoads as PartLoads
from ._design.sizing import chunked as chunked
from ._design.sizing import critical_preload as critical_preload
from ._design.sizing import direct_slip as direct_slip
from ._design.sizing import part_loads as part_loads
from ._design.sizing import sample_critical_preloads as sample_critical_preloads
from ._design.sizing import sample_direct_slip as sample_direct_slip
from ._design.sizing import sample_torques as sample_torques
from ._design.sizing import sample_vibration_peaks as sample_vibration_peaks
from ._design.sizing import torque_and_speed as torque_and_speed
from ._design.statistics import clopper_pearson as clopper_pearson
from ._design.statistics import lower_rank as lower_rank
from ._design.statistics import minimum_samples as minimum_samples
from ._design.statistics import quantile_bound as quantile_bound
from ._design.statistics import share as share
from ._design.statistics import upper_rank as upper_rank
from ._design.study import LAYOUTS as LAYOUTS
from ._design.study import DesignSpec as DesignSpec
from ._design.study import candidate_params as candidate_params
from ._design.study import design_params as design_params
from ._design.study import run_design as run_design
from ._design.study import size_candidate as size_candidate
from ._design.study import vibration_over_parts as vibration_over_parts
from ._design_case import default_design_config as default_design_config
from ._design_case import run_design_case as run_design_case
from ._design_case import sheet_config as sheet_config
from ._design_case import spec_from_config as spec_from_config
