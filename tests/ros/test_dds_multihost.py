"""Several hosts (issue 15): the optimiser and two workers in three network namespaces
joined by a bridge, DDS over UDP only (``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``: namespaces
share /dev/shm, so Fast DDS's shared-memory transport would bypass their network), one
worker's host cut off mid-run: the run completes and equals the in-process run.

Needs root for ``ip netns`` (CI and the project's machine have it); skipped with the
reason where it is not permitted. The test makes every namespace, link and address
itself, inside its own namespaces only (a bridge namespace holds the bridge; nothing is
added to the machine's own network), and removes them all at the end."""

from __future__ import annotations

import json
import re
import os
import shutil
import subprocess
import time

import pytest

from _nodeutil import REPO, cli_argv, node_argv
from _rosutil import RosProcess
from test_optimiser_nodes import in_process, same_run

pytestmark = pytest.mark.slow

POP, GENS = 12, 16
#: private addresses of the test's own hosts, only inside the namespaces it makes
SUBNET = "10.231.77"


def _ip(*args: str, ns: str | None = None) -> None:
    cmd = (["ip", "netns", "exec", ns, "ip"] if ns else ["ip"]) + list(args)
    subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=30)


class Hosts:
    """``n`` namespaces ``<tag>-h<k>`` with veth links to a bridge in ``<tag>-br``."""

    def __init__(self, n: int):
        self.tag = f"fxr{os.getpid() % 100000}"
        self.bridge = f"{self.tag}-br"
        self.hosts = [f"{self.tag}-h{k}" for k in range(1, n + 1)]
        self.made: list[str] = []

    def __enter__(self) -> "Hosts":
        try:
            for ns in [self.bridge] + self.hosts:
                _ip("netns", "add", ns)
                self.made.append(ns)
            _ip("link", "add", "br0", "type", "bridge", ns=self.bridge)
            _ip("link", "set", "br0", "up", ns=self.bridge)
            for k, ns in enumerate(self.hosts, start=1):
                # both ends made in the bridge namespace, one moved into the host
                _ip("link", "add", f"p{k}", "type", "veth", "peer", "name", "eth0", ns=self.bridge)
                _ip("link", "set", "eth0", "netns", ns, ns=self.bridge)
                _ip("link", "set", f"p{k}", "master", "br0", ns=self.bridge)
                _ip("link", "set", f"p{k}", "up", ns=self.bridge)
                _ip("addr", "add", f"{SUBNET}.{k}/24", "dev", "eth0", ns=ns)
                _ip("link", "set", "eth0", "up", "multicast", "on", ns=ns)
                _ip("link", "set", "lo", "up", ns=ns)
                _ip("route", "add", "224.0.0.0/4", "dev", "eth0", ns=ns)  # DDS discovery multicast
        except (subprocess.CalledProcessError, FileNotFoundError, subprocess.TimeoutExpired) as exc:
            self.__exit__()
            detail = getattr(exc, "stderr", "") or exc
            pytest.skip(f"network namespaces not permitted here ({' '.join(getattr(exc, 'cmd', []) or [])}: "
                        f"{str(detail).strip()[:200]})")
        return self

    def cut(self, k: int) -> None:
        """Host k (1-based) loses its link: no goodbye, its packets stop."""
        _ip("link", "set", f"p{k}", "down", ns=self.bridge)

    def __exit__(self, *exc) -> None:
        for ns in reversed(self.made):
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=30)
        self.made = []


def _env(ros_env: dict) -> dict:
    env = dict(ros_env, FASTDDS_BUILTIN_TRANSPORTS="UDPv4", ROS_AUTOMATIC_DISCOVERY_RANGE="SUBNET")
    env.pop("ROS_STATIC_PEERS", None)
    return env


def test_three_hosts_one_cut_off_mid_run_completes_as_in_process(ros_env, tmp_path):
    if shutil.which("ip") is None:
        pytest.skip("no ip command (iproute2)")
    env = _env(ros_env)
    procs: list[RosProcess] = []

    def run(ns: str, argv: list[str], name: str) -> RosProcess:
        p = RosProcess(["ip", "netns", "exec", ns, *argv], env=env, cwd=REPO, name=name)
        procs.append(p)
        return p

    out = tmp_path / "multihost"
    with Hosts(3) as net:
        try:
            workers = [run(net.hosts[k], node_argv("reliability_node", f"reliability_{k}"), f"reliability_{k}")
                       for k in (1, 2)]
            for w in workers:
                w.wait_for_line(r"\]: serving ", timeout=60)
            opt = run(net.hosts[0], node_argv("optimiser_node", params={"straggler_min_wait": 1.0,
                                                                         "output_root": str(tmp_path)}), "optimiser")
            opt.wait_for_line(r"reliability servers \(2\)", timeout=90)  # both found across the bridge
            call = run(net.hosts[0], cli_argv("call", "optimise", "--problem", "II-d", "--population", str(POP),
                                              "--generations", str(GENS), "--out", str(out), "--no-plots", "--json"),
                       "call")
            opt.wait_for_line(r"batch \d+: 12 designs in [0-9.]+ s \(reliability_1 6, reliability_2 6\)", timeout=90)
            t_cut = time.monotonic()
            net.cut(3)  # reliability_2's host
            assert call.wait(timeout=120) == 0, call.output + opt.output
            took = time.monotonic() - t_cut
        finally:
            for p in reversed(procs):
                p.stop()
    print(f"three hosts, reliability_2's host cut off mid-run: the run finished {took:.1f} s later")
    # the pool counts reliability_2 lost, and every batch after that runs on the other host
    lost = next((k for k, line in enumerate(opt.lines) if "reliability_2 lost" in line), None)
    assert lost is not None, opt.output
    later = [line for line in opt.lines[lost + 1:] if re.search(r"\]: batch \d+: ", line)]
    assert later and all("(reliability_1 12)" in line for line in later), "\n".join(later)
    got = json.loads(call.output[call.output.index("{"):])
    same_run(got, in_process("II-d", POP, GENS))
    same_run(json.loads((out / "result.json").read_text()), got)
