"""MuJoCo against atlasjax (docs/validation.md): the roller-level cases of `atlasjax
validate` and the check of an optimised design. Running them needs the optional `mujoco`
package."""

from ._validate import TARGETS as TARGETS
from ._validate import run_validation as run_validation
from ._validate import verdict as verdict
from ._validate._design import design_motions as design_motions
from ._validate._design import validate_design as validate_design
