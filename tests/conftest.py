"""Suite-wide test set-up: nothing a test does with ROS 2 leaves this machine.

Any rclpy node created in the test process itself (not only in the processes that
``tests/ros`` starts, each test in its own private domain) discovers peers on the
loopback interface only, in a ROS domain picked for this test run, and logs to a
throw-away folder. See tests/ros/_rosutil.py for the domain choice.
"""

from __future__ import annotations

import os
import sys
import tempfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "ros"))
from _rosutil import private_domain_id  # noqa: E402


def pytest_configure(config) -> None:
    # deprecated in Jazzy and overridden by the range below; drop to avoid warnings
    os.environ.pop("ROS_LOCALHOST_ONLY", None)
    os.environ.pop("ROS_STATIC_PEERS", None)
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    # a private domain even when the shell has one (FLEXRBO_TEST_DOMAIN_ID pins it)
    os.environ["ROS_DOMAIN_ID"] = str(private_domain_id())
    os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="flexrbo-test-roslog-"))
    # checkpoints signed with a key of this test run, never the user's own
    os.environ["FLEXRBO_CHECKPOINT_KEY"] = os.path.join(tempfile.mkdtemp(prefix="flexrbo-test-key-"), "checkpoint.key")
