"""Exports of a platform to other simulators (MuJoCo MJCF)."""

from .mjcf import CONTACT_MODELS as CONTACT_MODELS
from .mjcf import MjcfInfo as MjcfInfo
from .mjcf import compliant_timestep_limit as compliant_timestep_limit
from .mjcf import mjcf_info as mjcf_info
from .mjcf import to_mjcf as to_mjcf
