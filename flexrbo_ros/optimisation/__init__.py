"""Reliability-based optimisation of the manipulator (paper Sect. 3, Table 3, Eq. 28).

- :mod:`.problems` -- the eight Table 3 problems as pymoo problems (vectorised).
- :mod:`.evaluation` -- the default in-process evaluator (model + reliability libraries).
- :mod:`.driver` -- GA / NSGA-II with the paper's settings, per-generation checkpoints,
  exact resume, progress and cancel hooks, hypervolume per generation.
- :mod:`.output` -- result JSON / CSV and the Figs. 9-10 style plots.

Pure library: no rclpy. The ROS optimiser node passes its own evaluator.
"""

from .driver import GenerationRecord, OptimisationResult, OptimiserSettings, hypervolume, optimise
from .evaluation import EvaluationSettings, InProcessEvaluator, evaluate_population
from .problems import MATCHING_TYPE2, QUANTITIES, REPORTED, TABLE3, ProblemError, ProblemSpec, RBDOProblem, problem_spec

__all__ = [
    "optimise", "OptimiserSettings", "OptimisationResult", "GenerationRecord", "hypervolume",
    "EvaluationSettings", "InProcessEvaluator", "evaluate_population",
    "TABLE3", "MATCHING_TYPE2", "QUANTITIES", "REPORTED", "ProblemSpec", "ProblemError", "RBDOProblem", "problem_spec",
]
