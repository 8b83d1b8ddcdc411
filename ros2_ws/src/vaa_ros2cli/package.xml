<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vaa_ros2cli</name>
  <version>0.1.0</version>
  <description>The ros2 command subset of the pip environment: topic, bag, param, interface and node verbs with the grammar of ros2cli.</description>
  <maintainer email="maintainers@vaa-stack.org">VAA stack maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>vaa_common</exec_depend>
  <exec_depend>vaa_bag</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-yaml</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
