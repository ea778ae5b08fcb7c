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

The main entry points are importable from here: :class:`ManipulatorParameters`,
:func:`tip_vibration`, :func:`evaluate` (Table 1 of K designs) and the submodules.
"""

from flexrbo_ros.lazy import lazy_exports

#: name -> submodule, loaded on first use: importing e.g. the parameters alone does not
#: import scipy
__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "ManipulatorParameters": "parameters", "ParameterError": "parameters", "DESIGN_LOWER": "parameters",
    "DESIGN_UPPER": "parameters", "validate_designs": "parameters", "tip_vibration": "dynamics",
    "evaluate": "objectives", "natural_frequencies": "objectives", "Objectives": "objectives",
}, ("dynamics", "fem", "linear_response", "manoeuvre", "modal", "nonlinear_response", "objectives", "parallel",
    "parameters", "quantities", "random_field", "section", "uncertainty"))
