"""XLA compile options for programs that run a handful of times.

XLA's CPU backend spends most of a compile in its optimisation passes and its fusion
emitters, which pay off for a program called thousands of times (the optimiser's loss)
and not for one called a few dozen times on small inputs (the held-out check's
simulation segments, its rest states, a design's model matrices). `QUICK_COMPILE`, given
as `jax.jit(fn, compiler_options=QUICK_COMPILE)`, turns both off for such a program only:
XLA's global flags, and every other program, are left as they are.

Measured on the flagship's held-out check (2 cores): its three programs compiled in 0.18,
0.24 and 0.71 s with these options, against 0.71, 1.08 and 4.34 s without. A program
compiled so runs slower (the optimiser's loss: about 3× per evaluation), so it is for
programs whose compile, not their run time, is what a user waits for. The results agree
to rounding (XLA does not reassociate floating point at either level;
`tests/test_held_out_check.py` compares the check's figures with both).
"""

from __future__ import annotations

#: XLA options of a program compiled once and run a few times (module docstring)
QUICK_COMPILE = {"xla_backend_optimization_level": 0, "xla_cpu_use_fusion_emitters": False}
