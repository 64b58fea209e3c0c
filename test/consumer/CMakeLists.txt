# A tiny downstream project: proves that an installed loopdetect is usable with find_package.
cmake_minimum_required(VERSION 3.16)
project(loopdetect_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
find_package(loopdetect REQUIRED)
add_executable(consumer main.cc)
target_link_libraries(consumer PRIVATE loopdetect::loopdetect)
