"""Numbers printed in the paper ("Reliability-Based Optimization of Flexible Manipulators",
DOI 10.1007/s42417-022-00737-z), for comparison and reproduction.

Only data: the paper's designs and results, SI units. Nothing here is computed.
"""

from __future__ import annotations

import numpy as np

#: Table 2: x_d = [I_m1 kg m^2, h m, b m], R_f (MCS), R_f (FORM), n_f (MCS), n_f (FORM)
TABLE2 = (
    ((2e-5, 0.0025, 0.0290), 0.7113, 0.7268, 15000, 73),
    ((2e-5, 0.0020, 0.0290), 0.3121, 0.3212, 15000, 74),
    ((2e-5, 0.0010, 0.0290), 0.0181, 0.0178, 15000, 57),
    ((5e-5, 0.0025, 0.0290), 0.6913, 0.6870, 15000, 55),
    ((5e-5, 0.0020, 0.0290), 0.3120, 0.3212, 15000, 75),
    ((5e-5, 0.0010, 0.0290), 0.0219, 0.0178, 15000, 58),
    ((5e-5, 0.0025, 0.0250), 0.0928, 0.0934, 15000, 127),
    ((5e-5, 0.0010, 0.0250), 0.0008, 0.0000, 15000, 72),
    ((5e-6, 0.0025, 0.0270), 0.2965, 0.2978, 15000, 95),
    ((5e-6, 0.0010, 0.0270), 0.0010, 0.0000, 15000, 79),
)

#: the ten designs of Table 2, (10, 3)
TABLE2_DESIGNS = np.array([row[0] for row in TABLE2])

#: Table 4, type I: (problem, R(l)) -> (x_d = [I_m1 kg m^2, h m, b m], the objective's
#: value: Pot [W] for I-a, m [kg] for I-b, sigma_omega1 [rad/s] for I-c)
TABLE4 = {
    ("I-a", 0.0): ((5.4130e-6, 0.0011, 0.0300), 0.1107),
    ("I-a", 0.33): ((2.8435e-5, 0.0023, 0.0280), 0.1180),
    ("I-a", 0.66): ((2.2932e-5, 0.0027, 0.0284), 0.1209),
    ("I-b", 0.0): ((5.1172e-6, 0.0011, 0.0295), 0.2903),
    ("I-b", 0.33): ((5.5506e-6, 0.0018, 0.0301), 0.3578),
    ("I-b", 0.66): ((5.4070e-6, 0.0023, 0.0299), 0.3945),
    ("I-c", 0.0): ((7.9813e-6, 0.0017, 0.0259), 4.4654),
    ("I-c", 0.33): ((4.2563e-5, 0.0030, 0.0259), 5.4665),
    ("I-c", 0.66): ((3.6548e-5, 0.0028, 0.0280), 5.8974),
}
#: Sect. 4.1 (Fig. 4d): omega_1, omega_2 [rad/s] at Table 5's parameters
FIG4_OMEGA = (69.06, 599.41)
