"""Reliability-based optimisation of the manipulator (paper Sect. 3, Table 3, Eq. 28).

- :mod:`.problems` -- the eight Table 3 problems as pymoo problems (vectorised).
- :mod:`.evaluation` -- the default in-process evaluator (model + reliability libraries).
- :mod:`.settings` -- the optimiser's and the evaluation's settings, declared once.
- :mod:`.driver` -- GA / NSGA-II with the paper's settings, per-generation checkpoints,
  exact resume, progress and cancel hooks, hypervolume per generation.
- :mod:`.output` -- result JSON / CSV and the Figs. 9-10 style plots.
- :mod:`.run` -- an optimisation into a folder: the pipeline every front end calls.

Pure library: no rclpy. The ROS optimiser node passes its own evaluator.
"""

from flexrbo_ros.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "optimise": "driver", "OptimisationResult": "driver", "GenerationRecord": "driver", "hypervolume": "driver",
    "OptimiserSettings": "settings", "EvaluationSettings": "settings", "InProcessEvaluator": "evaluation",
    "evaluate_population": "evaluation", "TABLE3": "problems", "MATCHING_TYPE2": "problems", "QUANTITIES": "problems",
    "REPORTED": "problems", "ProblemSpec": "problems", "ProblemError": "problems", "RBDOProblem": "problems",
    "problem_spec": "problems", "Run": "run", "RunOutcome": "run",
}, ("checkpoint", "driver", "evaluation", "output", "problems", "run", "settings"))
