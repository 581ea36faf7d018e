# The C++ quick start and the C API example against an installed craneguard (the Debian package,
# or `cmake --install --prefix P` with P on CMAKE_PREFIX_PATH), outside any source tree:
#   cp -r /usr/share/doc/craneguard/examples my_examples && cd my_examples
#   cmake -S . -B build && cmake --build build
#   craneguard scan /usr/share/craneguard/models/scenes/paper.yaml -o scan.ply
#   build/quick_start /usr/share/craneguard/models/hiab_xs033/crane.urdf scan.ply
#   build/c_api_example /usr/share/craneguard/scenarios/paper.yaml
cmake_minimum_required(VERSION 3.22)
project(craneguard_examples C CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(craneguard 0.1 REQUIRED)
add_executable(quick_start quick_start.cc)
target_link_libraries(quick_start PRIVATE craneguard::craneguard)
add_executable(c_api_example c_api_example.c)
set_target_properties(c_api_example PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON)
target_link_libraries(c_api_example PRIVATE craneguard::craneguard m)
