# tf2_msgs with ROS 2 Jazzy's definitions, built against the ros-jazzy-* PyPI wheels.
# CMake >= 3.21: the fix-up below reads the IMPORTED_TARGETS directory property.
cmake_minimum_required(VERSION 3.21)
project(tf2_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)

# The message wheels export <pkg>::<pkg>__rosidl_generator_py targets whose include directories
# name the wheel build machine's Python (/opt/python/cp312-cp312/...). Where those directories
# do not exist, point the targets at this interpreter's Python and NumPy headers instead. This
# runs at the end of this directory, after every find_package(), including those that
# rosidl_generate_interfaces() makes for the dependencies.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
function(kin_ros_reset_rosidl_py_includes)
  get_property(targets DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}" PROPERTY IMPORTED_TARGETS)
  foreach(target IN LISTS targets)
    if(NOT target MATCHES "__rosidl_generator_py$")
      continue()
    endif()
    get_target_property(dirs ${target} INTERFACE_INCLUDE_DIRECTORIES)
    set(missing FALSE)
    foreach(dir IN LISTS dirs)
      if(NOT IS_DIRECTORY "${dir}")
        set(missing TRUE)
      endif()
    endforeach()
    if(missing)
      set_property(TARGET ${target} PROPERTY INTERFACE_INCLUDE_DIRECTORIES
        "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
    endif()
  endforeach()
endfunction()
cmake_language(DEFER CALL kin_ros_reset_rosidl_py_includes)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TF2Error.msg"
  "msg/TFMessage.msg"
  "srv/FrameGraph.srv"
  "action/LookupTransform.action"
  DEPENDENCIES builtin_interfaces geometry_msgs
)

ament_package()
