"""How this project's processes meet the ROS middleware: how they stop, and how a
refusal of the middleware reads.

SIGINT and SIGTERM raise KeyboardInterrupt in the main thread (:func:`install_stop_signals`),
instead of rclpy's own SIGINT handler (``SignalHandlerOptions.NO``): rclpy's handler shuts
the context down while callbacks may still be running, and a timer that publishes after
that fails with "publisher's context is invalid". Raising in the main thread instead stops
the spin loop first; the node is destroyed and rclpy shut down after it. It is installed
explicitly, because a process started in the background of a non-interactive shell
inherits SIGINT as ignored and Python then installs no handler of its own. The spin loops
wake at least every 0.2 s so that a signal is handled promptly (Python runs signal
handlers between bytecodes, not inside ``rcl_wait``).

An rcl error at init or node creation is one line (:func:`middleware_refusal`), naming the
security settings of the environment, their usual cause.
"""

from __future__ import annotations

import os
import signal


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def install_stop_signals() -> None:
    """SIGINT and SIGTERM raise KeyboardInterrupt in the main thread."""
    signal.signal(signal.SIGINT, _raise_interrupt)
    signal.signal(signal.SIGTERM, _raise_interrupt)


SECURITY_VARIABLES = ("ROS_SECURITY_ENABLE", "ROS_SECURITY_STRATEGY", "ROS_SECURITY_KEYSTORE",
                      "ROS_SECURITY_ENCLAVE_OVERRIDE")


def middleware_refusal(exc: Exception) -> str:
    """One line for an rcl error at init or node creation (rcl appends source locations
    and may span lines), naming the security settings of the environment, if any: they
    are the usual cause (the PyPI wheels' Fast DDS has no DDS Security, docs/security.md)."""
    import re

    text = "; ".join(line.strip() for line in str(exc).splitlines() if line.strip())
    text = re.sub(r",? at /\S+:\d+", "", text).strip()
    given = [f"{k}={os.environ[k]}" for k in SECURITY_VARIABLES if os.environ.get(k)]
    if given:
        unset = ("; ROS_SECURITY_KEYSTORE is not set" if os.environ.get("ROS_SECURITY_ENABLE", "").lower() == "true"
                 and not os.environ.get("ROS_SECURITY_KEYSTORE") else "")
        text += f" (security settings: {', '.join(given)}{unset}; see docs/security.md of flexrbo_ros)"
    return f"the ROS middleware refused to start: {text}"
