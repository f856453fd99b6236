<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mr_bringup</name>
  <version>0.1.0</version>
  <description>Scenarios, graph runner, bag recorder, offline engine and the mrs command line.</description>
  <maintainer email="maintainers@mr-suspension.dev">MR suspension maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>mr_core</exec_depend>
  <exec_depend>mr_runtime</exec_depend>
  <exec_depend>mr_sim</exec_depend>
  <exec_depend>road_profile</exec_depend>
  <exec_depend>suspension_plant</exec_depend>
  <exec_depend>mr_damper_model</exec_depend>
  <exec_depend>mr_controllers</exec_depend>
  <exec_depend>mr_estimation</exec_depend>
  <exec_depend>mr_analysis</exec_depend>
  <exec_depend>landing_impact</exec_depend>
  <exec_depend>hils_bridge</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>launch</exec_depend>
  <exec_depend>launch_ros</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-rosbags-pip</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-tqdm</exec_depend>
  <exec_depend>python3-pyarrow-pip</exec_depend>
  <exec_depend>python3-distributed-pip</exec_depend>
  <exec_depend>python3-cryptography</exec_depend>
  <exec_depend>python3-psutil</exec_depend>
  <exec_depend>python3-foxglove-sdk-pip</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
