"""Reliability engine (paper Sect. 3): FORM and sampling in standard-normal space.

A limit state ``g`` maps an ``(n, dim)`` array of standard-normal points to ``(n,)``
values, ``g >= 0`` safe. Pure numpy/scipy, no rclpy.

- :func:`form`, :func:`form_batch` -- FORM by HL-RF or improved HL-RF (default),
  batched finite-difference gradients, enforced evaluation budget, multistart.
- :func:`monte_carlo`, :func:`monte_carlo_batch` -- plain random or Latin hypercube
  sampling.
- :func:`importance_sampling`, :func:`importance_sampling_batch` -- sampling around a
  (FORM) design point.
- :class:`FormResult`, :class:`SamplingResult` -- results with ``to_dict()``; their
  ``status`` is a :class:`FormStatus` or :class:`SamplingStatus` (int enums).
- :class:`ManipulatorLimitState`, :func:`design_reliability` -- the manipulator's limit
  state ``G = delta_u - delta(x_d, u)`` (D8) and the reliability of K designs at once.
"""

from flexrbo_ros.reliability.form import form, form_batch
from flexrbo_ros.reliability.limit_state import ManipulatorLimitState, design_reliability
from flexrbo_ros.reliability.methods import METHODS
from flexrbo_ros.reliability.result import FormResult, SamplingResult
from flexrbo_ros.reliability.status import FormStatus, SamplingStatus
from flexrbo_ros.reliability.sampling import (
    importance_sampling,
    importance_sampling_batch,
    monte_carlo,
    monte_carlo_batch,
    wilson_interval,
)

__all__ = [
    "form",
    "form_batch",
    "monte_carlo",
    "monte_carlo_batch",
    "importance_sampling",
    "importance_sampling_batch",
    "wilson_interval",
    "FormResult",
    "SamplingResult",
    "FormStatus",
    "SamplingStatus",
    "ManipulatorLimitState",
    "design_reliability",
    "METHODS",
]
