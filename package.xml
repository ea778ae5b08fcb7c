<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>flexrbo_ros</name>
  <version>0.1.0</version>
  <description>
    Reliability-based design optimisation of a one-link flexible manipulator
    (stochastic finite-element model, FORM/MCS reliability, NSGA-II) and its
    ROS 2 node suite: simulator, reliability and optimiser nodes.
  </description>
  <maintainer email="flexrbo@example.com">flexrbo maintainers</maintainer>
  <license>Apache-2.0</license>

  <!-- ROS packages -->
  <depend>rclpy</depend>
  <depend>std_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>std_srvs</depend>
  <depend>visualization_msgs</depend>
  <depend>action_msgs</depend>
  <depend>rcl_interfaces</depend>
  <!-- launch/flexrbo.launch.py -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <!-- the interface package of this repository: msg_defs/ -->
  <depend>flexrbo_interfaces</depend>

  <!-- Python libraries (rosdep keys) -->
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- pymoo has no Debian/Ubuntu package and no rosdep key in the default
       rosdep database: python3-pymoo-pip is the rosdep naming style for a pip
       package (resolvable with a custom rosdep source); otherwise install it
       with `pip install pymoo` (see README, "Building in a ROS 2 Jazzy workspace"). -->
  <exec_depend>python3-pymoo-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
