"""The numbers the paper prints, typed from its text: the one place the report, ``flexrbo
table2`` and the tests take them from.

The paper: "Reliability-Based Optimization of Flexible Manipulators",
https://doi.org/10.1007/s42417-022-00737-z. Only data, SI units; nothing here is computed.
"""

from __future__ import annotations

import numpy as np

TITLE = "Reliability-Based Optimization of Flexible Manipulators"
DOI = "10.1007/s42417-022-00737-z"
DOI_URL = f"https://doi.org/{DOI}"

#: first and second natural frequency of the nominal design [rad/s] (Sect. 4.1)
OMEGA = (69.06, 599.41)
#: Fig. 4a: omega_1 converged for this many elements and more
CONVERGED_ELEMENTS = 4

#: Fig. 5: domain Omega_x = (0, 0.25) m, correlation lengths [m], eigenvalues computed
KL_DOMAIN = 0.25
KL_CORRELATION_LENGTHS = (2.5, 0.25, 0.025)
KL_EIGENVALUES_SHOWN = 10
#: Fig. 5a: the first four eigenvalues carry the field
KL_TERMS = 4

#: Fig. 6: the RMS of Eq. 29 converged from this many samples on
MCS_CONVERGED_SAMPLES = 80
#: Figs. 6-7: samples the paper uses for the envelopes
MCS_SAMPLES = 100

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
#: Table 2's MCS samples per design
TABLE2_SAMPLES = 15000

#: Table 4, type I: (problem, R(l)) -> (design [I_m1, h, b], objective value in its unit)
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
#: Table 4: the bounds R(l) of the type I optima, and of the type III fronts
TYPE1_BOUNDS = (0.0, 0.33, 0.66)
TYPE3_BOUNDS = (0.0, 0.33, 0.66, 1.0)
#: Fig. 10: the bounds whose fronts the paper draws
FIG10_BOUNDS = (0.0, 0.33, 0.66)
