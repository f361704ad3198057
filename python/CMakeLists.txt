# The casg Python module (CASG_PYTHON=ON): build/python/casg/ is an importable package
# (PYTHONPATH=build/python), _casg linked statically against the casg libraries.
find_package(Python3 COMPONENTS Interpreter Development.Module REQUIRED)
find_package(pybind11 CONFIG REQUIRED)
# The module imports NumPy at run time: an interpreter without it (a pyenv or venv python found
# first in PATH) would build a module that cannot be used.
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy" RESULT_VARIABLE CASG_PYTHON_NUMPY
                OUTPUT_QUIET ERROR_QUIET)
if(NOT CASG_PYTHON_NUMPY EQUAL 0)
  message(FATAL_ERROR "CASG_PYTHON: ${Python3_EXECUTABLE} cannot import numpy; "
                      "pass -DPython3_EXECUTABLE=/usr/bin/python3 (Debian's, with python3-numpy)")
endif()

file(GLOB CASG_PYTHON_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
# NO_EXTRAS: no LTO (the casg libraries it links are not LTO-built either; GCC 12 warns
# spuriously in AVX-512 headers when it re-optimises them at link time).
pybind11_add_module(casg_python MODULE NO_EXTRAS ${CASG_PYTHON_SOURCES})
target_link_libraries(casg_python PRIVATE casg_all)
target_compile_definitions(casg_python PRIVATE CASG_PROJECT_VERSION="${PROJECT_VERSION}")
set(CASG_PYTHON_PACKAGE ${CMAKE_CURRENT_BINARY_DIR}/casg)
set_target_properties(casg_python PROPERTIES OUTPUT_NAME _casg LIBRARY_OUTPUT_DIRECTORY ${CASG_PYTHON_PACKAGE})
# The package's Python part, copied beside the module at every build.
add_custom_command(TARGET casg_python POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/casg/__init__.py
          ${CASG_PYTHON_PACKAGE}/__init__.py)

# cmake --install (component python): the package into <prefix>/lib/python3.X/dist-packages,
# on Debian's sys.path for the /usr/local prefix.
set(CASG_PYTHON_INSTALL_DIR
    "${CMAKE_INSTALL_LIBDIR}/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages"
    CACHE STRING "Where cmake --install puts the casg Python package, relative to the prefix")
install(TARGETS casg_python LIBRARY DESTINATION ${CASG_PYTHON_INSTALL_DIR}/casg COMPONENT python)
install(FILES casg/__init__.py DESTINATION ${CASG_PYTHON_INSTALL_DIR}/casg COMPONENT python)

if(CASG_BUILD_TESTS)
  # The pytest suite (python/tests/), run by ctest and so by .ci/run; it drives the casg binary
  # too, to compare the bindings with the CLI.
  add_test(NAME Python.pytest
           COMMAND ${Python3_EXECUTABLE} -m pytest -q -p no:cacheprovider -p no:hypothesispytest ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(Python.pytest PROPERTIES TIMEOUT 900 ENVIRONMENT
    "PYTHONPATH=${CMAKE_CURRENT_BINARY_DIR};CASG_BINARY=${CMAKE_BINARY_DIR}/casg;CASG_SOURCE_DIR=${PROJECT_SOURCE_DIR};CASG_VALIDATE=1;CASG_POISON_EMPTY=1;XDG_CACHE_HOME=${CMAKE_BINARY_DIR}/test-cache")
endif()
