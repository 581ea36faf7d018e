add_library(craneguard SHARED
  common/error.cc
  geometry/triangle_mesh.cc
  io/cloud_io.cc
  io/mesh_io.cc
  model/robot_model.cc
  model/package_resolver.cc
  model/urdf_loader.cc
  model/surface_sampler.cc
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
  environment/scanner_simulation.cc
  environment/cloud_filters.cc
  environment/occupancy_map.cc
  environment/environment.cc
  world/collision_world.cc
  control/apf_controller.cc
  sim/crane_sim.cc
  sim/scenario.cc
  server/protocol.cc
  server/server_config.cc
  server/collision_service.cc
  server/udp_server.cc
  client/server_client.cc
  client/remote_world.cc
  client/load_probe.cc
  c_api/c_api.cc
)
add_library(craneguard::craneguard ALIAS craneguard)
target_include_directories(craneguard PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_include_directories(craneguard PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
  ${OCTOMAP_INCLUDE_DIRS}
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_compile_options(craneguard PRIVATE -Wall -Wextra)
target_link_libraries(craneguard
  PUBLIC Eigen3::Eigen ${OCTOMAP_LIBRARIES}
  PRIVATE ZLIB::ZLIB Threads::Threads urdfdom::urdfdom_model tinyxml2::tinyxml2 assimp::assimp nanoflann::nanoflann liblzf::liblzf yaml-cpp embree ${CMAKE_DL_LIBS})
set_source_files_properties(distance/backend_registry.cc PROPERTIES COMPILE_DEFINITIONS
  "CRANEGUARD_PLUGIN_BUILD_DIR=\"${CRANEGUARD_PLUGIN_BUILD_DIR}\";CRANEGUARD_PLUGIN_INSTALL_DIR=\"${CRANEGUARD_PLUGIN_INSTALL_DIR}\"")
set_target_properties(craneguard PROPERTIES VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR})
install(TARGETS craneguard EXPORT craneguardTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR} ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})

add_subdirectory(tools)
