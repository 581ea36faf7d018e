add_executable(craneguard_cli
  craneguard_main.cc
  command_help.cc
  model_info_command.cc
  sample_command.cc
  scan_command.cc
  query_command.cc
  validate_command.cc
  simulate_command.cc
  sweep.cc
  sweep_records.cc
  merge_sweep_command.cc
  campaign_command.cc
  hydraulics_sweep.cc
  bench_command.cc
  bench_clouds.cc
  bench_update.cc
  nanoflann_baseline.cc
  serve_command.cc
  client_commands.cc
  run_output.cc
  run_folder.cc
  time_stats.cc
  object_loading.cc
  data_paths.cc
  error_format.cc
  certify.cc
)
set_target_properties(craneguard_cli PROPERTIES OUTPUT_NAME craneguard)
target_compile_options(craneguard_cli PRIVATE -Wall -Wextra)
target_link_libraries(craneguard_cli PRIVATE craneguard CLI11::CLI11 nlohmann_json::nlohmann_json)
# Installed, the command finds libcraneguard relative to itself (any prefix, also when moved).
file(RELATIVE_PATH bin_to_lib "/prefix/${CMAKE_INSTALL_BINDIR}" "/prefix/${CMAKE_INSTALL_LIBDIR}")
set_target_properties(craneguard_cli PROPERTIES INSTALL_RPATH "$ORIGIN/${bin_to_lib}")
install(TARGETS craneguard_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The tools share the library's private code (YAML reading).
target_include_directories(craneguard_cli PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_definitions(craneguard_cli PRIVATE CRANEGUARD_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# Default data paths (models/, scenarios/, configs/): the source tree when run from this build
# tree, else the install tree (top-level CMakeLists.txt installs them to share/craneguard).
set_source_files_properties(craneguard_main.cc PROPERTIES COMPILE_DEFINITIONS "CRANEGUARD_VERSION=\"${PROJECT_VERSION}\"")
set_source_files_properties(data_paths.cc PROPERTIES COMPILE_DEFINITIONS
  "CRANEGUARD_BUILD_DIR=\"${PROJECT_BINARY_DIR}\";CRANEGUARD_DATA_INSTALL_DIR=\"${CMAKE_INSTALL_FULL_DATADIR}/craneguard\"")
# The 3D viewer: the page's template and script (viewer/) compiled in; three.js is read from
# Debian's libjs-three when a page is written.
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.cc
  COMMAND ${CMAKE_COMMAND} -DHTML=${PROJECT_SOURCE_DIR}/viewer/viewer.html -DJS=${PROJECT_SOURCE_DIR}/viewer/viewer.js
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.cc -P ${PROJECT_SOURCE_DIR}/cmake/embed_viewer.cmake
  DEPENDS ${PROJECT_SOURCE_DIR}/viewer/viewer.html ${PROJECT_SOURCE_DIR}/viewer/viewer.js ${PROJECT_SOURCE_DIR}/cmake/embed_viewer.cmake
  COMMENT "Embedding the viewer page")
# The viewer's writers, the progress line and starting other programs, a library so tests/ can link them.
add_library(craneguard_tools_common STATIC viewer_run_files.cc viewer_page.cc progress.cc child_process.cc ${CMAKE_CURRENT_BINARY_DIR}/viewer_assets.cc)
target_link_libraries(craneguard_tools_common PUBLIC craneguard nlohmann_json::nlohmann_json)
target_include_directories(craneguard_tools_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/src)
target_compile_options(craneguard_tools_common PRIVATE -Wall -Wextra)
target_sources(craneguard_cli PRIVATE view_command.cc)
target_link_libraries(craneguard_cli PRIVATE craneguard_tools_common)
