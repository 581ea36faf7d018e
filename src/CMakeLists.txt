add_library(craneguard SHARED
  common/error.cc
  geometry/triangle_mesh.cc
  io/cloud_io.cc
  io/mesh_io.cc
  io/mesh_prescan.cc
  io/mesh_file_gate.cc
  io/local_origin.cc
  io/scan_formats.cc
  model/robot_model.cc
  model/package_resolver.cc
  model/urdf_loader.cc
  model/urdf_xml_check.cc
  model/surface_sampler.cc
  model/farthest_points.cc
  model/covering_radius.cc
  kinematics/kinematics.cc
  kinematics/inverse_kinematics.cc
  geometry/box.cc
  geometry/point_octree.cc
  distance/backend_config.cc
  distance/backend_registry.cc
  distance/closest_pair.cc
  distance/distance_backend.cc
  distance/clearance_bound.cc
  common/yaml_reader.cc
  environment/scene.cc
  environment/moving_body.cc
  environment/scanner_simulation.cc
  environment/cloud_filters.cc
  environment/occupancy_map.cc
  environment/octomap_stream.cc
  environment/environment.cc
  environment/unknown_space.cc
  environment/observed_space.cc
  environment/live_map.cc
  environment/ray_caster.cc
  environment/spinning_lidar.cc
  environment/octree_keys.cc
  environment/finest_leaf_index.cc
  world/collision_world.cc
  world/mapped_volume.cc
  control/apf_controller.cc
  control/actuator_model.cc
  control/actuator_uncertainty.cc
  control/safety_filter.cc
  control/swing_allowance.cc
  control/guidance.cc
  control/tcp_path_search.cc
  sim/crane_sim.cc
  sim/scenario.cc
  sim/judge.cc
  sim/scene_family.cc
  sim/live_perception.cc
  sim/scanner_views.cc
  sim/people_separation.cc
  sim/failure_reason.cc
  sim/motion_smoothness.cc
  server/protocol.cc
  server/server_config.cc
  server/collision_service.cc
  server/request_handling.cc
  server/chunk_assembly.cc
  server/redundancy_monitor.cc
  server/world_builder.cc
  server/log_ring.cc
  server/udp_server.cc
  server/message_auth.cc
  client/server_client.cc
  client/remote_world.cc
  client/load_probe.cc
  c_api/c_api.cc
  io/atomic_output.cc
  common/input_file.cc
  common/input_tracking.cc
)
add_library(craneguard::craneguard ALIAS craneguard)
target_include_directories(craneguard PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(craneguard PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  ${OCTOMAP_INCLUDE_DIRS}
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_options(craneguard PRIVATE -Wall -Wextra)
# The ABI must not depend on the consumer's flags. Eigen's alignment follows -march (16 bytes
# with SSE2, 64 with AVX-512), and with it the layout of public structs holding fixed-size
# matrices, the alignment code assumes of dynamic storage, and the allocator: plain malloc at 16
# bytes, a hand-made one (the real pointer stored before the block) above, so a PointCloud from
# ReadPointCloud crashed in free() in a -march=native consumer. Every user of the exported target
# gets the library's 16 bytes and the hand-made allocator, which frees and reallocates blocks of
# any alignment correctly (tests/abi builds such a consumer).
target_compile_definitions(craneguard PUBLIC EIGEN_MAX_ALIGN_BYTES=16 EIGEN_MALLOC_ALREADY_ALIGNED=0)
target_link_libraries(craneguard
  PUBLIC Eigen3::Eigen ${OCTOMAP_LIBRARIES}
  PRIVATE ZLIB::ZLIB Threads::Threads urdfdom::urdfdom_model tinyxml2::tinyxml2 EXPAT::EXPAT assimp::assimp nanoflann::nanoflann liblzf::liblzf yaml-cpp embree ${CMAKE_DL_LIBS})
# The build tree's layout is the install tree's: the plugins in craneguard/plugins beside the
# library (CRANEGUARD_PLUGIN_BUILD_DIR), where the library looks for them.
set_target_properties(craneguard PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}
  LIBRARY_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
install(TARGETS craneguard EXPORT craneguardTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})

# libsodium: the MAC of the server's datagrams (HMAC-SHA-512-256) and random keys (keygen).
find_package(PkgConfig REQUIRED)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
target_link_libraries(craneguard PRIVATE PkgConfig::SODIUM)

add_subdirectory(tools)
