# One interface package made from definitions alone, for the ROS 2 test stack (tests/ros2/setup_ros2.sh):
# nav2_msgs' NavigateToPose (its own CMakeLists needs nav2_common and geographic_msgs, which no
# registry here carries), vision_msgs and tf2_msgs' TFMessage (the archive holds their definitions
# without build files). rosidl_default_generators, as the packages' own: a leaner set (the C structs,
# Fast DDS's C and the introspection type supports, Python) compiled the same targets, since
# rosidl_typesupport_fastrtps_c brings the C++ generators in, and rmw_fastrtps_cpp needs the
# introspection type support to register a type.
#   -DOBJSEARCH_IFACE_PKG=name -DOBJSEARCH_IFACE_FILES="msg/A.msg;action/B.action" -DOBJSEARCH_IFACE_DEPS="std_msgs;..."
cmake_minimum_required(VERSION 3.16)
project(${OBJSEARCH_IFACE_PKG})
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
foreach(dep ${OBJSEARCH_IFACE_DEPS})
  find_package(${dep} REQUIRED)
endforeach()
rosidl_generate_interfaces(${PROJECT_NAME} ${OBJSEARCH_IFACE_FILES} DEPENDENCIES ${OBJSEARCH_IFACE_DEPS})
ament_export_dependencies(rosidl_default_runtime)
ament_package()
