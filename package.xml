<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>liepc_guidance</name>
  <version>0.1.0</version>
  <description>
    Guidance for fixed-wing UAVs by Lu's nonlinear predictive control based on Lie
    derivatives, with Carloni and Bousson's (2008) adaptive prediction interval and
    variable-range waypoint switching; a kinematic plant node closes the loop, and an L1
    guidance law serves as the benchmark.
  </description>
  <maintainer email="maintainers@liepc-guidance.invalid">liepc_guidance maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <!-- sim_node publishes /tf where tf2_msgs is installed (apt/colcon; no PyPI wheel) -->
  <exec_depend>tf2_msgs</exec_depend>
  <!-- launch/liepc.launch.py -->
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <!-- WGS-84 <-> ENU of geodetic missions (core/geodetic.py); Debian/Ubuntu: python3-pymap3d -->
  <exec_depend>python3-pymap3d</exec_depend>
  <!-- rosbags (bag writing/reading) has no apt package: pip install rosbags.
       rosdep key, where your rosdep sources define it: python3-rosbags-pip -->
  <!-- pymavlink (mavlink_bridge) is pip-installed the same way: pip install pymavlink
       (rosdep key python3-pymavlink-pip where defined; MAVROS users already have it) -->
  <!-- The 6-DOF plant (sim_node plant:=jsbsim) needs jsbsim (JSBSim's wheel) and pymap3d
       (geodetic <-> ENU), neither an apt package: pip install jsbsim==1.3.3 pymap3d.
       rosdep keys, where defined: python3-jsbsim-pip, python3-pymap3d-pip -->

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-hypothesis</test_depend>
  <test_depend>ament_flake8</test_depend>
  <!-- The project's own lint is ruff (pyproject.toml [tool.ruff]); pip install ruff. -->

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
