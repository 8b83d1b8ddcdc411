<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ground_station_fsm</name>
  <version>0.1.0</version>
  <description>Ground station: integer-state finite state machine with a terminal, trajectory generator and geofence, and the phone web bridge.</description>
  <maintainer email="maintainers@vaa-stack.org">VAA stack maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>vaa_msgs</exec_depend>
  <exec_depend>vaa_common</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-websockets</exec_depend>
  <exec_depend>python3-transforms3d</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>vaa_sim</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
