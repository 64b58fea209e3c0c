find_package(OpenCV REQUIRED COMPONENTS core imgcodecs features2d)
add_executable(orbslam_keyframes orbslam_keyframes.cc)
target_link_libraries(orbslam_keyframes PRIVATE loopdetect::core ${OpenCV_LIBS})
