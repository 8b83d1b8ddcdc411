<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>vaa_bag</name>
  <version>0.1.0</version>
  <description>rosbag2 bags in pure Python: MCAP writer, reader, stored-order scan, metadata, recovery of a killed recording.</description>
  <maintainer email="maintainers@vaa-stack.org">VAA stack maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>python3-zstandard</exec_depend>

  <test_depend>vaa_common</test_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
