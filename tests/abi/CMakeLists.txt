# An outside project, as a user writes one: it finds the installed craneguard and is compiled with
# flags the library was not (-march=native: AVX, AVX-512), which changes Eigen's alignment and
# allocator unless the exported target pins them (tests/abi/run_abi_consumer.sh builds and runs it).
cmake_minimum_required(VERSION 3.22)
project(craneguard_abi_consumer CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(craneguard REQUIRED)
add_executable(abi_consumer abi_consumer.cc)
target_link_libraries(abi_consumer PRIVATE craneguard::craneguard)
