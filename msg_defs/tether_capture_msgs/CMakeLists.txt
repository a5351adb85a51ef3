cmake_minimum_required(VERSION 3.22)
project(tether_capture_msgs)

# Built by pip (scikit-build-core) into the venv that holds the ros-jazzy-* wheels:
# there is no sourced ROS install, so point ament at that prefix ourselves.
if(NOT DEFINED ENV{AMENT_PREFIX_PATH} OR "$ENV{AMENT_PREFIX_PATH}" STREQUAL "")
  if(NOT Python3_EXECUTABLE)
    if(Python_EXECUTABLE)
      set(Python3_EXECUTABLE "${Python_EXECUTABLE}")
    else()
      find_package(Python3 REQUIRED COMPONENTS Interpreter)
    endif()
  endif()
  execute_process(
    COMMAND "${Python3_EXECUTABLE}" -c
      "import importlib.metadata as m, pathlib; d = next(x for x in m.distributions() if any(str(p).endswith('ament_cmake_coreConfig.cmake') for p in (x.files or []))); f = next(p for p in d.files if str(p).endswith('ament_cmake_coreConfig.cmake')); print(pathlib.Path(d.locate_file(f)).resolve().parents[3])"
    OUTPUT_VARIABLE _ament_prefix OUTPUT_STRIP_TRAILING_WHITESPACE
    RESULT_VARIABLE _ament_rc)
  if(NOT _ament_rc EQUAL 0 OR "${_ament_prefix}" STREQUAL "")
    message(FATAL_ERROR "cannot locate ament_cmake_core (the ros-jazzy-ament-cmake wheel); install the build requirements first")
  endif()
  set(ENV{AMENT_PREFIX_PATH} "${_ament_prefix}")
endif()
message(STATUS "AMENT_PREFIX_PATH: $ENV{AMENT_PREFIX_PATH}")
string(REPLACE ":" ";" _prefixes "$ENV{AMENT_PREFIX_PATH}")
list(APPEND CMAKE_PREFIX_PATH ${_prefixes})

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(geometry_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)
# actions: their generated types use these (the ros-jazzy-action-msgs and
# ros-jazzy-unique-identifier-msgs wheels, which rclpy already pulls in)
find_package(action_msgs REQUIRED)
find_package(unique_identifier_msgs REQUIRED)

# The wheels record the include directory of the interpreter they were built with
# (.../python/cp311-cp311/include/python3.11), which does not exist here.
get_property(_imported DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_t IN LISTS _imported)
  get_target_property(_dirs ${_t} INTERFACE_INCLUDE_DIRECTORIES)
  if(_dirs)
    set(_kept "")
    foreach(_d IN LISTS _dirs)
      if(EXISTS "${_d}" OR _d MATCHES "^\\$<")
        list(APPEND _kept "${_d}")
      endif()
    endforeach()
    set_target_properties(${_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
  endif()
endforeach()

# What the node suite needs is the C messages, their type supports (introspection and Fast DDS) and
# the Python bindings; the C++ messages and type supports are half of the build and serve only a
# C++ node, which needs rclcpp (not among the PyPI wheels). They are built when rclcpp is found
# (a ROS install with a C++ toolchain) or when asked for.
if(NOT DEFINED TETHER_CAPTURE_MSGS_CPP)
  find_package(rclcpp QUIET)
  set(_cpp_default ${rclcpp_FOUND})
else()
  set(_cpp_default ${TETHER_CAPTURE_MSGS_CPP})
endif()
option(TETHER_CAPTURE_MSGS_CPP "also generate the C++ messages and type supports" ${_cpp_default})
if(NOT TETHER_CAPTURE_MSGS_CPP)
  # std_msgs and the others find the C++ generators for themselves (their exported dependencies),
  # and each registers itself with rosidl_generate_interfaces: take them out again.
  list(FILTER AMENT_EXTENSIONS_rosidl_generate_idl_interfaces EXCLUDE REGEX
    "^rosidl_(generator_cpp|typesupport_cpp|typesupport_fastrtps_cpp|typesupport_introspection_cpp):")
endif()
message(STATUS "C++ messages and type supports (TETHER_CAPTURE_MSGS_CPP): ${TETHER_CAPTURE_MSGS_CPP}")

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/OrbitalElements.msg"
  "msg/TetherState.msg"
  "msg/LengthCommand.msg"
  "msg/TensionCommand.msg"
  "msg/StepAck.msg"
  "msg/ReleaseEvent.msg"
  # simulation control, mirrored from ros-simulation/simulation_interfaces (docs/interfaces.md)
  "msg/Result.msg"
  "msg/SimulationState.msg"
  "msg/SimulatorFeatures.msg"
  "msg/Resource.msg"
  "msg/WorldResource.msg"
  "srv/StepSimulation.srv"
  "srv/ResetSimulation.srv"
  "srv/GetSimulationState.srv"
  "srv/SetSimulationState.srv"
  "srv/GetSimulatorFeatures.srv"
  "srv/LoadWorld.srv"
  "action/SimulateSteps.action"
  DEPENDENCIES std_msgs geometry_msgs builtin_interfaces action_msgs unique_identifier_msgs
)

# Each type support's generated sources compile as one translation unit (a unity build): their
# headers (Fast CDR's C++ above all) are then parsed once a library instead of once a message.
# The C messages' own library stays as it is: its type-description sources define the same static
# names in every file.
set(TETHER_CAPTURE_MSGS_UNITY
  "__rosidl_typesupport_fastrtps_c;__rosidl_typesupport_introspection_c;__rosidl_typesupport_c;__rosidl_generator_py"
  CACHE STRING "the generated libraries (target suffixes) built as one translation unit each")
foreach(_suffix IN LISTS TETHER_CAPTURE_MSGS_UNITY)
  if(TARGET ${PROJECT_NAME}${_suffix})
    set_target_properties(${PROJECT_NAME}${_suffix} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 0)
  endif()
endforeach()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
