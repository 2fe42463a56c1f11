"""Monte Carlo over tolerances: `model` (pure: spreads, sampling, evaluation), `run`
(chunks, devices, checkpoints), `summary` and `outputs` (docs/montecarlo.md). Private
package: the public names are re-exported by `atlasjax`."""
