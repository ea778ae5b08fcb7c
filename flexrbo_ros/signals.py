"""SIGINT and SIGTERM as KeyboardInterrupt in the main thread: how the nodes and the
command line's ROS clients stop.

Used instead of rclpy's own SIGINT handler (``SignalHandlerOptions.NO``): rclpy's handler
shuts the context down while callbacks may still be running, and a timer that publishes
after that fails with "publisher's context is invalid". Raising in the main thread instead
stops the spin loop first; the node is destroyed and rclpy shut down after it. It is
installed explicitly, because a process started in the background of a non-interactive
shell inherits SIGINT as ignored and Python then installs no handler of its own. The spin
loops wake at least every 0.2 s so that a signal is handled promptly (Python runs signal
handlers between bytecodes, not inside ``rcl_wait``).
"""

from __future__ import annotations

import signal


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt


def install_stop_signals() -> None:
    """SIGINT and SIGTERM raise KeyboardInterrupt in the main thread."""
    signal.signal(signal.SIGINT, _raise_interrupt)
    signal.signal(signal.SIGTERM, _raise_interrupt)
