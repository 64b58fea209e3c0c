add_executable(minimal minimal.cc)
target_link_libraries(minimal PRIVATE loopdetect::core)
