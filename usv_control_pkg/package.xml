<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>usv_control_pkg</name>
  <version>0.1.0</version>
  <description>RBF-MPC path-tracking controller with the fault-tolerant strategy, the traditional MPC baseline, and the thruster fault estimator.</description>
  <maintainer email="maintainers@usv-stack.org">USV stack maintainers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>usv_common</exec_depend>
  <exec_depend>usv_interfaces</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
