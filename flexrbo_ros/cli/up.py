"""``flexrbo up``: start the node suite; Ctrl-C (SIGINT) stops every process it started.

Starts, as separate processes in the namespace ``/flexrbo``: ``simulator``,
``reliability_1`` ... ``reliability_N`` (``--workers N``) and ``optimiser``; prefixes their
output with their names; waits until each is serving; then runs until SIGINT or SIGTERM,
when it sends SIGINT to each process, waits for them to stop cleanly and kills whatever
is left. A node that exits meanwhile is reported and the others keep running (as with
``ros2 launch``); the exit status is 1 if any node ended other than by the stop. Children also receive SIGTERM if ``flexrbo up`` itself dies.

Full-ROS equivalent: ``ros2 launch flexrbo_ros flexrbo.launch.py workers:=N`` (the launch
file and ``config/flexrbo.yaml`` are installed with the package).

DDS discovery stays on this machine (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``) unless
the environment sets a range; set ``ROS_DOMAIN_ID`` (or ``--domain-id``) to keep
separate suites apart. Workers on other machines join by running ``reliability_node``
with the same domain id and a discovery range that reaches them.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Callable, Sequence

READY = {
    "simulator": r"\]: simulating run",
    "reliability": r"\]: serving ",
    "optimiser": r"\]: action server .* ready",
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--workers", type=int, default=2, metavar="N", help="reliability servers (default 2)")
    parser.add_argument("--no-simulator", action="store_true", help="do not start the simulator")
    parser.add_argument("--no-optimiser", action="store_true", help="do not start the optimiser")
    parser.add_argument("--domain-id", type=int, default=None, metavar="D",
                        help="ROS_DOMAIN_ID of the suite (default: the environment's, else 0)")
    parser.add_argument("--config", metavar="FILE", default=None,
                        help="ROS parameter file for every node (e.g. config/flexrbo.yaml)")
    parser.add_argument("--params", metavar="FILE", default="", help="YAML of model parameters for every node "
                        "(as --params of the in-process commands)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="GROUP.NAME=VALUE",
                        help="model parameter override for every node (repeatable)")
    parser.add_argument("--quiet", action="store_true", help="do not echo the nodes' output")


# ----------------------------------------------------------------------------- processes
def _die_with_parent() -> None:  # pragma: no cover - runs in the child
    os.setsid()
    try:
        import ctypes

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except Exception:
        pass


def free_domain_id(lo: int = 2, hi: int = 101) -> int:
    """A ROS_DOMAIN_ID whose Fast DDS discovery port nobody here holds (as the tests pick)."""
    start = (os.getpid() * 7 + int(time.time())) % (hi - lo + 1)
    for k in range(hi - lo + 1):
        d = lo + (start + k) % (hi - lo + 1)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            try:
                s.bind(("127.0.0.1", 7400 + 250 * d + 10))
            except OSError:
                continue
        return d
    return lo + start


@dataclass
class NodeProcess:
    """One node of the suite as a child process."""

    name: str  #: node name (reliability_2)
    argv: list[str]
    ready_pattern: str
    proc: subprocess.Popen | None = None
    lines: list[str] = field(default_factory=list)
    ready: threading.Event = field(default_factory=threading.Event)
    exited: threading.Event = field(default_factory=threading.Event)


class Suite:
    """The suite's processes: start them, wait until they serve, stop them cleanly."""

    def __init__(self, workers: int = 2, *, simulator: bool = True, optimiser: bool = True,
                 env: dict | None = None, ros_args: Sequence[str] = (), node_args: dict | None = None,
                 echo: Callable[[str], None] | None = None, python: str | None = None):
        from flexrbo_ros.client.suite import local_discovery_default

        if workers < 0 or workers > 64:
            raise ValueError(f"--workers must be in 0..64, got {workers}")
        self.env = local_discovery_default(dict(os.environ if env is None else env))
        self.env.setdefault("PYTHONUNBUFFERED", "1")
        self.echo = echo
        py = python or sys.executable
        extra = list(ros_args)
        node_args = node_args or {}
        self.nodes: list[NodeProcess] = []
        if simulator:
            self.nodes.append(self._spec(py, "simulator", "simulator_node", READY["simulator"], extra,
                                         node_args.get("simulator", [])))
        for k in range(1, workers + 1):
            self.nodes.append(self._spec(py, f"reliability_{k}", "reliability_node", READY["reliability"],
                                         extra, node_args.get("reliability", []), rename=True))
        if optimiser:
            self.nodes.append(self._spec(py, "optimiser", "optimiser_node", READY["optimiser"], extra,
                                         node_args.get("optimiser", [])))
        self._stopped = False

    @staticmethod
    def _spec(py, name, module, ready, extra, own, rename=False) -> NodeProcess:
        argv = [py, "-m", f"flexrbo_ros.nodes.{module}", "--ros-args"]
        if rename:
            argv += ["-r", f"__node:={name}"]
        argv += list(extra) + list(own)
        return NodeProcess(name, argv, ready)

    def _read(self, n: NodeProcess) -> None:
        rx = re.compile(n.ready_pattern)
        assert n.proc is not None and n.proc.stdout is not None
        for line in n.proc.stdout:
            line = line.rstrip("\n")
            n.lines.append(line)
            if len(n.lines) > 2000:
                del n.lines[:1000]
            if not n.ready.is_set() and rx.search(line):
                n.ready.set()
            if self.echo is not None:
                self.echo(f"[{n.name}] {line}")
        n.exited.set()

    def start(self, timeout: float = 90.0) -> None:
        """Start every node and wait until each serves; on failure stop all and raise."""
        for n in self.nodes:
            n.proc = subprocess.Popen(n.argv, env=self.env, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                      stderr=subprocess.STDOUT, text=True, bufsize=1, preexec_fn=_die_with_parent)
            threading.Thread(target=self._read, args=(n,), daemon=True, name=f"read-{n.name}").start()
        deadline = time.monotonic() + timeout
        for n in self.nodes:
            while not n.ready.wait(0.1):
                if n.exited.is_set() or (n.proc.poll() is not None and not n.ready.is_set()):
                    n.exited.wait(1.0)
                    self.stop()
                    tail = "\n".join(n.lines[-15:])
                    raise RuntimeError(f"{n.name} exited (status {n.proc.returncode}) before serving:\n{tail}")
                if time.monotonic() > deadline:
                    self.stop()
                    raise RuntimeError(f"{n.name} did not start serving within {timeout:g} s")

    def wait_for_line(self, name: str, pattern: str, timeout: float) -> bool:
        """Wait until node ``name`` printed a line matching ``pattern`` (regex)."""
        rx = re.compile(pattern)
        n = self.node(name)
        deadline = time.monotonic() + timeout
        seen = 0
        while time.monotonic() < deadline:
            lines = list(n.lines)
            if any(rx.search(line) for line in lines[seen:]):
                return True
            seen = max(0, len(lines) - 1)
            if n.exited.is_set():
                return False
            time.sleep(0.05)
        return False

    def wait_for_discovery(self, timeout: float = 15.0) -> bool:
        """Wait until the optimiser has found every reliability worker of the suite."""
        workers = sum(1 for n in self.nodes if n.name.startswith("reliability_"))
        if not workers or not any(n.name == "optimiser" for n in self.nodes):
            return True
        return self.wait_for_line("optimiser", rf"reliability servers \({workers}\)", timeout)

    def alive(self) -> list[str]:
        return [n.name for n in self.nodes if n.proc is not None and n.proc.poll() is None]

    def node(self, name: str) -> NodeProcess:
        return next(n for n in self.nodes if n.name == name)

    def stop(self, grace: float = 10.0) -> dict[str, int | None]:
        """SIGINT to every node, wait ``grace`` seconds, SIGKILL what is left."""
        if self._stopped:
            return {n.name: (n.proc.returncode if n.proc else None) for n in self.nodes}
        self._stopped = True
        started = [n for n in self.nodes if n.proc is not None]
        for n in started:
            if n.proc.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(n.proc.pid, signal.SIGINT)
        deadline = time.monotonic() + grace
        for n in started:
            with contextlib.suppress(subprocess.TimeoutExpired):
                n.proc.wait(timeout=max(0.1, deadline - time.monotonic()))
        for n in started:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(n.proc.pid, signal.SIGKILL)  # stragglers, and anything they started
            with contextlib.suppress(subprocess.TimeoutExpired):
                n.proc.wait(timeout=5)
            n.exited.wait(2.0)
        return {n.name: n.proc.returncode if n.proc else None for n in self.nodes}

    def __enter__(self) -> "Suite":
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.stop()


def worker_config(path: str, workers: int, folder: str) -> str:
    """A copy of the ROS parameter file ``path`` in which the section ``/flexrbo/reliability``
    also applies to ``/flexrbo/reliability_1`` ... ``_<workers>`` (unless they have their
    own), as the launch file does."""
    import copy

    import yaml

    with open(path, encoding="utf-8") as f:
        data = yaml.safe_load(f) or {}
    if not isinstance(data, dict):
        raise ValueError(f"{path} is not a ROS parameter file (a mapping of node names)")
    section = data.get("/flexrbo/reliability")
    if section is not None:
        for k in range(1, workers + 1):
            data.setdefault(f"/flexrbo/reliability_{k}", copy.deepcopy(section))  # no YAML aliases: rcl refuses them
    out = os.path.join(folder, "flexrbo-params.yaml")
    with open(out, "w", encoding="utf-8") as f:
        yaml.safe_dump(data, f, sort_keys=False)
    return out


def model_ros_args(params_file: str, overrides: Sequence[str]) -> list[str]:
    """``-p`` arguments for the model parameters of every node."""
    out = []
    if params_file:
        out += ["-p", f"model_file:={os.path.abspath(params_file)}"]
    if overrides:
        for item in overrides:
            if "=" not in item or "'" in item:
                raise ValueError(f"--set expects GROUP.NAME=VALUE, got {item!r}")
        out += ["-p", "model_overrides:=[" + ", ".join(f"'{o}'" for o in overrides) + "]"]
    return out


def _ros_args(args: argparse.Namespace, env: dict) -> list[str]:
    """The ``--ros-args`` of every node: the parameter file, then the model parameters
    (the last value wins); bad model parameters are refused here, once."""
    from flexrbo_ros.cli.common import CLIError, model_parameters

    if args.domain_id is not None:
        if not 0 <= args.domain_id <= 232:
            raise CLIError("--domain-id must be in 0..232")
        env["ROS_DOMAIN_ID"] = str(args.domain_id)
    ros_args: list[str] = []
    if args.config:
        import tempfile

        if not os.path.isfile(args.config):
            raise CLIError(f"no such parameter file: {args.config}")
        ros_args += ["--params-file", worker_config(args.config, args.workers, tempfile.mkdtemp(prefix="flexrbo-up-"))]
    if args.params or args.overrides:  # the nodes read them the same way
        model_parameters(args)
    if args.workers == 0 and args.no_simulator and args.no_optimiser:
        raise CLIError("nothing to start: --workers 0 with --no-simulator and --no-optimiser")
    return ros_args + model_ros_args(args.params, args.overrides)


def _supervise(suite: Suite, stop: threading.Event, echo: Callable[[str], None]) -> None:
    """Like ros2 launch: a node that exits is reported and the others keep running (the
    optimiser retries a vanished worker's share elsewhere), until ``stop`` or every node
    has exited."""
    reported: set[str] = set()
    while not stop.wait(0.5):
        for n in suite.nodes:
            if n.proc.poll() is not None and n.name not in reported:
                reported.add(n.name)
                echo(f"flexrbo up: {n.name} exited (status {n.proc.returncode}); the others keep running")
        if len(reported) == len(suite.nodes):
            echo("flexrbo up: every node has exited")
            return


def run(args: argparse.Namespace) -> int:
    env = dict(os.environ)
    ros_args = _ros_args(args, env)
    out_lock = threading.Lock()

    def echo(line: str) -> None:
        with out_lock:
            print(line, flush=True)

    suite = Suite(args.workers, simulator=not args.no_simulator, optimiser=not args.no_optimiser, env=env,
                  ros_args=ros_args, echo=None if args.quiet else echo)
    stop = threading.Event()
    old = {s: signal.signal(s, lambda signum, frame: stop.set()) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        try:
            suite.start()
        except RuntimeError as exc:
            print(f"flexrbo: error: {exc}", file=sys.stderr)
            return 1
        suite.wait_for_discovery()
        echo(f"flexrbo up: {', '.join(n.name for n in suite.nodes)} serving in /flexrbo, ROS domain "
             f"{suite.env.get('ROS_DOMAIN_ID', '0')}, discovery {suite.env.get('ROS_AUTOMATIC_DISCOVERY_RANGE')}; "
             f"Ctrl-C stops them")
        _supervise(suite, stop, echo)
        codes = suite.stop()
    finally:
        for s, h in old.items():
            signal.signal(s, h)
    bad = {k: v for k, v in codes.items() if v not in (0, None, -signal.SIGINT)}
    echo("flexrbo up: stopped " + ", ".join(f"{k} ({v})" for k, v in codes.items()))
    return 0 if not bad and stop.is_set() else 1
