"""Stochastic finite-element model of the one-link flexible manipulator (paper Sect. 2,
decisions D1-D10). Pure numpy/scipy, no rclpy; every function is batched over a leading
sample (and design) axis. See docs/model.md.

- :mod:`.parameters` typed, validated parameters and the design x_d = [I_m1, h, b]
- :mod:`.fem`, :mod:`.section` Hermite finite elements (Eqs. 3-10, D1, D5)
- :mod:`.modal` natural frequencies, mode shapes, FRF (Eq. 12)
- :mod:`.random_field`, :mod:`.uncertainty` KL fields and uncertain inputs (Eqs. 13-19)
- :mod:`.manoeuvre` the slew and its torque (D7)
- :mod:`.linear_response`, :mod:`.nonlinear_response`, :mod:`.dynamics` the tip
  vibration delta (Eq. 9, D6, D8)
- :mod:`.objectives` Table 1
"""
