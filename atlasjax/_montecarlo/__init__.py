"""Monte Carlo over tolerances: `model` (pure: spreads, sampling, evaluation), `study`
(the study and result objects), `run` (chunks, devices, checkpoints), `summary` and
`outputs` (docs/montecarlo.md). Private package: the public names are re-exported by
`atlasjax`."""
