# Objectives, constraints and diagnostics of one design. SI units (REP 103).
# Constraints follow the g <= 0 convention: h1 <= 0 and h2 <= 0 mean feasible.

Design design                # the design these values belong to
float64 mass                 # [kg] f2 (D2): link + hub (2 I_m1 / r_m1^2) + tip mass
float64 actuator_power       # [W] actuator power needed for the manoeuvre
float64 sigma_omega1         # [rad/s] standard deviation of the first natural frequency over the parameter uncertainty
float64 reliability          # [-] probability that the design does not fail, R = 1 - P_f; NaN when not computed
float64 beta                 # [-] reliability index (FORM), Phi(-beta) = P_f; NaN when not computed (and in Optimise results, which do not carry it)
float64 static_tip_deflection  # [m] static tip deflection y_t = f_t L^3 / (3 E I) under the tip force f_t (parameter limits.tip_force, 1 N) (D3)
float64 omega1               # [rad/s] first natural (angular) frequency at mean inputs
float64 omega2               # [rad/s] second natural (angular) frequency at mean inputs
float64 residual_vibration   # [m] tip vibration delta = max |u_tip| at mean inputs over the D8 window (manoeuvre.window: the whole motion and rest by default, or the rest only)
float64 h1                   # [m] deflection constraint y_t - limits.static_deflection (0.002 m); <= 0 feasible
float64 h2                   # [rad/s] frequency constraint limits.min_frequency (70 rad/s) - omega1; <= 0 feasible
bool feasible                # EvaluateDesigns: h1 <= 0 and h2 <= 0 (a request has no reliability bound); Optimise results: every constraint the problem imposes holds
bool within_bounds           # true when the design lies inside the design-variable bounds
uint32 model_evaluations     # [-] number of model evaluations spent on this design's reliability (0 in Optimise results, which do not carry it)
bool reliability_converged   # the reliability above is converged (FORM: design point found; sampling: as EvaluateReliability's converged); false when not computed
