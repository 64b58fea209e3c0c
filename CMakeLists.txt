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
option(LOOPDETECT_BUILD_EXAMPLES "Build the example programs of examples/" ON)
option(LOOPDETECT_NATIVE "Compile for the host CPU (-march=native)" OFF)
# Reliability builds (tools/sanitize.sh, tools/fuzz.sh): every target, the library included, is
# instrumented. address = AddressSanitizer + UndefinedBehaviorSanitizer (any UB aborts), thread =
# ThreadSanitizer. LOOPDETECT_FUZZ builds the libFuzzer targets of test/fuzz/ (clang only) with
# ASan + UBSan.
set(LOOPDETECT_SANITIZE "" CACHE STRING "Sanitizer build: address (ASan + UBSan) or thread (TSan); empty = none")
set_property(CACHE LOOPDETECT_SANITIZE PROPERTY STRINGS "" address thread)
option(LOOPDETECT_FUZZ "Build the libFuzzer targets in test/fuzz/ (clang, -fsanitize=fuzzer,address,undefined)" OFF)

# The library and the CLI link only the OpenCV modules below; imgcodecs and videoio (~140 and
# ~244 shared libraries on Debian: GDAL, GStreamer, FFmpeg) cost every process ~0.3 s at start,
# so only the loopdetect_cv_io module links them and the library dlopens it when a file needs it
# (video, image formats other than PNG / JPEG, which libpng / libjpeg decode).
set(LOOPDETECT_OPENCV_LINKED core imgproc features2d calib3d dnn)  # dnn: features.type onnx (~2 more libraries)
find_package(OpenCV REQUIRED COMPONENTS ${LOOPDETECT_OPENCV_LINKED} imgcodecs videoio)
set(LOOPDETECT_OPENCV_LIBS opencv_core opencv_imgproc opencv_features2d opencv_calib3d opencv_dnn)
set(LOOPDETECT_OPENCV_IO_LIBS opencv_imgcodecs opencv_videoio)
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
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
# Two parts: loopdetect::core, what a SLAM system embeds (features, vocabulary, place indexes,
# detector, verification, pose graph), and loopdetect::eval (dataset readers, config files, ground truth and
# metrics), which needs the core; loopdetect::loopdetect is both (the CLI and the tests link it).
set(LOOPDETECT_CORE_MODULES core cv_io database detector features index posegraph verification vocabulary)
set(LOOPDETECT_CORE_SOURCES "")
foreach(module ${LOOPDETECT_CORE_MODULES})
  file(GLOB_RECURSE module_sources CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/loopdetect/${module}/*.cc)
  list(APPEND LOOPDETECT_CORE_SOURCES ${module_sources})
endforeach()
file(GLOB_RECURSE LOOPDETECT_EVAL_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/loopdetect/*.cc)
# The OpenCV I/O module's own source is built apart (below), loaded at run time only.
list(FILTER LOOPDETECT_CORE_SOURCES EXCLUDE REGEX "/loopdetect/cv_io/module\\.cc$")
list(REMOVE_ITEM LOOPDETECT_EVAL_SOURCES ${LOOPDETECT_CORE_SOURCES} ${PROJECT_SOURCE_DIR}/loopdetect/cv_io/module.cc)
add_library(loopdetect_core ${LOOPDETECT_CORE_SOURCES})
add_library(loopdetect_eval ${LOOPDETECT_EVAL_SOURCES})
target_link_libraries(loopdetect_core
  PUBLIC Eigen3::Eigen ${LOOPDETECT_OPENCV_LIBS}
  PRIVATE Ceres::ceres yaml-cpp Threads::Threads ZLIB::ZLIB PNG::PNG JPEG::JPEG ${CMAKE_DL_LIBS})
target_link_libraries(loopdetect_eval PUBLIC loopdetect_core PRIVATE Ceres::ceres yaml-cpp Threads::Threads ZLIB::ZLIB)
foreach(part core eval)
  add_library(loopdetect::${part} ALIAS loopdetect_${part})
  set_target_properties(loopdetect_${part} PROPERTIES EXPORT_NAME ${part})
  target_include_directories(loopdetect_${part}
    PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:include>
    PRIVATE ${PROJECT_SOURCE_DIR})
  target_include_directories(loopdetect_${part} SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})
  target_compile_options(loopdetect_${part} PRIVATE ${LOOPDETECT_WARNINGS})
  if(LOOPDETECT_HAS_MPOPCNT)
    target_compile_options(loopdetect_${part} PRIVATE -mpopcnt)
  endif()
  if(LOOPDETECT_NATIVE)
    target_compile_options(loopdetect_${part} PRIVATE -march=native)
  endif()
endforeach()
add_library(loopdetect INTERFACE)
target_link_libraries(loopdetect INTERFACE loopdetect_core loopdetect_eval)
add_library(loopdetect::loopdetect ALIAS loopdetect)
include(GNUInstallDirs)
# Where loopdetect/cv_io/cv_io.cc looks for the module besides next to the executable (on that
# file only: the other objects keep their flags, and their ccache entries).
set_source_files_properties(${PROJECT_SOURCE_DIR}/loopdetect/cv_io/cv_io.cc PROPERTIES COMPILE_DEFINITIONS
  "LOOPDETECT_CV_IO_INSTALL_PATH=\"${CMAKE_INSTALL_FULL_LIBDIR}/loopdetect/loopdetect_cv_io.so\";LOOPDETECT_CV_IO_LIBDIR=\"${CMAKE_INSTALL_LIBDIR}\"")

# The OpenCV image / video I/O module (loopdetect/cv_io/cv_io.h), next to the CLI and the tests.
add_library(loopdetect_cv_io MODULE ${PROJECT_SOURCE_DIR}/loopdetect/cv_io/module.cc)
set_target_properties(loopdetect_cv_io PROPERTIES PREFIX "" LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
target_include_directories(loopdetect_cv_io PRIVATE ${PROJECT_SOURCE_DIR})
target_include_directories(loopdetect_cv_io SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
target_link_libraries(loopdetect_cv_io PRIVATE ${LOOPDETECT_OPENCV_IO_LIBS} opencv_core)
target_compile_options(loopdetect_cv_io PRIVATE ${LOOPDETECT_WARNINGS})
add_dependencies(loopdetect_core loopdetect_cv_io)  # whatever links the library can load it
install(TARGETS loopdetect_cv_io LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}/loopdetect)

if(LOOPDETECT_BUILD_TOOLS)
  find_package(CLI11 REQUIRED)
  # The commands' work (run, sweep, their outputs) in a static library that the CLI's main and
  # the Python module (loopdetect.run / sweep) both link: one implementation, the same files.
  file(GLOB LOOPDETECT_TOOL_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tools/*.cc)
  list(REMOVE_ITEM LOOPDETECT_TOOL_SOURCES ${PROJECT_SOURCE_DIR}/tools/main.cc)
  add_library(loopdetect_commands STATIC ${LOOPDETECT_TOOL_SOURCES})
  target_link_libraries(loopdetect_commands PUBLIC loopdetect CLI11::CLI11 yaml-cpp Threads::Threads)  # yaml-cpp: the benchmark configuration
  target_include_directories(loopdetect_commands PUBLIC ${PROJECT_SOURCE_DIR})
  target_compile_options(loopdetect_commands PRIVATE ${LOOPDETECT_WARNINGS})
  add_executable(loopdetect_cli ${PROJECT_SOURCE_DIR}/tools/main.cc)
  set_target_properties(loopdetect_cli PROPERTIES OUTPUT_NAME loopdetect)
  target_link_libraries(loopdetect_cli PRIVATE loopdetect_commands)
  target_compile_options(loopdetect_cli PRIVATE ${LOOPDETECT_WARNINGS})
  if(LOOPDETECT_HAS_MPOPCNT)
    target_compile_options(loopdetect_commands PRIVATE -mpopcnt)
    target_compile_options(loopdetect_cli PRIVATE -mpopcnt)
  endif()
  install(TARGETS loopdetect_cli RUNTIME DESTINATION bin)
endif()

if(LOOPDETECT_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  function(loopdetect_test_executable name)
    add_executable(${name} ${ARGN})
    # imgcodecs / videoio: the tests write fixture images and videos, and cv::imread is the oracle
    # of the PNG / JPEG decoder.
    target_link_libraries(${name} PRIVATE loopdetect GTest::gtest GTest::gtest_main Threads::Threads ${LOOPDETECT_OPENCV_IO_LIBS} PNG::PNG)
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
    # The example programs as a user builds them (find_package), run on the shipped demo.
    add_test(NAME ExamplesBuildAgainstTheInstalledPackageAndFindLoops
      COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${PROJECT_BINARY_DIR} -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
        -DWORK_DIR=${PROJECT_BINARY_DIR}/examples_test -P ${PROJECT_SOURCE_DIR}/examples/run_examples_test.cmake)
    set_tests_properties(ExamplesBuildAgainstTheInstalledPackageAndFindLoops PROPERTIES TIMEOUT 900)
  endif()
endif()

if(LOOPDETECT_BUILD_EXAMPLES)
  add_subdirectory(examples)
endif()

# Python module `loopdetect` (python/): pybind11 from Debian (pybind11-dev) against the system
# interpreter. Python3_EXECUTABLE picks the interpreter (default /usr/bin/python3, whose site
# directory Debian's python3-numpy / -pytest / -matplotlib install into; a pyenv python3 first on
# PATH would not see them). Sanitizer and fuzzing builds leave it out: an instrumented module
# needs the sanitizer runtime preloaded into python.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "Python interpreter of the loopdetect module and its tests")
endif()
set(LOOPDETECT_PYTHON_DEFAULT OFF)
if(LOOPDETECT_BUILD_TOOLS AND NOT LOOPDETECT_SANITIZER_FLAGS)
  find_package(Python3 COMPONENTS Interpreter Development.Module)
  if(Python3_FOUND)
    set(PYBIND11_FINDPYTHON ON)
    find_package(pybind11 CONFIG QUIET)
    if(pybind11_FOUND)
      set(LOOPDETECT_PYTHON_DEFAULT ON)
    endif()
  endif()
endif()
option(LOOPDETECT_BUILD_PYTHON "Build the Python module (python/; needs pybind11-dev and the tools)" ${LOOPDETECT_PYTHON_DEFAULT})
if(LOOPDETECT_BUILD_PYTHON)
  if(NOT LOOPDETECT_BUILD_TOOLS)
    message(FATAL_ERROR "LOOPDETECT_BUILD_PYTHON needs LOOPDETECT_BUILD_TOOLS (loopdetect.run / sweep are the CLI's commands)")
  endif()
  if(NOT pybind11_FOUND)
    find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module)
    set(PYBIND11_FINDPYTHON ON)
    find_package(pybind11 CONFIG REQUIRED)
  endif()
  add_subdirectory(python)
endif()

if(LOOPDETECT_FUZZ)
  # One libFuzzer target per parser: test/fuzz/fuzz_<parser>.cc (run them with tools/fuzz.sh).
  file(GLOB LOOPDETECT_FUZZ_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/test/fuzz/fuzz_*.cc)
  foreach(source ${LOOPDETECT_FUZZ_SOURCES})
    get_filename_component(name ${source} NAME_WE)
    add_executable(${name} ${source})
    target_link_libraries(${name} PRIVATE loopdetect opencv_imgcodecs)  # some write fixture images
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
include(CMakePackageConfigHelpers)
install(TARGETS loopdetect_core loopdetect_eval loopdetect EXPORT loopdetectTargets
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
