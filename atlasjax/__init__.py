"""atlasjax: differentiable simulation of spheres driven by omnidirectional wheels.

The public surface is re-exported here, each name as it is defined (no `as` renames): the
physics at the top level, the study-level APIs in the sub-namespaces `aj.config`,
`aj.optimize`, `aj.montecarlo`, `aj.robust`, `aj.design` and `aj.validate` (docs/api.md
lists every name). The implementation lives in private modules, one thesis concept per file.
Importing this package enables float64 (see ``_precision``).
"""

from . import _precision, _xla_workaround

_precision.enable_x64()
_xla_workaround.apply()  # batched-LAPACK deadlock of jaxlib 0.10.x on CPU (_xla_workaround.py)

from ._contact import ContactMaterial as ContactMaterial  # noqa: E402
from ._contact import effective_modulus as effective_modulus
from ._contact import effective_radius as effective_radius
from ._contact import hertz_contact_radius as hertz_contact_radius
from ._contact import hertz_deflection as hertz_deflection
from ._contact import hertz_tangent_stiffness as hertz_tangent_stiffness
from ._contact import smooth_abs as smooth_abs
from ._contact import smooth_sign as smooth_sign
from ._contact import spin_lever as spin_lever
from ._dual_race import TABLE_2_1 as TABLE_2_1  # noqa: E402
from ._dual_race import all_race_jacobians as all_race_jacobians
from ._dual_race import dual_race_inverse_jacobian as dual_race_inverse_jacobian
from ._dual_race import race_contact_dirs as race_contact_dirs
from ._dual_race import race_indices as race_indices
from ._dual_race import race_tracking as race_tracking
from ._dual_race import velocity_errors as velocity_errors
from ._dynamics import contact_forces_from_balance as contact_forces_from_balance  # noqa: E402
from ._dynamics import effective_inertia as effective_inertia
from ._dynamics import kinetic_energy as kinetic_energy
from ._dynamics import minimum_normal_forces as minimum_normal_forces
from ._dynamics import normal_forces_eq_3_46 as normal_forces_eq_3_46
from ._dynamics import preload_for_friction_limit as preload_for_friction_limit
from ._dynamics import static_normal_forces as static_normal_forces
from ._dynamics import torque_drive_acceleration as torque_drive_acceleration
from ._dynamics import traction_forces as traction_forces
from ._dynamics import wheel_torques as wheel_torques
from ._export import to_mjcf as to_mjcf  # noqa: E402
from ._kinematics import KinematicCondition as KinematicCondition  # noqa: E402
from ._kinematics import constraint_rows as constraint_rows
from ._kinematics import forward_kinematics as forward_kinematics
from ._kinematics import inverse_jacobian as inverse_jacobian
from ._kinematics import inverse_kinematics as inverse_kinematics
from ._kinematics import jacobian as jacobian
from ._kinematics import master_slave_speeds as master_slave_speeds
from ._kinematics import no_slip_condition as no_slip_condition
from ._kinematics import slip_indicator as slip_indicator
from ._kinematics import slip_ratios as slip_ratios
from ._kinematics import slip_velocities as slip_velocities
from ._kinematics_report import kinematics_report as kinematics_report  # noqa: E402
from ._layout import Layout as Layout  # noqa: E402
from ._layout import contact_frame as contact_frame
from ._layout import layout_angles as layout_angles  # noqa: E402
from ._layout import rotate_layout as rotate_layout
from ._metrics import safe_norm as safe_norm  # noqa: E402
from ._metrics import transfer_ratio as transfer_ratio
from ._metrics import transmission_effectiveness as transmission_effectiveness
from ._motion import angular_velocity_from_attitude as angular_velocity_from_attitude  # noqa: E402
from ._motion import attitude_from_wheel_speeds as attitude_from_wheel_speeds
from ._motion import integrate_attitude as integrate_attitude
from ._motion import wheel_speeds_from_angular_velocity as wheel_speeds_from_angular_velocity
from ._motion import wheel_speeds_from_attitude as wheel_speeds_from_attitude
from ._params import PlatformParams as PlatformParams  # noqa: E402
from ._params import make_params as make_params
from ._params import thesis_atlas_params as thesis_atlas_params
from ._params import thesis_orthogonal_params as thesis_orthogonal_params
from ._presets import preset as preset  # noqa: E402
from ._quaternion import quat_mul as quat_mul  # noqa: E402
from ._quaternion import quat_to_matrix as quat_to_matrix
from ._reference import constant_speed_kink_times as constant_speed_kink_times  # noqa: E402
from ._reference import simulate_reference as simulate_reference
from ._schedule import Schedule as Schedule  # noqa: E402
from ._simulate import Drive as Drive  # noqa: E402
from ._simulate import SimulationResult as SimulationResult
from ._simulate import Trajectory as Trajectory
from ._simulate import constant_speed_drive as constant_speed_drive
from ._simulate import constant_torque_drive as constant_torque_drive
from ._simulate import gradient_memory_estimate as gradient_memory_estimate
from ._simulate import rigid_vector_field as rigid_vector_field
from ._simulate import simulate as simulate
from ._steady_state import PeriodicResponse as PeriodicResponse  # noqa: E402
from ._steady_state import SteadyStateRun as SteadyStateRun
from ._steady_state import WorstPhase as WorstPhase
from ._steady_state import periodic_response as periodic_response
from ._steady_state import superposition_run as superposition_run
from ._steady_state import worst_phase_vibration as worst_phase_vibration
from ._triple_race import contact_set as contact_set  # noqa: E402
from ._triple_race import triple_race_condition as triple_race_condition
from ._triple_race import triple_race_motion as triple_race_motion
from ._vibration import LinearModel as LinearModel  # noqa: E402
from ._vibration import build_linear_model as build_linear_model
from ._vibration import modal_analysis as modal_analysis
from ._vibration import natural_frequencies_eq_4_9 as natural_frequencies_eq_4_9
from ._vibration import rolling_added_mass as rolling_added_mass
from ._wheel_shape import WheelShape as WheelShape  # noqa: E402
from ._wheel_shape import excitation as excitation
from ._wheel_shape import gap_depth as gap_depth
from ._wheel_shape import kink_angles as kink_angles
from ._wheel_shape import mecanum_depth as mecanum_depth
from ._wheel_shape import peak_excitation as peak_excitation
from ._wheel_shape import radius_profile as radius_profile
from ._xla_workaround import xla_guard_status as xla_guard_status  # noqa: E402

__version__ = "0.1.0"

from . import config as config  # noqa: E402
from . import design as design
from . import montecarlo as montecarlo
from . import optimize as optimize
from . import presets as presets
from . import robust as robust
from . import validate as validate
from ._simulation_case import SimulationCaseRun as SimulationCaseRun  # noqa: E402
from ._simulation_case import run_simulation_case as run_simulation_case
from ._status import Status as Status  # noqa: E402
from ._status import status_message as status_message
