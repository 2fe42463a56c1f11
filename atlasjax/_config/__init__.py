"""The configuration schema of every command: the platform (layout, wheel shape, platform,
drive, time settings) and the study sections on top (docs/config.md)."""
