"""flexrbo_ros: reliability-based design optimisation of flexible-link manipulators.

Layers (no rclpy below ``nodes``):

- :mod:`flexrbo_ros.model` -- stochastic finite-element model of a one-link flexible
  manipulator (paper Sect. 2), batched over parameter samples.
- :mod:`flexrbo_ros.reliability` -- FORM and sampling reliability methods (Sect. 3).
- :mod:`flexrbo_ros.optimisation` -- the Table 3 problems solved with pymoo.
- :mod:`flexrbo_ros.nodes` -- thin ROS 2 adapters; :mod:`flexrbo_ros.cli` -- the CLI.

All quantities are SI (REP 103): m, kg, s, rad, N, N m, W.
"""

__version__ = "0.1.0"
