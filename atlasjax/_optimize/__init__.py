"""Differentiable layout optimisation: design space, objectives, constraints and
the optimiser loop. Private package: the public names are re-exported by `atlasjax`.
"""
