<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mr_estimation</name>
  <version>0.1.0</version>
  <description>What a car measures and what its ECU estimates: accelerometer and suspension-travel sensor models; state estimators (filtered integration, quarter-car Kalman filter); sensor and state_estimator nodes.</description>
  <maintainer email="maintainers@mr-suspension.dev">MR suspension maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>mr_core</exec_depend>
  <exec_depend>mr_runtime</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>

  <test_depend>mr_controllers</test_depend>
  <test_depend>mr_damper_model</test_depend>
  <test_depend>mr_sim</test_depend>
  <test_depend>road_profile</test_depend>
  <test_depend>suspension_plant</test_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
