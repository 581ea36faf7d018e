add_executable(craneguard_cli
  craneguard_main.cc
  model_info_command.cc
  sample_command.cc
  scan_command.cc
  query_command.cc
  validate_command.cc
  simulate_command.cc
  sweep.cc
  bench_command.cc
  serve_command.cc
  client_commands.cc
  run_output.cc
  time_stats.cc
  object_loading.cc
  certify.cc
)
set_target_properties(craneguard_cli PROPERTIES OUTPUT_NAME craneguard)
target_compile_options(craneguard_cli PRIVATE -Wall -Wextra)
target_link_libraries(craneguard_cli PRIVATE craneguard CLI11::CLI11 nlohmann_json::nlohmann_json)
install(TARGETS craneguard_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The tools share the library's private helpers (YAML reading).
target_include_directories(craneguard_cli PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_definitions(craneguard_cli PRIVATE CRANEGUARD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
