"""The error every configuration layer raises (the lowest floor: no imports)."""

from __future__ import annotations


class ConfigError(ValueError):
    """A configuration file or command-line value is invalid; the message names the table
    and the key (or the command-line option)."""
