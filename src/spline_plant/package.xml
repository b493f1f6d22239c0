<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>spline_plant</name>
  <version>0.1.0</version>
  <description>Plant models (scalar, spacecraft fuel slosh, aircraft with synthetic jets), closed-loop engine and the plant simulator node.</description>
  <maintainer email="maintainers@spline-stack.invalid">spline-stack maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>spline_msgs_py</exec_depend>
  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
