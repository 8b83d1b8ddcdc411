<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vaa_sim</name>
  <version>0.1.0</version>
  <description>Simulated quadrotor: rigid-body physics with rotor drag and wind, IMU/magnetometer/ESC/Vicon sensors, the radio link emulation and faults.</description>
  <maintainer email="maintainers@vaa-stack.org">VAA stack maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>vaa_msgs</exec_depend>
  <exec_depend>vaa_common</exec_depend>
  <exec_depend>vaa_bag</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>vaa_estimator</exec_depend>
  <exec_depend>vaa_controller</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
