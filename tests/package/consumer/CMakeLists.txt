# An outside project as a user writes one against an installed craneguard (the Debian package or
# `cmake --install --prefix P`): find_package, one target, nothing from the source tree.
cmake_minimum_required(VERSION 3.22)
project(craneguard_package_consumer CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(craneguard 0.1 REQUIRED)
add_executable(package_consumer package_consumer.cc)
target_link_libraries(package_consumer PRIVATE craneguard::craneguard)
