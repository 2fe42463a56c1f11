"""The one configuration file of every command (docs/config.md): read and resolve a file
into a `Config` (layout, params, drive, run settings), check it for every command, write
one back; `preset_text` is the text of a built-in config (a preset, `flagship`, ...)."""

from ._check_case import check_file as check_file
from ._config.platform import Config as Config
from ._config.platform import dumps_toml as dumps_toml
from ._config.platform import load_config as load_config
from ._config.platform import preset_text as preset_text
from ._config.platform import resolve as resolve
from ._errors import ConfigError as ConfigError
