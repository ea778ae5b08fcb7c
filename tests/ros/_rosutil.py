"""Helpers for tests that run real ROS 2 processes over DDS, on this machine only.

Tests under ``tests/ros/`` import it as ``from _rosutil import ...`` (pytest puts this
folder on ``sys.path`` because it has a conftest.py and no ``__init__.py``); the
fixtures ``ros_domain``, ``ros_env`` and ``ros_procs`` in ``tests/ros/conftest.py``
wrap it.

Every process started here gets

- ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``: DDS discovery stays on the loopback
  interface, nothing leaves the machine;
- a private ``ROS_DOMAIN_ID`` in 2..101 (the range whose Fast DDS ports lie below
  Linux's ephemeral port range), chosen per test from the pid and a counter, skipping
  domains whose discovery port is already taken by another participant on this machine;
- ``RMW_IMPLEMENTATION=rmw_fastrtps_cpp`` and a throw-away ``ROS_LOG_DIR``.

Processes are started in their own session, read line by line in a thread, and
always stopped (SIGINT, then SIGKILL of the whole process group) by :meth:`RosProcess.stop`.
"""

from __future__ import annotations

import itertools
import os
import queue
import re
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from typing import Iterable, Mapping

#: the interpreter of the tests (``.venv/bin/python`` under ``make test``), used for
#: the child processes too, so they see the same ROS wheels and built interfaces
PYTHON = sys.executable

_DOMAIN_MIN, _DOMAIN_MAX = 2, 101
_counter = itertools.count()


def _domain_port_free(domain_id: int) -> bool:
    """True when participant 0's metatraffic unicast port of ``domain_id`` is free.

    Fast DDS (RTPS well-known ports): 7400 + 250 * domain + 10 + 2 * participant.
    A participant already running in that domain on this machine holds it.
    """
    port = 7400 + 250 * domain_id + 10
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            return False
    return True


def private_domain_id() -> int:
    """A ROS_DOMAIN_ID in 2..101 that no other participant here seems to use.

    Override with ``FLEXRBO_TEST_DOMAIN_ID`` (e.g. to debug with a fixed id).
    """
    fixed = os.environ.get("FLEXRBO_TEST_DOMAIN_ID")
    if fixed:
        return int(fixed)
    span = _DOMAIN_MAX - _DOMAIN_MIN + 1
    start = (os.getpid() * 7 + next(_counter) * 13) % span
    for k in range(span):
        d = _DOMAIN_MIN + (start + k) % span
        if _domain_port_free(d):
            return d
    return _DOMAIN_MIN + start


def ros_env(domain_id: int | None = None, log_dir: str | None = None,
            extra: Mapping[str, str] | None = None) -> dict[str, str]:
    """Environment for a ROS process that talks only to localhost, in a private domain."""
    env = dict(os.environ)
    # deprecated in Jazzy and overridden by the range below; drop to avoid warnings
    env.pop("ROS_LOCALHOST_ONLY", None)
    env.pop("ROS_STATIC_PEERS", None)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(private_domain_id() if domain_id is None else domain_id)
    env["RMW_IMPLEMENTATION"] = "rmw_fastrtps_cpp"
    env["ROS_LOG_DIR"] = log_dir or tempfile.mkdtemp(prefix="flexrbo-roslog-")
    env["PYTHONUNBUFFERED"] = "1"
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    if extra:
        env.update(extra)
    return env


class RosProcess:
    """A child process whose combined stdout/stderr is collected line by line."""

    def __init__(self, argv: list[str], env: Mapping[str, str], cwd: str | None = None,
                 name: str | None = None):
        self.argv = list(argv)
        self.name = name or os.path.basename(self.argv[-1])
        self.lines: list[str] = []
        self._queue: queue.Queue[str | None] = queue.Queue()
        self.proc = subprocess.Popen(
            self.argv, env=dict(env), cwd=cwd,
            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
            text=True, bufsize=1, start_new_session=True,
        )
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            line = line.rstrip("\n")
            self.lines.append(line)
            self._queue.put(line)
        self._queue.put(None)

    @property
    def output(self) -> str:
        return "\n".join(self.lines)

    def wait_for_line(self, pattern: str, timeout: float) -> re.Match[str]:
        """Block until a line matches ``pattern`` (regex); raise on timeout or exit."""
        rx = re.compile(pattern)
        for line in self.lines:
            m = rx.search(line)
            if m:
                return m
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"{self.name}: no line matching {pattern!r} within "
                                   f"{timeout:.0f} s; output so far:\n{self.output}")
            try:
                line = self._queue.get(timeout=left)
            except queue.Empty:
                continue
            if line is None:
                raise RuntimeError(f"{self.name} exited (code {self.proc.wait()}) before a "
                                   f"line matching {pattern!r}; output:\n{self.output}")
            m = rx.search(line)
            if m:
                return m

    def wait(self, timeout: float) -> int:
        """Wait for the process to exit by itself; kill it and raise on timeout."""
        try:
            code = self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.stop()
            raise TimeoutError(f"{self.name} did not exit within {timeout:.0f} s; "
                               f"output:\n{self.output}") from None
        self._reader.join(timeout=5)
        return code

    def stop(self, grace: float = 5.0) -> int | None:
        """SIGINT, then SIGKILL of the process group after ``grace`` seconds."""
        if self.proc.poll() is None:
            try:
                os.killpg(self.proc.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
            try:
                self.proc.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                pass
        # the group may hold children even when the leader has gone
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        try:
            self.proc.wait(timeout=grace)
        except subprocess.TimeoutExpired:
            pass
        self._reader.join(timeout=2)
        return self.proc.returncode


def start_python(script: str, args: Iterable[str] = (), *, env: Mapping[str, str],
                 cwd: str | None = None) -> RosProcess:
    """Start ``script`` (a path) with the tests' interpreter."""
    return RosProcess([PYTHON, script, *args], env=env, cwd=cwd,
                      name=os.path.basename(script))
