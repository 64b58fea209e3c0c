# The Python module `loopdetect`, built as build/python/loopdetect*.so (PYTHONPATH=build/python).
# NO_EXTRAS: no LTO (the work is in the static libraries, not in this file) and a faster link.
pybind11_add_module(loopdetect_python NO_EXTRAS loopdetect_module.cc)
set_target_properties(loopdetect_python PROPERTIES OUTPUT_NAME loopdetect LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
target_link_libraries(loopdetect_python PRIVATE loopdetect loopdetect_commands)
target_include_directories(loopdetect_python PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_options(loopdetect_python PRIVATE ${LOOPDETECT_WARNINGS})

# Relative to CMAKE_INSTALL_PREFIX: with the default prefix /usr/local this is Debian's
# /usr/local/lib/python3.X/dist-packages, on the system interpreter's sys.path.
set(LOOPDETECT_PYTHON_INSTALL_DIR "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages"
    CACHE STRING "Where `cmake --install` puts the Python module (relative to CMAKE_INSTALL_PREFIX, or absolute)")
install(TARGETS loopdetect_python LIBRARY DESTINATION ${LOOPDETECT_PYTHON_INSTALL_DIR})
# loopdetect_dask (distributed sweeps on Dask): pure Python, beside the module in the build tree
# (copied again whenever it changes) and in the install.
configure_file(loopdetect_dask.py ${PROJECT_BINARY_DIR}/python/loopdetect_dask.py COPYONLY)
install(FILES loopdetect_dask.py DESTINATION ${LOOPDETECT_PYTHON_INSTALL_DIR})

if(LOOPDETECT_BUILD_TESTS)
  # pytest of python/tests against the built module; the CLI is the oracle of some tests.
  add_test(NAME PythonModuleTests
    COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${PROJECT_BINARY_DIR}/python LOOPDETECT_CLI=$<TARGET_FILE:loopdetect_cli>
      LOOPDETECT_SOURCE_DIR=${PROJECT_SOURCE_DIR} LOOPDETECT_NO_PROGRESS=1
      ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/tests
    WORKING_DIRECTORY ${PROJECT_BINARY_DIR})
  set_tests_properties(PythonModuleTests PROPERTIES TIMEOUT 600)
endif()
