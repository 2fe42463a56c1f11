"""The one configuration file of every command (docs/config.md): read and resolve a file
into a `Config` (layout, params, drive, run settings), check it for every command, write
one back."""

from ._check_case import check_file as check_file
from ._config.platform import Config as Config
from ._config.platform import dumps_toml as dumps_toml
from ._config.platform import load_config as load_config
from ._config.platform import resolve as resolve
from ._errors import ConfigError as ConfigError
