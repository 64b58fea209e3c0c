# The example programs. Built with the project (LOOPDETECT_BUILD_EXAMPLES, on by default) and on
# their own against an installed loopdetect, as a user's project would:
#   cmake -S examples -B build-examples -DCMAKE_PREFIX_PATH=<install prefix>
cmake_minimum_required(VERSION 3.16)
project(loopdetect_examples LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT TARGET loopdetect::core)
  find_package(loopdetect REQUIRED)
endif()
add_subdirectory(minimal)
add_subdirectory(orbslam_keyframes)
add_subdirectory(pose_graph)
