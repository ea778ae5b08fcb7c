# State of the link's tip during a manoeuvre. SI units (REP 103).

std_msgs/Header header                # stamp: the ROS time at which the simulation reaches the sample at the current real-time factor (strictly increasing); frame_id: the base frame
float64 tip_deflection                # [m] transverse elastic deflection of the tip in the rotating (link) frame
float64 tip_deflection_rate           # [m/s] time derivative of tip_deflection
geometry_msgs/Point tip_position      # [m] position of the tip in the base frame (rigid rotation + elastic deflection)
float64 hub_angle                     # [rad] hub (joint) angle, positive counter-clockwise about the base z axis
float64 time_from_start               # [s] time since the start of the current manoeuvre run (0 at its first sample)
