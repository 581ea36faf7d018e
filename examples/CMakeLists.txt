# Example programs: the C API from C (compiled as C99, not C++), the C++ client library.
add_executable(c_api_example c_api_example.c)
set_target_properties(c_api_example PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(c_api_example PRIVATE -Wall -Wextra -pedantic)
target_link_libraries(c_api_example PRIVATE craneguard m)

add_executable(client_example client_example.cc)
target_compile_options(client_example PRIVATE -Wall -Wextra)
target_link_libraries(client_example PRIVATE craneguard)
target_compile_definitions(client_example PRIVATE CRANEGUARD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The README's C++ quick start.
add_executable(quick_start quick_start.cc)
target_compile_options(quick_start PRIVATE -Wall -Wextra)
target_link_libraries(quick_start PRIVATE craneguard)
