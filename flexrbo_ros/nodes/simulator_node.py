"""``simulator`` node: the nonlinear model of the manipulator integrated in real time.

Publishes (relative names, in the node's namespace ``/flexrbo``):

- ``joint_states`` (sensor_msgs/JointState): joint ``hub_joint``, position [rad],
  velocity [rad/s], effort [N m] (the hub torque applied);
- ``tip_state`` (flexrbo_interfaces/TipState): tip deflection [m] and rate [m/s] in the
  rotating frame, tip position [m] in the base frame, hub angle [rad], time since the
  start of the run [s];
- ``link_marker`` (visualization_msgs/Marker): the deflected link as a line strip in
  the base frame, for RViz or Foxglove (``marker_deflection_scale`` magnifies the
  millimetre deflections for display).

Subscribes to ``torque_command`` (std_msgs/Float64, [N m]): added to the feed-forward
torque of the manoeuvre, clipped to ``max_torque_command``; after ``torque_timeout``
seconds without a new command it falls back to zero. Services ``~/start_manoeuvre`` and
``~/reset`` (std_srvs/Trigger).

By default the default manoeuvre repeats, so that an echo of ``tip_state`` shows the
vibration at once. Every run is exactly :func:`flexrbo_ros.model.nonlinear_response.integrate`
of the same manoeuvre (:mod:`.sim_core`); ``random_parameters`` draws the uncertain
inputs for each run from ``seed`` and the run number.

Stamps are ROS time (the node's clock): the time at which the sample's simulated instant
is reached at the current ``real_time_factor``. So they follow the clock at any factor
and across changes of it, and increase strictly; ``time_from_start`` carries the
simulated time of the run. The hub angle is continuous (never wrapped).

The simulation is paced by the wall clock (``real_time_factor``), its timer too, and the
stamps are ROS time. With ``use_sim_time`` the ROS time is /clock's: while it does not
advance (no /clock yet, or /clock stopped) for :data:`CLOCK_STALL` seconds, the
simulator stops publishing rather than stamp samples with a time no clock of the system
shows, and says so once, with the reason; when /clock advances again it resumes from
where it stopped.
"""

from __future__ import annotations

import sys
import time
from typing import Any

from geometry_msgs.msg import Point
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.time import Duration, Time
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker

from flexrbo_interfaces.msg import TipState

from flexrbo_ros.model.parameters import Design, ParameterError, validate_designs
from flexrbo_ros.service.declarations import NAMESPACE, SIMULATOR, SIMULATOR_NODE

from .rosutil import declare_options, model_parameters, set_result, spin_node
from .sim_core import SimulatorCore, SimulatorSettings, link_points

JOINT = "hub_joint"
#: at most this much simulation time is computed per timer tick; beyond it the simulator
#: falls behind real time (it never tries to catch up by more)
MAX_LAG = 0.25
#: [s] of wall-clock time without the ROS time advancing (use_sim_time without /clock)
#: after which the simulator stops publishing and says why
CLOCK_STALL = 1.0
USE_SIM_TIME = ("use the ROS time of /clock for the stamps; the simulation stays paced by the wall clock "
                "(real_time_factor). While /clock does not advance (none published yet, or it stopped) the "
                "simulator publishes nothing, says so once and resumes when /clock advances: a sample "
                "stamped with a time no clock of the system shows would be misplaced by every consumer")


class SimulatorNode(Node):
    """See the module docstring."""

    def __init__(self, **kwargs: Any):
        super().__init__(SIMULATOR, namespace=NAMESPACE, **kwargs)
        values = declare_options(self, SIMULATOR_NODE)
        self.frame_id = values["frame_id"]
        params = model_parameters(self)
        self.core = SimulatorCore(self._settings(SimulatorSettings(params=params), {}))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.add_post_set_parameters_callback(self._after_set_parameters)

        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.pub_joint = self.create_publisher(JointState, "joint_states", qos)
        self.pub_tip = self.create_publisher(TipState, "tip_state", qos)
        self.pub_marker = self.create_publisher(Marker, "link_marker", 10)
        self.create_subscription(Float64, "torque_command", self._on_torque, 10)
        self.create_service(Trigger, "~/start_manoeuvre", self._on_start)
        self.create_service(Trigger, "~/reset", self._on_reset)

        # read-only: switching the time source at run time would silence or move every consumer's stamps
        self.set_descriptor("use_sim_time", ParameterDescriptor(name="use_sim_time", description=USE_SIM_TIME,
                                                                type=ParameterType.PARAMETER_BOOL, read_only=True))
        self._anchor(0.0)
        self._last_stamp_ns = -1
        self._last_lag_warning = 0.0
        self._clock_seen = (self.get_clock().now().nanoseconds, time.monotonic())  # (ROS time [ns], wall [s])
        self._paused = False  # waiting for the ROS time to advance (see _clock_advancing)
        # a steady timer: one on the ROS clock never fires while /clock stands still
        self.create_timer(1.0 / self.get_parameter("update_rate").value, self._on_timer,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"simulating {self.core.run.describe()}; publishing tip_state, joint_states, "
                               f"link_marker at real-time factor {self.get_parameter('real_time_factor').value:g}")

    # -- parameters -------------------------------------------------------------------
    def _value(self, changes: dict[str, Any], name: str) -> Any:
        return changes[name] if name in changes else self.get_parameter(name).value

    def _settings(self, base: SimulatorSettings, changes: dict[str, Any]) -> SimulatorSettings:
        v = lambda n: self._value(changes, n)  # noqa: E731
        design = [v("design.hub_inertia"), v("design.thickness"), v("design.width")]
        validate_designs([design], base.params)
        out = SimulatorSettings(
            params=base.params, design=Design(*design), dt=v("dt"), publish_every=v("publish_every"),
            repeat=v("repeat"), random_parameters=v("random_parameters"), seed=v("seed"),
            uncertainty=v("uncertainty"), torque_timeout=v("torque_timeout"),
            max_torque_command=v("max_torque_command"))
        out.validate()
        return out

    def _on_set_parameters(self, params):
        try:
            self._settings(self.core.settings, {p.name: p.value for p in params})
        except (ValueError, ParameterError) as exc:
            return set_result(False, str(exc))
        return set_result(True)

    def _after_set_parameters(self, params) -> None:
        changes = {p.name: p.value for p in params}
        new = self._settings(self.core.settings, changes)
        self.core.update(**{k: getattr(new, k) for k in ("design", "publish_every", "repeat", "random_parameters",
                                                          "seed", "uncertainty", "torque_timeout",
                                                          "max_torque_command")})
        if "real_time_factor" in changes:  # keep simulation time and the stamps continuous
            self._anchor(self.core.sim_time)

    # -- callbacks --------------------------------------------------------------------
    def _on_torque(self, msg: Float64) -> None:
        try:
            applied = self.core.command(msg.data)
        except ParameterError as exc:
            self.get_logger().warning(f"torque_command ignored: {exc}", throttle_duration_sec=2.0)
            return
        if self.core.halted:
            self.get_logger().warning("torque_command ignored: holding the link at rest after repeated divergence "
                                      "(change design.*, or call ~/start_manoeuvre or ~/reset)", throttle_duration_sec=2.0)
        elif applied != msg.data:
            self.get_logger().warning(f"torque_command {msg.data:g} N m clipped to {applied:g} N m "
                                      "(parameter max_torque_command)", throttle_duration_sec=2.0)

    def _on_start(self, request, response):
        info = self.core.start_manoeuvre()
        response.success = True
        response.message = f"started {info.describe()}"
        return response

    def _on_reset(self, request, response):
        info = self.core.reset()
        response.success = True
        response.message = f"reset to rest at hub angle 0; {info.describe()}"
        return response

    def _anchor(self, sim_time: float) -> None:
        """From now on, simulation time ``sim_time`` is reached now (pacing and stamps)."""
        self._sim0 = sim_time
        self._wall0 = time.monotonic()
        self._ros0 = self.get_clock().now()
        self._rtf = self.get_parameter("real_time_factor").value

    def _clock_advancing(self) -> bool:
        """False while the ROS time has stood still for CLOCK_STALL s of wall time under
        use_sim_time (said once per stop); on its first advance after that, the pacing
        and the stamps are anchored anew at the current simulation time."""
        clock = self.get_clock()
        now_ns, wall = clock.now().nanoseconds, time.monotonic()
        if now_ns != self._clock_seen[0]:
            self._clock_seen = (now_ns, wall)
            if self._paused:
                self._paused = False
                self._anchor(self.core.sim_time)
                self._last_stamp_ns = min(self._last_stamp_ns, self._ros0.nanoseconds - 1)  # the clock may jump back
                self.get_logger().info("the ROS time advances again: publishing tip_state, joint_states and "
                                       "link_marker again")
            return True
        if self._paused or not clock.ros_time_is_active or wall - self._clock_seen[1] < CLOCK_STALL:
            return not self._paused
        self._paused = True
        self.get_logger().warning(
            f"not publishing tip_state, joint_states or link_marker: use_sim_time is true and the ROS time has not "
            f"advanced for {CLOCK_STALL:g} s (no /clock message yet, or /clock stopped); the stamps are ROS time, so "
            f"the simulator waits for /clock (publish it, or set use_sim_time false)")
        return False

    def _on_timer(self) -> None:
        if not self._clock_advancing():
            return
        rtf = self._rtf
        target = self._sim0 + (time.monotonic() - self._wall0) * rtf
        lag = target - self.core.sim_time
        if lag > MAX_LAG * max(1.0, rtf):
            now = time.monotonic()
            if now - self._last_lag_warning > 5.0:
                self.get_logger().warning(f"{lag:.2f} s behind real time x {rtf:g}: slowing down")
                self._last_lag_warning = now
            lag = MAX_LAG * max(1.0, rtf)
            self._anchor(self.core.sim_time + lag)
        samples = self.core.advance(lag)
        for event in self.core.events:
            self.get_logger().warning(event)
        self.core.events.clear()
        for sample in samples:
            self._publish(sample)
        if samples:
            self._publish_marker(samples[-1])

    # -- publishing ---------------------------------------------------------------------
    def _stamp(self, sim_time: float):
        """ROS time at which ``sim_time`` is reached at the current pace; strictly increasing."""
        ns = (self._ros0 + Duration(nanoseconds=int(round((sim_time - self._sim0) / self._rtf * 1e9)))).nanoseconds
        ns = max(ns, self._last_stamp_ns + 1)
        self._last_stamp_ns = ns
        return Time(nanoseconds=ns, clock_type=self._ros0.clock_type).to_msg()

    def _publish(self, s) -> None:
        stamp = self._last_stamp = self._stamp(s.sim_time)
        js = JointState()
        js.header.stamp = stamp
        js.header.frame_id = self.frame_id
        js.name = [JOINT]
        js.position = [s.hub_angle]
        js.velocity = [s.hub_rate]
        js.effort = [s.torque]
        self.pub_joint.publish(js)
        tip = TipState()
        tip.header.stamp = stamp
        tip.header.frame_id = self.frame_id
        tip.tip_deflection = s.tip_deflection
        tip.tip_deflection_rate = s.tip_rate
        tip.tip_position = Point(x=s.tip_position[0], y=s.tip_position[1], z=0.0)
        tip.hub_angle = s.hub_angle
        tip.time_from_start = s.time_from_start
        self.pub_tip.publish(tip)

    def _publish_marker(self, s) -> None:
        if self.pub_marker.get_subscription_count() == 0:
            return
        link = self.core.settings.params.link
        pts = link_points(s.q, link.length, link.n_elements, s.hub_angle,
                          self.get_parameter("marker_points_per_element").value,
                          self.get_parameter("marker_deflection_scale").value)
        m = Marker()
        m.header.stamp = self._last_stamp  # the stamp of the sample s (the last one published)
        m.header.frame_id = self.frame_id
        m.ns = "flexible_link"
        m.id = 0
        m.type = Marker.LINE_STRIP
        m.action = Marker.ADD
        m.pose.orientation.w = 1.0
        m.scale.x = max(0.005, 2.0 * self.core.run.design.width)  # the line twice as wide as the link [m]
        m.color.r, m.color.g, m.color.b, m.color.a = 0.2, 0.5, 0.9, 1.0
        m.points = [Point(x=float(x), y=float(y), z=0.0) for x, y in pts]
        self.pub_marker.publish(m)


def main(args: list[str] | None = None) -> int:
    return spin_node(SimulatorNode, threads=0, args=args)


if __name__ == "__main__":
    sys.exit(main())
