<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>tf2_msgs</name>
  <version>0.36.4</version>
  <description>
    ROS 2 Jazzy's tf2_msgs interfaces (TFMessage, TF2Error, FrameGraph, LookupTransform),
    for a pip-installed ROS 2 that has no tf2_msgs. kin_ros's `make setup` builds it into the
    venv only when `import tf2_msgs.msg` fails; COLCON_IGNORE keeps colcon from building it
    over a full install's own tf2_msgs. The definitions are Jazzy's, so the type hashes match.
  </description>
  <maintainer email="kin_ros@example.com">kin_ros developers</maintainer>
  <license>Apache-2.0</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>

  <exec_depend>rosidl_default_runtime</exec_depend>

  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
