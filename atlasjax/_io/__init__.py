"""Output writers and plots shared by the study runners and the CLI (no physics)."""
