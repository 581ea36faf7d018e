# The Python module `craneguard` (pybind11): bindings over the public headers, no logic of its own.
# Built for /usr/bin/python3 (Debian's numpy, matplotlib and pytest live there) when its
# development files and pybind11 are installed; skipped with a message otherwise.
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module)
if(NOT Python3_FOUND)
  message(STATUS "craneguard: Python 3 development files not found; the Python module is not built")
  return()
endif()
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(STATUS "craneguard: pybind11 not found (Debian: pybind11-dev); the Python module is not built")
  return()
endif()

# NO_EXTRAS: no LTO or stripping, which would cost build time on a 2-core machine for nothing.
pybind11_add_module(craneguard_python MODULE NO_EXTRAS
  module.cc
  conversions.cc
  bind_geometry_io.cc
  bind_model.cc
  bind_environment.cc
  bind_distance.cc
  bind_world.cc
  # The command's object loading and timing code the module shares, so both load objects and summarise timings alike.
  ${PROJECT_SOURCE_DIR}/src/tools/object_loading.cc
  ${PROJECT_SOURCE_DIR}/src/tools/time_stats.cc
)
set_target_properties(craneguard_python PROPERTIES OUTPUT_NAME craneguard LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
target_compile_options(craneguard_python PRIVATE -Wall -Wextra)
# The library's private functions (PoseFromXyzRpy) and the tools' headers, as the command uses them.
target_include_directories(craneguard_python PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(craneguard_python PRIVATE craneguard)
set(CRANEGUARD_PYTHON_DIR ${CMAKE_BINARY_DIR}/python CACHE INTERNAL "Where the built Python module is (for PYTHONPATH)")
set(CRANEGUARD_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} CACHE INTERNAL "The interpreter the module is built for")
set(CRANEGUARD_PYTHON_VERSION "${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}" CACHE INTERNAL "Its version (the package's dependency)")

# Installed where Debian's /usr/bin/python3 looks for local modules (/usr/local/lib/python3.X/dist-packages
# with the default prefix); a relative rpath finds libcraneguard under any prefix.
set(CRANEGUARD_PYTHON_INSTALL_DIR "lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/dist-packages"
  CACHE STRING "Where `cmake --install` puts the Python module (relative to the prefix)")
file(RELATIVE_PATH python_to_lib "/prefix/${CRANEGUARD_PYTHON_INSTALL_DIR}" "/prefix/${CMAKE_INSTALL_LIBDIR}")
set_target_properties(craneguard_python PROPERTIES INSTALL_RPATH "$ORIGIN/${python_to_lib}")
install(TARGETS craneguard_python LIBRARY DESTINATION ${CRANEGUARD_PYTHON_INSTALL_DIR})
