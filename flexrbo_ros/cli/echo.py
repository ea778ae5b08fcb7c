"""``flexrbo echo``: print the messages of a topic of the running suite (``ros2 topic echo``).

Examples::

    flexrbo echo tip_state --count 5
    flexrbo echo joint_states --json          # one JSON object per message, its own field names

Full-ROS equivalent: ``ros2 topic echo /flexrbo/tip_state``. Discovery stays on this
machine unless ``ROS_AUTOMATIC_DISCOVERY_RANGE`` says otherwise.
"""

from __future__ import annotations

import argparse
import json
import sys

from flexrbo_ros.cli.common import seconds

TOPICS = {
    "tip_state": ("flexrbo_interfaces.msg", "TipState"),
    "joint_states": ("sensor_msgs.msg", "JointState"),
    "link_marker": ("visualization_msgs.msg", "Marker"),
}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("topic", choices=sorted(TOPICS), help="topic of the simulator (in --namespace)")
    parser.add_argument("--count", type=int, default=0, metavar="N", help="stop after N messages (default: until Ctrl-C)")
    parser.add_argument("--json", action="store_true", help="one JSON object per message, with the message's field names")
    parser.add_argument("--timeout", type=seconds, default=30.0, metavar="S",
                        help="give up when no message arrives for S seconds (default 30; 0: wait forever)")
    parser.add_argument("--namespace", default="/flexrbo", help="namespace of the suite (default /flexrbo)")
    # (the default is NAMESPACE of flexrbo_ros.service.declarations, written out: --help stays light)


def _line(topic: str, msg) -> str:
    st = msg.header.stamp
    t = f"{st.sec}.{st.nanosec:09d}"
    if topic == "tip_state":
        p = msg.tip_position
        return (f"[{t}] t={msg.time_from_start:.4f} s  tip_deflection={msg.tip_deflection:+.6e} m  "
                f"rate={msg.tip_deflection_rate:+.4e} m/s  hub_angle={msg.hub_angle:+.6f} rad  "
                f"tip=({p.x:+.5f}, {p.y:+.5f}) m")
    if topic == "joint_states":
        return "  ".join(f"[{t}] {n}: position={p:+.6f} rad velocity={v:+.5f} rad/s effort={e:+.5e} N m"
                         for n, p, v, e in zip(msg.name, msg.position, msg.velocity, msg.effort))
    return f"[{t}] {msg.ns}/{msg.id}: {len(msg.points)} points, tip=({msg.points[-1].x:+.5f}, {msg.points[-1].y:+.5f}) m" \
        if msg.points else f"[{t}] {msg.ns}/{msg.id}: empty"


def run(args: argparse.Namespace) -> int:
    import importlib

    from flexrbo_ros.cli.common import CLIError
    from flexrbo_ros.client import SuiteClient
    from flexrbo_ros.jsonable import to_jsonable
    from flexrbo_ros.service.messages import to_dict

    if args.count < 0:
        raise CLIError("--count must be >= 0")
    module, name = TOPICS[args.topic]
    msg_type = getattr(importlib.import_module(module), name)

    def show(msg) -> None:
        print(json.dumps(to_jsonable(to_dict(msg)), allow_nan=False) if args.json else _line(args.topic, msg),
              flush=True)

    with SuiteClient(args.namespace, name="flexrbo_echo") as suite:
        received = suite.messages(msg_type, args.topic, show, count=args.count, idle_timeout=args.timeout)
    if args.count and received >= args.count or not args.timeout:
        return 0
    what = "no message" if received == 0 else f"no message after {received}"
    print(f"flexrbo: error: {what} on {args.namespace.rstrip('/')}/{args.topic} within {args.timeout:g} s "
          f"(is 'flexrbo up' running in this ROS domain?)", file=sys.stderr)
    return 1
