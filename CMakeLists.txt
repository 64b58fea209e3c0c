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
option(LOOPDETECT_BUILD_EXAMPLES "Build the example programs in examples/" ON)
option(LOOPDETECT_NATIVE "Compile for the host CPU (-march=native)" OFF)
# Reliability builds (tools/sanitize.sh, tools/fuzz.sh): every target, the library included, is
# instrumented. address = AddressSanitizer + UndefinedBehaviorSanitizer (any UB aborts), thread =
# ThreadSanitizer. LOOPDETECT_FUZZ builds the libFuzzer targets of test/fuzz/ (clang only) with
# ASan + UBSan.
set(LOOPDETECT_SANITIZE "" CACHE STRING "Sanitizer build: address (ASan + UBSan) or thread (TSan); empty = none")
set_property(CACHE LOOPDETECT_SANITIZE PROPERTY STRINGS "" address thread)
option(LOOPDETECT_FUZZ "Build the libFuzzer targets in test/fuzz/ (clang, -fsanitize=fuzzer,address,undefined)" OFF)

find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs features2d calib3d videoio)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)

set(LOOPDETECT_WARNINGS -Wall -Wextra -Wpedantic)

set(LOOPDETECT_SANITIZER_FLAGS "")
if(LOOPDETECT_SANITIZE STREQUAL "address")
  set(LOOPDETECT_SANITIZER_FLAGS -fsanitize=address,undefined -fno-sanitize-recover=undefined)
elseif(LOOPDETECT_SANITIZE STREQUAL "thread")
  set(LOOPDETECT_SANITIZER_FLAGS -fsanitize=thread)
elseif(NOT LOOPDETECT_SANITIZE STREQUAL "")
  message(FATAL_ERROR "LOOPDETECT_SANITIZE must be address, thread or empty (got '${LOOPDETECT_SANITIZE}')")
endif()
if(LOOPDETECT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "LOOPDETECT_FUZZ needs clang (libFuzzer): configure with CXX=clang++-14")
  endif()
  if(LOOPDETECT_SANITIZE STREQUAL "thread")
    message(FATAL_ERROR "LOOPDETECT_FUZZ uses ASan + UBSan; it cannot be combined with LOOPDETECT_SANITIZE=thread")
  endif()
  # Coverage instrumentation everywhere; the fuzz targets link libFuzzer's main (-fsanitize=fuzzer).
  set(LOOPDETECT_SANITIZER_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined)
endif()
if(LOOPDETECT_SANITIZER_FLAGS)
  add_compile_options(${LOOPDETECT_SANITIZER_FLAGS} -fno-omit-frame-pointer)
  string(REPLACE "fuzzer-no-link," "" LOOPDETECT_SANITIZER_LINK_FLAGS "${LOOPDETECT_SANITIZER_FLAGS}")
  add_link_options(${LOOPDETECT_SANITIZER_LINK_FLAGS})
endif()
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
  function(loopdetect_test_executable name)
    add_executable(${name} ${ARGN})
    target_link_libraries(${name} PRIVATE loopdetect GTest::gtest GTest::gtest_main Threads::Threads)
    target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
    target_compile_options(${name} PRIVATE ${LOOPDETECT_WARNINGS})
    target_compile_definitions(${name} PRIVATE
      LOOPDETECT_TEST_DATA_DIR="${PROJECT_SOURCE_DIR}/test/data"
      LOOPDETECT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    if(TARGET loopdetect_cli)
      add_dependencies(${name} loopdetect_cli)  # the CLI tests run the built tool
      target_compile_definitions(${name} PRIVATE LOOPDETECT_CLI_PATH="$<TARGET_FILE:loopdetect_cli>")
    else()  # LOOPDETECT_BUILD_TOOLS=OFF: the CLI tests fail, run the others
      target_compile_definitions(${name} PRIVATE LOOPDETECT_CLI_PATH="loopdetect-not-built")
    endif()
  endfunction()
  file(GLOB LOOPDETECT_TEST_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/test/*_test.cc)
  loopdetect_test_executable(loopdetect_tests ${LOOPDETECT_TEST_SOURCES})
  if(LOOPDETECT_SANITIZE STREQUAL "thread")
    # What the TSan run of tools/sanitize.sh needs: the tests where threads share a detector, a
    # verifier or a trainer (a third of the suite's compile time).
    loopdetect_test_executable(loopdetect_thread_tests
      ${PROJECT_SOURCE_DIR}/test/loop_detector_test.cc ${PROJECT_SOURCE_DIR}/test/loop_detector_threads_test.cc
      ${PROJECT_SOURCE_DIR}/test/geometric_verification_test.cc ${PROJECT_SOURCE_DIR}/test/vocabulary_test.cc)
  endif()
  include(GoogleTest)
  # A hung test fails after 10 minutes instead of holding CI to its limit.
  gtest_discover_tests(loopdetect_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
  # Packaging, not memory safety: an instrumented library would need the sanitizer runtime in the
  # consumer's link too, so sanitizer builds leave this test out.
  if(NOT LOOPDETECT_SANITIZER_FLAGS)
    add_test(NAME InstalledPackageWorksWithFindPackage
      COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
        -DWORK_DIR=${PROJECT_BINARY_DIR}/consumer_test -P ${PROJECT_SOURCE_DIR}/test/consumer/run_consumer_test.cmake)
  endif()
endif()

if(LOOPDETECT_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

if(LOOPDETECT_FUZZ)
  # One libFuzzer target per parser: test/fuzz/fuzz_<parser>.cc (run them with tools/fuzz.sh).
  file(GLOB LOOPDETECT_FUZZ_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/test/fuzz/fuzz_*.cc)
  foreach(source ${LOOPDETECT_FUZZ_SOURCES})
    get_filename_component(name ${source} NAME_WE)
    add_executable(${name} ${source})
    target_link_libraries(${name} PRIVATE loopdetect)
    target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR})
    target_compile_options(${name} PRIVATE ${LOOPDETECT_WARNINGS})
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
    list(APPEND LOOPDETECT_FUZZ_TARGETS ${name})
  endforeach()
  # Writes the seed corpus of test/fuzz/corpus/ with the library's own writers.
  add_executable(fuzz_make_corpus ${PROJECT_SOURCE_DIR}/test/fuzz/make_corpus.cc)
  target_link_libraries(fuzz_make_corpus PRIVATE loopdetect)
  target_include_directories(fuzz_make_corpus PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_options(fuzz_make_corpus PRIVATE ${LOOPDETECT_WARNINGS})
  set_target_properties(fuzz_make_corpus PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
  add_custom_target(fuzz_targets DEPENDS ${LOOPDETECT_FUZZ_TARGETS} fuzz_make_corpus)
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
