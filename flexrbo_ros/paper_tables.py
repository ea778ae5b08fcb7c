"""Numbers printed in the paper ("Reliability-Based Optimization of Flexible Manipulators";
../shared/paper/ beside the repository), for comparison and reproduction.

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
