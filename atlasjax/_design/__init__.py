"""From a specification to a design (docs/design.md): the motion envelope and the
candidate layouts, the per-part sizing of preload and motor torque, the order statistics
of the chance constraints, and the design sheet's report."""
