"""Fixtures for tests that run ROS 2 processes over DDS (see _rosutil.py)."""

from __future__ import annotations

import os

import pytest

from _rosutil import RosProcess, private_domain_id, ros_env as _ros_env, start_python

HERE = os.path.dirname(os.path.abspath(__file__))


@pytest.fixture
def ros_domain() -> int:
    """A private ROS_DOMAIN_ID for this test."""
    return private_domain_id()


@pytest.fixture
def ros_env(ros_domain, tmp_path) -> dict[str, str]:
    """Environment for child processes: localhost-only discovery, private domain."""
    return _ros_env(ros_domain, log_dir=str(tmp_path / "ros_log"))


@pytest.fixture
def ros_procs():
    """Start processes with ``ros_procs(script, *args, env=...)``; all are stopped
    (SIGINT, then SIGKILL of their process groups) when the test ends."""
    started: list[RosProcess] = []

    def start(script: str, *args: str, env, cwd: str | None = None) -> RosProcess:
        p = start_python(script, args, env=env, cwd=cwd)
        started.append(p)
        return p

    yield start
    for p in reversed(started):
        p.stop()
