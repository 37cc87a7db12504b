<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ved_bridge_sim</name>
  <version>0.1.0</version>
  <description>
    Dynamics of high-speed railway bridges retrofitted with viscoelastic dampers (VEDs):
    an offline physics library (HSLM-A trains, exact modal solution, Eurocode checks, damper
    optimisation, fleet studies), ROS 2 nodes (train passage, bridge simulator, compliance
    monitor, digital twin, Foxglove server) and MCAP recording, replay and reports.
  </description>
  <maintainer email="ved-bridge-sim@example.org">ved_bridge_sim developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <!-- mcap (the MCAP writer), numba (compiled kernels), dask, distributed, pyarrow and tqdm
       (fleet studies), foxglove-sdk (the live Foxglove server) and, for the tests,
       mcap-ros2-support, rosbags and websockets have no rosdep keys here: they come from PyPI,
       pinned in requirements.txt (pip install -r requirements.txt). -->

  <test_depend>ament_copyright</test_depend>
  <test_depend>ament_flake8</test_depend>
  <test_depend>ament_pep257</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
