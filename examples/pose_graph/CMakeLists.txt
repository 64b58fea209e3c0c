# Closing loops over drifting odometry with loopdetect's pose graph (include/loopdetect/pose_graph.h).
cmake_minimum_required(VERSION 3.16)
project(loopdetect_example_pose_graph LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT TARGET loopdetect::loopdetect)  # built on its own: the installed package
  find_package(loopdetect REQUIRED)
endif()
add_executable(example_pose_graph main.cc)
target_link_libraries(example_pose_graph PRIVATE loopdetect::loopdetect)
if(LOOPDETECT_BUILD_TESTS)  # inside the main build: ctest runs it
  add_test(NAME ExamplePoseGraph COMMAND example_pose_graph)
endif()
