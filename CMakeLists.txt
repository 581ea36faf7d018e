cmake_minimum_required(VERSION 3.22)
project(craneguard VERSION 0.1.0 LANGUAGES CXX C)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Rebuilds of several checkouts share one compiler cache when ccache is installed (never required).
find_program(CRANEGUARD_CCACHE ccache)
if(CRANEGUARD_CCACHE)
  set(CMAKE_C_COMPILER_LAUNCHER ${CRANEGUARD_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CRANEGUARD_CCACHE})
endif()

option(CRANEGUARD_BUILD_TESTS "Build the tests" ON)
option(CRANEGUARD_BUILD_BENCH "Build the benchmarks" ON)
option(CRANEGUARD_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)

if(CRANEGUARD_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
option(CRANEGUARD_SANITIZE_THREAD "Build with ThreadSanitizer (the tsan preset: server, client, live environment)" OFF)
if(CRANEGUARD_SANITIZE_THREAD)
  add_compile_options(-fsanitize=thread -fno-omit-frame-pointer)
  add_link_options(-fsanitize=thread)
endif()

include(GNUInstallDirs)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(urdfdom REQUIRED)
find_package(tinyxml2 REQUIRED)
find_package(EXPAT REQUIRED)
find_package(assimp REQUIRED)
find_package(nanoflann REQUIRED)
find_package(liblzf REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(octomap REQUIRED)
find_package(embree 3 REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)

# Plugins are found beside the library at run time, in craneguard/plugins under the library's
# folder (src/distance/backend_registry.cc): src/ in the build tree, the libdir when installed.
set(CRANEGUARD_PLUGIN_BUILD_DIR "${CMAKE_BINARY_DIR}/src/craneguard/plugins")

add_subdirectory(src)
add_subdirectory(plugins)
add_subdirectory(examples)
# The Python module (python/), when Python 3 and pybind11 are installed.
add_subdirectory(python)

if(CRANEGUARD_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
  add_subdirectory(fuzz)
endif()
if(CRANEGUARD_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

include(CMakePackageConfigHelpers)
install(EXPORT craneguardTargets NAMESPACE craneguard:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/craneguard)
configure_package_config_file(cmake/craneguardConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/craneguardConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/craneguard)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/craneguardConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/craneguardConfig.cmake ${CMAKE_CURRENT_BINARY_DIR}/craneguardConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/craneguard)
install(DIRECTORY include/craneguard DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# The bundled crane, scenes, scenarios and server configurations: the commands' default paths
# resolve here when installed (src/tools/data_paths.cc).
install(DIRECTORY models scenarios configs DESTINATION ${CMAKE_INSTALL_DATADIR}/craneguard)
install(FILES scripts/plot_run.py DESTINATION ${CMAKE_INSTALL_DATADIR}/craneguard/scripts)
# The viewer's page and script (the command embeds them; these are for reading and reuse).
install(DIRECTORY viewer DESTINATION ${CMAKE_INSTALL_DATADIR}/craneguard)
install(FILES README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
install(DIRECTORY docs DESTINATION ${CMAKE_INSTALL_DOCDIR})  # README.md links to docs/
# The C++ quick start and the C example, with a CMake project that builds them against the install.
install(FILES examples/quick_start.cc examples/c_api_example.c DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples)
install(FILES examples/installed/CMakeLists.txt DESTINATION ${CMAKE_INSTALL_DOCDIR}/examples)
include(cmake/packaging.cmake)
