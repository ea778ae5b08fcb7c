"""The reliability methods of the paper (Sect. 3) by name, and their sample counts.

Light on purpose (no numpy): the option declarations and the command line import it.
"""

#: FORM (improved HL-RF), plain Monte Carlo, Latin hypercube MCS (the paper's), importance
#: sampling around the FORM design point
METHODS = ("form", "mcs", "lhs", "is")
#: the methods that sample, and take a number of samples
SAMPLING_METHODS = ("mcs", "lhs", "is")
#: default number of samples per design of the sampling methods (the paper's Table 2)
DEFAULT_SAMPLES = {"mcs": 15000, "lhs": 15000, "is": 2000}
