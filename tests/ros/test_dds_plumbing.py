"""Two real processes pass a TipState message and an EvaluateReliability call over DDS.

Checks the built flexrbo_interfaces types end to end: generation, type support,
serialisation and discovery. Localhost only, in a private ROS domain (see _rosutil).
"""

import json
import os

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
SERVER = os.path.join(HERE, "_dds_server.py")
CLIENT = os.path.join(HERE, "_dds_client.py")


def test_message_and_service_cross_processes(ros_env, ros_procs):
    assert ros_env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    server = ros_procs(SERVER, env=ros_env, cwd=HERE)
    server.wait_for_line(r"^READY$", timeout=30)

    client = ros_procs(CLIENT, "40", env=ros_env, cwd=HERE)
    code = client.wait(timeout=60)
    assert code == 0, f"client failed:\n{client.output}\n--- server:\n{server.output}"
    line = client.wait_for_line(r"^RESULT ", timeout=1)
    out = json.loads(line.string[len("RESULT "):])

    msg = out["msg"]
    assert msg["frame_id"] == "base_link"
    assert msg["stamp_sec"] > 0
    assert msg["tip_deflection"] == pytest.approx(0.00125)
    assert msg["tip_deflection_rate"] == pytest.approx(-0.5)
    assert msg["tip_position"] == pytest.approx([0.8, 0.25, 0.0])
    assert msg["hub_angle"] >= 1.0 and float(msg["hub_angle"]).is_integer()

    res = out["res"]
    assert res["success"] is True
    assert res["method"] == "mcs"
    assert res["message"] == "echo mcs samples=1000 seed=42"
    assert res["beta"] == pytest.approx(0.5 + 0.01 + 0.05)
    assert res["failure_probability"] == pytest.approx(0.125)
    assert res["reliability"] == pytest.approx(0.875)
    assert res["model_evaluations"] == 1001
    assert res["converged"] is True
    assert res["design_point_standard"] == pytest.approx([0.5, -1.5, 2.0])
    assert res["design_point_physical"] == pytest.approx([0.5, 0.01, 0.05])
    assert res["design_point_names"] == ["I_m1", "h", "b"]
    assert res["std_error"] == pytest.approx(0.01)
    assert res["ci95"] == pytest.approx([0.1, 0.15])

    assert server.proc.poll() is None, "server died:\n" + server.output
    assert server.stop() in (0, -2), server.output  # stops cleanly on SIGINT


def test_generated_types_roundtrip_in_process():
    """The interfaces import and (de)serialise in this interpreter, nothing sourced."""
    from rclpy.serialization import deserialize_message, serialize_message

    from flexrbo_interfaces.action import Optimise
    from flexrbo_interfaces.msg import Design, Objectives, TipState
    from flexrbo_interfaces.srv import EvaluateDesigns, EvaluateReliability

    obj = Objectives(design=Design(hub_inertia=0.4, thickness=0.008, width=0.04),
                     mass=1.25, reliability=float("nan"), h2=-3.0, feasible=True,
                     model_evaluations=7)
    back = deserialize_message(serialize_message(obj), Objectives)
    assert back.design.thickness == pytest.approx(0.008)
    assert back.mass == pytest.approx(1.25) and back.h2 == pytest.approx(-3.0)
    assert back.reliability != back.reliability  # NaN survives
    assert back.feasible is True and back.model_evaluations == 7

    req = EvaluateDesigns.Request(designs=[obj.design, Design()], sigma_samples=50)
    back = deserialize_message(serialize_message(req), EvaluateDesigns.Request)
    assert len(back.designs) == 2 and back.sigma_samples == 50

    res = EvaluateReliability.Response(ci95=[0.01, 0.02], design_point_names=["h"])
    back = deserialize_message(serialize_message(res), EvaluateReliability.Response)
    assert list(back.ci95) == pytest.approx([0.01, 0.02])
    assert list(back.design_point_names) == ["h"]

    goal = Optimise.Goal(problem="II-d", min_reliability=0.99, seed=-1)
    assert deserialize_message(serialize_message(goal), Optimise.Goal).problem == "II-d"
    fb = Optimise.Feedback(generation=3, hypervolume=0.5)
    assert deserialize_message(serialize_message(fb), Optimise.Feedback).generation == 3
    assert "result_json" in Optimise.Result.get_fields_and_field_types()
    assert TipState.get_fields_and_field_types()["tip_position"] == "geometry_msgs/Point"
