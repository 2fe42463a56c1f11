"""Exports of a platform to other simulators (MuJoCo MJCF)."""

from .mjcf import MjcfInfo as MjcfInfo
from .mjcf import mjcf_info as mjcf_info
from .mjcf import to_mjcf as to_mjcf
