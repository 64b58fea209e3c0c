# Example programs using the library's public API. Built from the main CMakeLists
# (LOOPDETECT_BUILD_EXAMPLES, default ON), or each on its own against an installed loopdetect
# (cmake -S examples/<name> -B build -DCMAKE_PREFIX_PATH=<prefix>). One folder per example.
add_subdirectory(pose_graph)
