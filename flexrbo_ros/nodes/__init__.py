"""The ROS 2 node suite: thin adapters over the pure library.

- :mod:`.simulator_node`, :mod:`.reliability_node`, :mod:`.optimiser_node` -- the three
  nodes (rclpy), console scripts ``simulator_node``, ``reliability_node``,
  ``optimiser_node``;
- :mod:`.sim_core`, :mod:`.conversions`, :mod:`.work_split`, :mod:`.backend` -- the logic
  that is not ROS plumbing (real-time stepping, request validation and message fields,
  splitting a population among servers, retry bookkeeping). These never import rclpy
  and are tested without ROS;
- :mod:`.rosutil` -- small rclpy helpers shared by the nodes and the CLI.

Only the node modules and :mod:`.rosutil` import rclpy.
"""
