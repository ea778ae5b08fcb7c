"""``flexrbo up`` starts the suite and SIGINT stops every process it started; ``flexrbo
demo`` runs end to end (here on a tiny problem) and stops everything too."""

from __future__ import annotations

import json
import os
import signal

from _nodeutil import cli_argv, nodes  # noqa: F401  (nodes is a fixture)


def suite_processes(domain: str) -> list[int]:
    """Pids of node processes running in ROS domain ``domain`` (ours alone: it is private)."""
    out = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/cmdline", "rb") as f:
                cmd = f.read().decode(errors="replace")
            if "flexrbo_ros.nodes." not in cmd:
                continue
            with open(f"/proc/{pid}/environ", "rb") as f:
                env = f.read().split(b"\0")
        except OSError:
            continue
        if f"ROS_DOMAIN_ID={domain}".encode() in env:
            out.append(int(pid))
    return out


def test_up_starts_the_suite_and_sigint_stops_it(ros_env, nodes, tmp_path):
    # the workers take requests of minutes here (below: what stops while one runs)
    config = tmp_path / "long.yaml"
    config.write_text("/flexrbo/reliability:\n  ros__parameters:\n    max_request_seconds: 3600.0\n")
    up = nodes.run(cli_argv("up", "--workers", "2", "--config", str(config)), env=ros_env, name="up")
    up.wait_for_line(r"flexrbo up: simulator, reliability_1, reliability_2, optimiser serving", timeout=90)
    assert len(suite_processes(ros_env["ROS_DOMAIN_ID"])) == 4
    echo = nodes.run(cli_argv("echo", "joint_states", "--count", "1", "--json"), env=ros_env, name="echo")
    assert echo.wait(timeout=60) == 0, echo.output
    assert json.loads(echo.lines[-1])["name"] == ["hub_joint"]
    call = nodes.run(cli_argv("call", "designs", "--design", "2e-5", "0.002", "0.028", "--server", "reliability_2"),
                     env=ros_env, name="call")
    assert call.wait(timeout=60) == 0, call.output
    # refused by the node: with --json, the refusal as JSON on stdout too (status 1)
    bad = nodes.run(cli_argv("call", "reliability", "--design", "2e-5", "0", "0.028", "--json"), env=ros_env,
                    name="bad")
    assert bad.wait(timeout=60) == 1, bad.output
    got = json.loads(bad.output[bad.output.index("{"):])
    assert got["success"] is False and "thickness" in got["message"] and "refused" in bad.output
    # refused before sending: a count the message field would wrap (uint32), one line, status 2
    big = nodes.run(cli_argv("call", "reliability", "--design", "2e-5", "0.002", "0.028", "--method", "mcs",
                             "--samples", str(2**32 + 100)), env=ros_env, name="big")
    assert big.wait(timeout=60) == 2 and "--samples: must be 0 (the default) or between 2 and" in big.output, big.output
    # --namespace is honoured: no server there
    other = nodes.run(cli_argv("call", "reliability", "--design", "2e-5", "0.002", "0.028", "--namespace", "/nosuch",
                               "--timeout", "2"), env=ros_env, name="other")
    assert other.wait(timeout=60) == 3 and "no reliability server" in other.output, other.output
    # A request that takes minutes (25 designs x 200,000 LHS samples): the waits below
    # would run out on the old behaviour (a client that ignored Ctrl-C until the answer
    # came, nodes that held their exit until it was computed, a client that waited for
    # its 300 s timeout after its server had gone); they are liveness bounds, not timings.
    def long_call(server: str, name: str):
        designs = [a for k in range(25) for a in ("--design", "2e-5", f"{0.002 + 1e-6 * k:.6f}", "0.028")]
        return nodes.run(cli_argv("call", "designs", *designs, "--reliability", "--method", "lhs", "--samples",
                                  "200000", "--server", server), env=ros_env, name=name)

    waiting = long_call("reliability_1", "waiting")
    up.wait_for_line(r"reliability_1.*evaluate_designs: started 25 design", timeout=60)
    os.killpg(waiting.proc.pid, signal.SIGINT)  # Ctrl-C while the answer is awaited
    assert waiting.wait(timeout=30) == 130, waiting.output
    # stopping the suite while both workers compute: every node exits 0, without a traceback
    busy = long_call("reliability_2", "busy")
    up.wait_for_line(r"reliability_2.*evaluate_designs: started 25 design", timeout=60)
    os.killpg(up.proc.pid, signal.SIGINT)
    assert up.wait(timeout=60) == 0, up.output
    assert "stopped simulator (0), reliability_1 (0), reliability_2 (0), optimiser (0)" in up.output
    assert "Traceback" not in up.output and "InvalidHandle" not in up.output, up.output
    assert suite_processes(ros_env["ROS_DOMAIN_ID"]) == []
    # the client whose server went away says so (status 3), long before its timeout
    assert busy.wait(timeout=60) == 3 and "is gone" in busy.output, busy.output


def test_up_keeps_the_others_running_when_a_worker_dies(ros_env, nodes):
    up = nodes.run(cli_argv("up", "--workers", "2", "--no-simulator", "--no-optimiser"), env=ros_env, name="up")
    up.wait_for_line(r"flexrbo up: reliability_1, reliability_2 serving", timeout=90)
    pids = suite_processes(ros_env["ROS_DOMAIN_ID"])
    victim = next(p for p in pids if "reliability_2" in open(f"/proc/{p}/cmdline", "rb").read().decode(errors="replace"))
    os.kill(victim, signal.SIGKILL)
    up.wait_for_line(r"reliability_2 exited \(status -9\); the others keep running", timeout=30)
    call = nodes.run(cli_argv("call", "designs", "--design", "2e-5", "0.002", "0.028", "--server", "reliability_1"),
                     env=ros_env, name="call")
    assert call.wait(timeout=60) == 0, call.output
    os.killpg(up.proc.pid, signal.SIGINT)
    assert up.wait(timeout=30) == 1, up.output  # a node ended other than by the stop
    assert "reliability_1 (0)" in up.output and suite_processes(ros_env["ROS_DOMAIN_ID"]) == []


def test_demo_runs_end_to_end_and_stops_everything(ros_env, nodes, tmp_path):
    out = tmp_path / "demo"
    demo = nodes.run(cli_argv("demo", "--population", "8", "--generations", "3", "--out", str(out),
                              "--domain-id", ros_env["ROS_DOMAIN_ID"]), env=ros_env, name="demo")
    assert demo.wait(timeout=180) == 0, demo.output
    text = demo.output
    assert "reliability_1" in text and "reliability_2" in text and "Pareto front" in text
    assert "stopped: simulator (0), reliability_1 (0), reliability_2 (0), optimiser (0)" in text
    for name in ("result.json", "solutions.csv", "front.png", "hypervolume.png"):
        assert (out / name).exists(), name
    assert json.loads((out / "result.json").read_text())["evaluations"] == 24
    assert suite_processes(ros_env["ROS_DOMAIN_ID"]) == []
