<?xml version="1.0"?>
<package format="2">
  <name>granular_langevin</name>
  <version>0.1.0</version>
  <description>
    Exact event-driven simulation of driven granular gases under gravity (1D rods on a vibrating
    plate, 2D disks on a thermal wall) and live Langevin analysis of their centre of mass
    (Wakou and Isobe). The ROS-free core (engine, boundaries, scenes, estimators) lives in
    granular_langevin_core; the ROS nodes are thin wrappers over it.
  </description>
  <maintainer email="dev@granular-langevin.invalid">granular_langevin developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>

  <depend>roscpp</depend>
  <depend>std_msgs</depend>
  <depend>rosbag</depend>
  <depend>eigen</depend>
  <depend>boost</depend>
  <depend>fftw3</depend>
  <depend>yaml-cpp</depend>
  <depend>zlib</depend>
  <depend>rosgraph_msgs</depend>
  <depend>std_srvs</depend>
  <depend>visualization_msgs</depend>
  <depend>sensor_msgs</depend>
  <depend>tf2_msgs</depend>
  <depend>dynamic_reconfigure</depend>
  <depend>diagnostic_msgs</depend>
  <depend>diagnostic_updater</depend>
  <depend>geometry_msgs</depend>  <!-- the simulator's /tf frame for RViz -->
  <build_depend>message_generation</build_depend>
  <exec_depend>message_runtime</exec_depend>
  <exec_depend>python3-yaml</exec_depend>  <!-- scripts/reproduce writes its scenes with PyYAML -->

  <build_depend>nlohmann-json-dev</build_depend>
  <build_depend>libcli11-dev</build_depend>
  <build_depend>libpcg-cpp-dev</build_depend>

  <test_depend>rostest</test_depend>
  <test_depend>gtest</test_depend>
  <test_depend>rospy</test_depend>
  <test_depend>python3-rosbag</test_depend>
  <exec_depend>python3-numpy</exec_depend>       <!-- scripts' plots -->
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-rospkg</exec_depend>
</package>
