"""The client library of a running suite: :class:`SuiteClient` sends requests and goals
and turns the answers into the JSON records of the in-process commands (``flexrbo call``,
``flexrbo demo``, the tests and the benches use it)."""

from .suite import NoAnswer, Refused, SuiteClient, check_namespace, local_discovery_default

__all__ = ["SuiteClient", "NoAnswer", "Refused", "check_namespace", "local_discovery_default"]
