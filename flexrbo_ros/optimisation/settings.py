"""The settings of an optimisation run, declared once (:mod:`flexrbo_ros.options`).

:class:`OptimiserSettings` (the algorithm: the paper's population 45, 100 generations,
tournament selection, crossover rate 0.8) and :class:`EvaluationSettings` (how objectives
and reliability are computed). Their fields are the options the command line, the ROS
goal and the nodes' parameters render and validate (:mod:`flexrbo_ros.service.declarations`).
Light on purpose (no numpy, no pymoo): ``flexrbo --help`` imports it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from flexrbo_ros.model.parameters import FIDELITIES, UNCERTAINTY_MODES
from flexrbo_ros.options import SEED_MAX, check_fields, option, options_of
from flexrbo_ros.reliability.methods import METHODS, SAMPLING_METHODS

#: most samples per design of an in-process sampling analysis (its inputs alone are
#: samples x dim doubles: 1e7 x 3 is 240 MB)
MAX_SAMPLES = 10_000_000


@dataclass(frozen=True)
class OptimiserSettings:
    """Paper settings by default (Sect. 4); the operators are described in :mod:`.driver`."""

    population: int = option(45, "population size (the paper's 45)", lo=4, hi=100_000)
    generations: int = option(100, "generations, the initial population counting as the first (the paper's 100)",
                              lo=1, hi=1_000_000)
    seed: int = option(1, "seed of the optimiser's random generator", lo=0, hi=SEED_MAX)
    crossover_prob: float = option(0.8, "SBX crossover probability (the paper's crossover rate)", lo=0.0, hi=1.0)
    crossover_eta: float = option(15.0, "SBX distribution index (pymoo's default)", lo=1e-9, hi=1e3)
    mutation_eta: float = option(20.0, "polynomial mutation distribution index", lo=1e-9, hi=1e3)
    tournament_size: int = option(2, "tournament size of the selection (binary: the paper's)", lo=2, hi=100)

    def __post_init__(self) -> None:
        check_fields(self)

    def to_dict(self) -> dict:
        return asdict(self)


#: the declarations of :class:`OptimiserSettings`' fields
OPTIMISER_OPTIONS = options_of(OptimiserSettings)


@dataclass(frozen=True)
class EvaluationSettings:
    """How objectives and reliability are computed (seeds fixed: R_f is a function of x_d).

    Common random numbers (one seed for every design) keep R_f smooth in x_d for the
    optimiser; the paper's optimisation uses FORM's cost (Table 2)."""

    method: str = option("form", "reliability method: form (improved HL-RF), mcs (plain Monte Carlo), lhs "
                         "(Latin hypercube, the paper's MCS), is (importance sampling at the FORM design point)",
                         choices=METHODS)
    samples: int | None = option(None, "samples per design of the sampling methods (default 15000 for mcs and "
                                 "lhs, 2000 for is)", type=int, lo=2, hi=MAX_SAMPLES)
    seed: int = option(0, "seed of the reliability samples, common to all designs", lo=0, hi=SEED_MAX)
    sigma_samples: int = option(100, "n_s, samples of sigma_omega1 (the paper's 100)", lo=2, hi=MAX_SAMPLES)
    sigma_seed: int = option(0, "seed of the n_s samples of sigma_omega1", lo=0, hi=SEED_MAX)
    uncertainty: str = option("lumped", "uncertain inputs: lumped E, rho, m_p (D9) or KL random fields of E(x), "
                              "rho(x) (D10)", choices=UNCERTAINTY_MODES)
    fidelity: str = option("linear", "model of the limit state: linear (the linearised model solved exactly by "
                           "modal superposition) or nonlinear (Eq. 9 integrated, implicit midpoint)",
                           choices=FIDELITIES)

    def __post_init__(self) -> None:
        check_fields(self, renamed={"method": "reliability method"})
        if self.samples is not None and self.method not in SAMPLING_METHODS:
            raise ValueError(f"samples applies to the sampling methods ({', '.join(SAMPLING_METHODS)}), "
                             f"not to {self.method}")

    def to_dict(self) -> dict:
        return asdict(self)


#: the declarations of :class:`EvaluationSettings`' fields
EVALUATION_OPTIONS = options_of(EvaluationSettings)


