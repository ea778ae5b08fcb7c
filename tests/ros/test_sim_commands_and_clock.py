"""The simulator under what a peer can send it (issue 15, item 4): torque commands that
drive a stable design to divergence restart the run and keep being obeyed (they had
locked it at rest after three divergences), a design that diverges by itself is still
held at rest, and ``use_sim_time`` without /clock is said, not silent (tip_state had
gone to 0 Hz without a word).

The first two tests are the simulator's logic without ROS, checked against the
integrator stepped by hand under feed-forward + commanded torque; the others drive the
node over DDS with real torque commands and a real /clock."""

from __future__ import annotations

import time

import numpy as np

from _nodeutil import RosClient, nodes  # noqa: F401  (nodes is a fixture)

from flexrbo_ros.model import manoeuvre as mv
from flexrbo_ros.model.dynamics import build_system
from flexrbo_ros.model.nonlinear_response import MidpointIntegrator
from flexrbo_ros.model.parameters import Design, ManipulatorParameters
from flexrbo_ros.nodes.sim_core import MAX_DIVERGED_RUNS, SimulatorCore, SimulatorSettings, run_grid

DT = 1e-3
PARAMS = ManipulatorParameters()  # T = 1 s slew + 0.5 s rest: 10 N m diverges inside the run (~1.1 s)
COMMAND = 10.0  # [N m] the default max_torque_command: inside the clip
UNSTABLE = Design(2e-5, 1e-5, 0.028)  # h = 10 um: diverges within 2 ms of every run by itself


def _stream(core: SimulatorCore, torque: float, seconds: float, rate: float = 50.0) -> list:
    """A controller publishing ``torque`` at ``rate`` Hz for ``seconds`` of simulation."""
    out = []
    for _ in range(int(round(seconds * rate))):
        core.command(torque)
        out += core.advance(1.0 / rate)
    return out


def _feed_forward(design: Design) -> np.ndarray:
    """The run's feed-forward torque at the step mid-points (n,) [N m] (D7)."""
    system = build_system(design.to_array()[None], PARAMS)
    n, dt, t = run_grid(PARAMS, DT)
    return mv.torque(PARAMS.manoeuvre, t[:-1] + 0.5 * dt, system.torque_scale)[0]


def _by_hand(design: Design, torques: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hub angle and tip deflection (steps+1,) of a run from rest under the hub torques
    ``torques`` (steps,) [N m], stepped with the library's implicit-midpoint integrator."""
    system = build_system(design.to_array()[None], PARAMS)
    integ = MidpointIntegrator(system, run_grid(PARAMS, DT)[1])
    q, v = integ.zeros()
    tip = system.matrices.mesh.tip_index
    phi, u = [0.0], [0.0]
    for tau in torques:
        q, v = integ.step(q, v, np.array([tau]))
        phi.append(float(q[0, 0]))
        u.append(float(q[0, tip]))
    return np.array(phi), np.array(u)


def test_commands_that_drive_a_stable_design_to_divergence_restart_it_and_keep_working():
    core = SimulatorCore(SimulatorSettings(params=PARAMS, dt=DT, repeat=False, publish_every=1))
    samples = _stream(core, COMMAND, 6.0)
    diverged = [e for e in core.events if "diverged" in e]
    # before the fix: halted after the 3rd divergence (3.3 s), every later command ignored
    assert len(diverged) >= 4 and not core.halted, core.events
    assert all("commanded torque drove it" in e for e in diverged), diverged
    # the last run, begun from rest after a divergence, follows the commands: each step's
    # torque is the feed-forward torque plus the command (or nothing, in the moment
    # between the restart and the controller's next message), and the state is exactly
    # the integrator's stepped by hand under those torques
    last = [s for s in samples if s.run == core.run.index]
    assert last[0].time_from_start == 0.0 and last[0].hub_rate == 0.0 and len(last) > 100
    k = [int(round(s.time_from_start / core.run.dt)) for s in last]
    assert k == list(range(len(last)))
    applied = np.array([s.torque for s in last[1:]])
    commanded = applied - _feed_forward(core.run.design)[:len(applied)]
    assert np.all((commanded == 0.0) | (np.abs(commanded - COMMAND) < 1e-12))
    assert np.mean(commanded != 0.0) > 0.9, np.mean(commanded != 0.0)
    phi, u = _by_hand(core.run.design, applied)
    assert np.array_equal([s.tip_deflection for s in last], u)
    assert np.allclose([s.hub_angle - last[0].hub_angle for s in last], phi, rtol=0, atol=1e-9)


def test_a_design_that_diverges_by_itself_is_still_held_while_commands_stream():
    core = SimulatorCore(SimulatorSettings(params=PARAMS, dt=DT, design=UNSTABLE))
    _stream(core, 0.5, 2.0)
    assert core.halted and len([e for e in core.events if "diverged at" in e]) == MAX_DIVERGED_RUNS
    assert "holding the link at rest" in core.events[-1]
    runs = core.run_count
    held = _stream(core, 0.5, 1.0)
    assert core.run_count == runs and all(s.hub_rate == 0.0 and s.torque == 0.0 for s in held)


def _effort_log(c: RosClient):
    from sensor_msgs.msg import JointState

    got: list[tuple[float, float]] = []  # (wall time, effort)
    c.node.create_subscription(JointState, "/flexrbo/joint_states",
                               lambda m: got.append((time.monotonic(), float(m.effort[0]))), 200)
    return got


def _publish_for(c: RosClient, torque: float, seconds: float, rate: float = 50.0) -> None:
    from std_msgs.msg import Float64

    pub = getattr(c, "_torque_pub", None) or c.node.create_publisher(Float64, "/flexrbo/torque_command", 10)
    c._torque_pub = pub
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        pub.publish(Float64(data=torque))
        c.spin_until(lambda: False, 1.0 / rate)


def test_node_obeys_torque_commands_through_repeated_divergence(ros_env, nodes):
    sim = nodes("simulator_node", env=ros_env, params={"repeat": False, "real_time_factor": 2.0, "dt": DT})
    with RosClient(ros_env) as c:
        efforts = _effort_log(c)
        assert c.spin_until(lambda: len(efforts) > 5, 30), "no joint_states"
        # ~7 s of simulation at 2x: five or six divergences; a loaded machine lags behind
        # real time, so the commands go on (at most 20 s) until three have happened
        deadline = time.monotonic() + 20.0
        _publish_for(c, COMMAND, 3.5)
        while sum("the state diverged at" in line for line in sim.lines) < 3 and time.monotonic() < deadline:
            _publish_for(c, COMMAND, 0.5)
        _publish_for(c, COMMAND, 1.0)  # the last second: the command alone
        t_end = time.monotonic()
        lines = list(sim.lines)
    diverged = [line for line in lines if "the state diverged at" in line]
    assert len(diverged) >= 3, sim.output
    assert not any("holding the link at rest" in line or "torque_command ignored" in line for line in lines), sim.output
    # still obeyed at the end: after the manoeuvre's slew the applied torque is the command alone
    late = [e for t, e in efforts if t_end - 1.0 < t < t_end]
    assert late and COMMAND in late, late[-20:]


def test_node_holds_a_design_that_diverges_by_itself_under_commands(ros_env, nodes):
    sim = nodes("simulator_node", env=ros_env, params={"dt": DT, "design.thickness": UNSTABLE.thickness})
    with RosClient(ros_env) as c:
        efforts = _effort_log(c)
        _publish_for(c, 0.5, 3.0)
        sim.wait_for_line(r"holding the link at rest", timeout=10)
        t_held = time.monotonic()
        _publish_for(c, 0.5, 1.0)
    assert len([line for line in sim.lines if "the state diverged at" in line]) == MAX_DIVERGED_RUNS, sim.output
    assert all(e == 0.0 for t, e in efforts if t > t_held + 0.2)


def test_use_sim_time_without_clock_is_said_and_publishing_resumes_with_clock(ros_env, nodes):
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock

    from flexrbo_interfaces.msg import TipState

    sim = nodes("simulator_node", env=ros_env, params={"use_sim_time": True, "dt": DT})
    # before: no line at all, and tip_state at 0 Hz for ever
    sim.wait_for_line(r"not publishing tip_state.*use_sim_time is true.*/clock", timeout=15)
    with RosClient(ros_env) as c:
        tips: list = []
        c.node.create_subscription(TipState, "/flexrbo/tip_state", tips.append, 200)
        c.spin_until(lambda: False, 1.0)
        assert tips == []  # said, and nothing stamped with a time no clock shows
        clock = c.node.create_publisher(Clock, "/clock", 10)
        t0 = 1000.0
        end = time.monotonic() + 3.0
        while time.monotonic() < end:  # /clock at 100 Hz, running at wall rate
            ns = int((t0 + 3.0 - (end - time.monotonic())) * 1e9)
            clock.publish(Clock(clock=Time(sec=ns // 10**9, nanosec=ns % 10**9)))
            c.spin_until(lambda: False, 0.01)
        assert len(tips) > 20, len(tips)
        stamps = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in tips]
        assert np.all(np.diff(stamps) > 0) and t0 <= stamps[0] and stamps[-1] < t0 + 4.0  # on /clock's time
    sim.wait_for_line(r"the ROS time advances again", timeout=5)
    # /clock stopped (the publisher is gone): said again
    seen = sum("not publishing tip_state" in line for line in sim.lines)
    deadline = time.monotonic() + 10
    while sum("not publishing tip_state" in line for line in sim.lines) <= seen and time.monotonic() < deadline:
        time.sleep(0.1)
    assert sum("not publishing tip_state" in line for line in sim.lines) == seen + 1, sim.output
    assert "Traceback" not in sim.output
