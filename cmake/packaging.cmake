# The Debian package: `cpack -G DEB` in the build folder (scripts/package) writes
# craneguard_VERSION_ARCH.deb holding everything `cmake --install` installs, under /usr: the command,
# the library and its plugins, the Python module for Debian's python3, the headers and CMake
# package, the bundled data (share/craneguard) and the docs (share/doc/craneguard).
set(CPACK_PACKAGE_NAME craneguard)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_CONTACT "craneguard maintainers")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "Real-time distance queries and collision avoidance for hydraulic cranes")
set(CPACK_PACKAGE_DESCRIPTION "A C++ library, a command line tool (craneguard) and a Python module:
EOBB shortest-distance queries between crane links and scanned point clouds behind pluggable
backends, a potential-field controller for redundant knuckle-boom cranes, a simulated scanner,
a UDP collision server and a browser viewer.")
set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_DEBIAN_FILE_NAME DEB-DEFAULT)
set(CPACK_DEBIAN_PACKAGE_SECTION science)
# The shared libraries the binaries link (dpkg-shlibdeps), and what they use at run time besides:
# the interpreter the Python module is built for and its numpy, three.js for the viewer, and for
# find_package(craneguard) the headers the public headers include (Eigen, OctoMap).
set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
set(craneguard_python_depends "")
if(CRANEGUARD_PYTHON_VERSION)
  string(REPLACE "." ";" v "${CRANEGUARD_PYTHON_VERSION}")
  list(GET v 0 major)
  list(GET v 1 minor)
  math(EXPR next "${minor} + 1")
  set(craneguard_python_depends "python3 (>= ${major}.${minor}), python3 (<< ${major}.${next}), python3-numpy, ")
endif()
set(CPACK_DEBIAN_PACKAGE_DEPENDS "${craneguard_python_depends}libjs-three, libeigen3-dev, liboctomap-dev")
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "python3-matplotlib, cmake, g++")
# cpack packages what is built; it does not build everything first (tests, benchmarks and fuzz
# targets are not installed). `cmake --build BUILD --target installed` builds what is installed.
set(CMAKE_SKIP_INSTALL_ALL_DEPENDENCY ON)
add_custom_target(installed)
add_dependencies(installed craneguard craneguard_cli craneguard_backend_brute craneguard_backend_eobb
  craneguard_backend_fcl craneguard_backend_dualtree craneguard_backend_nanoflann_exact)
if(TARGET craneguard_python)
  add_dependencies(installed craneguard_python)
endif()
include(CPack)
