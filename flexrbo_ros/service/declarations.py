"""The suite's public interface, without ROS: its names and every option of its requests,
goals and nodes, each declared once (:mod:`flexrbo_ros.options`).

The library's settings declare what they share with the interface
(:data:`~flexrbo_ros.optimisation.evaluation.EVALUATION_OPTIONS`,
:data:`~flexrbo_ros.optimisation.driver.OPTIMISER_OPTIONS`); here they gain what a message
field needs (the ``unset`` value of a field left empty: ``""``, ``0``, ``-1``), and the
interface adds its own (output folders, limits, node settings). From these tables come the
flags of ``flexrbo call`` and ``flexrbo optimise``, the nodes' parameters with their
descriptors, ``config/flexrbo.yaml`` and the validation of every request
(:mod:`.queries`); the interfaces of ``msg_defs/`` are checked against them by a test.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from flexrbo_ros.model.parameters import MAX_HUB_INERTIA
from flexrbo_ros.model.quantities import QUANTITY_UNITS
from flexrbo_ros.optimisation.settings import EVALUATION_OPTIONS, OPTIMISER_OPTIONS
from flexrbo_ros.options import Option, OptionError, OptionSet, as_field, check_fields, option, options_of, yaml_lines

# ----------------------------------------------------------------------------- names
#: the namespace of the suite (REP 2001-style: one namespace per application)
NAMESPACE = "/flexrbo"
SIMULATOR = "simulator"
OPTIMISER = "optimiser"
#: the reliability workers are reliability_1, reliability_2, ... (one node name each)
RELIABILITY = "reliability"
EVALUATE_RELIABILITY = "evaluate_reliability"
EVALUATE_DESIGNS = "evaluate_designs"
OPTIMISE = "optimise"
#: the service type the optimiser finds reliability servers by
EVALUATE_DESIGNS_TYPE = "flexrbo_interfaces/srv/EvaluateDesigns"
#: largest value of the interfaces' uint32 fields
UINT32_MAX = 2**32 - 1

#: the Table 1 quantities an EvaluateDesigns request may ask for (Objectives fields)
QUANTITIES = tuple(QUANTITY_UNITS)

_E = EVALUATION_OPTIONS
_O = OPTIMISER_OPTIONS

# ----------------------------------------------------------------------------- requests
#: EvaluateReliability fields after ``design``, in the interface's order
RELIABILITY_REQUEST = OptionSet([
    replace(_E["method"], unset=""),
    replace(_E["samples"], default=0, unset=0, hi=UINT32_MAX),
    replace(_E["seed"], unset=-1),
    replace(_E["fidelity"], unset=""),
    replace(_E["uncertainty"], unset=""),
])

#: EvaluateDesigns fields after ``designs``, in the interface's order
DESIGNS_REQUEST = OptionSet([
    Option("compute_reliability", bool, False, "also compute the reliability and beta of each design (slower)"),
    *RELIABILITY_REQUEST,
    replace(_E["sigma_samples"], unset=0, hi=UINT32_MAX),
    replace(_E["sigma_seed"], unset=-1),
    Option("quantities", list, [], "what to compute, any of the Table 1 quantities; empty: all of them",
           choices=QUANTITIES),
    Option("skip_infeasible_reliability", bool, False, "with compute_reliability: skip designs that violate h1 "
           "or h2 (their reliability and beta are NaN, model_evaluations 0)"),
])

#: Optimise goal fields, in the interface's order; ``default`` is what a goal left empty
#: gets (the defaults of ``flexrbo optimise``)
OPTIMISE_GOAL = OptionSet([
    Option("problem", str, "", "Table 3 problem: I-a, I-b, I-c (GA), II-d, II-e, II-f, III-g, III-h (NSGA-II)"),
    Option("min_reliability", float, 0.0, "reliability bound R(l) of types I and III", lo=0.0, hi=1.0),
    replace(_O["population"], unset=0),
    replace(_O["generations"], unset=0, help=_O["generations"].help + "; with resume: the checkpoint's own"),
    replace(_O["seed"], unset=-1),
    replace(_E["method"], unset=""),
    replace(_E["fidelity"], unset=""),
    Option("output_dir", str, "", "folder of the result files, inside the optimiser's results root (output_root; a "
           "relative one is taken from it; empty: output_root/<problem>)"),
    Option("resume", bool, False, "continue from the checkpoint in output_dir, if there is one (generations more "
           "than the run had extends it)"),
    replace(_E["samples"], default=0, unset=0, hi=UINT32_MAX),
    replace(_E["seed"], name="reliability_seed", unset=-1),
    replace(_E["uncertainty"], unset=""),
    replace(_O["crossover_prob"], unset=0.0),
    Option("no_plots", bool, False, "do not write the PNG plots"),
])

# ----------------------------------------------------------------------------- nodes
MODEL_OPTIONS = OptionSet([
    Option("model_file", str, "", "YAML file of model parameters (as --params of the in-process commands); "
           "empty: the defaults", read_only=True),
    Option("model_overrides", list, [], "model parameter overrides group.name=value (as --set)", read_only=True),
])


@dataclass(frozen=True)
class ServiceDefaults:
    """What the empty fields of a request stand for, and the limits of one request: the
    reliability node's parameters of the same names. All are read-only (set at start-up,
    from a parameter file or ``--ros-args``): a default changed by one client would change
    what every other client that leaves the field empty gets, and the limits protect the
    server from its clients."""

    method: str = as_field(_E["method"], help="default reliability method of requests that name none", read_only=True)
    samples: int = as_field(_E["samples"], default=0, lo=0, hi=10**9, read_only=True,
                            help="default samples per design of mcs/lhs/is (0: the library's, 15000 for mcs/lhs, "
                                 "2000 for is)")
    seed: int = as_field(_E["seed"], help="default seed of the reliability samples", read_only=True)
    fidelity: str = as_field(_E["fidelity"], help="default model of the limit state: linear or nonlinear",
                             read_only=True)
    uncertainty: str = as_field(_E["uncertainty"], help="default uncertainty model: lumped or field", read_only=True)
    sigma_samples: int = as_field(_E["sigma_samples"], hi=10**9, help="default n_s, samples of sigma_omega1",
                                  read_only=True)
    sigma_seed: int = as_field(_E["sigma_seed"], help="default seed of the sigma_omega1 samples", read_only=True)
    max_samples: int = option(200_000, "most samples per design a request may ask for", lo=2, read_only=True)
    max_designs: int = option(5_000, "most designs in one EvaluateDesigns request", lo=1, read_only=True)
    max_total_samples: int = option(5_000_000, "most designs x samples (model runs) in one request; a nonlinear "
                                    "run counts 500 linear ones, a FORM analysis 50 runs", lo=2, read_only=True)
    max_request_seconds: float = option(60.0, "longest predicted computation of one request (from this node's "
                                        "model cost, measured at start-up); longer ones are refused, with the "
                                        "estimate", unit="s", lo=0.1, hi=86400.0, read_only=True)

    def __post_init__(self) -> None:
        check_fields(self)
        if self.samples == 1 or self.samples > self.max_samples:
            raise OptionError(f"samples must be 0 (library default) or 2..{self.max_samples}, got {self.samples!r}")
        if self.sigma_samples > self.max_samples:
            raise OptionError(f"sigma_samples must be an integer in 2..{self.max_samples}, got {self.sigma_samples!r}")


#: the reliability node's parameters
RELIABILITY_NODE = options_of(ServiceDefaults) + OptionSet([
    Option("max_concurrent", int, 2, "evaluations computed at the same time (threads); more requests wait, "
           "refusals never do", lo=1, hi=64, read_only=True),
    Option("model_threads", int, 1, "threads of each large model call of this process (1: several workers share "
           "the cores; raise it for a lone worker)", lo=1, hi=256, read_only=True),
]) + MODEL_OPTIONS

#: the optimiser node's parameters: the goal's fields for a headless run, then its own
OPTIMISER_NODE = OptionSet(replace(o, help="headless: " + o.help, read_only=True) for o in OPTIMISE_GOAL) + OptionSet([
    Option("output_root", str, "results", "results root: the only folder the optimiser writes into (goals' "
           "output_dir inside it; a relative root is the node's working directory's)", read_only=True),
    Option("chunks", int, 0, "chunks per generation (0: the servers found when a run starts); fixed for a run",
           lo=0, hi=10_000),
    Option("call_timeout", float, 120.0, "hard limit of one EvaluateDesigns call", unit="s", lo=0.1, hi=86400.0),
    Option("discovery_timeout", float, 30.0, "waiting for a reliability server", unit="s", lo=0.1, hi=86400.0),
    Option("max_attempts", int, 4, "failed attempts of one chunk before the run fails", lo=1, hi=100),
    Option("straggler_slack", float, 3.0, "a call slower than this x the median time per design ...", lo=1.0,
           hi=1000.0),
    Option("straggler_min_wait", float, 2.0, "... plus this gets a backup call on an idle server", unit="s",
           lo=0.0, hi=3600.0),
    Option("service_type", str, EVALUATE_DESIGNS_TYPE, "service type of the reliability servers", read_only=True),
    Option("server_namespace", str, "", "namespace of the reliability servers used (empty: this node's own; '/': "
           "every server of the graph)", read_only=True),
]) + MODEL_OPTIONS

#: the simulator node's parameters
SIMULATOR_NODE = OptionSet([
    Option("real_time_factor", float, 1.0, "simulated seconds per wall-clock second", lo=1e-3, hi=100.0),
    Option("update_rate", float, 50.0, "timer rate at which the simulation catches up with the wall clock", unit="Hz",
           lo=1.0, hi=1000.0, read_only=True),
    # about 14 steps per period of omega_1 ~ 450 rad/s: delta within 0.05 % of dt = 2.5e-4 s
    Option("dt", float, 1e-3, "integration step (rounded so that whole steps fill a run)", unit="s", lo=1e-5,
           hi=1e-2, read_only=True),
    Option("publish_every", int, 10, "publish a sample every this many steps", lo=1, hi=10**6),
    Option("repeat", bool, True, "start the next run of the manoeuvre when one ends"),
    Option("random_parameters", bool, False, "draw the uncertain inputs at random for each run (seeded)"),
    Option("seed", int, 0, "seed of the per-run draws (run k uses [seed, k])", lo=0, hi=_E["seed"].hi),
    replace(_E["uncertainty"], help="model of the drawn inputs: lumped or field"),
    Option("torque_timeout", float, 0.5, "simulation time a torque command stays applied", unit="s", lo=0.0,
           hi=3600.0),
    Option("max_torque_command", float, 10.0, "torque commands are clipped to +- this (the default manoeuvre's "
           "peak torque is about 1 N m)", unit="N m", lo=1e-9, hi=1e6),
    Option("design.hub_inertia", float, 2e-5, "I_m1 of the simulated link (applies from the next run)",
           unit="kg m^2", lo=1e-9, hi=MAX_HUB_INERTIA),
    Option("design.thickness", float, 0.002, "h (applies from the next run)", unit="m", lo=1e-6, hi=1.0),
    Option("design.width", float, 0.028, "b (applies from the next run)", unit="m", lo=1e-6, hi=1.0),
    Option("frame_id", str, "base_link", "base frame of tip_position and link_marker", read_only=True),
    Option("marker_deflection_scale", float, 1.0, "display magnification of the deflection in link_marker",
           lo=0.0, hi=1e4),
    Option("marker_points_per_element", int, 8, "points per finite element in link_marker", lo=1, hi=100,
           read_only=True),
]) + MODEL_OPTIONS


# ----------------------------------------------------------------------------- config/flexrbo.yaml
_CONFIG_HEAD = """\
# Parameters of the flexrbo_ros node suite (ROS 2 parameter file). Every value here is
# the node's built-in default: edit a copy to change the suite.
#
#   ros2 launch flexrbo_ros flexrbo.launch.py config:=/path/to/flexrbo.yaml workers:=2
#   ros2 run flexrbo_ros reliability_node --ros-args --params-file config/flexrbo.yaml
#   flexrbo up --config config/flexrbo.yaml
#
# The section /flexrbo/reliability applies to every reliability worker (reliability_1,
# reliability_2, ...): the launch file and `flexrbo up` pass it to each. Units are SI.
# Parameters marked read-only are set at start (from this file or -p); `ros2 param set`
# refuses them.
#
# Generated from flexrbo_ros/service/declarations.py (the one declaration of every
# parameter): python -m flexrbo_ros.service.declarations > config/flexrbo.yaml

# Model parameters shared by every node (they must agree, or the optimiser's limits and
# the servers' answers describe different manipulators).
/**:
  ros__parameters:
"""

#: node section of the parameter file -> its parameters (the model ones are shared, above)
CONFIG_SECTIONS = {f"{NAMESPACE}/{SIMULATOR}": SIMULATOR_NODE, f"{NAMESPACE}/{RELIABILITY}": RELIABILITY_NODE,
                   f"{NAMESPACE}/{OPTIMISER}": OPTIMISER_NODE}


def parameter_file() -> str:
    """The text of ``config/flexrbo.yaml``: every node parameter with its default."""
    shared = MODEL_OPTIONS.names
    lines = _CONFIG_HEAD.splitlines()
    # an empty string array cannot be written as []: rcl reads it as a byte array
    lines += [line if not line.lstrip().startswith("model_overrides:") else
              "    # model_overrides: [\"manoeuvre.angle=0.8\"]  # " + line.split("#", 1)[1].strip()
              for line in yaml_lines(MODEL_OPTIONS)]
    for section, options in CONFIG_SECTIONS.items():
        lines += ["", f"{section}:", "  ros__parameters:"]
        lines += yaml_lines(o for o in options if o.name not in shared)
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    print(parameter_file(), end="")
