"""The simulator node over real DDS: the tip deflection echoed by ``flexrbo echo`` equals
the in-process simulation of the same manoeuvre, also with seeded random parameters."""

from __future__ import annotations

import json

import numpy as np

from _nodeutil import SHORT_MANOEUVRE, RosClient, cli_argv, nodes  # noqa: F401  (nodes is a fixture)

from flexrbo_ros.model.dynamics import build_system
from flexrbo_ros.model.nonlinear_response import integrate
from flexrbo_ros.model.parameters import ManipulatorParameters
from flexrbo_ros.model.uncertainty import UncertaintyModel
from flexrbo_ros.nodes.sim_core import run_draw

DESIGN = np.array([[2e-5, 0.002, 0.028]])
DT = 1e-3
PARAMS = ManipulatorParameters().override({o.split("=")[0]: float(o.split("=")[1]) for o in SHORT_MANOEUVRE})


def _runs(samples):
    """Split (time_from_start, hub_angle, tip_deflection) samples into complete runs."""
    runs, cur = [], []
    for s in samples:
        if cur and s[0] <= cur[-1][0]:
            runs.append(cur)
            cur = []
        cur.append(s)
    runs.append(cur)
    return [r for r in runs if r and r[0][0] == 0.0 and abs(r[-1][0] - 0.3) < 1e-9]


def _check_run(run, u=None):
    ref = integrate(build_system(DESIGN, PARAMS, None if u is None else u[None]), dt=DT)
    idx = [int(round(t / DT)) for t, _, _ in run]
    assert idx[:3] == [0, 5, 10] and idx[-1] == 300
    assert [d for _, _, d in run] == [float(ref.u[0, i]) for i in idx]  # exactly the in-process values
    phi0 = run[0][1]
    assert np.allclose([a - phi0 for _, a, _ in run], ref.phi[0, idx], atol=1e-12)


def test_echoed_tip_deflection_equals_in_process_simulation(ros_env, nodes):
    from sensor_msgs.msg import JointState
    from std_srvs.srv import Trigger
    from visualization_msgs.msg import Marker

    from flexrbo_interfaces.msg import TipState

    nodes("simulator_node", env=ros_env, params={"publish_every": 5, "real_time_factor": 2.0, "dt": DT},
          overrides=SHORT_MANOEUVRE)
    # the default cycle, echoed by the CLI: 130 samples at 2x real time span two whole runs
    echo = nodes.run(cli_argv("echo", "tip_state", "--count", "130", "--json"), env=ros_env, name="echo")
    assert echo.wait(timeout=60) == 0, echo.output
    msgs = [json.loads(line) for line in echo.lines if line.startswith("{")]
    assert len(msgs) == 130 and msgs[0]["header"]["frame_id"] == "base_link"
    assert {"tip_deflection", "tip_deflection_rate", "tip_position", "hub_angle", "time_from_start"} <= set(msgs[0])
    runs = _runs([(m["time_from_start"], m["hub_angle"], m["tip_deflection"]) for m in msgs])
    assert runs, "no complete run echoed"
    for run in runs:
        _check_run(run)

    # seeded random parameters: reset starts run 0 at hub angle 0; runs k draw [seed, k]
    with RosClient(ros_env) as c:
        got, joints = [], []
        c.node.create_subscription(TipState, "/flexrbo/tip_state",
                                   lambda m: got.append((m.time_from_start, m.hub_angle, m.tip_deflection)), 200)
        stamps = []  # (stamp, ROS time received) [ns] of tip_state

        def on_tip_stamp(m):
            stamps.append((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, c.node.get_clock().now().nanoseconds))

        c.node.create_subscription(TipState, "/flexrbo/tip_state", on_tip_stamp, 200)
        c.node.create_subscription(JointState, "/flexrbo/joint_states", joints.append, 200)
        markers = []
        c.node.create_subscription(Marker, "/flexrbo/link_marker", markers.append, 10)
        results = c.set_parameters("/flexrbo/simulator", random_parameters=True, seed=3)
        assert all(r.successful for r in results)
        refused = c.set_parameters("/flexrbo/simulator", real_time_factor=-1.0)
        assert not refused[0].successful and refused[0].reason
        res = c.call(c.client(Trigger, "/flexrbo/simulator/reset"), Trigger.Request())
        assert res.success and "run 0" in res.message and "youngs_modulus=" in res.message
        assert c.spin_until(lambda: len(_after_reset(got)) >= 2, 30)
        for k, run in enumerate(_after_reset(got)[:2]):
            _check_run(run, run_draw(3, k, UncertaintyModel(PARAMS).dim))
        assert joints and list(joints[-1].name) == ["hub_joint"] and len(joints[-1].effort) == 1
        # the marker is drawn twice as wide as the design's link (b = 0.028 m), in the base frame
        assert markers and markers[-1].scale.x == 2 * DESIGN[0, 2] and markers[-1].header.frame_id == "base_link"
        # stamps are ROS time, strictly increasing, at real-time factor 2 as at 1 (not
        # start time + simulated time, which runs ahead of the clock at 2x)
        st = np.array(stamps)
        assert len(st) > 50 and np.all(np.diff(st[:, 0]) > 0)
        late = (st[:, 1] - st[:, 0]) / 1e9  # received minus stamped [s]
        assert np.all(late > -0.05) and np.all(late < 1.0), (late.min(), late.max())


def _after_reset(samples):
    """The complete runs from the first one that starts at rest at hub angle 0."""
    runs = _runs(samples)
    for i, r in enumerate(runs):
        if r[0][1] == 0.0:
            return runs[i:]
    return []
