cmake_minimum_required(VERSION 3.16)
project(laser_node)

if(NOT CMAKE_BUILD_TYPE)
  # ICP is the hot path; an unoptimised build is 10x slower and misleading.
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(catkin REQUIRED COMPONENTS
  message_generation
  std_msgs
  sensor_msgs
  geometry_msgs
  nav_msgs
  actionlib_msgs
  dynamic_reconfigure
)

# Must come before generate_messages() (catkin's rule).
catkin_python_setup()

add_message_files(FILES Target.msg CalibrationProgress.msg)
add_service_files(FILES ListDocks.srv RemoveDock.srv SetReference.srv PutBox.srv RemoveBox.srv)
add_action_files(FILES Dock.action Undock.action Teach.action)
generate_messages(DEPENDENCIES std_msgs geometry_msgs actionlib_msgs)

# Live tuning: each .cfg generates its entries from laser_node.tuning (the nodes' table rows; the
# devel space's python path, which the macro's command runs with, leads to src/laser_node), so it is
# generated again when the core changes, not only when the .cfg does (APPEND: the macro's command).
# The whole core, not a list of modules: tuning.py imports the params dataclasses from wherever they live.
generate_dynamic_reconfigure_options(cfg/Controller.cfg cfg/Aligner.cfg)
file(GLOB _core_python CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/laser_node/*.py)
foreach(_cfg Controller Aligner)
  add_custom_command(OUTPUT ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_INCLUDE_DESTINATION}/${_cfg}Config.h APPEND
    DEPENDS ${_core_python})
endforeach()

catkin_package(CATKIN_DEPENDS message_runtime std_msgs sensor_msgs geometry_msgs nav_msgs actionlib_msgs
               dynamic_reconfigure)

# ---------------------------------------------------------------- ICP binding
# A private compiled module laser_node._icp behind the Python API in
# src/laser_node/icp.py (the tf2_py layout).
find_package(PCL 1.13 REQUIRED COMPONENTS common io search kdtree registration filters features)
find_package(Eigen3 REQUIRED)
# Without this pybind11 picks its own Python and overwrites catkin's choice.
set(PYBIND11_PYTHON_VERSION ${PYTHON_VERSION_STRING})
find_package(pybind11 REQUIRED)
# Header-only; the k-d tree behind the ICP's correspondence search.
find_package(nanoflann REQUIRED)

# One translation unit per job: the binding, the staged aligner, the
# correspondence search, the point-to-line estimator, PCD files.
pybind11_add_module(_icp MODULE
  src/icp_module.cpp
  src/icp_aligner.cpp
  src/nanoflann_search.cpp
  src/point_to_line.cpp
  src/pcd_io.cpp
)
target_include_directories(_icp PRIVATE include ${PCL_INCLUDE_DIRS} ${EIGEN3_INCLUDE_DIR})
target_compile_definitions(_icp PRIVATE ${PCL_DEFINITIONS})
target_link_libraries(_icp PRIVATE ${PCL_LIBRARIES} nanoflann::nanoflann)
set_target_properties(_icp PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${CATKIN_DEVEL_PREFIX}/${CATKIN_PACKAGE_PYTHON_DESTINATION})
add_dependencies(_icp ${catkin_EXPORTED_TARGETS})

install(TARGETS _icp LIBRARY DESTINATION ${CATKIN_PACKAGE_PYTHON_DESTINATION})

# ---------------------------------------------------------------- executables
catkin_install_python(PROGRAMS
  scripts/calibration
  scripts/scan_combiner
  scripts/aligner
  scripts/controller
  scripts/simulator
  scripts/nav_standin
  scripts/experiments
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

install(DIRECTORY launch config msg srv action cfg DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

# ---------------------------------------------------------------- tests
# `catkin_make run_tests` runs every rostest suite of test/ (each a <test> node with its defaults; the
# pytest files that also run them with other arguments are ./run.sh test). CONFIGURE_DEPENDS: a suite
# added or removed is picked up at the next build.
if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  file(GLOB _rostests CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/test/*.test)
  foreach(_rostest ${_rostests})
    add_rostest(${_rostest})
  endforeach()
  # simulator.test holds two suites, chosen by check:= (its default is the topics one)
  if(EXISTS ${PROJECT_SOURCE_DIR}/test/simulator.test)
    add_rostest(test/simulator.test ARGS check:=script)
  endif()
endif()
