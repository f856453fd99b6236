<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mr_controllers</name>
  <version>0.1.0</version>
  <description>Semi-active control laws (passive, open-loop, on/off skyhook and modified skyhook); controller node.</description>
  <maintainer email="maintainers@mr-suspension.dev">MR suspension maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>mr_core</exec_depend>
  <exec_depend>mr_runtime</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
