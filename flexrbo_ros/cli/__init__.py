"""The ``flexrbo`` command line: thin wrappers over the library and the ROS nodes."""
