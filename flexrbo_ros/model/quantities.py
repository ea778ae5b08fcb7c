"""Table 1 of the paper: the quantities of a design, and their SI units.

Light on purpose (no numpy): the option declarations and the command line import it.
"""

#: the Table 1 quantities of a design (fields of :class:`~.objectives.Objectives` and of
#: the Objectives message) and their SI units
QUANTITY_UNITS = {"mass": "kg", "actuator_power": "W", "sigma_omega1": "rad/s", "static_tip_deflection": "m",
                  "omega1": "rad/s", "omega2": "rad/s", "residual_vibration": "m"}
