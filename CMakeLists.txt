cmake_minimum_required(VERSION 3.16)
project(loopdetect VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(LOOPDETECT_BUILD_TESTS "Build the GoogleTest suite" ON)
option(LOOPDETECT_BUILD_TOOLS "Build the loopdetect command-line tool" ON)
option(LOOPDETECT_NATIVE "Compile for the host CPU (-march=native)" OFF)

find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d videoio)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)

set(LOOPDETECT_WARNINGS -Wall -Wextra -Wpedantic)
# popcnt is on every x86-64 CPU made since 2008; without it std::popcount is a slow table walk.
include(CheckCXXCompilerFlag)
check_cxx_compiler_flag(-mpopcnt LOOPDETECT_HAS_MPOPCNT)

# Library: one folder per pipeline stage under loopdetect/, public headers in include/loopdetect/.
file(GLOB_RECURSE LOOPDETECT_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/loopdetect/*.cc)
add_library(loopdetect ${LOOPDETECT_SOURCES})
add_library(loopdetect::loopdetect ALIAS loopdetect)
target_include_directories(loopdetect
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
  PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(loopdetect
  PUBLIC Eigen3::Eigen ${OpenCV_LIBS}
  PRIVATE Ceres::ceres yaml-cpp Threads::Threads ZLIB::ZLIB)
target_include_directories(loopdetect SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
target_compile_options(loopdetect PRIVATE ${LOOPDETECT_WARNINGS})
if(LOOPDETECT_HAS_MPOPCNT)
  target_compile_options(loopdetect PRIVATE -mpopcnt)
endif()
if(LOOPDETECT_NATIVE)
  target_compile_options(loopdetect PRIVATE -march=native)
endif()

if(LOOPDETECT_BUILD_TOOLS)
  find_package(CLI11 REQUIRED)
  file(GLOB LOOPDETECT_TOOL_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tools/*.cc)
  add_executable(loopdetect_cli ${LOOPDETECT_TOOL_SOURCES})
  set_target_properties(loopdetect_cli PROPERTIES OUTPUT_NAME loopdetect)
  target_link_libraries(loopdetect_cli PRIVATE loopdetect CLI11::CLI11 Threads::Threads)
  target_include_directories(loopdetect_cli PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(loopdetect_cli PRIVATE ${LOOPDETECT_WARNINGS})
  if(LOOPDETECT_HAS_MPOPCNT)
    target_compile_options(loopdetect_cli PRIVATE -mpopcnt)
  endif()
  install(TARGETS loopdetect_cli RUNTIME DESTINATION bin)
endif()

if(LOOPDETECT_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  file(GLOB LOOPDETECT_TEST_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/test/*_test.cc)
  add_executable(loopdetect_tests ${LOOPDETECT_TEST_SOURCES})
  target_link_libraries(loopdetect_tests PRIVATE loopdetect GTest::gtest GTest::gtest_main Threads::Threads)
  add_dependencies(loopdetect_tests loopdetect_cli)  # the CLI tests run the built tool
  target_include_directories(loopdetect_tests PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(loopdetect_tests PRIVATE ${LOOPDETECT_WARNINGS})
  target_compile_definitions(loopdetect_tests PRIVATE
    LOOPDETECT_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/test/data"
    LOOPDETECT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    LOOPDETECT_CLI_PATH="$<TARGET_FILE:loopdetect_cli>")
  include(GoogleTest)
  gtest_discover_tests(loopdetect_tests DISCOVERY_TIMEOUT 60)
  add_test(NAME InstalledPackageWorksWithFindPackage
    COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
      -DWORK_DIR=${PROJECT_BINARY_DIR}/consumer_test -P ${PROJECT_SOURCE_DIR}/test/consumer/run_consumer_test.cmake)
endif()

# Installation + exported package so that find_package(loopdetect) works for a SLAM project.
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS loopdetect EXPORT loopdetectTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/loopdetect DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT loopdetectTargets NAMESPACE loopdetect::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/loopdetect)
configure_package_config_file(cmake/loopdetectConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/loopdetectConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/loopdetect)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/loopdetectConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/loopdetectConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/loopdetectConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/loopdetect)
