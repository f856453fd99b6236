<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>mr_studies</name>
  <version>0.1.0</version>
  <description>The thesis studies (chapters 3, 5 and 6) and their sweep, operating-point and report toolkit.</description>
  <maintainer email="maintainers@mr-suspension.dev">MR suspension maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>mr_core</exec_depend>
  <exec_depend>mr_sim</exec_depend>
  <exec_depend>mr_analysis</exec_depend>
  <exec_depend>mr_bringup</exec_depend>
  <exec_depend>landing_impact</exec_depend>
  <exec_depend>mr_damper_model</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
