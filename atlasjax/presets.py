"""Layouts of the thesis by name: `orthogonal`, `atlas`, `collinear`, `orthogonal6`,
`atlas_demonstrator`, and `preset(name, **kwargs)` (`PRESETS` lists the names)."""

from ._presets import PRESETS as PRESETS
from ._presets import atlas as atlas
from ._presets import atlas_demonstrator as atlas_demonstrator
from ._presets import collinear as collinear
from ._presets import orthogonal as orthogonal
from ._presets import orthogonal6 as orthogonal6
from ._presets import preset as preset
