"""The service layer: what the suite's front ends ask and answer, without ROS.

The ROS nodes, the ``flexrbo`` command and the client library are thin adapters over it:

- :mod:`.declarations` -- the suite's names and every option of its requests, goals and
  nodes, declared once;
- :mod:`.queries` -- requests and goals validated into queries (:class:`RequestError`);
- :mod:`.evaluate` -- the library calls that answer a query;
- :mod:`.answers` -- library results as message fields, and message fields as the JSON
  records of the in-process commands;
- :mod:`.messages` -- message objects from and to plain dicts.

No rclpy: everything here is tested without a ROS graph.
"""

from flexrbo_ros.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "OBJECTIVE_FIELDS": "answers", "design_fields": "answers", "design_of": "answers",
    "objectives_fields": "answers", "objectives_record": "answers", "quantities_of": "answers",
    "refusal_reliability_fields": "answers", "reliability_fields": "answers", "reliability_record": "answers",
    "solution_fields": "answers", "values_fields": "answers", "DESIGNS_REQUEST": "declarations",
    "NAMESPACE": "declarations", "OPTIMISE_GOAL": "declarations", "OPTIMISER_NODE": "declarations",
    "QUANTITIES": "declarations", "RELIABILITY_NODE": "declarations", "RELIABILITY_REQUEST": "declarations",
    "SIMULATOR_NODE": "declarations", "ServiceDefaults": "declarations", "FORM_RUNS": "queries",
    "NONLINEAR_COST": "queries", "DesignsQuery": "queries", "OptimiseJob": "queries",
    "ReliabilityQuery": "queries", "RequestError": "queries", "check_designs": "queries",
    "default_output_dir": "queries", "designs_query": "queries", "optimise_job": "queries",
    "reliability_query": "queries", "fill": "messages", "to_dict": "messages",
}, ("answers", "declarations", "evaluate", "messages", "queries"))
