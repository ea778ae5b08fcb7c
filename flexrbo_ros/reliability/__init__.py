"""Generic reliability engine (paper Sect. 3): FORM and sampling in standard-normal space.

A limit state ``g`` maps an ``(n, dim)`` array of standard-normal points to ``(n,)``
values, ``g >= 0`` safe. Pure numpy/scipy; the manipulator limit state is built on top
of this API elsewhere.

- :func:`form`, :func:`form_batch` -- FORM by HL-RF or improved HL-RF (default),
  batched finite-difference gradients, enforced evaluation budget, multistart.
- :func:`monte_carlo` -- plain random or Latin hypercube sampling.
- :func:`importance_sampling` -- sampling around a (FORM) design point.
- :class:`FormResult`, :class:`SamplingResult` -- results with ``to_dict()``.
"""

from flexrbo_ros.reliability.form import form, form_batch
from flexrbo_ros.reliability.result import FormResult, SamplingResult
from flexrbo_ros.reliability.sampling import importance_sampling, monte_carlo, wilson_interval

__all__ = [
    "form",
    "form_batch",
    "monte_carlo",
    "importance_sampling",
    "wilson_interval",
    "FormResult",
    "SamplingResult",
]
