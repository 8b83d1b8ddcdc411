<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vaa_common</name>
  <version>0.1.0</version>
  <description>Shared frames (the NED/FRD to ENU/FLU conversion), quaternion helpers and QoS profiles of the VAA stack.</description>
  <maintainer email="maintainers@vaa-stack.org">VAA stack maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
