<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tether_capture_msgs</name>
  <version>0.1.0</version>
  <description>Messages of the tether_capture node suite (SI units, REP-103), and the simulation-control services and action of ros-simulation/simulation_interfaces, mirrored.</description>
  <maintainer email="dev@tether-capture.invalid">tether_capture developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <depend>builtin_interfaces</depend>
  <!-- the SimulateSteps action (srv/ and action/ mirror ros-simulation/simulation_interfaces) -->
  <depend>action_msgs</depend>
  <depend>unique_identifier_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
