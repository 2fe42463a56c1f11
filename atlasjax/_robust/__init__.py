"""Robust design: objective terms as risk measures over the Monte Carlo tolerance model
(`problem`: `RobustSpec`, `ChanceConstraint`, `RobustProblem`, `evaluate_design`; `risk`:
smooth and empirical risk measures). Private package: the public names are re-exported by
`atlasjax`."""
