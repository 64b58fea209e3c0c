# ctest driver: install the built project into a scratch prefix, build examples/ against it with
# find_package(loopdetect), run the two image examples on the shipped demo and check they find
# loops. Variables: BUILD_DIR, SOURCE_DIR, WORK_DIR.
file(REMOVE_RECURSE ${WORK_DIR})
execute_process(COMMAND ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${WORK_DIR}/prefix RESULT_VARIABLE rc OUTPUT_QUIET)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "install failed: ${rc}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} -S ${SOURCE_DIR}/examples -B ${WORK_DIR}/build -DCMAKE_BUILD_TYPE=Release
                -DCMAKE_PREFIX_PATH=${WORK_DIR}/prefix RESULT_VARIABLE rc OUTPUT_QUIET)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "configuring the examples failed: ${rc}")
endif()
execute_process(COMMAND ${CMAKE_COMMAND} --build ${WORK_DIR}/build -j2 RESULT_VARIABLE rc OUTPUT_QUIET)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "building the examples failed: ${rc}")
endif()
set(demo ${SOURCE_DIR}/data/kitti_demo)
# The demo's camera (data/kitti_demo/sequences/00/calib.txt, P0).
set(camera 287.5424 287.5424 242.8771 74.0863)
execute_process(COMMAND ${WORK_DIR}/build/minimal/minimal ${demo}/vocabulary.ldv ${demo}/sequences/00/image_0 0.1 ${camera}
                RESULT_VARIABLE rc OUTPUT_VARIABLE out)
if(NOT rc EQUAL 0 OR NOT out MATCHES "413 images, ([1-9][0-9]*) loops")
  message(FATAL_ERROR "minimal failed: ${rc} ${out}")
endif()
message(STATUS "minimal: ${CMAKE_MATCH_1} loops")
execute_process(COMMAND ${WORK_DIR}/build/orbslam_keyframes/orbslam_keyframes ${demo}/vocabulary.ldv
                ${demo}/sequences/00/image_0 ${camera} ${WORK_DIR} RESULT_VARIABLE rc OUTPUT_VARIABLE out)
if(NOT rc EQUAL 0 OR NOT out MATCHES "reloaded 104 keyframes" OR NOT out MATCHES "207 keyframes, ([1-9][0-9]*) loops"
   OR NOT out MATCHES "rotation")
  message(FATAL_ERROR "orbslam_keyframes failed: ${rc} ${out}")
endif()
message(STATUS "orbslam_keyframes: ${CMAKE_MATCH_1} loops")
