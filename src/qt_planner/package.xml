<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>qt_planner</name>
  <version>0.1.0</version>
  <description>Reference generators (set-point sequences) and the MPC trajectory replanner.</description>
  <maintainer email="maintainers@qt-stack.invalid">qt-stack maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>qt_common</exec_depend>
  <exec_depend>qt_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-qpsolvers</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
