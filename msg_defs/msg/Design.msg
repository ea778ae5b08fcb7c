# One design of the one-link flexible manipulator: the three design variables of the
# paper's optimisation problems. SI units (REP 103).

float64 hub_inertia  # I_m1 [kg m^2]: mass moment of inertia of the hub (motor side)
float64 thickness    # h [m]: thickness of the link's rectangular cross-section (bending direction)
float64 width        # b [m]: width of the link's rectangular cross-section
